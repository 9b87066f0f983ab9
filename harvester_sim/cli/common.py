"""Shared pieces of the sub-commands: case arguments, JSON output, progress display."""
from __future__ import annotations

import json
import math
import sys
import time

import numpy as np


def add_json(parser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print exactly one JSON object on stdout")


def add_case_arguments(parser, *, many_u: bool = False, u_default: float | None = 7.0,
                       mounting_default: str = "plunge") -> None:
    """--u-star, --mounting, --chi, --r (validated by the library, not here)."""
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


def add_model_arguments(parser) -> None:
    """--model nfom | nrom and the NROM's --treatment, --basis, --u-ref."""
    parser.add_argument("--model", choices=("nfom", "nrom"), default="nfom")
    parser.add_argument("--treatment", choices=("reproject", "expand"), default="reproject",
                        help="NROM velocity treatment, Eq. (areproj) or Eq. (aexp)")
    parser.add_argument("--basis", default="critical,second",
                        help="NROM basis: comma list of critical, second, flap, electrical, full")
    parser.add_argument("--u-ref", type=float, default=7.0, help="NROM construction velocity")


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
