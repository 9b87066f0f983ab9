"""Shared pieces of the sub-commands: case arguments, their validation, JSON output,
progress display."""
from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..live.parameters import BY_NAME
from .parser import GIVEN, Needs, check_repeats, check_rules, closest


def _range(name: str) -> tuple[float, float]:
    spec = BY_NAME[name]
    return spec.low, spec.high


# Every numeric argument of every sub-command, by its argparse dest: (low, high, kind),
# closed ranges; "open" excludes the lower bound. The case and march ranges are the live
# node's (one table, live.parameters), where the model and the march are valid.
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
    # replay (logs.replay's RATE_MAX, CLOCK_MAX, WAIT_MAX) and the view's TCP port
    "rate": (0.0, 1e4, "real"), "clock": (0.0, 1e4, "open"), "wait": (0.0, 3600.0, "real"),
    "start": (0.0, 1e12, "real"), "port": (0, 65535, "int"),
}
OPTION_NAMES = {"t_from": "from", "t_to": "to"}
"""Options whose argparse dest is not their name."""
CONTINUATION_RANGES = {"u_star": U_STAR, "r": _range("r"), "chi": _range("chi")}
"""--to of branch-lco, by --parameter."""
OUTPUT_FILES = ("plot", "out")
"""Path arguments that name a file to write (a folder for ``paper --out``)."""


def check_number(name: str, value, low: float, high: float, kind: str = "real",
                 label: str | None = None):
    """``value`` finite and within [low, high] ((low, high] for kind "open"), an integer
    for kind "int", never a negative zero (its sign means nothing); ValueError naming the
    option (or ``label``) otherwise."""
    option = label or "--" + name.replace("_", "-")
    if isinstance(value, (list, tuple)):
        for v in value:
            check_number(name, v, low, high, kind, label)
        return value
    ok = math.isfinite(value) and (low < value if kind == "open" else low <= value) \
        and value <= high
    if not ok:
        bounds = f"{'(' if kind == 'open' else '['}{low:g}, {high:g}]"
        what = "an integer" if kind == "int" else "a finite number"
        raise ValueError(f"{option} must be {what} in {bounds}, got {value!r}")
    if value == 0 and math.copysign(1.0, value) < 0:
        raise ValueError(f"{option} is a signed zero (-0), whose sign means nothing: write 0")
    return value


def writable(option: str, path, folder: Path, probe: Path | None = None) -> None:
    """Prove that ``probe`` (a new file), or else a new file in ``folder``, can be written
    by creating and removing it; an existing ``probe`` is opened for appending (nothing
    written). What the process can write is what the system says here, not what
    ``os.access`` guesses (root passes it for /proc and /sys); ValueError, one line."""
    try:
        if probe is not None and probe.exists():
            with open(probe, "ab"):
                pass
        elif probe is not None:
            os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
            probe.unlink()
        else:
            fd, name = tempfile.mkstemp(dir=folder, prefix=".harvester-sim-probe-")
            os.close(fd)
            os.unlink(name)
    except OSError as exc:
        raise ValueError(f"cannot write {option} {path}: {exc.strerror or exc}") from None


def output_file(option: str, path: str, *, image: bool = False) -> Path:
    """A file to write, checked before any work: a name, in an existing folder, not a
    folder itself, writable (:func:`writable`); with ``image`` a format matplotlib writes."""
    if not str(path).strip():
        raise ValueError(f"{option} needs a file name")
    target = Path(path)
    if target.is_dir():
        raise ValueError(f"cannot write {option} {path}: it is a folder, not a file")
    folder = target.parent
    if not folder.is_dir():
        raise ValueError(f"cannot write {option} {path}: folder {folder} does not exist")
    if image:
        from matplotlib.backend_bases import FigureCanvasBase
        formats = FigureCanvasBase.get_supported_filetypes()
        if target.suffix[1:].lower() not in formats:
            raise ValueError(f"cannot write {option} {path}: the name must end in an image "
                             f"format ({', '.join('.' + f for f in sorted(formats))})")
    writable(option, path, folder, target)
    return target


def output_folder(option: str, path: str) -> Path:
    """A folder to write into (created by the command): a name, not an existing file, in
    (or below) a folder where files can be written (:func:`writable`)."""
    if not str(path).strip():
        raise ValueError(f"{option} needs a folder name")
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise ValueError(f"cannot write {option} {path}: it is a file, not a folder")
    existing = next(p for p in (target, *target.absolute().parents) if p.exists())
    if not existing.is_dir():
        raise ValueError(f"cannot write {option} {path}: {existing} is a file, not a folder")
    writable(option, path, existing)
    return target


def parse_gains(items) -> dict[str, float]:
    """``["xi=0.1", "alpha_dot=-0.5,v=1"]`` to {state: K}: each state once, a known state
    (the closest named otherwise), each gain a number in the range of --k-min/--k-max."""
    from ..model.system import FULL_STATE_NAMES
    low, high, kind = ARGUMENT_RANGES["k_min"]
    gains: dict[str, float] = {}
    for item in (i for s in items for i in s.split(",")):
        name, sep, value = (part.strip() for part in item.partition("="))
        if not sep:
            raise ValueError(f"--flap-feedback must be STATE=GAIN, got {item!r}")
        if name not in FULL_STATE_NAMES:
            raise ValueError("--flap-feedback: " + closest(name, FULL_STATE_NAMES,
                                                           "feedback state"))
        if name in gains:
            raise ValueError(f"--flap-feedback gives {name} twice ({gains[name]:g} and "
                             f"{value}): the loop sums one gain per state, give it once")
        try:
            gains[name] = float(value)
        except ValueError:
            raise ValueError(f"--flap-feedback: gain of {name} must be a number, "
                             f"got {value!r}") from None
        check_number(name, gains[name], low, high, kind, f"--flap-feedback: gain of {name}")
    return gains


def _mounting(value: str) -> None:
    from ..model.parameters import MOUNTINGS
    if value not in (*MOUNTINGS, "none"):
        raise ValueError("--mounting: " + closest(value, (*MOUNTINGS, "none"), "mounting"))


def _basis(value) -> None:
    from ..reduction import parse_basis
    from ..reduction.basis import MODE_SETS
    for spec in value if isinstance(value, list) else [value]:
        for name in (n.strip() for n in spec.split(",")):
            if name and name not in MODE_SETS:
                raise ValueError(f"--basis {spec!r}: " + closest(name, MODE_SETS, "mode set"))
        try:
            parse_basis(spec)
        except ValueError as exc:
            raise ValueError(f"--basis: {exc}") from None


def _state(value: str) -> None:
    from ..model.system import FULL_STATE_NAMES
    if value not in FULL_STATE_NAMES:
        raise ValueError("--state: " + closest(value, FULL_STATE_NAMES, "state"))


def _not_empty(option: str, what: str):
    def check(value: str) -> None:
        if not str(value).strip():
            raise ValueError(f"{option} needs {what}")
    return check


def _dask(value: str) -> None:
    from ..studies.executors import check_address
    try:
        check_address(value)
    except ValueError as exc:
        raise ValueError(f"--dask: {exc}") from None


def _ros_name(option: str, kind: str):
    """A check of a node name or namespace by rclpy's own validation, before rclpy uses it."""
    def check(value: str) -> None:
        from ..ros.startup import check_name
        check_name(option, value, kind)
    return check


def _topics(value: list) -> None:
    from ..logs.replay import topic_name
    for pattern in value:
        if not any(c in pattern for c in "*?["):
            topic_name(pattern, "--topics")


def _remaps(value: list) -> None:
    from ..logs.replay import parse_remaps
    olds = [parse_remaps([item]).popitem()[0] for item in value]
    twice = sorted({old for old in olds if olds.count(old) > 1})
    if twice:
        raise ValueError(f"--remap gives {twice[0]} twice: remap each topic once")


TEXT_CHECKS = {
    "mounting": _mounting, "basis": _basis, "state": _state,
    "flap_feedback": parse_gains,
    "host": _not_empty("--host", "an address to listen on, e.g. 127.0.0.1"),
    "dask": _dask,
    "node": _ros_name("--node", "node"), "namespace": _ros_name("--namespace", "namespace"),
    "topics": _topics, "remap": _remaps,
}
"""Every option that takes a name or text, by dest: its check (ValueError, one line)."""
INPUT_FILES = ("log", "other", "wing")
"""Arguments that name a file to read: a log (the log readers judge it) or the --wing
params file (its argparse type, ``cli.si.wing_file``, judges it)."""


def kind_of(action) -> str | None:
    """How :func:`check_arguments` judges an option: "flag", "choice", "number", "text",
    "output", "input", or None for an option it does not know (a defect)."""
    if action.dest in ("help", "version"):
        return "help"
    if action.nargs == 0:
        return "flag"
    if action.choices is not None:
        return "choice"
    if action.dest in ARGUMENT_RANGES or action.dest == "to":
        return "number"
    if action.dest in TEXT_CHECKS:
        return "text"
    if action.dest in OUTPUT_FILES:
        return "output"
    if action.dest in INPUT_FILES:
        return "input"
    return None


def check_arguments(args, parser=None) -> None:
    """Validate a parsed command line before any work: no option given twice, every
    number, every name and text given, what each option given needs (``parser``'s
    declarations, :func:`.parser.check_rules`), and, last, every output path, by writing
    it."""
    given = vars(args)
    check_repeats(args)
    for name, (low, high, kind) in ARGUMENT_RANGES.items():
        if given.get(name) is not None:
            check_number(OPTION_NAMES.get(name, name), given[name], low, high, kind)
    if given.get("u_min") is not None and given.get("u_max") is not None \
            and not args.u_min < args.u_max:
        raise ValueError(f"--u-min must be below --u-max, got {args.u_min:g} and {args.u_max:g}")
    if given.get("to") is not None:
        low, high = CONTINUATION_RANGES[given.get("parameter", "u_star")]
        check_number("to", args.to, low, high)
    for name in getattr(args, GIVEN, {}):
        if name in TEXT_CHECKS and given.get(name) is not None:
            TEXT_CHECKS[name](given[name])
    if parser is not None:
        check_rules(parser, args)
    for name in OUTPUT_FILES:
        value = given.get(name)
        if value is None:
            continue
        if args.command == "paper":
            output_folder("--" + name, value)
        else:
            output_file("--" + name, value, image=name == "plot")


def add_json(parser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print exactly one JSON object on stdout")


def add_case_arguments(parser, *, many_u: bool = False, u_default: float | None = 7.0,
                       mounting_default: str = "plunge", u_unused: str | None = None,
                       u_needs=()) -> None:
    """--u-star, --mounting, --chi, --r (ranges: :func:`check_arguments`); ``u_unused``:
    why --u-star has no effect on this command (it is refused, with that reason),
    ``u_needs`` what it needs to act (:class:`.parser.Needs`)."""
    if many_u:
        parser.add_argument("--u-star", type=float, nargs="+", default=[u_default],
                            metavar="U", help="reduced velocity U* (one or more)")
    else:
        parser.add_argument("--u-star", type=float, default=u_default, metavar="U",
                            unused=u_unused, needs=u_needs,
                            help="reduced velocity U* = U/(b omega_alpha)"
                            + (f" (not used here: {u_unused})" if u_unused else ""))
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


def add_basis_arguments(parser, *, basis: bool = True, needs=()) -> None:
    """The NROM's --u-ref and (with ``basis``) --basis, defaults of the node's table;
    ``needs``: what they need to act (:class:`.parser.Needs`)."""
    if basis:
        parser.add_argument("--basis", default=BY_NAME["basis"].default, needs=needs,
                            help="NROM basis: comma list of critical, second, flap, "
                                 "electrical, full")
    parser.add_argument("--u-ref", type=float, default=BY_NAME["u_ref"].default, needs=needs,
                        help="NROM construction point U*_ref")


NROM = Needs("--model", ("nrom",))
"""What the NROM's options need where --model chooses the model."""


def add_model_arguments(parser) -> None:
    """--model nfom | nrom and the NROM's --treatment, --basis, --u-ref (with --model nrom)."""
    parser.add_argument("--model", choices=("nfom", "nrom"), default="nfom")
    treatment = BY_NAME["treatment"]
    parser.add_argument("--treatment", choices=treatment.listed, default=treatment.default,
                        needs=NROM, help="NROM velocity treatment, Eq. (areproj) or Eq. (aexp)")
    add_basis_arguments(parser, needs=NROM)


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
