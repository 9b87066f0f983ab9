"""power-map: mean harvested power over (chi, r) at one U* (paper Section 5.3)."""
from __future__ import annotations

from ..common import Progress, add_json, emit
from ..parser import Needs
from ..si import add_wing_argument, headline, si_text, with_wing
from .limit_cycles import add_march_arguments, march_options


def register(sub) -> None:
    from ...studies.power_map import DEFAULT_CHIS, DEFAULT_RS
    p = sub.add_parser("power-map", help="mean power over the coupling / load plane (fig:B)")
    p.add_argument("--u-star", type=float, default=7.0, metavar="U", help="reduced velocity U*")
    p.add_argument("--mounting", default="plunge", help="plunge | pitch | flap")
    p.add_argument("--chi", type=float, nargs="+", default=list(DEFAULT_CHIS), metavar="CHI",
                   help="coupling grid (default: 8 values, 0.05 to 1.00)")
    p.add_argument("--r", type=float, nargs="+", default=list(DEFAULT_RS), metavar="R",
                   help="load grid (default: r = 10^(k/4), k = -4..8)")
    p.add_argument("--out", metavar="CSV", help="write the cells (with status) to a CSV file")
    p.add_argument("--plot", metavar="PNG", help="write the map (masked cells grey)")
    p.add_argument("--workers", type=int, default=None, needs=Needs("--dask", without=True),
                   help="local worker processes (default: one per CPU; 1 = this process)")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run the cells on an existing Dask cluster, e.g. tcp://host:8786")
    add_march_arguments(p)
    add_wing_argument(p)
    add_json(p)
    p.set_defaults(func=run_power_map)


def run_power_map(args) -> int:
    from ...studies.executors import executor_for, local_workers
    from ...studies.power_map import figure_map, power_grid, power_map, write_csv
    with executor_for(args.workers, args.dask) as executor:
        # interleaved batches: 4 per local worker keep every process busy to the end
        chunks = None if args.dask else 4 * local_workers(args.workers)
        result = power_map(args.u_star, args.mounting, args.chi, args.r, executor=executor,
                           chunks=chunks, progress=Progress("power-map"), **march_options(args))
    if args.out:
        write_csv(result, args.out)
    if args.plot:
        from ...plots import fig_b, save
        save(fig_b({"u_star": result["u_star"], "maps": [figure_map(result)]}), args.plot)
    payload = {"cells": [{key: row[key] for key in ("chi", "r", "status", "mean_power_ref",
                                                     "mean_power", "growth_rate", "blocks")}
                         for row in result["cells"]],
               "optimum": result["optimum"], "counts": result["counts"],
               "u_star": result["u_star"], "mounting": result["mounting"]}
    if args.wing:
        payload = with_wing(args, payload)

    def text():
        grid = power_grid(result)
        corner = "chi \\ r"
        lines = [f"Mean power on the common reference, {result['mounting']} mounting, "
                 f"U* = {result['u_star']:g} ('--': no converged cycle)",
                 f"{corner:>8} " + " ".join(f"{r:>9.3g}" for r in result["rs"])]
        for chi, row in zip(result["chis"], grid):
            lines.append(f"{chi:8.3g} " + " ".join("       --" if v != v else f"{v:9.3e}"
                                                     for v in row))
        lines.append("cells: " + ", ".join(f"{n} {s}" for s, n in sorted(result["counts"].items())))
        best = result["optimum"]
        lines.append("optimum: none (no converged cell)" if best is None else
                     f"optimum: {best['mean_power_ref']:.4e} at chi = {best['chi']:g}, "
                     f"r = {best['r']:.4g}")
        if args.wing:
            lines.append(headline(args.wing))
            lines.append(f"at U = {payload['flow_speed_m_s']:.3f} m/s" + (
                "" if best is None else ", optimum: " + si_text(payload["optimum"], (
                    ("mean_power_w", "<P> =", 1e3, "mW", ".4g"),
                    ("load_resistance_ohm", "into R =", 1e-3, "kohm", ".4g")))))
        return "\n".join(lines)
    return emit(args, payload, text)
