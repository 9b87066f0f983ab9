"""The cells measured on limit cycles: tab:romfom with the Section 5.4-5.5 numbers of
its sweep, tab:basis, the Section 5.4 voltage analysis, the NFOM cycle at U* = 6.4, 7
and 8 (flap amplitudes, crest factor, harmonics) and the Section 5.3 power map.

Each part is ``part(run, ctx, progress)``: it adds its cells to ``run`` and leaves the
study results the figures need in ``ctx``.
"""
from __future__ import annotations

import numpy as np

from ...march import find_lcos
from ...march.measure import upward_crossings
from ...model import nfom
from ...model.parameters import TREATMENT_EQUATIONS as TREATMENT_NAMES
from ...model.system import ALPHA, DELTA, V
from ...paper_values import load
from .. import power_map as pm
from .. import romfom as study
from .cells import DEFINITION, INPUT
from .run import PaperRun

QUICK_ROMFOM_SPEEDS = (6.4, 7.0, 7.5)
QUICK_POWER_CHIS = (1.0,)
QUICK_POWER_RS = tuple(float(10.0 ** (k / 4)) for k in range(-2, 3))
NFOM_CYCLE_SPEEDS = (6.4, 7.0, 8.0)
QUANTITIES = ("alpha", "xi", "delta", "v", "mean_power")


def errors(row: dict | None, q: str) -> float | None:
    """The relative error [%] of ``q`` in a study row; None without the row or a cycle."""
    return ((row or {}).get("errors") or {}).get(q)


def romfom_name(u: float, treatment: str, q: str) -> str:
    """The name of a tab:romfom cell."""
    return f"U*={u:.2f} {TREATMENT_NAMES[treatment]} {q} [%]"


# ---------------------------------------------------------------- tab:romfom

def romfom_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """tab:romfom (both treatments) and the Section 5.4-5.5 numbers of its sweep."""
    paper = load()["tab:romfom"]
    table = run.table("tab:romfom", "NROM against NFOM over U*: NFOM pitch amplitude and "
                      "relative errors [%] under Eq. (aexp) and Eq. (areproj)")
    speeds = QUICK_ROMFOM_SPEEDS if run.quick else study.ROMFOM_SPEEDS
    result = ctx["romfom"] = study.romfom_table(speeds, progress=progress)
    u_ref = float(paper["u_ref"])
    rows = {(r["u_star"], r["treatment"]): r for r in result["rows"]}
    for prow in paper["rows"]:
        u = float(prow["u_star"])
        if u not in speeds:
            continue
        if "alpha_nfom_deg" not in prow:
            got = {t: rows.get((u, t), {}) for t in TREATMENT_NAMES}
            table.notes.append(
                f"U* = {prow['u_star']}: paper \"{prow['note']}\"; computed: NFOM "
                f"{got['expand'].get('nfom_status')}, Eq. (aexp) {got['expand'].get('status')}, "
                f"Eq. (areproj) {got['reproject'].get('status')}.")
            continue
        table.add(f"U*={prow['u_star']} alpha_NFOM [deg]", prow["alpha_nfom_deg"],
                  rows.get((u, "reproject"), {}).get("alpha_nfom_deg"))
        for t in TREATMENT_NAMES:
            row = rows.get((u, t), {})
            for q in QUANTITIES:
                kw = {}
                if u == u_ref and t == "reproject":
                    kw = {"repeat_of": table.find(romfom_name(u, "expand", q)),
                          "reason": "the two treatments coincide at U*_ref"}
                table.add(romfom_name(u, t, q), prow[t][q], errors(row, q),
                          note="" if row.get("status") in (None, "converged")
                          else f"NROM status {row.get('status')}", **kw)
    _romfom_text(run, result, speeds)


def _romfom_text(run: PaperRun, result: dict, speeds) -> None:
    """The numbers Sections 5.4-5.5 quote from the tab:romfom sweep."""
    by = {(r["u_star"], r["treatment"]): r for r in result["rows"]}

    def cell(u, t, q):
        return run.find("tab:romfom", romfom_name(u, t, q))

    at_ref = by[(7.0, "reproject")]
    run.text("rom_uref_pitch_error_pct", errors(at_ref, "alpha"), repeat_of=cell(7.0, "reproject", "alpha"))
    run.text("rom_uref_plunge_error_pct", errors(at_ref, "xi"), repeat_of=cell(7.0, "reproject", "xi"))
    run.text("rom_uref_voltage_shortfall_pct", -errors(at_ref, "v"), repeat_of=cell(7.0, "reproject", "v"))
    run.text("rom_uref_period_shortfall_pct", -errors(at_ref, "period"))
    run.text("rom_uref_flap_shortfall_pct", -errors(at_ref, "delta"), repeat_of=cell(7.0, "reproject", "delta"))
    run.text("nfom_pitch_amplitude_uref_deg", at_ref["alpha_nfom_deg"],
             repeat_of=run.find("tab:romfom", "U*=7.00 alpha_NFOM [deg]"))
    for u, key in ((6.4, "reproject_flap_error_u640_pct"), (8.0, "reproject_flap_error_u800_pct")):
        if (u, "reproject") in by:
            run.text(key, errors(by[(u, "reproject")], "delta"), repeat_of=cell(u, "reproject", "delta"))
    if run.quick:
        return

    def cyc(t):
        return [r for r in result["rows"] if r["treatment"] == t and errors(r, "alpha") is not None]

    ex, rp = cyc("expand"), cyc("reproject")
    hi = max(ex, key=lambda r: errors(r, "alpha"))
    lo = min(ex, key=lambda r: errors(r, "alpha"))
    run.text("expand_pitch_error_max_pct", errors(hi, "alpha"), repeat_of=cell(hi["u_star"], "expand", "alpha"))
    run.text("expand_pitch_error_max_u_star", hi["u_star"])
    run.text("expand_pitch_error_min_pct", errors(lo, "alpha"), repeat_of=cell(lo["u_star"], "expand", "alpha"))
    run.text("expand_pitch_error_min_u_star", lo["u_star"])
    spurious = [r["u_star"] for r in result["rows"] if r["treatment"] == "expand"
                and r["status"] == "converged" and r["nfom_status"] == "decayed"]
    first = run.text("expand_spurious_lco_u_star", min(spurious) if spurious else None,
                     note="Eq. (aexp) converges where the NFOM decays")
    run.text("cost_expand_spurious_lco_u_star", min(spurious) if spurious else None, repeat_of=first)
    lo = min(rp, key=lambda r: errors(r, "alpha"))
    hi = max(rp, key=lambda r: errors(r, "alpha"))
    run.text("reproject_pitch_error_min_pct", errors(lo, "alpha"), repeat_of=cell(lo["u_star"], "reproject", "alpha"))
    run.text("reproject_pitch_error_max_pct", errors(hi, "alpha"), repeat_of=cell(hi["u_star"], "reproject", "alpha"))
    run.text("reproject_pitch_error_range_u_star_min", min(r["u_star"] for r in rp))
    run.text("reproject_pitch_error_range_u_star_max", max(r["u_star"] for r in rp),
             uncounted=INPUT, reason="the last speed of the tab:romfom sweep")
    short = [-errors(r, "period") for r in rp]
    run.text("reproject_period_shortfall_min_pct", min(short))
    run.text("reproject_period_shortfall_max_pct", max(short))
    simple = [r for r in ex if r["status"] == "converged" and r["nfom_status"] == "converged"]
    short = [-errors(r, "period") for r in simple]
    run.text("expand_period_shortfall_min_pct", min(short), note="simple limit cycles only")
    run.text("expand_period_shortfall_max_pct", max(short), note="simple limit cycles only")
    two = [r for r in ex if r["status"] == "period-two"]
    run.text("expand_period_two_u_star", two[0]["u_star"] if two else None)
    at8 = by.get((8.0, "expand"))
    run.text("expand_period_u800", at8 and at8["period"])
    # Section 5.5: simulated time = blocks marched, summed over the sweep
    nfom_blocks = sum(r["nfom_blocks"] for r in result["rows"] if r["treatment"] == "expand")
    for t in TREATMENT_NAMES:
        rom_blocks = sum(r["blocks"] for r in result["rows"] if r["treatment"] == t)
        run.text(f"cost_simulated_time_ratio_{t}", rom_blocks / nfom_blocks,
                 note="blocks marched by the NROM / by the NFOM over the tab:romfom sweep")
    slow = sorted(r["u_star"] for r in ex if r["blocks"] > r["nfom_blocks"]
                  and r["nfom_status"] == "converged")
    for i in (1, 2):
        run.text(f"cost_expand_slow_convergence_u_star_{i}", slow[i - 1] if len(slow) >= i else None,
                 note="Eq. (aexp) marches more blocks than the NFOM (both with cycles)")
    same = sorted(u for u in speeds if all(by.get((u, t)) for t in TREATMENT_NAMES)
                  and by[(u, "expand")]["nfom_status"] == "converged"
                  and by[(u, "expand")]["blocks"] == by[(u, "reproject")]["blocks"]
                  == by[(u, "expand")]["nfom_blocks"])
    run.text("cost_same_time_u_star_min", same[0] if same else None)
    run.text("cost_same_time_u_star_max", same[-1] if same else None)


# ---------------------------------------------------------------- tab:basis

def basis_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """tab:basis: every retained basis at U*_ref, and the Section 5.4 numbers on it."""
    paper = load()["tab:basis"]
    table = run.table("tab:basis", f"Relative error [%] of the NROM at U*_ref = {paper['u_ref']} "
                      "for each retained basis (q real reduced coordinates)")
    result = study.basis_table(progress=progress)
    u_ref = float(paper["u_ref"])
    rows = {r["basis"]: r for r in result["rows"]}
    for prow in paper["rows"]:
        row = rows.get(prow["basis"], {})
        table.add(f"{prow['basis']}: q", str(prow["q"]), row.get("q"), uncounted=DEFINITION,
                  reason="q of a basis is 2 per retained pair and 1 per real mode; the full "
                         "spectrum of the fifteen-state system has 15")
        for q in ("alpha", "xi", "delta", "v"):
            kw = {}
            if prow["basis"] == study.BASIS:
                kw = {"repeat_of": run.find("tab:romfom", romfom_name(u_ref, "expand", q)),
                      "reason": "the NROM of tab:romfom at U*_ref"}
            elif prow["basis"] == "full":
                kw = {"uncounted": DEFINITION,
                      "reason": "the full basis is a change of coordinates (V W^T = I), so the "
                                "NROM is the NFOM and its errors are zero up to rounding"}
            table.add(f"{prow['basis']}: {q} [%]", prow["errors"][q], errors(row, q), **kw)
    pick = {
        "critical": {"alpha": "critical_only_pitch_error_pct", "xi": "critical_only_plunge_error_pct"},
        "critical,second,electrical": {"v": "electrical_modes_voltage_error_pct"},
        "critical,second,flap": {"delta": "critical_second_flap_flap_error_pct",
                                 "alpha": "critical_second_flap_pitch_error_pct",
                                 "xi": "critical_second_flap_plunge_error_pct",
                                 "v": "critical_second_flap_voltage_error_pct"},
        "critical,flap": {"alpha": "critical_flap_pitch_error_pct",
                          "xi": "critical_flap_plunge_error_pct",
                          "delta": "critical_flap_flap_overprediction_pct"},
        "critical,second,flap,electrical": {"delta": "eight_state_flap_error_pct",
                                            "v": "eight_state_voltage_error_pct"},
    }
    for basis, keys in pick.items():
        for q, key in keys.items():
            run.text(key, errors(rows.get(basis), q), repeat_of=table.find(f"{basis}: {q} [%]"))


# ---------------------------------------------------------------- Section 5.4

def projection_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """Section 5.4: the voltage deficit, projection of the NFOM cycle, circuit gains."""
    result = study.projection_analysis()
    projected = result["projected_errors"]
    run.text("projected_nfom_pitch_error_pct", projected["alpha"])
    run.text("projected_nfom_plunge_error_pct", projected["xi"])
    keys = {"reduced_dynamics_further_voltage_loss_pct": "nrom_further_v_loss_pct",
            "circuit_gain_critical_pair": "circuit_gain_critical",
            "lco_omega0": "omega0",
            "circuit_gain_lco": "circuit_gain_lco",
            "nfom_voltage_plunge_ratio": "nfom_v_over_xi",
            "predicted_voltage_shortfall_pct": "predicted_v_shortfall_pct",
            "nrom_voltage_in_subspace": "v_nrom",
            "projected_nfom_voltage_in_subspace": "v_projected",
            "electrical_modes_voltage_share": "electrical_v"}
    for key, name in keys.items():
        run.text(key, result[name])
    run.text("circuit_lambda", result["circuit_lambda"], uncounted=DEFINITION,
             reason="lambda = 1/(U* r), Eq. (circuit)")
    run.text("projected_nfom_voltage_loss_pct", -projected["v"])


# ---------------------------------------------------------------- the NFOM cycle

def harmonic_ratio(t: np.ndarray, y: np.ndarray, omega: float, k: int = 3) -> float:
    """|k-th harmonic| / |fundamental| of ``y`` over whole cycles (uniform ``t``)."""
    c1 = np.mean(y * np.exp(-1j * omega * t))
    ck = np.mean(y * np.exp(-1j * k * omega * t))
    return float(abs(ck) / abs(c1))


def nfom_cycle_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """The Section 5.4 numbers measured on the NFOM cycle: flap amplitudes at 6.4, 7 and
    8, the crest factor of v and the third harmonics at 7."""
    foms = find_lcos([nfom(u, harvester=study.CASE) for u in NFOM_CYCLE_SPEEDS], keep_history=True)
    ctx["nfom_cycles"] = dict(zip(NFOM_CYCLE_SPEEDS, foms))
    for key, res in zip(("nfom_flap_amplitude_u640_deg", "nfom_flap_amplitude_uref_deg",
                         "nfom_flap_amplitude_u800_deg"), foms):
        run.text(key, res.delta_deg)
    fom = ctx["nfom_cycles"][study.U_REF]
    run.text("voltage_crest_factor", fom.crest_factor)
    run.text("sine_crest_factor", np.sqrt(2.0), uncounted=DEFINITION,
             reason="the crest factor of a sine, sqrt 2")
    t, x = fom.history["t"], fom.history["x"]
    up = upward_crossings(t, x[:, V])
    w = (t >= up[0]) & (t < up[-1])
    for key, col in (("voltage", V), ("pitch", ALPHA), ("flap", DELTA)):
        run.text(f"{key}_third_harmonic_pct", 100.0 * harmonic_ratio(t[w], x[w, col], fom.omega))


# ---------------------------------------------------------------- power map

def power_map_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """The Section 5.3 power-map numbers: optima, and in the full run the pitch cells."""
    table = run.table("power map", "Power-map optima and cell counts at U* = 7 (Section 5.3)")
    grid = {"chis": QUICK_POWER_CHIS, "rs": QUICK_POWER_RS} if run.quick else {}
    u_star = float(load()["text"]["power_map_u_star"]["value"])
    maps = ctx["maps"] = {}
    for i, mounting in enumerate(("plunge", "pitch")):
        sub = (lambda d, n, _i=i: progress(_i * n + d, 2 * n)) if progress else None
        maps[mounting] = pm.power_map(u_star, mounting, executor=ctx.get("executor"),
                                      progress=sub, **grid)
    chis, rs = maps["pitch"]["chis"], maps["pitch"]["rs"]
    table.notes.append(
        f"Grid: chi in {{{', '.join(f'{c:g}' for c in chis)}}} x r = 10^(k/4) "
        f"({len(rs)} values from {rs[0]:.3g} to {rs[-1]:.3g})"
        + (" (quick set: the cells around both optima only)." if run.quick else
           ". The paper states its r grid but not its chi grid; the cell counts depend on it."))
    run.text("power_map_u_star", maps["pitch"]["u_star"], table="power map", uncounted=INPUT,
             reason="the U* of the map")
    for mounting in ("plunge", "pitch"):
        opt = maps[mounting]["optimum"]
        prefix = f"power_map_{mounting}"
        run.text(f"{prefix}_max", opt and opt["mean_power_ref"], table="power map")
        one_chi = {"uncounted": INPUT, "reason": "the quick grid has a single chi"} \
            if len(chis) == 1 else {}
        run.text(f"{prefix}_max_chi", opt and opt["chi"], table="power map", **one_chi)
        run.text(f"{prefix}_max_r", opt and opt["r"], table="power map")
    best = [maps[m]["optimum"] for m in ("plunge", "pitch")]
    run.text("power_map_plunge_pitch_ratio",
             best[0]["mean_power_ref"] / best[1]["mean_power_ref"] if all(best) else None,
             table="power map")
    if run.quick:
        return
    cells = maps["pitch"]["cells"]
    run.text("power_map_pitch_cells", len(cells), table="power map", uncounted=INPUT,
             reason=f"the size of the grid, {len(chis)} chi x {len(rs)} r")
    run.text("power_map_pitch_cells_converged", sum(c["status"] == "converged" for c in cells),
             table="power map")
    run.text("power_map_pitch_cells_linearly_stable", sum(c["growth_rate"] < 0 for c in cells),
             table="power map")
    run.text("power_map_pitch_cells_unconverged", sum(c["status"] == "unconverged" for c in cells),
             table="power map")
    run.text("power_map_pitch_cells_masked", sum(c["status"] != "converged" for c in cells),
             table="power map", uncounted=DEFINITION,
             reason="the masked cells are all cells less the converged ones")
    odd = [c for c in cells if c["status"] == "unconverged"]
    for key in ("chi", "r", "growth_rate"):
        run.text(f"power_map_unconverged_cell_{key}", odd[0][key] if odd else None,
                 table="power map")
