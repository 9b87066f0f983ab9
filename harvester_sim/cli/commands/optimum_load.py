"""optimum-load: the load r* of largest settled LCO power, and the power curve around it."""
from __future__ import annotations

from ..common import add_json, emit
from ..si import add_wing_argument, headline, si_text, with_wing


def register(sub) -> None:
    from ...live.parameters import BY_NAME
    r_range = BY_NAME["r"]
    p = sub.add_parser("optimum-load", help="optimum load r* of the settled LCO power and "
                       "the power curve around it (how flat the optimum is)")
    p.add_argument("--u-star", type=float, nargs="+", default=[7.0], metavar="U",
                   help="reduced velocity U* (one or more)")
    p.add_argument("--mounting", default="plunge", help="plunge | pitch | flap")
    p.add_argument("--chi", type=float, default=0.2, help="coupling chi > 0")
    p.add_argument("--bounds", type=float, nargs=2, default=[r_range.low, r_range.high],
                   metavar=("LOW", "HIGH"),
                   help="range of r searched (default the live node's range of r)")
    p.add_argument("--r-start", type=float, default=1.0, help="where the search starts")
    p.add_argument("--tolerance", type=float, default=1e-3,
                   help="relative power loss that bounds the reported band of r (0.1 %%)")
    p.add_argument("--span", type=float, default=2.0,
                   help="the curve covers r* / SPAN to r* x SPAN")
    p.add_argument("--points", type=int, default=17, help="points of the curve")
    add_wing_argument(p)
    add_json(p)
    p.set_defaults(func=run_optimum_load)


def run_optimum_load(args) -> int:
    from ...studies.optimum_load import optimum_load
    cases = [optimum_load(u, args.mounting, args.chi, bounds=tuple(args.bounds),
                          r_start=args.r_start, tolerance=args.tolerance, span=args.span,
                          points=args.points) for u in args.u_star]
    if args.wing:
        cases = [with_wing(args, case) for case in cases]
    payload = cases[0] if len(cases) == 1 else {"cases": cases}

    def fmt(r):
        return "beyond the curve" if r is None else f"{r:.4f}"

    def fmt_si(ohm):
        return "beyond the curve" if ohm is None else f"{ohm * 1e-3:.4g}"

    def text():
        lines = []
        for c in cases:
            band = c["band"]
            lines += [
                f"Optimum load, {c['mounting']} mounting, "
                f"chi = {c['chi']:g}, U* = {c['u_star']:g} ({c['method']}, "
                f"{c['evaluations']} orbits)",
                f"  r* = {c['r_star']:.5f}{'  (at the end of the range)' if c['at_bound'] else ''}"
                f": mean power {c['mean_power']:.6e} (common reference "
                f"{c['mean_power_ref']:.6e}), alpha {c['alpha_deg']:.4f} deg, "
                f"period {c['period']:.3f}",
                "  flatness: " + ", ".join(f"P(r* x {f['factor']:g}) = P* {100 * f['relative']:+.3f} %"
                                           for f in c["flatness"]),
                f"  within {100 * band['tolerance']:g} % of P*: r in [{fmt(band['r_low'])}, "
                f"{fmt(band['r_high'])}]",
                *([] if c["unimodal"] else ["  WARNING: the curve has more than one maximum; "
                                            "r* is the one found from --r-start"]),
                *([] if not args.wing else [
                    "  " + headline(args.wing),
                    "  in SI: " + si_text(c, (
                        ("flow_speed_m_s", "U =", 1.0, "m/s", ".3f"),
                        ("load_resistance_ohm", "R* =", 1e-3, "kohm", ".4g"),
                        ("mean_power_w", "<P> =", 1e3, "mW", ".4g"),
                        ("voltage_v", "V amplitude", 1.0, "V", ".4g"),
                        ("frequency_hz", "f", 1.0, "Hz", ".4f"))) + (
                        f", band [{fmt_si(band.get('r_low_ohm'))}, "
                        f"{fmt_si(band.get('r_high_ohm'))}] kohm")]),
                f"  {'r':>10} {'<p>':>12} {'<p> ref':>12} {'P/P* - 1':>10}"]
            lines += [f"  {row['r']:10.4f} {row['mean_power']:12.5e} {row['mean_power_ref']:12.5e} "
                      f"{100 * row['relative']:+9.3f}%" for row in c["curve"]]
        return "\n".join(lines)
    return emit(args, payload, text)
