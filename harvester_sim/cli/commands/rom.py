"""rom-table, basis-table, rom-linear, coupling-table, rom-voltage: the NROM studies of
the paper's Sections 5.4-5.7, each with the paper's printed values beside."""
from __future__ import annotations

from ...model.parameters import TREATMENTS
from ..common import Progress, add_basis_arguments, add_json, emit


def register(sub) -> None:
    p = sub.add_parser("rom-table", help="tab:romfom: NROM (both treatments) against the NFOM over U*")
    _reduction_arguments(p, speeds="6.20 ... 8.00")
    add_json(p)
    p.set_defaults(func=run_rom_table)

    p = sub.add_parser("basis-table", help="tab:basis: NROM error at U*_ref for each retained mode set")
    p.add_argument("--basis", nargs="+", default=None, metavar="SET",
                   help="comma lists of critical, second, flap, electrical, full "
                        "(default: the paper's eight)")
    add_basis_arguments(p, basis=False)
    add_json(p)
    p.set_defaults(func=run_basis_table)

    p = sub.add_parser("rom-linear", help="tab:linear: flutter-branch growth rate, FOM and both ROMs, "
                                          "with the Hopf points")
    _reduction_arguments(p, speeds="6.00 ... 8.50")
    add_json(p)
    p.set_defaults(func=run_rom_linear)

    p = sub.add_parser("coupling-table", help="tab:coupling: Eq. (aexp) error in the retained-mode "
                                              "and inter-mode blocks")
    _reduction_arguments(p, speeds="6.20 ... 8.50")
    p.add_argument("--order", type=int, default=3, help="expansion order K of Eq. (aexp)")
    add_json(p)
    p.set_defaults(func=run_coupling_table)

    p = sub.add_parser("rom-voltage", help="Section 5.4: projected NFOM cycle and circuit gains")
    _reduction_arguments(p)
    add_json(p)
    p.set_defaults(func=run_rom_voltage)


def _reduction_arguments(p, speeds: str | None = None) -> None:
    """--u-ref and --basis; with ``speeds`` (the paper's sweep, for the help) also --u-star."""
    if speeds is not None:
        p.add_argument("--u-star", type=float, nargs="+", default=None, metavar="U",
                       help=f"reduced velocities (default: the paper's, {speeds})")
    add_basis_arguments(p)


def _given(value, default):
    return default if value is None else value


def _num(x, fmt) -> str:
    return "—" if x is None else format(x, fmt)


def run_rom_table(args) -> int:
    from ...studies.romfom import ROMFOM_SPEEDS, romfom_table
    table = romfom_table(_given(args.u_star, ROMFOM_SPEEDS), u_ref=args.u_ref, basis=args.basis,
                         progress=Progress("rom-table"))
    keys = ("alpha", "xi", "delta", "v", "mean_power", "period")

    def text():
        lines = [f"NROM ({table['basis']}, U*_ref = {table['u_ref']:g}) against the NFOM; "
                 "errors in %, paper in brackets",
                 f"{'U*':>5} {'treatment':9} {'status':11} {'alpha_NFOM':>10} "
                 + " ".join(f"{k:>17}" for k in keys)]
        for row in table["rows"]:
            paper = row["paper"] or {}
            cells = [f"{_num(row['errors'][k], '+.2f'):>8} [{paper.get(k, ''):>7}]" for k in keys]
            lines.append(f"{row['u_star']:5.2f} {row['treatment']:9} {row['status']:11} "
                         f"{_num(row['alpha_nfom_deg'], '.4f'):>10} " + " ".join(cells))
            if row["errors"]["alpha"] is None and row["alpha_deg"] is not None:
                lines.append(f"      NROM cycle alpha = {row['alpha_deg']:.4f} deg, "
                             f"NFOM {row['nfom_status']}")
            if row["paper_note"] and row["treatment"] == "reproject":
                lines.append(f"      paper: {row['paper_note']}")
        return "\n".join(lines)
    return emit(args, table, text)


def run_basis_table(args) -> int:
    from ...studies.romfom import BASES, basis_table
    table = basis_table(_given(args.basis, BASES), u_ref=args.u_ref, u_star=args.u_ref,
                        progress=Progress("basis-table"))
    keys = ("alpha", "xi", "delta", "v")

    def text():
        lines = [f"NROM at U*_ref = {table['u_ref']:g} for each basis; errors in %, paper in brackets",
                 f"{'basis':32} {'q':>3} " + " ".join(f"{k:>17}" for k in keys)]
        for row in table["rows"]:
            paper = row["paper"] or {}
            q = f"{row['q']}" + ("" if row["paper_q"] in (None, row["q"]) else f"[{row['paper_q']}]")
            lines.append(f"{row['basis']:32} {q:>3} " + " ".join(
                f"{_num(row['errors'][k], '+.2f'):>8} [{paper.get(k, ''):>7}]" for k in keys))
        return "\n".join(lines)
    return emit(args, table, text)


def run_rom_linear(args) -> int:
    from ...paper_values import load
    from ...studies.romfom import BRANCH_SPEEDS, linear_table
    table = linear_table(_given(args.u_star, BRANCH_SPEEDS), u_ref=args.u_ref, basis=args.basis)
    text_values = load()["text"]

    def text():
        lines = ["Growth rate of the flutter branch (paper in brackets)",
                 f"{'U*':>5} " + " ".join(f"{k:>22}" for k in ("fom", *TREATMENTS))]
        for row in table["rows"]:
            lines.append(f"{row['u_star']:5.2f} " + " ".join(
                f"{row[k]:+10.6f} [{row['paper'].get(k, ''):>9}]" for k in ("fom", *TREATMENTS)))
        hopf = table["hopf"]
        paper_hopf = {k: text_values[f"hopf_{k}"]["value"] for k in ("fom", *TREATMENTS)}
        lines.append("Hopf point: " + ", ".join(
            f"{k} {_num(hopf[k], '.4f')} [{paper_hopf[k]}]" for k in ("fom", *TREATMENTS)))
        study = table["order_study"]
        lines.append(f"Eq. (aexp) at U* = {study['u_star']:g} by order K (FOM {study['fom']:.6f}): "
                     + ", ".join(f"K={k} {v:.6f}" for k, v in study["expand"].items()))
        return "\n".join(lines)
    return emit(args, table, text)


def run_coupling_table(args) -> int:
    from ...studies.romfom import COUPLING_SPEEDS, coupling_table
    table = coupling_table(_given(args.u_star, COUPLING_SPEEDS), u_ref=args.u_ref, basis=args.basis, order=args.order)

    def text():
        lines = [f"Largest |entry| of A_r(aexp, K={table['order']}) - A_r(areproj) (paper in brackets)",
                 f"normalisation: {table['normalisation']}",
                 f"{'U*':>5} {'retained-mode':>22} {'inter-mode':>22} {'ratio':>11}"]
        for row in table["rows"]:
            paper = row["paper"]
            lines.append(f"{row['u_star']:5.2f} {row['retained']:10.3e} [{paper.get('retained', ''):>9}] "
                         f"{row['inter']:10.3e} [{paper.get('inter', ''):>9}] "
                         f"{_num(row['ratio'], '5.2f')} [{paper.get('ratio') or '—':>3}]")
        lines.append(f"median ratio {_num(table['median_ratio'], '.2f')}")
        return "\n".join(lines)
    return emit(args, table, text)


def run_rom_voltage(args) -> int:
    from ...studies.romfom import projection_analysis
    out = projection_analysis(u_ref=args.u_ref, u_star=args.u_ref, basis=args.basis)

    def text():
        e = out["projected_errors"]
        return "\n".join([
            f"NFOM cycle at U* = {out['u_star']:g} projected onto the {args.basis} subspace:",
            f"  pitch {e['alpha']:+.1f} %, plunge {e['xi']:+.1f} %, flap {e['delta']:+.1f} %, "
            f"voltage {e['v']:+.1f} %",
            f"  voltage amplitude: NFOM {out['v_nfom']:.4f}, projected {out['v_projected']:.4f}, "
            f"NROM {out['v_nrom']:.4f} (a further {out['nrom_further_v_loss_pct']:.1f} %)",
            f"  electrical modes carry {out['electrical_v']:.3f} of the voltage",
            f"circuit gain |s|/|s+{out['circuit_lambda']:.4f}|: critical pair "
            f"{out['circuit_gain_critical']:.3f} (eigenvector v/xi {out['eigenvector_v_over_xi']:.3f}), "
            f"cycle at omega0 = {out['omega0']:.4f}: {out['circuit_gain_lco']:.3f} "
            f"(NFOM v/xi {out['nfom_v_over_xi']:.3f})",
            f"predicted voltage shortfall {out['predicted_v_shortfall_pct']:.1f} %",
        ])
    return emit(args, out, text)
