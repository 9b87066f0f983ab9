"""lco: limit cycles by the block march or by shooting, NFOM or NROM.

The NROM (``--model nrom``, harvester_sim.reduction.nrom) and shooting
(``--method shooting``, harvester_sim.orbits.lco_shooting) are imported only when asked
for; ``--compare`` adds the NROM's per-cent errors against the NFOM at the same point.
The march stays inside Heun's stability region (sub-steps where --dt is outside it, the
``substeps`` key); ``--strict-paper`` refuses such a --dt instead. A status that
contradicts the linear growth rate carries a ``warning``, printed under the table.
"""
from __future__ import annotations

import re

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
from ..si import add_wing_argument, headline, with_wing
from .gust import add_turbulent_lco_arguments, run_turbulent_lco


def add_march_arguments(parser, step_needs: tuple = (), block_needs: tuple = ()) -> None:
    """The thresholds of the block march (paper Section 4), all with the paper's defaults;
    ``step_needs`` what --dt needs to act, ``block_needs`` what the block thresholds need
    (:class:`.parser.Needs`)."""
    parser.add_argument("--dt", type=float, default=0.05, needs=step_needs,
                        help="Heun step in tau")
    parser.add_argument("--block-steps", type=int, default=20000, needs=block_needs,
                        help="steps per block")
    parser.add_argument("--tol", type=float, default=1e-3, needs=block_needs,
                        help="relative change of the block max |alpha| for convergence")
    parser.add_argument("--max-blocks", type=int, default=40, needs=block_needs,
                        help="cap on the blocks")
    parser.add_argument("--floor", type=float, default=1e-9, needs=block_needs,
                        help="decay floor on |alpha|")
    parser.add_argument("--strict-paper", action="store_true", needs=block_needs,
                        help="Heun at exactly --dt, as the paper marched: refuse (exit 2) where "
                             "--dt is outside Heun's stability region instead of sub-stepping")


def march_options(args) -> dict:
    return {"dt": args.dt, "block_steps": args.block_steps, "tol": args.tol,
            "max_blocks": args.max_blocks, "floor": args.floor, "strict": args.strict_paper}


def register(sub) -> None:
    p = sub.add_parser("lco", help="limit cycle: amplitudes, period, mean power (Section 4)")
    add_case_arguments(p, many_u=True)
    add_model_arguments(p)
    p.add_argument("--compare", action="store_true",
                   needs=(Needs("--model", ("nrom",)), Needs("--gust", without=True)),
                   help="add the NROM errors in per cent against the NFOM (needs --model nrom)")
    p.add_argument("--method", choices=("march", "shooting"), default="march")
    march = Needs("--method", ("march",))
    add_march_arguments(p, step_needs=(march,),
                        block_needs=(march, Needs("--gust", without=True)))
    add_turbulent_lco_arguments(p)  # --gust dryden: the cycle in turbulence (commands/gust.py)
    add_wing_argument(p)
    add_json(p)
    p.set_defaults(func=run_lco)


def scaled(case: dict, key: str, factor: float):
    """``case[key] * factor``, None where the key is missing (no converged cycle)."""
    value = case.get(key)
    return None if value is None else value * factor


def _missing(what: str, exc: ImportError) -> ValueError:
    return ValueError(f"{what} is not available in this installation ({exc})")


def _systems(args, model: str):
    harvester = harvester_from(args)
    try:
        return [system_from(args, u, harvester, model) for u in args.u_star]
    except ImportError as exc:
        raise _missing("--model nrom (harvester_sim.reduction.nrom)", exc) from None


def _solve(args, systems) -> list[dict]:
    if args.method == "shooting":
        try:
            from ...orbits import lco_shooting
        except ImportError as exc:
            raise _missing("--method shooting (harvester_sim.orbits.lco_shooting)", exc) from None
        return [dict(lco_shooting(s)) for s in systems]
    from ...march import find_lcos
    progress = Progress("lco") if len(systems) > 1 else None
    results = [r.as_dict() for r in find_lcos(systems, progress=progress, **march_options(args))]
    # where the march is unconverged or reads period-two, add the orbit analysis
    from ...orbits import crosscheck
    for system, case in zip(systems, results):
        if case["status"] in ("unconverged", "period-two"):
            case["orbit_analysis"] = crosscheck(system, case, block=args.block_steps * args.dt,
                                                march_tol=args.tol)
    return results


def run_lco(args) -> int:
    if args.gust:
        return run_turbulent_lco(args)
    if args.compare and args.model != "nrom":
        raise ValueError("--compare needs --model nrom (it compares the NROM with the NFOM)")
    cases = _solve(args, _systems(args, args.model))
    for u, case in zip(args.u_star, cases):
        case.setdefault("u_star", u)
    if args.compare:
        from ...march.measure import relative_errors
        for case, ref in zip(cases, _solve(args, _systems(args, "nfom"))):
            case["errors"] = relative_errors(case, ref)
            case["nfom"] = ref
    if args.wing:
        cases = [with_wing(args, case) for case in cases]
    payload = cases[0] if len(cases) == 1 else {"cases": cases}

    def fmt(value, spec):
        width = re.match(r"\+?(\d*)", spec).group(1)
        return f"{value:{spec}}" if value is not None else f"{'--':>{width or 2}}"

    def text():
        head = (f"{'U*':>6} {'status':>11} {'blocks':>6} {'alpha deg':>9} {'xi':>8} "
                f"{'delta deg':>9} {'v':>8} {'period':>8} {'omega':>8} {'<p>':>10} "
                f"{'<p> ref':>10} {'growth':>10}")
        lines = [f"{args.model.upper()} limit cycles ({args.method}), mounting {args.mounting}, "
                 f"chi = {args.chi:g}, r = {args.r:g}", head]
        for c in cases:
            lines.append(f"{c['u_star']:6.2f} {c['status']:>11} {fmt(c.get('blocks'), '6d')} "
                         f"{fmt(c['alpha_deg'], '9.4f')} {fmt(c['xi'], '8.5f')} "
                         f"{fmt(c['delta_deg'], '9.4f')} {fmt(c['v'], '8.5f')} "
                         f"{fmt(c['period'], '8.3f')} {fmt(c['omega'], '8.5f')} "
                         f"{fmt(c['mean_power'], '10.4e')} {fmt(c['mean_power_ref'], '10.4e')} "
                         f"{fmt(c['growth_rate'], '10.3e')}")
            if "errors" in c:
                lines.append("       errors vs NFOM [%]: " + ", ".join(
                    f"{k} {fmt(v, '+.2f')}" for k, v in c["errors"].items()))
            if (c.get("substeps") or 1) > 1:
                lines.append(f"       marched with up to {c['substeps']} Heun sub-steps per --dt "
                             "(the step rule: doc/march.md)")
            for model, case in (("", c), ("NFOM: ", c.get("nfom") or {})):
                if case.get("warning"):
                    lines.append(f"       warning: {model}{case['warning']}")
        if args.wing:
            lines += [headline(args.wing),
                      f"{'U m/s':>8} {'plunge mm':>9} {'alpha deg':>9} {'V':>9} {'<P> mW':>10} "
                      f"{'f Hz':>7} {'R kohm':>9}"]
            lines += [f"{c['flow_speed_m_s']:8.3f} {fmt(scaled(c, 'plunge_m', 1e3), '9.3f')} "
                      f"{fmt(c['alpha_deg'], '9.4f')} {fmt(c.get('voltage_v'), '9.4g')} "
                      f"{fmt(scaled(c, 'mean_power_w', 1e3), '10.4g')} "
                      f"{fmt(c.get('frequency_hz'), '7.4f')} "
                      f"{fmt(scaled(c, 'load_resistance_ohm', 1e-3), '9.4g')}" for c in cases]
        return "\n".join(lines)
    return emit(args, payload, text)
