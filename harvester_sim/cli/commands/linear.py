"""modes, flutter (open loop, or with flap feedback beside it), flutter-table, branch:
the linear analyses."""
from __future__ import annotations

from ..common import add_case_arguments, add_json, add_u_range_arguments, emit, harvester_from
from ..si import add_wing_argument, headline, si_text, with_wing
from .closed_loop import add_flap_feedback_arguments, closed_loop_payload, feedback_from

BRANCH_DEFAULT = [6.0, 6.2, 6.4, 6.6, 6.8, 7.0, 7.25, 7.5, 7.75, 8.0, 8.25, 8.5]


def register(sub) -> None:
    p = sub.add_parser("modes", help="labelled spectrum of A(U*) (tab:modes)")
    add_case_arguments(p)
    add_json(p)
    p.set_defaults(func=run_modes)

    p = sub.add_parser("flutter", help="linear flutter boundary U*_F and frequency")
    add_case_arguments(p, u_default=None, u_unused="it scans U* from --u-min to --u-max")
    add_u_range_arguments(p, u_max=10.0)
    add_flap_feedback_arguments(p)
    add_wing_argument(p)
    add_json(p)
    p.set_defaults(func=run_flutter)

    p = sub.add_parser("flutter-table", help="tab:flutter, both mountings, with the paper beside")
    add_json(p)
    p.set_defaults(func=run_flutter_table)

    p = sub.add_parser("branch", help="growth rate of the flutter branch (tab:linear, FOM)")
    add_case_arguments(p, many_u=True)
    p.set_defaults(u_star=BRANCH_DEFAULT)
    p.add_argument("--u-from", type=float, default=7.0,
                   help="U* where the branch starts (least-stable pair there)")
    add_json(p)
    p.set_defaults(func=run_branch)


def run_modes(args) -> int:
    from ...linear import labelled_spectrum
    from ...model import jacobian
    modes = labelled_spectrum(jacobian(args.u_star, harvester=harvester_from(args)))
    rows = [{"re": m.eigenvalue.real, "im": m.eigenvalue.imag, "type": m.type,
             "mechanism": m.mechanism} for m in modes]

    def text():
        lines = [f"Spectrum of A at U* = {args.u_star:g}, mounting {args.mounting}, "
                 f"chi = {args.chi:g}, r = {args.r:g} ({len(rows)} states)",
                 f"{'Re':>12} {'Im':>12}  mechanism"]
        lines += [f"{r['re']:12.7f} {r['im']:12.7f}  {r['mechanism']}" for r in rows]
        return "\n".join(lines)
    return emit(args, {"eigenvalues": rows}, text)


def run_flutter(args) -> int:
    from ...linear import nfom_flutter
    law = feedback_from(args)  # validated before the work starts
    point = nfom_flutter(harvester_from(args), args.u_min, args.u_max)
    if point is None:
        payload = {"u_star_flutter": None, "omega_flutter": None}
        text = f"no flutter crossing in {args.u_min:g} <= U* <= {args.u_max:g}"
    else:
        payload = {"u_star_flutter": point.u_star, "omega_flutter": point.omega}
        text = f"U*_F = {point.u_star:.6f}, flutter frequency {point.omega:.6f} per unit tau"
    if law is not None:
        payload["closed_loop"], closed = closed_loop_payload(args, law)
        text = f"open loop:   {text}\nclosed loop: {closed}"
    if args.wing:
        payload = with_wing(args, payload)
        text = "\n".join([text, headline(args.wing), "in SI: " + si_text(payload, (
            ("flutter_speed_m_s", "U_F =", 1.0, "m/s", ".3f"),
            ("flutter_frequency_hz", "flutter frequency", 1.0, "Hz", ".4f"),
            ("load_resistance_ohm", "load R =", 1e-3, "kohm", ".4g")))])
    return emit(args, payload, text)


def run_flutter_table(args) -> int:
    from ...studies.flutter_table import flutter_table
    table = flutter_table()

    def text():
        lines = [f"Baseline U*_F = {table['baseline']:.6f} (paper {table['paper_baseline']})",
                 f"{'mounting':8} {'chi':>5} {'r':>6} {'U*_F':>10} {'paper':>8}"]
        for row in table["rows"]:
            lines.append(f"{row['mounting']:8} {row['chi']:5.2f} {row['r']:6g} "
                         f"{row['u_star_flutter']:10.6f} {row['paper']:>8}"
                         f"{'' if row['agrees'] else '  differs'}")
        return "\n".join(lines)
    return emit(args, table, text)


def run_branch(args) -> int:
    from functools import partial

    from ...linear import critical_eigenvalue, follow_branch
    from ...model import jacobian
    jac = partial(jacobian, harvester=harvester_from(args))
    lam = follow_branch(jac, args.u_from, critical_eigenvalue(jac(args.u_from)), args.u_star)
    rows = [{"u_star": u, "growth_rate": l.real, "frequency": abs(l.imag)}
            for u, l in zip(args.u_star, lam)]

    def text():
        lines = [f"{'U*':>6} {'growth rate':>12} {'frequency':>10}"]
        lines += [f"{r['u_star']:6.2f} {r['growth_rate']:12.6f} {r['frequency']:10.6f}" for r in rows]
        return "\n".join(lines)
    return emit(args, {"rows": rows}, text)
