"""Shared pieces of the sub-commands: case arguments, their validation, JSON output,
progress display."""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..live.parameters import BY_NAME


def _range(name: str) -> tuple[float, float]:
    spec = BY_NAME[name]
    return spec.low, spec.high


# Every numeric argument of every sub-command, by its argparse dest: (low, high, kind),
# closed ranges; "open" excludes the lower bound. The case and march ranges are the live
# node's (one table, ros.parameters), where the model and the march are valid.
U_STAR = _range("u_star")
R = _range("r")
ARGUMENT_RANGES = {
    "u_star": (*U_STAR, "real"), "u_ref": (*_range("u_ref"), "real"),
    "u_from": (*U_STAR, "real"), "u_min": (*U_STAR, "real"), "u_max": (*U_STAR, "real"),
    "lco_u_star": (*U_STAR, "real"),
    "chi": (*_range("chi"), "real"), "r": (*R, "real"), "bounds": (*R, "real"),
    "r_start": (*R, "real"),
    "dt": (*_range("dt"), "real"),
    "block_steps": (1, 200_000, "int"),       # ten paper blocks; recorded for measurement
    "max_blocks": (1, 1000, "int"),
    "tol": (0.0, 1.0, "open"), "floor": (0.0, 1.0, "open"), "tolerance": (0.0, 1.0, "open"),
    "max_step": (0.0, 100.0, "open"),
    "order": (0, 8, "int"),
    "workers": (1, 256, "int"),
    # gusts and turbulence: w_g = (gust velocity)/U, sigma_w/U, L_w/b, reduced frequency
    "amplitude": (-1.0, 1.0, "real"), "intensity": (0.0, 1.0, "real"),
    "length_scale": (0.0, 1e5, "open"), "k": (0.0, 100.0, "open"),
    "duration": (0.0, 1e9, "open"), "settle": (0.0, 1e9, "real"),
    "bins": (1, 1000, "int"), "seed": (0, 2 ** 63 - 1, "int"),
    # flap feedback: gains, the bound on u_delta (a static flap angle, rad), the sampled loop
    "k_min": (-1e3, 1e3, "real"), "k_max": (-1e3, 1e3, "real"),
    "max_flap_moment": (0.0, 10.0, "open"), "n_scan": (3, 1000, "int"),
    "sample_rate": (*_range("sample_rate"), "real"), "delay": (0.0, 1.0, "real"),
    "omega_alpha": (*_range("omega_alpha"), "real"),
    # the optimum load's curve
    "span": (1.0, 100.0, "open"), "points": (2, 1000, "int"),
    # pictures of a log: seconds of simulated time, frames per second of video
    "t_from": (0.0, 1e12, "real"), "t_to": (0.0, 1e12, "real"), "at": (0.0, 1e12, "real"),
    "window": (0.0, 3600.0, "open"), "fps": (0.0, 120.0, "open"), "speed": (1e-3, 1e3, "real"),
}
OPTION_NAMES = {"t_from": "from", "t_to": "to"}
"""Options whose argparse dest is not their name."""
CONTINUATION_RANGES = {"u_star": U_STAR, "r": _range("r"), "chi": _range("chi")}
"""--to of branch-lco, by --parameter."""
OUTPUT_FILES = ("plot", "out")
"""Path arguments that name a file to write (a folder for ``paper --out``)."""


def check_number(name: str, value, low: float, high: float, kind: str = "real"):
    """``value`` finite and within [low, high] ((low, high] for kind "open"), an integer
    for kind "int"; ValueError naming the option otherwise."""
    option = "--" + name.replace("_", "-")
    if isinstance(value, (list, tuple)):
        for v in value:
            check_number(name, v, low, high, kind)
        return value
    ok = math.isfinite(value) and (low < value if kind == "open" else low <= value) \
        and value <= high
    if not ok:
        bounds = f"{'(' if kind == 'open' else '['}{low:g}, {high:g}]"
        what = "an integer" if kind == "int" else "a finite number"
        raise ValueError(f"{option} must be {what} in {bounds}, got {value!r}")
    return value


def output_file(option: str, path: str, *, image: bool = False) -> Path:
    """A file to write, checked before any work: a name, in an existing folder that can be
    written, not a folder itself; with ``image`` a format matplotlib writes."""
    if not str(path).strip():
        raise ValueError(f"{option} needs a file name")
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"cannot write {option} {path}: it is a folder, not a file")
    folder = target.parent
    if not folder.is_dir():
        raise ValueError(f"cannot write {option} {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write {option} {path}: no permission in folder {folder}")
    if image:
        from matplotlib.backend_bases import FigureCanvasBase
        formats = FigureCanvasBase.get_supported_filetypes()
        if target.suffix[1:].lower() not in formats:
            raise ValueError(f"cannot write {option} {path}: the name must end in an image "
                             f"format ({', '.join('.' + f for f in sorted(formats))})")
    return target


def output_folder(option: str, path: str) -> Path:
    """A folder to write into (created by the command): a name, not an existing file."""
    if not str(path).strip():
        raise ValueError(f"{option} needs a folder name")
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise ValueError(f"cannot write {option} {path}: it is a file, not a folder")
    return target


def check_arguments(args) -> None:
    """Validate every number and output path of a parsed command line before any work
    (the library validates the rest: mountings, bases, model choices)."""
    given = vars(args)
    for name, (low, high, kind) in ARGUMENT_RANGES.items():
        if given.get(name) is not None:
            check_number(OPTION_NAMES.get(name, name), given[name], low, high, kind)
    if given.get("u_min") is not None and given.get("u_max") is not None \
            and not args.u_min < args.u_max:
        raise ValueError(f"--u-min must be below --u-max, got {args.u_min:g} and {args.u_max:g}")
    if given.get("to") is not None:
        low, high = CONTINUATION_RANGES[given.get("parameter", "u_star")]
        check_number("to", args.to, low, high)
    for name in OUTPUT_FILES:
        value = given.get(name)
        if value is None:
            continue
        if args.command == "paper":
            output_folder("--" + name, value)
        else:
            output_file("--" + name, value, image=name == "plot")
    if given.get("dask") is not None and not str(args.dask).strip():
        raise ValueError("--dask needs a scheduler address, e.g. tcp://host:8786")


def add_json(parser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print exactly one JSON object on stdout")


def add_case_arguments(parser, *, many_u: bool = False, u_default: float | None = 7.0,
                       mounting_default: str = "plunge") -> None:
    """--u-star, --mounting, --chi, --r (ranges: :func:`check_arguments`)."""
    if many_u:
        parser.add_argument("--u-star", type=float, nargs="+", default=[u_default],
                            metavar="U", help="reduced velocity U* (one or more)")
    else:
        parser.add_argument("--u-star", type=float, default=u_default, metavar="U",
                            help="reduced velocity U* = U/(b omega_alpha)")
    parser.add_argument("--mounting", default=mounting_default,
                        help="plunge | pitch | flap | none (14-state baseline)")
    parser.add_argument("--chi", type=float, default=0.2, help="coupling chi >= 0")
    parser.add_argument("--r", type=float, default=1.0, help="load resistance r > 0")


def harvester_from(args):
    from ..model import Harvester
    return Harvester(mounting=args.mounting, chi=args.chi, r=args.r)


def add_u_range_arguments(parser, u_max: float) -> None:
    """--u-min, --u-max: the range of U* scanned for a flutter boundary."""
    parser.add_argument("--u-min", type=float, default=4.0, help="lowest U* scanned")
    parser.add_argument("--u-max", type=float, default=u_max, help="highest U* scanned")


def add_basis_arguments(parser, *, basis: bool = True) -> None:
    """The NROM's --u-ref and (with ``basis``) --basis, defaults of the node's table."""
    if basis:
        parser.add_argument("--basis", default=BY_NAME["basis"].default,
                            help="NROM basis: comma list of critical, second, flap, "
                                 "electrical, full")
    parser.add_argument("--u-ref", type=float, default=BY_NAME["u_ref"].default,
                        help="NROM construction point U*_ref")


def add_model_arguments(parser) -> None:
    """--model nfom | nrom and the NROM's --treatment, --basis, --u-ref."""
    parser.add_argument("--model", choices=("nfom", "nrom"), default="nfom")
    treatment = BY_NAME["treatment"]
    parser.add_argument("--treatment", choices=treatment.listed, default=treatment.default,
                        help="NROM velocity treatment, Eq. (areproj) or Eq. (aexp)")
    add_basis_arguments(parser)


def system_from(args, u_star: float, harvester, model: str | None = None):
    """The ``model`` (default --model) system at ``u_star``: the NFOM, or the NROM of
    --basis, --u-ref, --treatment."""
    if (model or args.model) == "nfom":
        from ..model import nfom
        return nfom(u_star, harvester=harvester)
    from ..reduction import nrom
    return nrom(u_star, harvester, basis=args.basis, u_ref=args.u_ref, treatment=args.treatment)


def to_jsonable(obj):
    """numpy scalars and arrays to Python; non-finite floats to None (valid JSON)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def emit(args, payload: dict, text) -> int:
    """Print ``payload`` as one JSON object with --json, else ``text`` (str or callable)."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(to_jsonable(payload), allow_nan=False) + "\n")
    else:
        sys.stdout.write((text() if callable(text) else text).rstrip("\n") + "\n")
    return 0


class Progress:
    """A one-line progress bar on stderr, shown only when stderr is a terminal.

    Usable as the ``progress`` callback of the studies: ``progress(done, total)``.
    """

    def __init__(self, label: str, stream=None, enabled: bool | None = None):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        elapsed = time.perf_counter() - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        self.stream.write(f"\r{self.label} [{bar:<30}] {done}/{total} "
                          f"{elapsed:5.1f}s elapsed, {eta:5.1f}s left ")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
