"""Flap feedback: the options of ``flutter --flap-feedback`` and ``flap-gain`` (the gain
on one state that raises the closed-loop flutter speed most within an actuator bound)."""
from __future__ import annotations

from ..common import (
    add_case_arguments,
    add_json,
    add_u_range_arguments,
    emit,
    harvester_from,
    parse_gains,
)
from ..parser import Needs

DEFAULT_SAMPLE_RATE = 50.0  # the node's sample_rate, per simulated second


def add_loop_arguments(parser, needs: tuple = ()) -> None:
    """--sample-rate, --delay, --omega-alpha: how the loop is closed; ``needs``: what they
    need to act (:class:`.parser.Needs`)."""
    parser.add_argument("--sample-rate", type=float, default=None, metavar="HZ", needs=needs,
                        help="sampled loop: samples per simulated second, command held between "
                             "(default: continuous feedback)")
    parser.add_argument("--delay", type=float, nargs="?", const=1.0, default=0.0, metavar="D",
                        needs=needs,
                        help="latency of the sampled loop in samples, 0..1 (alone: one sample); "
                             f"implies --sample-rate {DEFAULT_SAMPLE_RATE:g} if none is given")
    parser.add_argument("--omega-alpha", type=float, default=10.0,
                        needs=(*needs, Needs("--sample-rate", alternative="--delay")),
                        help="pitch frequency [rad/s] mapping tau to seconds (tau = U* omega_alpha t)")


def add_flap_feedback_arguments(parser) -> None:
    parser.add_argument("--flap-feedback", nargs="+", default=None, metavar="STATE=K",
                        help="static feedback u_delta = -sum K y on the flap hinge moment, y any "
                             "state (xi, alpha, delta, xi_dot, alpha_dot, ..., v): prints the "
                             "closed-loop flutter speed beside the open-loop one")
    add_loop_arguments(parser, needs=(Needs("--flap-feedback"),))


def _law(args, gains):
    from ...linear.closed_loop import FlapFeedback
    rate = args.sample_rate
    if rate is None and args.delay:
        rate = DEFAULT_SAMPLE_RATE
    return FlapFeedback(gains, rate, args.delay, args.omega_alpha)


def feedback_from(args):
    """The FlapFeedback of --flap-feedback and the loop options, or None without it."""
    if args.flap_feedback is None:
        return None
    return _law(args, parse_gains(args.flap_feedback))


def _build(args):
    from functools import partial

    from ...model import nfom
    return partial(nfom, harvester=harvester_from(args))


def describe(law) -> str:
    gains = ", ".join(f"{k:g} {name}" for name, k in law.gains.items())
    if law.sample_rate is None:
        loop = "continuous"
    else:
        loop = f"sampled at {law.sample_rate:g}/s" + (f", delay {law.delay:g} sample" if law.delay else "")
    return f"u_delta = -({gains}), {loop}"


def _flutter_text(result) -> str:
    if result.unstable_at_u_min:
        return "unstable already at the lowest U* scanned"
    if result.u_star is None:
        return "no flutter crossing in the range scanned"
    if result.omega < 1e-9:
        return f"U*_F = {result.u_star:.6f}, a real root: static divergence, not flutter"
    return f"U*_F = {result.u_star:.6f}, flutter frequency {result.omega:.6f} per unit tau"


def _loop_payload(law, result) -> dict:
    return {"u_star_flutter": result.u_star, "omega_flutter": result.omega,
            "unstable_at_u_min": result.unstable_at_u_min, "gains": dict(law.gains),
            "sample_rate": law.sample_rate, "delay": law.delay, "omega_alpha": law.omega_alpha}


def closed_loop_payload(args, law) -> tuple[dict, str]:
    """(JSON object, text line) of the closed-loop flutter boundary of ``law``."""
    from ...linear.closed_loop import closed_loop_flutter
    result = closed_loop_flutter(_build(args), law, args.u_min, args.u_max)
    return _loop_payload(law, result), f"{_flutter_text(result)}  [{describe(law)}]"


def register(sub) -> None:
    p = sub.add_parser("flap-gain",
                       help="gain on one state that maximises the closed-loop flutter speed "
                            "within a flap-moment bound")
    add_case_arguments(p, u_default=None, u_unused="the U* range scanned is --u-min to "
                       "--u-max, the limit cycle's U* --lco-u-star")
    p.add_argument("--state", required=True, help="fed-back state (xi, alpha, alpha_dot, ...)")
    p.add_argument("--max-flap-moment", type=float, default=None,
                   help="bound on |u_delta| at the open-loop limit cycle of --lco-u-star "
                        "(sets the gain range)")
    p.add_argument("--lco-u-star", type=float, default=7.0, needs=Needs("--max-flap-moment"),
                   help="U* of the open-loop limit cycle whose amplitude of STATE sets the bound")
    p.add_argument("--k-min", type=float, default=None, help="lowest gain (default -bound)")
    p.add_argument("--k-max", type=float, default=None, help="highest gain (default +bound)")
    p.add_argument("--n-scan", type=int, default=41, help="gains scanned before refining")
    add_u_range_arguments(p, u_max=12.0)
    add_loop_arguments(p)
    add_json(p)
    p.set_defaults(func=run_flap_gain)


def run_flap_gain(args) -> int:
    import numpy as np

    from ...linear.closed_loop import check_gains
    from ...studies.flap_gain import flap_gain_study
    check_gains({args.state: 0.0})
    if isinstance(args.n_scan, bool) or args.n_scan < 3:
        raise ValueError(f"--n-scan must be at least 3, got {args.n_scan}")
    law = _law(args, {args.state: 0.0})
    if args.max_flap_moment is None and (args.k_min is None or args.k_max is None):
        raise ValueError("give --max-flap-moment, or the gain range --k-min and --k-max")
    study = flap_gain_study(_build(args), law, args.state, args.u_min, args.u_max,
                            n_scan=args.n_scan, k_min=args.k_min, k_max=args.k_max,
                            max_flap_moment=args.max_flap_moment, lco_u_star=args.lco_u_star)
    open_loop, best, amplitude, bound = study.open_loop, study.best, study.amplitude, study.bound
    payload = {"state": args.state, "open_loop": _loop_payload(law, open_loop),
               "lco_u_star": args.lco_u_star if amplitude is not None else None,
               "lco_amplitude": amplitude, "max_flap_moment": args.max_flap_moment,
               "gain_range": list(study.gain_range), "best_gain": best.gain,
               "closed_loop": _loop_payload(law.with_gains({args.state: best.gain}), best.flutter),
               "commanded_moment_at_lco": (abs(best.gain) * amplitude if amplitude else None),
               "scan": [{"gain": float(k), "u_star_flutter": float(s) if np.isfinite(s) else None,
                         "unstable_at_u_min": bool(s == -np.inf)}
                        for k, s in zip(best.gains, best.speeds)]}

    def text():
        lines = [f"flap feedback on {args.state}, mounting {args.mounting}, chi = {args.chi:g}, "
                 f"r = {args.r:g}; U* scanned {args.u_min:g} .. {args.u_max:g}",
                 f"open loop:  {_flutter_text(open_loop)}"]
        if amplitude is not None:
            lines.append(f"open-loop limit cycle at U* = {args.lco_u_star:g}: |{args.state}| <= "
                         f"{amplitude:.6g}, so |u_delta| <= {args.max_flap_moment:g} needs "
                         f"|K| <= {bound:.6g}")
        lines.append(f"{'K':>12} {'U*_F':>10}")
        for row in payload["scan"]:
            value = ("unstable at U*_min" if row["unstable_at_u_min"] else
                     f"> {args.u_max:g}" if row["u_star_flutter"] is None else
                     f"{row['u_star_flutter']:10.4f}")
            lines.append(f"{row['gain']:12.5g} {value:>10}")
        lines.append(f"best: K = {best.gain:.6g}: {_flutter_text(best.flutter)}  "
                     f"[{describe(law.with_gains({args.state: best.gain}))}]")
        if amplitude is not None:
            lines.append(f"commanded |u_delta| on the open-loop cycle: "
                         f"{payload['commanded_moment_at_lco']:.4g}")
        return "\n".join(lines)
    return emit(args, payload, text)
