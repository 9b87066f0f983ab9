"""branch-lco: the limit-cycle branch by shooting and continuation."""
from __future__ import annotations

from ..common import (
    Progress,
    add_case_arguments,
    add_json,
    add_model_arguments,
    emit,
    harvester_from,
    system_from,
)
from ..parser import Needs

PARAMETERS = ("u_star", "r", "chi")


def register(sub) -> None:
    p = sub.add_parser("branch-lco", help="LCO branch from the Hopf point: shooting, "
                                          "continuation, Floquet stability, bifurcations")
    # a U* branch starts at the Hopf point; --u-star is the fixed U* of an r or chi branch
    add_case_arguments(p, u_needs=Needs("--parameter", ("r", "chi")))
    p.add_argument("--to", type=float, default=8.5, help="end value of the parameter")
    p.add_argument("--parameter", choices=PARAMETERS, default="u_star",
                   help="continuation parameter (r or chi continue at fixed --u-star from "
                        "the cycle at --r / --chi)")
    add_model_arguments(p)
    p.add_argument("--max-step", type=float, default=0.05,
                   help="largest parameter change between branch points")
    p.add_argument("--no-switch", action="store_true", needs=Needs("--parameter", ("u_star",)),
                   help="do not follow the branches born at bifurcations")
    p.add_argument("--plot", metavar="PNG", help="amplitude against the parameter")
    add_json(p)
    p.set_defaults(func=run_branch_lco)


def _family(args):
    """build(P) for the continuation parameter, and the U* family for the Hopf point."""
    from ...model import Harvester
    base = harvester_from(args)
    by_u = lambda u: system_from(args, u, base)
    if args.parameter == "u_star":
        return by_u, by_u
    build = lambda value: system_from(args, args.u_star, Harvester(
        base.mounting, value if args.parameter == "chi" else base.chi,
        value if args.parameter == "r" else base.r))
    return build, by_u


def branch_payload(args, progress=None) -> dict:
    from ...orbits import Continuation, branch_from_hopf, find_orbit, hopf_point, point_dict
    build, by_u = _family(args)
    hopf = hopf_point(by_u)
    options = dict(max_dp=args.max_step, progress=progress)
    if args.parameter == "u_star":
        if args.to <= hopf.u_star and hopf.type == "supercritical":
            raise ValueError(f"--to {args.to:g} is below the Hopf point {hopf.u_star:.4f}: "
                             "no limit cycles there")
        _, branches, _ = branch_from_hopf(by_u, args.to, hopf=hopf, switch=not args.no_switch,
                                          **options)
    else:
        start = getattr(args, args.parameter)
        orbit, status = find_orbit(build(start))
        if orbit is None:
            raise ValueError(f"no limit cycle at {args.parameter} = {start:g} "
                             f"(U* = {args.u_star:g}): {status}")
        cont = Continuation(build, name=args.parameter, **options)
        cont.run(orbit, start, args.to)
        branches = cont.branches
    name = args.parameter
    points = [point_dict(name, p, o, b.index) for b in branches for p, o in b.points]
    bifs = [bif.as_dict(name) for b in branches for bif in b.bifurcations]
    return {"hopf": hopf.as_dict(), "parameter": name, "points": points, "bifurcations": bifs,
            "branches": [{"index": b.index, "parent": b.parent, "points": len(b.points),
                          "stop_reason": b.stop_reason} for b in branches]}


def run_branch_lco(args) -> int:
    payload = branch_payload(args, Progress("branch-lco"))
    if args.plot:
        from ...plots.lco_branch import fig_lco_branch
        from ...plots.style import save
        try:
            save(fig_lco_branch(payload), args.plot)
        except OSError as exc:
            raise ValueError(f"cannot write plot {args.plot}: {exc.strerror or exc}") from None

    def text():
        h = payload["hopf"]
        name = payload["parameter"]
        lines = [f"Hopf point U* = {h['u_star']:.6f} ({h['type']}, first Lyapunov coefficient "
                 f"{h['lyapunov']:.4g}), omega = {h['omega']:.5f}",
                 f"{'br':>2} {name:>8} {'alpha deg':>9} {'alpha min':>9} {'xi':>8} {'v':>8} "
                 f"{'period':>8} {'stable':>6} {'sym':>4} {'|mu| lead':>9}"]
        for p in payload["points"]:
            lead = abs(complex(*p["leading_multiplier"]))
            v = f"{p['v']:8.5f}" if p["v"] is not None else f"{'--':>8}"
            lines.append(f"{p['branch']:2d} {p[name]:8.4f} {p['alpha_deg']:9.4f} "
                         f"{p['alpha_min_deg']:9.4f} {p['xi']:8.5f} {v} {p['period']:8.3f} "
                         f"{str(p['stable']):>6} {'yes' if p['symmetric'] else 'no':>4} {lead:9.5f}")
        for b in payload["bifurcations"]:
            lines.append(f"{b['type']} at {name} = {b[name]:.6f} (branch {b['branch']}, "
                         f"period {b['period']:.3f})")
        return "\n".join(lines)
    return emit(args, payload, text)
