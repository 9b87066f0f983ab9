"""The cells of the linear analyses: tab:modes, the chi = 0 verification, tab:flutter with
the Section 5.2 numbers, tab:linear with the order study, and tab:coupling.

Each part is ``part(run, ctx, progress)``: it adds its cells to ``run`` and leaves the
study results the figures need in ``ctx``.
"""
from __future__ import annotations

import numpy as np

from ...linear import labelled_spectrum
from ...model import BASELINE, Aerodynamics, Harvester, jacobian
from ...model.parameters import TREATMENT_EQUATIONS, TREATMENTS
from ...paper_values import load
from .. import romfom as study
from ..flutter_table import flutter_speed, flutter_table
from .cells import DEFINITION, INPUT, NORMALISATION, Cell
from .run import PaperRun


def _rates_given(aero: Aerodynamics) -> dict[float, str]:
    """The aerodynamic rates given to the model, with why -rate is an eigenvalue of A."""
    wagner = ("the Wagner rate given to the model: it drives the equations of motion through "
              "one combination of its three lag states, so two of them stay at -rate by "
              "construction")
    kussner = ("the Küssner rate given to the model: the gust states are inert and decoupled, "
               "so -rate is an eigenvalue by construction")
    return {aero.eps1: f"-eps1, {wagner}", aero.eps2: f"-eps2, {wagner}",
            aero.eps3: f"-eps3, {kussner}", aero.eps4: f"-eps4, {kussner}"}


# ---------------------------------------------------------------- tab:modes

def modes_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """tab:modes: the labelled spectrum at U* = 7, matched row by row by mechanism, and
    the Section 3 and 5.4 numbers quoted from it."""
    paper = load()["tab:modes"]
    case = Harvester(paper["mounting"], float(paper["chi"]), float(paper["r"]))
    u_star = float(paper["u_star"])
    modes = labelled_spectrum(jacobian(u_star, harvester=case))
    table = run.table("tab:modes", f"Eigenvalues of A(U*) at U* = {u_star:g}, {case.mounting} "
                      f"mounting, chi = {case.chi:g}, r = {case.r:g}")
    given = _rates_given(Aerodynamics())
    free = [m for m in modes if m.eigenvalue.imag >= 0.0]
    first: dict[tuple[str, str], Cell] = {}     # (type, "re"/"im") -> its first cell
    for row in paper["rows"]:
        target = complex(float(row["re"]), float(row["im"] or 0.0))
        same = sorted((m for m in free if m.type == row["type"]
                       and (abs(m.eigenvalue.imag) > 0) == (row["im"] is not None)),
                      key=lambda m: abs(m.eigenvalue - target))
        taken = same[:row["multiplicity"]]
        name = f"{row['type']} {row['re']}" + (f" ± {row['im']}i" if row["im"] else "")
        note = "" if len(taken) == row["multiplicity"] else \
            f"{len(taken)} computed mode(s) of type {row['type']}, {row['multiplicity']} printed"
        for m in taken:
            free.remove(m)
        # the worst of the matched modes stands for a multiple eigenvalue
        lam = None
        if len(taken) == row["multiplicity"]:
            lam = max((m.eigenvalue for m in taken), key=lambda l: abs(l - target))
        rate = next((r for r in given if lam is not None and lam.imag == 0
                     and abs(lam.real + r) < 1e-12), None)
        kw = {} if rate is None else {"uncounted": INPUT, "reason": given[rate]}
        first.setdefault((row["type"], "re"), table.add(
            f"{name}: Re", row["re"], None if lam is None else lam.real, note=note, **kw))
        if row["im"] is not None:
            first.setdefault((row["type"], "im"), table.add(
                f"{name}: Im", row["im"], None if lam is None else lam.imag, note=note))
    ctx["critical_re"] = first["critical", "re"]

    # Section 3 and 5.4 prose on the same spectrum
    by_type = {m.type: m.eigenvalue for m in modes if m.eigenvalue.imag >= 0}
    crit, flap = by_type["critical"], by_type["flap"]
    run.text("flap_mode_reduced_frequency", flap.imag, repeat_of=first["flap", "im"])
    run.text("transducer_pole_uncoupled", -1.0 / (u_star * case.r), uncounted=DEFINITION,
             reason="-1/(U* r), the decay rate of Eq. (circuit)")
    run.text("transducer_pole_coupled", by_type["transducer"].real, repeat_of=first["transducer", "re"])
    run.text("flap_mode_eigenvalue_re", flap.real, repeat_of=first["flap", "re"])
    run.text("flap_mode_eigenvalue_im", flap.imag, repeat_of=first["flap", "im"])
    run.text("flap_to_flutter_frequency_ratio", flap.imag / crit.imag)
    run.text("critical_pair_s_re", crit.real, repeat_of=first["critical", "re"])
    run.text("critical_pair_s_im", crit.imag, repeat_of=first["critical", "im"])
    run.text("retained_eigenvalue_re_uref", crit.real, repeat_of=first["critical", "re"])
    run.text("retained_eigenvalue_im_uref", crit.imag, repeat_of=first["critical", "im"])
    kussner = min((m.eigenvalue.real for m in modes if m.type == "kussner"),
                  key=lambda x: abs(x - by_type["transducer"].real))
    run.text("transducer_kussner_pole_gap", abs(kussner - by_type["transducer"].real))


def chi0_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """Section 5.1: with chi = 0 the spectrum is the 14 baseline eigenvalues plus
    -1/(U* r), over 5 <= U* <= 10 and r = 0.1, 1, 10 (all mountings)."""
    from scipy.optimize import linear_sum_assignment

    grid = [5.0, 7.5, 10.0] if run.quick else list(np.arange(5.0, 10.0001, 0.25))
    worst = 0.0
    for u in grid:
        base = np.linalg.eigvals(jacobian(u, harvester=BASELINE))
        for mounting in ("plunge", "pitch", "flap"):
            for r in (0.1, 1.0, 10.0):
                lam = np.linalg.eigvals(jacobian(u, harvester=Harvester(mounting, 0.0, r)))
                want = np.append(base, -1.0 / (u * r))
                dist = np.abs(lam[:, None] - want[None, :])
                i, j = linear_sum_assignment(dist)
                worst = max(worst, float(dist[i, j].max()))
    run.text("verification_chi0_eigenvalue_max_deviation", worst, bound=True,
             note=f"max over {len(grid)} U* in [5, 10], r = 0.1, 1, 10, three mountings; "
                  "the paper prints a bound",
             uncounted=DEFINITION,
             reason="with chi = 0 no row of A depends on v, so its spectrum is the baseline's "
                    "plus -1/(U* r) by construction; the deviation is rounding, which any "
                    "correct implementation keeps below the printed bound")


# ---------------------------------------------------------------- tab:flutter

def flutter_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """tab:flutter (:func:`~harvester_sim.studies.flutter_table.flutter_table`) and the
    Section 5.2 numbers."""
    from scipy.optimize import minimize_scalar

    result = flutter_table()
    ctx["flutter"] = result
    table = run.table("tab:flutter", "Linear flutter boundary U*_F against load resistance r")
    cells = {}
    for row in result["rows"]:
        key = (row["mounting"], row["chi"], row["r"])
        cells[key] = table.add(f"{row['mounting']} chi={row['chi']:.2f} r={row['r']:g}",
                               row["paper"], row["u_star_flutter"])
    base = result["baseline"]
    run.text("baseline_flutter", base)
    at_largest_chi = "the condition of the quoted extreme, the largest chi of tab:flutter"
    plunge = [r for r in result["rows"] if r["mounting"] == "plunge"]
    low = min(plunge, key=lambda r: r["u_star_flutter"])
    run.text("plunge_flutter_min", low["u_star_flutter"],
             repeat_of=cells[low["mounting"], low["chi"], low["r"]])
    run.text("plunge_flutter_min_shift_pct", 100.0 * (low["u_star_flutter"] / base - 1.0))
    run.text("plunge_flutter_min_chi", low["chi"], uncounted=INPUT, reason=at_largest_chi)

    # the pitch optimum: the continuous maximum of U*_F(r) at the chi of the table's largest
    pitch = [r for r in result["rows"] if r["mounting"] == "pitch"]
    chi = max(pitch, key=lambda r: r["u_star_flutter"])["chi"]
    best = minimize_scalar(lambda lr: -flutter_speed(Harvester("pitch", chi, 10.0 ** lr)),
                           bounds=(0.5, 2.0), method="bounded", options={"xatol": 1e-4})
    u_max, r_max = -best.fun, 10.0 ** best.x
    run.text("pitch_flutter_max", u_max, note=f"maximum of U*_F(r), at r = {r_max:.4g}")
    r_quoted = float(load()["text"]["pitch_flutter_max_r"]["value"])
    entry = load()["text"]["pitch_flutter_max"]
    run.table("text").add(f"pitch_flutter_max at the paper's r = {r_quoted:g} ({entry['where']})",
                          entry["value"], flutter_speed(Harvester("pitch", chi, r_quoted)),
                          uncounted=INPUT, reason="U*_F evaluated at the r the paper prints for "
                                                  "the maximum, not a maximum")
    run.text("pitch_flutter_max_shift_pct", 100.0 * (u_max / base - 1.0))
    run.text("pitch_flutter_max_chi", chi, uncounted=INPUT, reason=at_largest_chi)
    run.text("pitch_flutter_max_r", r_max, note="continuous maximiser of U*_F(r)")
    r100 = next(r for r in pitch if r["chi"] == chi and r["r"] == 100.0)
    run.text("pitch_flutter_shift_r100_pct", 100.0 * (r100["u_star_flutter"] / base - 1.0))
    run.text("pitch_flutter_shift_r100_r", r100["r"], uncounted=INPUT,
             reason="the r at which the shift is evaluated")
    hopf = cells["plunge", study.CASE.chi, study.CASE.r]
    run.text("hopf_fom", hopf.computed, repeat_of=hopf,
             note="linear flutter boundary of the accuracy case (plunge, chi = 0.2, r = 1)")


# ---------------------------------------------------------------- tab:linear

def linear_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """tab:linear (all three columns), the reduced Hopf points and the order study."""
    paper = load()["tab:linear"]
    table = run.table("tab:linear", "Growth rate of the flutter branch, FOM and the two ROMs "
                      f"(basis at U*_ref = {paper['u_ref']})")
    result = ctx["linear"] = study.linear_table()
    u_ref = float(paper["u_ref"])
    rows = {r["u_star"]: r for r in result["rows"]}
    for prow in paper["rows"]:
        u = float(prow["u_star"])
        row = rows.get(u, {})
        for col, name in (("fom", "FOM"), ("expand", "ROM Eq. (aexp)"),
                          ("reproject", "ROM Eq. (areproj)")):
            kw = {}
            if u == u_ref:
                kw = {"repeat_of": ctx["critical_re"],
                      "reason": "the critical eigenvalue at U*_ref, which both reduced "
                                "operators have by construction"}
            table.add(f"U*={prow['u_star']} {name}", prow[col], row.get(col), **kw)
    deviation = {}
    for col, name in TREATMENT_EQUATIONS.items():
        deviation[col] = table.add(f"max abs deviation from FOM, {name}",
                                   paper["max_abs_deviation"][col], result["max_abs_deviation"][col])
        run.text(f"linear_max_deviation_{col}", result["max_abs_deviation"][col],
                 repeat_of=deviation[col])
    for key in ("linear_range_u_star_min", "linear_range_u_star_max"):
        speeds = [r["u_star"] for r in result["rows"]]
        run.text(key, min(speeds) if key.endswith("min") else max(speeds), uncounted=INPUT,
                 reason="the range of speeds tab:linear is computed at")
    hopf = result["hopf"]
    for col in TREATMENTS:
        u = hopf.get(col)
        run.text(f"hopf_{col}", u, note="lowest zero crossing of max Re eig A_r")
        run.text(f"hopf_{col}_error_pct",
                 None if u is None or hopf.get("fom") is None else 100.0 * (u / hopf["fom"] - 1.0))
    order = result["order_study"]
    fom, k2, k3 = order["fom"], order["expand"]["2"], order["expand"]["3"]
    last = f"U*={order['u_star']:.2f}"
    run.text("order_study_u_star", order["u_star"], uncounted=INPUT,
             reason="the speed of the order study (the last of tab:linear)")
    run.text("growth_fom_u850", fom, repeat_of=table.find(f"{last} FOM"))
    run.text("growth_expand_k2_u850", k2)
    run.text("growth_expand_k3_u850", k3, repeat_of=table.find(f"{last} ROM Eq. (aexp)"))
    run.text("growth_expand_k3_overshoot_u850", k3 - fom)
    run.text("growth_expand_k2_undershoot_u850", fom - k2)
    run.text("growth_expand_k3_error_reduction_pct", 100.0 * (1.0 - abs(k3 - fom) / abs(k2 - fom)))


# ---------------------------------------------------------------- tab:coupling

def coupling_part(run: PaperRun, ctx: dict, progress=None) -> None:
    """tab:coupling and its Section 5.7 numbers: normalisation-dependent (doc/model.md)."""
    paper = load()["tab:coupling"]
    table = run.table("tab:coupling", "Largest |entry| of A_r(aexp, K = 3) - A_r(areproj) in the "
                      "retained-mode and inter-mode blocks (normalisation-dependent)")
    result = study.coupling_table()
    table.notes.append("These entries depend on the scaling of the eigenvectors, which the "
                       "paper does not state (doc/model.md, tab:coupling); this run uses "
                       f"{result['normalisation']}. They are counted separately from the "
                       "formulation cells. In every normalisation both blocks vanish at "
                       "U*_ref and Eq. (aexp) has no inter-mode entry: largest computed "
                       "inter-mode entry of Eq. (aexp) over all speeds and orders "
                       f"{max((r['expand_inter'] for r in result['rows']), default=0.0):.1e}.")
    rows = {r["u_star"]: r for r in result["rows"]}
    u_ref = float(load()["tab:linear"]["u_ref"])
    kw = {"kind": NORMALISATION}
    for prow in paper["rows"]:
        u = float(prow["u_star"])
        row = rows.get(u, {})
        at_ref = {}
        if u == u_ref:
            # at U*_ref the paper prints rounding-level numbers: read as bounds
            at_ref = {"bound": True, "uncounted": DEFINITION,
                      "reason": "both treatments give the same operator at U*_ref by "
                                "construction; the printed values are rounding"}
        for col in ("retained", "inter", "ratio"):
            if prow[col] is not None:
                table.add(f"U*={prow['u_star']} {col}", prow[col], row.get(col), **at_ref, **kw)
    inter = max(result["rows"], key=lambda r: r["inter"])
    at = f"U*={inter['u_star']:.2f}"
    run.text("inter_mode_coupling_max", inter["inter"], repeat_of=table.find(f"{at} inter"), **kw)
    run.text("inter_mode_coupling_max_u_star", inter["u_star"], **kw)
    run.text("coupling_ratio_median", result["median_ratio"], **kw)
    off = [r for r in result["rows"] if r["u_star"] != u_ref]
    run.text("order_study_velocities", len(off), uncounted=INPUT,
             reason="the number of speeds of tab:coupling other than U*_ref", **kw)
    lowers = [r for r in off if r["retained_by_order"]["3"] < r["retained_by_order"]["2"]]
    run.text("k3_lowers_retained_error_count", len(lowers), **kw)
    run.text("k3_raises_retained_error_count", len(off) - len(lowers), uncounted=DEFINITION,
             reason="the speeds (an input) less those where K = 3 lowers the error", **kw)
    last = max(result["rows"], key=lambda r: r["u_star"])
    run.text("retained_block_error_k3_u850", last["retained_by_order"]["3"],
             repeat_of=table.find(f"U*={last['u_star']:.2f} retained"), **kw)
    run.text("retained_block_error_k2_u850", last["retained_by_order"]["2"], **kw)
