"""gust-response (the harvester below flutter driven by a gust) and the turbulence options
of ``lco`` (the limit cycle in Dryden turbulence, ``lco --gust dryden``)."""
from __future__ import annotations

from ..common import (
    add_case_arguments,
    add_json,
    add_model_arguments,
    emit,
    harvester_from,
    system_from,
)
from ..parser import Needs
from ..si import add_wing_argument, headline, with_wing

HISTORY_KEYS = ("tau", "w_g", "xi", "alpha_deg", "delta_deg", "v", "power")


def add_turbulence_arguments(parser, *, gusts=("dryden",), needs: Needs) -> None:
    """--gust, --intensity, --length-scale, --seed (the Dryden turbulence, which acts with
    ``needs``)."""
    parser.add_argument("--gust", choices=gusts, default=None,
                        help="gust input" + (": " + " | ".join(gusts) if len(gusts) > 1 else
                                             " (the limit cycle in turbulence)"))
    parser.add_argument("--intensity", type=float, default=0.01, needs=needs,
                        help="Dryden turbulence intensity sigma_w / U")
    parser.add_argument("--length-scale", type=float, default=10.0, needs=needs,
                        help="Dryden length scale L_w / b (per unit semi-chord)")
    parser.add_argument("--seed", type=int, default=0, needs=needs,
                        help="seed of the turbulence (reproducible)")


def register(sub) -> None:
    p = sub.add_parser("gust-response",
                       help="linear response below flutter to a step, sine or Dryden gust")
    add_case_arguments(p, u_default=6.0)
    add_model_arguments(p)
    add_turbulence_arguments(p, gusts=("step", "sine", "dryden"),
                             needs=Needs("--gust", ("dryden",)))
    p.set_defaults(gust="step")
    p.add_argument("--amplitude", type=float, default=0.01, needs=Needs("--gust", ("step", "sine")),
                   help="step or sine gust w_g = (vertical gust velocity)/U")
    p.add_argument("--k", type=float, default=0.1, needs=Needs("--gust", ("sine",)),
                   help="reduced frequency of the sine gust")
    p.add_argument("--method", choices=("linear", "march"), default="linear",
                   help="linear: exact march of the linear plant; march: the NFOM/NROM Heun march")
    p.add_argument("--duration", type=float, default=None,
                   help="tau marched (default: 600 step, 20 periods sine, 20000 dryden)")
    p.add_argument("--dt", type=float, default=0.05, help="output (and Heun) step in tau")
    p.add_argument("--out", default=None, metavar="CSV", help="write the history as CSV")
    p.add_argument("--plot", default=None, metavar="PNG", help="plot the history")
    add_wing_argument(p)
    add_json(p)
    p.set_defaults(func=run_gust_response)


def _dryden(args):
    from ...model.turbulence import Dryden
    return Dryden(args.intensity, args.length_scale)


def _case_title(args, system) -> str:
    return (f"{system.case.model.upper()} at U* = {system.case.u_star:g}, mounting "
            f"{args.mounting}, chi = {args.chi:g}, r = {args.r:g}")


def run_gust_response(args) -> int:
    from ...studies.gust_response import gust_response
    system = system_from(args, args.u_star, harvester_from(args))
    result = gust_response(system, args.gust, amplitude=args.amplitude, k=args.k,
                           dryden=_dryden(args) if args.gust == "dryden" else None, seed=args.seed,
                           duration=args.duration, dt=args.dt, method=args.method)
    if args.out:
        _write_csv(args.out, result["history"])
    title = f"{args.gust} gust response ({args.method}), {_case_title(args, system)}"
    if args.plot:
        from ...plots.gust import fig_gust_response
        from ...plots.style import save
        save(fig_gust_response(result, title), args.plot)
    payload = {key: value for key, value in result.items() if key != "history"}
    payload["case"] = system.case.as_dict()
    if args.wing:
        payload = with_wing(args, payload)
        return emit(args, payload, lambda: "\n".join([_gust_text(title, result),
                                                       _gust_si_text(args, payload)]))
    return emit(args, payload, lambda: _gust_text(title, result))


def _gust_si_text(args, payload: dict) -> str:
    """The SI lines of a gust response (--wing): the flow, the gust and each summary in
    m, V, mW, mJ."""
    s, lines = payload["summary"], [headline(args.wing)]
    gust = payload["gust"]
    lines.append(f"in SI: U = {payload['flow_speed_m_s']:.3f} m/s, load R = "
                 f"{payload['load_resistance_ohm'] * 1e-3:.4g} kohm"
                 + (f", gust {gust['amplitude_m_s']:.4g} m/s" if "amplitude_m_s" in gust else ""))
    hist = s["history"]
    if gust["kind"] == "step":
        peak = hist["peak"]
        lines.append(f"peak plunge {peak['plunge_m'] * 1e3:.4g} mm, peak voltage "
                     f"{peak.get('voltage_v', 0.0):.4g} V, peak power {peak.get('power_w', 0.0) * 1e3:.4g} mW"
                     + (f", energy {hist['energy_j'] * 1e3:.4g} mJ" if "energy_j" in hist else ""))
    elif gust["kind"] == "sine":
        lin = s["linear"]
        lines.append(f"plunge amplitude {lin['plunge_m']['amplitude'] * 1e3:.4g} mm"
                     + (f", voltage amplitude {lin['voltage_v']['amplitude']:.4g} V"
                        if "voltage_v" in lin else "")
                     + (f", mean power {lin['mean_power_w'] * 1e3:.4g} mW" if "mean_power_w" in lin
                        else ""))
    else:
        lin = s["linear"]
        lines.append(f"plunge std {lin['plunge_m']['std'] * 1e3:.4g} mm"
                     + (f", voltage std {lin['voltage_v']['std']:.4g} V" if "voltage_v" in lin else "")
                     + (f", mean power {lin['mean_power_w'] * 1e3:.4g} mW" if "mean_power_w" in lin
                        else ""))
    return "\n".join(lines)


def _write_csv(path, history: dict) -> None:
    import numpy as np
    keys = [k for k in HISTORY_KEYS if k in history]
    np.savetxt(path, np.column_stack([history[k] for k in keys]), delimiter=",",
               header=",".join(keys), comments="")


def _gust_text(title: str, result: dict) -> str:
    s, g = result["summary"], result["gust"]
    lin, hist = s["linear"], s["history"]
    lines = [title, f"growth rate {result['growth_rate']:+.6f} (below flutter), "
                    f"{result['duration']:g} tau at dtau = {result['dt']:g}"]
    names = [n for n in ("xi", "alpha_deg", "delta_deg", "v") if n in hist.get("peak", hist)]
    if g["kind"] == "step":
        lines.append(f"sharp-edged gust w_g = {g['amplitude']:g} reaching the leading edge at tau = 0")
        lines.append(f"{'':12} {'static (linear)':>16} {'peak':>12} {'final':>12}")
        for n in names:
            static = lin["static"].get(n)
            lines.append(f"{n:12} {'--' if static is None else format(static, '.6g'):>16} "
                         f"{hist['peak'][n]:12.6g} {hist['final'][n]:12.6g}")
        if "energy" in hist:
            lines.append(f"peak power {hist['peak']['power']:.6g}, energy harvested "
                         f"int chi v^2/r dtau = {hist['energy']:.6g}")
    elif g["kind"] == "sine":
        lines.append(f"sine gust w_g = {g['amplitude']:g} sin(k tau) at the leading edge, k = {g['k']:g}")
        lines.append(f"{'':12} {'amplitude':>12} {'phase deg':>10} {'history amp':>12}")
        for n in names:
            lines.append(f"{n:12} {lin[n]['amplitude']:12.6g} {lin[n]['phase_deg']:10.2f} "
                         f"{hist[n]['amplitude'] if n in hist else float('nan'):12.6g}")
        if "mean_power" in lin:
            lines.append(f"mean power {lin['mean_power']:.6g} (linear), "
                         f"{hist['mean_power']:.6g} (history, last {hist['cycles']} periods)")
    else:
        lines.append(f"Dryden turbulence sigma_w/U = {g['intensity']:g}, L_w/b = {g['length_scale']:g}, "
                     f"seed {g['seed']}; history from tau = {hist['from_tau']:.0f}")
        lines.append(f"{'':12} {'std (Lyapunov)':>15} {'std (history)':>14}")
        for n in ["w_g"] + names:
            lines.append(f"{n:12} {lin[n]['std']:15.6g} {hist[n]['std']:14.6g}")
        if "mean_power" in lin:
            lines.append(f"mean power {lin['mean_power']:.6g} (Lyapunov), {hist['mean_power']:.6g} "
                         f"+- {hist['mean_power_stderr']:.2g} (history)")
    return "\n".join(lines)


def run_turbulent_lco(args) -> int:
    """``lco --gust dryden``: the limit cycle of each --u-star in turbulence."""
    from ...studies.turbulence import turbulent_lco
    if args.compare or args.method != "march":
        raise ValueError("--gust marches the model in turbulence: no --compare or --method shooting")
    harvester = harvester_from(args)
    cases = []
    for u in args.u_star:
        system = system_from(args, u, harvester)
        result = turbulent_lco(system, _dryden(args), args.seed, duration=args.duration,
                               settle=args.settle, dt=args.dt, bins=args.bins)
        title = (f"{system.case.model.upper()} limit cycle in Dryden turbulence at U* = {u:g} "
                 f"(sigma_w/U = {args.intensity:g}, L_w/b = {args.length_scale:g}, seed {args.seed})")
        if args.plot:
            from ...plots.gust import fig_turbulent_lco
            from ...plots.style import save
            path = args.plot if len(args.u_star) == 1 else _numbered(args.plot, u)
            save(fig_turbulent_lco(result, title), path)
        cases.append((title, result))
    payloads = [{k: v for k, v in r.items() if k != "history"} for _, r in cases]
    if args.wing:
        payloads = [with_wing(args, p) for p in payloads]
    payload = payloads[0] if len(payloads) == 1 else {"cases": payloads}

    def text():
        blocks = [_turbulence_text(t, r) for t, r in cases]
        if args.wing:
            blocks = [f"{block}\n{headline(args.wing)}\nin SI: U = {p['flow_speed_m_s']:.3f} m/s, "
                      f"load R = {p['load_resistance_ohm'] * 1e-3:.4g} kohm, mean power "
                      f"{p['turbulent']['mean_power_w'] * 1e3:.4g} mW turbulent, "
                      f"{p['calm']['mean_power_w'] * 1e3:.4g} mW calm, voltage rms "
                      f"{p['turbulent']['voltage_rms_v']:.4g} V turbulent"
                      for block, p in zip(blocks, payloads)]
        return "\n\n".join(blocks)
    return emit(args, payload, text)


def _numbered(path: str, u: float) -> str:
    from pathlib import Path
    p = Path(path)
    return str(p.with_name(f"{p.stem}-u{u:g}{p.suffix}"))


def _turbulence_text(title: str, r: dict) -> str:
    t, c = r["turbulent"], r["calm"]
    lines = [title, f"{r['duration']:g} tau after {r['settle']:g} tau of growth, dtau = {r['dt']:g}; "
                    f"gust std {r['gust']['sample_std']:.4g}",
             f"{'':18} {'turbulent':>22} {'calm':>22}",
             f"{'mean power':18} {t['mean_power']:12.5e} +- {t['mean_power_stderr']:7.1e} "
             f"{c['mean_power']:12.5e} +- {c['mean_power_stderr']:7.1e}"]
    for key, label in (("std_power", "std of power"), ("max_power", "max power")):
        lines.append(f"{label:18} {t[key]:22.5e} {c[key]:22.5e}")
    for q in t["percentiles"]:
        lines.append(f"{'power p' + q:18} {t['percentiles'][q]:22.5e} {c['percentiles'][q]:22.5e}")
    for key, label in (("alpha_rms_deg", "alpha rms [deg]"), ("alpha_max_deg", "alpha max [deg]"),
                       ("v_rms", "v rms")):
        lines.append(f"{label:18} {t[key]:22.5f} {c[key]:22.5f}")
    hist = t["histogram"]
    peak = max(hist["counts"].max(), 1)
    lines.append("histogram of the turbulent power (fraction of samples):")
    for lo, hi, n in zip(hist["edges"][:-1], hist["edges"][1:], hist["counts"]):
        lines.append(f"  {lo:10.3e} - {hi:10.3e} {n / hist['counts'].sum():7.4f} "
                     f"{'#' * int(round(40 * n / peak))}")
    return "\n".join(lines)


def add_turbulent_lco_arguments(parser) -> None:
    """The options of ``lco --gust dryden``, each acting only with --gust (--dt is the
    march's own)."""
    gust = Needs("--gust")
    add_turbulence_arguments(parser, needs=gust)
    parser.add_argument("--duration", type=float, default=20000.0, needs=gust,
                        help="with --gust: tau over which the power statistics are taken")
    parser.add_argument("--settle", type=float, default=3000.0, needs=gust,
                        help="with --gust: tau of growth onto the cycle before the statistics")
    parser.add_argument("--bins", type=int, default=20, needs=gust,
                        help="with --gust: histogram bins")
    parser.add_argument("--plot", default=None, metavar="PNG", needs=gust,
                        help="with --gust: power histogram and voltage history")
