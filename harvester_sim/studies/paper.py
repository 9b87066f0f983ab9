"""The paper, reproduced: every table cell computed beside its printed value (issue 7).

:func:`reproduce` runs the studies of the project (the linear analyses, the batched
march, the power map, the NROM comparison) and returns a :class:`PaperRun`: one
:class:`~.cells.Table` per paper table (and one for the Section 3-5 text numbers), each
cell holding the paper's printed string (from ``paper_values``) and the computed value,
plus the data of the five figures. Nothing here re-implements a study; a study that is
not available is reported as "not computed: <which>" and its cells stay empty, so they
count against the agreement instead of being faked.

Cells are of two kinds. "formulation" cells test the model and its procedures and
enter the agreement count. tab:coupling depends on an eigenvector normalisation the
paper does not state (MODEL.md section 5.7); its cells are "normalisation-dependent"
and are counted separately.

The quick set (``quick=True``, for CI, well under a minute) is a subset of the same
cells, with the same batched march: every table except that tab:romfom is swept at
three speeds (so the sweep's extremes and costs of Sections 5.4-5.5 are left out), the
power map covers only the cells around both optima (so the cell counts are left out),
Fig. A draws the table's cells instead of a finer grid, and the cells of
:data:`KNOWN_DISCREPANCIES` are left out (the full run reports them with their reason).
"""
from __future__ import annotations

import importlib
import importlib.util
import time
from dataclasses import dataclass, field
from functools import partial
from typing import Callable

import numpy as np

from ..linear import critical_eigenvalue, follow_branch, labelled_spectrum
from ..model import BASELINE, Harvester, jacobian
from ..paper_values import load
from .cells import NORMALISATION, Cell, Table

#: the harvester case of the paper's accuracy section (tab:modes, tab:linear, tab:romfom)
ACCURACY_CASE = Harvester("plunge", 0.2, 1.0)

Progress = Callable[[int, int], None]

#: cells where this formulation and the paper differ for a reason found and stated here
#: (table, cell name without the section): reported in the full run, left out of the
#: quick set
KNOWN_DISCREPANCIES = {
    ("text", "pitch_flutter_max_r"):
        "the maximum of U*_F(r) is flat; the paper's 14.7 matches the best node of a grid of "
        "six r per decade (10^(7/6) = 14.68, U*_F = 8.005758), not the continuous maximiser",
    ("tab:basis", "full: q"):
        "the harvester system has 15 states, so the full spectrum gives q = 15; the paper's "
        "14 matches the state count without the transducer (its errors, 0.00, agree)",
    **{("text", f"cost_simulated_time_ratio_{t}"):
       "depends on the march driver, not the model: here NFOM and NROM stop alike once their "
       "own operator is stable and the amplitude falls (MODEL.md 4); the paper's NFOM 'stops "
       "on the spectrum' while its NROM 'waits for the transient'. Stopping the NFOM after one "
       "block at U* = 6.2 and 6.3 and marching the NROM there to the 1e-9 floor (4 and 24 "
       "blocks under Eq. (areproj); 6 blocks at 6.2 under Eq. (aexp)), all else as computed, "
       "gives 52/26 = 2.0 for Eq. (areproj) and 39/26 = 1.5 for Eq. (aexp), the paper's values"
       for t in ("expand", "reproject")},
    **{("power map", key):
       "depends on the chi grid of the map, which the paper does not state (its r grid and the "
       "optima agree): at U* = 7 the linearly stable pitch cells per chi are 0 for chi <= 0.15, "
       "5 at 0.2, 6 at 0.25, 7 for 0.3-0.5 and 8 from 0.6 on"
       for key in ("power_map_pitch_cells_converged", "power_map_pitch_cells_linearly_stable",
                   "power_map_pitch_cells_masked")},
}

#: numbers of the paper's prose that are not results of the formulation
NOT_COMPARED = {
    "power_map_u_star": "an input (the U* of the power map)",
    "linear_range_u_star_min": "an input (the range of tab:linear)",
    "linear_range_u_star_max": "an input (the range of tab:linear)",
    "order_study_u_star": "an input of the order study",
    "order_study_velocities": "an input of the order study (the speeds of tab:coupling)",
    "cost_march_length_tau": "an input (the march length of the cost comparison)",
    "sine_crest_factor": "an analytic constant (sqrt 2)",
    "rom_uref_phase_drift_cycles": "depends on the time window of the paper's Fig. D, which "
                                   "the paper does not give",
    **{k: "wall-clock cost on the paper's machine and code; speed is measured by bench/, not "
          "reproducible to printed digits"
       for k in ("cost_apparent_speedup", "cost_speedup_min", "cost_speedup_max",
                 "cost_residual_flops", "cost_residual_arithmetic_share_pct")},
}


@dataclass
class PaperRun:
    """Everything :func:`reproduce` computed: tables (label -> Table), figure data
    (name -> dict, the input of :mod:`harvester_sim.plots`), what was not computed."""

    quick: bool
    tables: dict[str, Table] = field(default_factory=dict)
    figures: dict[str, dict] = field(default_factory=dict)
    not_computed: list[str] = field(default_factory=list)
    left_out: list[Cell] = field(default_factory=list)
    part_s: dict[str, float] = field(default_factory=dict)
    wall_s: float = 0.0

    def table(self, label: str, title: str) -> Table:
        if label not in self.tables:
            self.tables[label] = Table(label, title)
        return self.tables[label]

    def text(self, key: str, computed: float | None, *, table: str = "text", **kw) -> Cell:
        """A number of the paper's prose (``paper_values`` "text" entry ``key``), in the
        "text" table unless ``table`` names another (created beforehand)."""
        entry = load()["text"][key]
        t = self.tables[table] if table in self.tables else \
            self.table("text", "Numbers of the text (Sections 3-5)")
        note = kw.pop("note", "") or entry.get("note", "")
        return t.add(f"{key} ({entry['where']})", entry["value"], computed, note=note, **kw)

    def finish(self) -> None:
        """Apply :data:`KNOWN_DISCREPANCIES`: their reason joins the note in the full run;
        the quick set (which CI requires to agree completely) leaves them out."""
        for table in self.tables.values():
            kept = []
            for c in table.cells:
                reason = KNOWN_DISCREPANCIES.get((c.table, c.cell.split(" (sec")[0]))
                if reason is None or c.agrees:
                    kept.append(c)
                elif self.quick:
                    self.left_out.append(c)
                else:
                    c.note = f"{c.note}; {reason}" if c.note else reason
                    kept.append(c)
            table.cells = kept

    def not_compared(self) -> dict[str, str]:
        """Numbers of the paper's prose that this run does not compare, with the reason."""
        done = {c.cell.split(" (sec")[0] for c in self.cells if c.table in ("text", "power map")}
        done |= {c.cell.split(" (sec")[0] for c in self.left_out}
        return {k: NOT_COMPARED.get(k, "not in the quick set" if self.quick else "not computed")
                for k in load()["text"] if k not in done}

    def missing(self, table: Table, what: str) -> None:
        msg = f"not computed: {what}"
        if msg not in table.missing:
            table.missing.append(msg)
        if what not in self.not_computed:
            self.not_computed.append(what)

    @property
    def cells(self) -> list[Cell]:
        return [c for t in self.tables.values() for c in t.cells]

    def formulation_cells(self) -> list[Cell]:
        return [c for c in self.cells if c.kind != NORMALISATION]

    def normalisation_cells(self) -> list[Cell]:
        return [c for c in self.cells if c.kind == NORMALISATION]

    def summary(self) -> dict:
        """The ``--json`` payload of ``harvester-sim paper``."""
        form, norm = self.formulation_cells(), self.normalisation_cells()
        return {
            "cells_total": len(form),
            "cells_agree": sum(c.agrees for c in form),
            "mismatches": [{"table": c.table, "cell": c.cell, "paper": c.paper,
                            "computed": c.computed, "note": c.note}
                           for c in form if not c.agrees],
            "wall_s": self.wall_s,
            "quick": self.quick,
            "normalisation_dependent": {
                "cells_total": len(norm), "cells_agree": sum(c.agrees for c in norm),
                "mismatches": [{"table": c.table, "cell": c.cell, "paper": c.paper,
                                "computed": c.computed} for c in norm if not c.agrees]},
            "not_computed": list(self.not_computed),
        }


def _module(name: str):
    """The module ``name`` of another part of the project, or None while it does not exist."""
    try:
        if importlib.util.find_spec(name) is None:
            return None
    except ModuleNotFoundError:
        return None
    return importlib.import_module(name)


def _study(run: PaperRun, table: Table, name: str, what: str):
    """:func:`_module` ``name``; when it is None, ``what`` is recorded as not computed in
    ``table``."""
    module = _module(name)
    if module is None:
        run.missing(table, what)
    return module


# ---------------------------------------------------------------- tab:modes

def modes_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """tab:modes: the labelled spectrum at U* = 7, matched row by row by mechanism."""
    paper = load()["tab:modes"]
    case = Harvester(paper["mounting"], float(paper["chi"]), float(paper["r"]))
    u_star = float(paper["u_star"])
    modes = labelled_spectrum(jacobian(u_star, harvester=case))
    table = run.table("tab:modes", f"Eigenvalues of A(U*) at U* = {u_star:g}, {case.mounting} "
                      f"mounting, chi = {case.chi:g}, r = {case.r:g}")
    free = [m for m in modes if m.eigenvalue.imag >= 0.0]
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
        table.add(f"{name}: Re", row["re"], None if lam is None else lam.real, note=note)
        if row["im"] is not None:
            table.add(f"{name}: Im", row["im"], None if lam is None else lam.imag, note=note)
    # Section 3 prose on the same spectrum
    by_type = {m.type: m.eigenvalue for m in modes if m.eigenvalue.imag >= 0}
    run.text("flap_mode_reduced_frequency", by_type["flap"].imag)
    run.text("transducer_pole_uncoupled", -1.0 / (u_star * case.r))
    run.text("transducer_pole_coupled", by_type["transducer"].real)
    crit, flap = by_type["critical"], by_type["flap"]
    run.text("flap_mode_eigenvalue_re", flap.real)
    run.text("flap_mode_eigenvalue_im", flap.imag)
    run.text("flap_to_flutter_frequency_ratio", flap.imag / crit.imag)
    run.text("critical_pair_s_re", crit.real)
    run.text("critical_pair_s_im", crit.imag)
    run.text("retained_eigenvalue_re_uref", crit.real)
    run.text("retained_eigenvalue_im_uref", crit.imag)
    kussner = min((m.eigenvalue.real for m in modes if m.type == "kussner"),
                  key=lambda x: abs(x - by_type["transducer"].real))
    run.text("transducer_kussner_pole_gap", abs(kussner - by_type["transducer"].real))


def chi0_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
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
                  "the paper prints a bound")


# ---------------------------------------------------------------- tab:flutter, Fig. A

def flutter_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """tab:flutter (studies.flutter_table), the Section 5.2 numbers and Fig. A data."""
    from scipy.optimize import minimize_scalar

    from .flutter_table import flutter_speed, flutter_table

    result = flutter_table()
    table = run.table("tab:flutter", "Linear flutter boundary U*_F against load resistance r")
    for row in result["rows"]:
        table.add(f"{row['mounting']} chi={row['chi']:.2f} r={row['r']:g}", row["paper"],
                  row["u_star_flutter"])
    base = result["baseline"]
    run.text("baseline_flutter", base)
    plunge = [r for r in result["rows"] if r["mounting"] == "plunge"]
    low = min(plunge, key=lambda r: r["u_star_flutter"])
    run.text("plunge_flutter_min", low["u_star_flutter"])
    run.text("plunge_flutter_min_shift_pct", 100.0 * (low["u_star_flutter"] / base - 1.0))
    run.text("plunge_flutter_min_chi", low["chi"])
    # the pitch optimum: the paper quotes U*_F at r = 14.7; the continuous maximum is
    # found separately (the curve is flat there, MODEL.md 5.3)
    chi = float(load()["text"]["pitch_flutter_max_chi"]["value"])
    r_quoted = float(load()["text"]["pitch_flutter_max_r"]["value"])
    at_quoted = flutter_speed(Harvester("pitch", chi, r_quoted))
    run.text("pitch_flutter_max", at_quoted, note=f"U*_F at the quoted r = {r_quoted:g}")
    run.text("pitch_flutter_max_shift_pct", 100.0 * (at_quoted / base - 1.0))
    run.text("pitch_flutter_max_chi", chi)
    best = minimize_scalar(lambda lr: -flutter_speed(Harvester("pitch", chi, 10.0 ** lr)),
                           bounds=(0.5, 2.0), method="bounded", options={"xatol": 1e-4})
    run.text("pitch_flutter_max_r", 10.0 ** best.x,
             note=f"continuous maximiser; there U*_F = {-best.fun:.6f} (U*_F = {at_quoted:.6f} "
                  f"at r = {r_quoted:g})")
    r100 = next(r for r in result["rows"] if r["mounting"] == "pitch" and r["chi"] == chi
                and r["r"] == 100.0)
    run.text("pitch_flutter_shift_r100_pct", 100.0 * (r100["u_star_flutter"] / base - 1.0))
    run.text("pitch_flutter_shift_r100_r", r100["r"])
    run.text("hopf_fom", flutter_speed(ACCURACY_CASE),
             note="linear flutter boundary of the accuracy case (plunge, chi = 0.2, r = 1)")

    # Fig. A: U*_F(r) for every (mounting, chi) row of the table; the quick set draws
    # the table's own cells, the full run a finer grid in r
    keys = sorted({(r["mounting"], r["chi"]) for r in result["rows"]},
                  key=lambda k: (k[0] != "plunge", k[1]))
    curves = []
    for n, (mounting, chi_) in enumerate(keys):
        if run.quick:
            cells = [r for r in result["rows"] if (r["mounting"], r["chi"]) == (mounting, chi_)]
            rs = np.array([r["r"] for r in cells])
            u_f = np.array([r["u_star_flutter"] for r in cells])
        else:
            rs = np.logspace(-2.0, 2.0, 33)
            u_f = np.array([flutter_speed(Harvester(mounting, chi_, r)) for r in rs])
        curves.append({"mounting": mounting, "chi": chi_, "r": rs, "u_star_flutter": u_f})
        if progress:
            progress(n + 1, len(keys))
    run.figures["A"] = {"baseline": base, "curves": curves,
                        "table": [(r["mounting"], r["chi"], r["r"], r["u_star_flutter"])
                                  for r in result["rows"]]}


# ---------------------------------------------------------------- the NROM studies

ROMFOM = "harvester_sim.studies.romfom"
ROMFOM_WHAT = "the NROM studies (harvester_sim.studies.romfom, issue 4)"
QUICK_ROMFOM_SPEEDS = (6.4, 7.0, 7.5)


def _get(mapping, *path):
    """mapping[path...] or None when any level is missing or None."""
    for key in path:
        if mapping is None:
            return None
        mapping = mapping.get(key) if isinstance(mapping, dict) else None
    return mapping


def linear_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """tab:linear (all three columns, the reduced Hopf points, the order study) and
    the Fig. E branch data."""
    paper = load()["tab:linear"]
    table = run.table("tab:linear", "Growth rate of the flutter branch, FOM and the two ROMs "
                      f"(basis at U*_ref = {paper['u_ref']})")
    romfom = _study(run, table, ROMFOM, ROMFOM_WHAT)
    result = romfom.linear_table() if romfom else {"rows": [], "hopf": {}, "max_abs_deviation": {}}
    ctx["linear"] = result
    rows = {r["u_star"]: r for r in result["rows"]}
    for prow in paper["rows"]:
        row = rows.get(float(prow["u_star"]), {})
        for col, name in (("fom", "FOM"), ("expand", "ROM Eq. (aexp)"),
                          ("reproject", "ROM Eq. (areproj)")):
            table.add(f"U*={prow['u_star']} {name}", prow[col], row.get(col))
    for col, name in (("expand", "Eq. (aexp)"), ("reproject", "Eq. (areproj)")):
        table.add(f"max abs deviation from FOM, {name}", paper["max_abs_deviation"][col],
                  _get(result, "max_abs_deviation", col))
        run.text(f"linear_max_deviation_{col}", _get(result, "max_abs_deviation", col))
    hopf = result.get("hopf", {})
    hopf_fom = hopf.get("fom")
    for col in ("expand", "reproject"):
        u = hopf.get(col)
        run.text(f"hopf_{col}", u, note="lowest zero crossing of max Re eig A_r")
        run.text(f"hopf_{col}_error_pct",
                 None if u is None or hopf_fom is None else 100.0 * (u / hopf_fom - 1.0))
    study = result.get("order_study", {})
    fom, k2, k3 = study.get("fom"), _get(study, "expand", "2"), _get(study, "expand", "3")
    run.text("growth_fom_u850", fom)
    run.text("growth_expand_k2_u850", k2)
    run.text("growth_expand_k3_u850", k3)
    have = None not in (fom, k2, k3)
    run.text("growth_expand_k3_overshoot_u850", k3 - fom if have else None)
    run.text("growth_expand_k2_undershoot_u850", fom - k2 if have else None)
    run.text("growth_expand_k3_error_reduction_pct",
             100.0 * (1.0 - abs(k3 - fom) / abs(k2 - fom)) if have else None)

    # Fig. E, left and centre: the complex branch on a finer grid than the table
    us = np.array([float(r["u_star"]) for r in paper["rows"]]) if run.quick \
        else np.round(np.arange(6.0, 8.5001, 0.05), 10)
    u_ref = float(paper["u_ref"])
    jacs = (romfom.branch_jacobians(ACCURACY_CASE, u_ref) if romfom
            else {"fom": partial(jacobian, harvester=ACCURACY_CASE)})
    start = critical_eigenvalue(jacs["fom"](u_ref))
    ctx["branch"] = {"u_star": us, **{k: follow_branch(j, u_ref, start, us) for k, j in jacs.items()}}


def _errors(row, q):
    return _get(row, "errors", q)


def romfom_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """tab:romfom (both treatments), its Section 5.4-5.5 numbers and the Fig. C data."""
    paper = load()["tab:romfom"]
    table = run.table("tab:romfom", "NROM against NFOM over U*: NFOM pitch amplitude and "
                      "relative errors [%] under Eq. (aexp) and Eq. (areproj)")
    romfom = _study(run, table, ROMFOM, ROMFOM_WHAT)
    speeds = QUICK_ROMFOM_SPEEDS if run.quick else None
    if romfom is None:
        result = {"rows": []}
    else:
        speeds = speeds or romfom.ROMFOM_SPEEDS
        result = romfom.romfom_table(speeds, progress=progress)
    rows = {(r["u_star"], r["treatment"]): r for r in result["rows"]}
    quantities = ("alpha", "xi", "delta", "v", "mean_power")
    for prow in paper["rows"]:
        u = float(prow["u_star"])
        if speeds is not None and u not in speeds:
            continue
        if "alpha_nfom_deg" not in prow:
            got = {t: rows.get((u, t), {}) for t in ("expand", "reproject")}
            table.notes.append(
                f"U* = {prow['u_star']}: paper \"{prow['note']}\"; computed: NFOM "
                f"{got['expand'].get('nfom_status')}, Eq. (aexp) {got['expand'].get('status')}, "
                f"Eq. (areproj) {got['reproject'].get('status')}.")
            continue
        any_row = rows.get((u, "reproject"), {})
        table.add(f"U*={prow['u_star']} alpha_NFOM [deg]", prow["alpha_nfom_deg"],
                  any_row.get("alpha_nfom_deg"))
        for t, name in (("expand", "Eq. (aexp)"), ("reproject", "Eq. (areproj)")):
            row = rows.get((u, t), {})
            for q in quantities:
                table.add(f"U*={prow['u_star']} {name} {q} [%]", prow[t][q], _errors(row, q),
                          note="" if row.get("status") in (None, "converged")
                          else f"NROM status {row.get('status')}")
    ctx["romfom"] = result
    if romfom is None:
        return
    _romfom_text(run, result, speeds)
    _fig_c(run, ctx, result)


def _romfom_text(run: PaperRun, result: dict, speeds) -> None:
    """The numbers Section 5.4-5.5 quotes from the tab:romfom sweep."""
    by = {(r["u_star"], r["treatment"]): r for r in result["rows"]}
    full = not run.quick
    at_ref = by.get((7.0, "reproject"))
    if at_ref:
        run.text("rom_uref_pitch_error_pct", _errors(at_ref, "alpha"))
        run.text("rom_uref_plunge_error_pct", _errors(at_ref, "xi"))
        run.text("rom_uref_voltage_shortfall_pct", -_errors(at_ref, "v"))
        run.text("rom_uref_period_shortfall_pct", -_errors(at_ref, "period"))
        run.text("rom_uref_flap_shortfall_pct", -_errors(at_ref, "delta"))
        run.text("nfom_pitch_amplitude_uref_deg", at_ref["alpha_nfom_deg"])
    for u, key in ((6.4, "reproject_flap_error_u640_pct"), (8.0, "reproject_flap_error_u800_pct")):
        if (u, "reproject") in by:
            run.text(key, _errors(by[(u, "reproject")], "delta"))
    if not full:
        return

    def cyc(t):
        return [r for r in result["rows"] if r["treatment"] == t and _errors(r, "alpha") is not None]

    ex, rp = cyc("expand"), cyc("reproject")
    hi = max(ex, key=lambda r: _errors(r, "alpha"))
    lo = min(ex, key=lambda r: _errors(r, "alpha"))
    run.text("expand_pitch_error_max_pct", _errors(hi, "alpha"))
    run.text("expand_pitch_error_max_u_star", hi["u_star"])
    run.text("expand_pitch_error_min_pct", _errors(lo, "alpha"))
    run.text("expand_pitch_error_min_u_star", lo["u_star"])
    spurious = [r["u_star"] for r in result["rows"] if r["treatment"] == "expand"
                and r["status"] == "converged" and r["nfom_status"] == "decayed"]
    run.text("expand_spurious_lco_u_star", min(spurious) if spurious else None,
             note="Eq. (aexp) converges where the NFOM decays")
    run.text("cost_expand_spurious_lco_u_star", min(spurious) if spurious else None)
    errs = [_errors(r, "alpha") for r in rp]
    run.text("reproject_pitch_error_min_pct", min(errs))
    run.text("reproject_pitch_error_max_pct", max(errs))
    run.text("reproject_pitch_error_range_u_star_min", min(r["u_star"] for r in rp))
    run.text("reproject_pitch_error_range_u_star_max", max(r["u_star"] for r in rp))
    short = [-_errors(r, "period") for r in rp]
    run.text("reproject_period_shortfall_min_pct", min(short))
    run.text("reproject_period_shortfall_max_pct", max(short))
    simple = [r for r in ex if r["status"] == "converged" and r["nfom_status"] == "converged"]
    short = [-_errors(r, "period") for r in simple]
    run.text("expand_period_shortfall_min_pct", min(short), note="simple limit cycles only")
    run.text("expand_period_shortfall_max_pct", max(short), note="simple limit cycles only")
    two = [r for r in ex if r["status"] == "period-two"]
    run.text("expand_period_two_u_star", two[0]["u_star"] if two else None)
    at8 = by.get((8.0, "expand"))
    run.text("expand_period_u800", at8 and at8["period"])
    # Section 5.5: simulated time = blocks marched, summed over the sweep
    nfom_blocks = sum(r["nfom_blocks"] for r in result["rows"] if r["treatment"] == "expand")
    for t in ("expand", "reproject"):
        rom_blocks = sum(r["blocks"] for r in result["rows"] if r["treatment"] == t)
        run.text(f"cost_simulated_time_ratio_{t}", rom_blocks / nfom_blocks,
                 note="blocks marched by the NROM / by the NFOM over the tab:romfom sweep")
    slow = sorted(r["u_star"] for r in ex if r["blocks"] > r["nfom_blocks"]
                  and r["nfom_status"] == "converged")
    for i in (1, 2):
        run.text(f"cost_expand_slow_convergence_u_star_{i}", slow[i - 1] if len(slow) >= i else None,
                 note="Eq. (aexp) marches more blocks than the NFOM (both with cycles)")
    same = sorted(u for u in speeds if all(by.get((u, t)) for t in ("expand", "reproject"))
                  and by[(u, "expand")]["nfom_status"] == "converged"
                  and by[(u, "expand")]["blocks"] == by[(u, "reproject")]["blocks"]
                  == by[(u, "expand")]["nfom_blocks"])
    run.text("cost_same_time_u_star_min", same[0] if same else None)
    run.text("cost_same_time_u_star_max", same[-1] if same else None)


def _fig_c(run: PaperRun, ctx: dict, result: dict) -> None:
    by = {(r["u_star"], r["treatment"]): r for r in result["rows"]}
    us = sorted({r["u_star"] for r in result["rows"]})

    def arr(values):
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    nan = float("nan")
    data = {"u_star": np.array(us),
            "nfom": {"alpha": arr(by[(u, "reproject")]["alpha_nfom_deg"]
                                  if by[(u, "reproject")]["nfom_status"] != "decayed" else nan
                                  for u in us)},
            "nrom": {}, "errors": {}, "hopf": dict(_get(ctx, "linear", "hopf") or {})}
    for t in ("expand", "reproject"):
        data["nrom"][t] = {"alpha": arr(by[(u, t)]["alpha_deg"] if by[(u, t)]["status"] != "decayed"
                                        else nan for u in us)}
        data["errors"][t] = {q: arr(_errors(by[(u, t)], q) for u in us) for q in ("alpha", "v")}
    run.figures["C"] = data
    if "branch" in ctx:
        run.figures["E"] = {"branch": ctx["branch"],
                            "lco": {"u_star": data["u_star"], "nfom": data["nfom"]["alpha"],
                                    **{t: data["nrom"][t]["alpha"] for t in ("expand", "reproject")}}}


def basis_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """tab:basis: every retained basis at U*_ref, and the Section 5.4 numbers on it."""
    paper = load()["tab:basis"]
    table = run.table("tab:basis", f"Relative error [%] of the NROM at U*_ref = {paper['u_ref']} "
                      "for each retained basis (q real reduced coordinates)")
    romfom = _study(run, table, ROMFOM, ROMFOM_WHAT)
    result = romfom.basis_table(progress=progress) if romfom else {"rows": []}
    rows = {r["basis"]: r for r in result["rows"]}
    for prow in paper["rows"]:
        row = rows.get(prow["basis"], {})
        table.add(f"{prow['basis']}: q", str(prow["q"]), row.get("q"))
        for q in ("alpha", "xi", "delta", "v"):
            table.add(f"{prow['basis']}: {q} [%]", prow["errors"][q], _errors(row, q))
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
    if romfom is None:
        return
    for basis, keys in pick.items():
        for q, key in keys.items():
            run.text(key, _errors(rows.get(basis), q))


def coupling_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """tab:coupling and its Section 5.7 numbers: normalisation-dependent (MODEL.md 5.7)."""
    paper = load()["tab:coupling"]
    table = run.table("tab:coupling", "Largest |entry| of A_r(aexp, K = 3) - A_r(areproj) in the "
                      "retained-mode and inter-mode blocks (normalisation-dependent)")
    romfom = _study(run, table, ROMFOM, ROMFOM_WHAT)
    if romfom is None:
        result = {"rows": []}
    else:
        result = romfom.coupling_table()
        table.notes.append("These entries depend on the scaling of the eigenvectors, which the "
                           "paper does not state (MODEL.md 5.7); this run uses "
                           f"{result['normalisation']}. They are counted separately from the "
                           "formulation cells. In every normalisation both blocks vanish at "
                           "U*_ref and Eq. (aexp) has no inter-mode entry: largest computed "
                           "inter-mode entry of Eq. (aexp) over all speeds and orders "
                           f"{max((r['expand_inter'] for r in result['rows']), default=0.0):.1e}.")
    rows = {r["u_star"]: r for r in result["rows"]}
    kw = {"kind": NORMALISATION}
    for prow in paper["rows"]:
        row = rows.get(float(prow["u_star"]), {})
        at_ref = float(prow["u_star"]) == float(load()["tab:linear"]["u_ref"])
        for col in ("retained", "inter", "ratio"):
            if prow[col] is not None:
                # at U*_ref the paper prints rounding-level numbers: read as bounds
                table.add(f"U*={prow['u_star']} {col}", prow[col], row.get(col), bound=at_ref, **kw)
    if romfom is None:
        return
    inter = max(result["rows"], key=lambda r: r["inter"])
    run.text("inter_mode_coupling_max", inter["inter"], **kw)
    run.text("inter_mode_coupling_max_u_star", inter["u_star"], **kw)
    run.text("coupling_ratio_median", result["median_ratio"], **kw)
    u_ref = float(load()["tab:linear"]["u_ref"])
    off = [r for r in result["rows"] if r["u_star"] != u_ref]
    lowers = [r for r in off if r["retained_by_order"]["3"] < r["retained_by_order"]["2"]]
    run.text("k3_lowers_retained_error_count", len(lowers), **kw)
    run.text("k3_raises_retained_error_count", len(off) - len(lowers), **kw)
    last = max(result["rows"], key=lambda r: r["u_star"])
    run.text("retained_block_error_k3_u850", last["retained_by_order"]["3"], **kw)
    run.text("retained_block_error_k2_u850", last["retained_by_order"]["2"], **kw)


def projection_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """Section 5.4: the voltage deficit, projection of the NFOM cycle, circuit gains."""
    romfom = _study(run, run.table("text", "Numbers of the text (Sections 3-5)"), ROMFOM, ROMFOM_WHAT)
    keys = {"projected_nfom_pitch_error_pct": ("projected_errors", "alpha"),
            "projected_nfom_plunge_error_pct": ("projected_errors", "xi"),
            "reduced_dynamics_further_voltage_loss_pct": ("nrom_further_v_loss_pct",),
            "circuit_lambda": ("circuit_lambda",),
            "circuit_gain_critical_pair": ("circuit_gain_critical",),
            "lco_omega0": ("omega0",),
            "circuit_gain_lco": ("circuit_gain_lco",),
            "nfom_voltage_plunge_ratio": ("nfom_v_over_xi",),
            "predicted_voltage_shortfall_pct": ("predicted_v_shortfall_pct",),
            "nrom_voltage_in_subspace": ("v_nrom",),
            "projected_nfom_voltage_in_subspace": ("v_projected",),
            "electrical_modes_voltage_share": ("electrical_v",)}
    result = romfom.projection_analysis() if romfom else None
    for key, path in keys.items():
        run.text(key, _get(result, *path))
    loss = _get(result, "projected_errors", "v")
    run.text("projected_nfom_voltage_loss_pct", None if loss is None else -loss)


# ---------------------------------------------------------------- power map, Fig. B

POWER_MAP = "harvester_sim.studies.power_map"
POWER_MAP_WHAT = "the power map (harvester_sim.studies.power_map, issue 3)"
QUICK_POWER_CHIS = (1.0,)
QUICK_POWER_RS = tuple(float(10.0 ** (k / 4)) for k in range(-2, 3))


def power_map_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """The Section 5.3 power-map numbers (optima, pitch cell counts) and Fig. B."""
    table = run.table("power map", "Power-map optima and cell counts at U* = 7 (Section 5.3)")
    pm = _study(run, table, POWER_MAP, POWER_MAP_WHAT)
    maps = {}
    if pm:
        grid = {"chis": QUICK_POWER_CHIS, "rs": QUICK_POWER_RS} if run.quick else {}
        u_star = float(load()["text"]["power_map_u_star"]["value"])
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
    key = {"plunge": "power_map_plunge", "pitch": "power_map_pitch"}
    for mounting, prefix in key.items():
        opt = _get(maps, mounting, "optimum")
        run.text(f"{prefix}_max", _get(opt, "mean_power_ref"), table="power map")
        run.text(f"{prefix}_max_chi", _get(opt, "chi"), table="power map")
        run.text(f"{prefix}_max_r", _get(opt, "r"), table="power map")
    p_opt = _get(maps, "plunge", "optimum", "mean_power_ref")
    q_opt = _get(maps, "pitch", "optimum", "mean_power_ref")
    run.text("power_map_plunge_pitch_ratio", p_opt / q_opt if p_opt and q_opt else None,
             table="power map")
    if not run.quick:
        cells = _get(maps, "pitch", "cells") or []
        counts = {"power_map_pitch_cells": len(cells) if cells else None,
                  "power_map_pitch_cells_converged": sum(c["status"] == "converged" for c in cells),
                  "power_map_pitch_cells_linearly_stable": sum(c["growth_rate"] < 0 for c in cells),
                  "power_map_pitch_cells_unconverged": sum(c["status"] == "unconverged" for c in cells),
                  "power_map_pitch_cells_masked": sum(c["status"] != "converged" for c in cells)}
        for k, v in counts.items():
            run.text(k, v if cells else None, table="power map")
        odd = [c for c in cells if c["status"] == "unconverged"]
        run.text("power_map_unconverged_cell_chi", odd[0]["chi"] if odd else None, table="power map")
        run.text("power_map_unconverged_cell_r", odd[0]["r"] if odd else None, table="power map")
        run.text("power_map_unconverged_cell_growth_rate", odd[0]["growth_rate"] if odd else None,
                 table="power map")
    if maps:
        run.figures["B"] = {"u_star": maps["pitch"]["u_star"], "maps": [
            {"mounting": m, "chi": np.array(r["chis"]), "r": np.array(r["rs"]),
             "power_ref": pm.power_grid(r), "optimum": r["optimum"]} for m, r in maps.items()]}


# ---------------------------------------------------------------- time histories, Fig. D

MARCH = "harvester_sim.march.lco"
MARCH_WHAT = "the batched march (harvester_sim.march.lco.find_lcos, issue 3)"
GROWTH_STEPS = 20000          # one block from rest, 1000 tau
SETTLED_CYCLES = 4


def harmonic_ratio(t: np.ndarray, y: np.ndarray, omega: float, k: int = 3) -> float:
    """|k-th harmonic| / |fundamental| of ``y`` over whole cycles (uniform ``t``)."""
    c1 = np.mean(y * np.exp(-1j * omega * t))
    ck = np.mean(y * np.exp(-1j * k * omega * t))
    return float(abs(ck) / abs(c1))


def histories_part(run: PaperRun, ctx: dict, progress: Progress | None = None) -> None:
    """Fig. D (NFOM and the four-state NROM at U* = 7, growth and settled cycle) and the
    Section 5.4 numbers measured on the NFOM cycle (flap amplitudes, crest factor,
    third harmonics)."""
    from ..model import nfom
    from ..model.system import ALPHA, DELTA, V

    table = run.table("text", "Numbers of the text (Sections 3-5)")
    march = _study(run, table, MARCH, MARCH_WHAT)
    if march is None:
        for key in ("voltage_crest_factor", "voltage_third_harmonic_pct", "pitch_third_harmonic_pct",
                    "flap_third_harmonic_pct", "nfom_flap_amplitude_uref_deg",
                    "nfom_flap_amplitude_u640_deg", "nfom_flap_amplitude_u800_deg"):
            run.text(key, None)
        return
    from ..march import initial_state, integrate
    from ..march.measure import upward_crossings

    u_ref = float(load()["tab:romfom"]["u_ref"])
    speeds = (6.4, u_ref, 8.0)
    foms = march.find_lcos([nfom(u, harvester=ACCURACY_CASE) for u in speeds], keep_history=True)
    fom = foms[1]
    for u, res in zip(speeds, foms):
        key = {6.4: "nfom_flap_amplitude_u640_deg", u_ref: "nfom_flap_amplitude_uref_deg",
               8.0: "nfom_flap_amplitude_u800_deg"}[u]
        run.text(key, res.delta_deg)
    run.text("voltage_crest_factor", fom.crest_factor)
    t, x = fom.history["t"], fom.history["x"]
    up = upward_crossings(t, x[:, V])
    w = (t >= up[0]) & (t < up[-1])
    for key, col in (("voltage", V), ("pitch", ALPHA), ("flap", DELTA)):
        run.text(f"{key}_third_harmonic_pct", 100.0 * harmonic_ratio(t[w], x[w, col], fom.omega))

    systems = {"nfom": nfom(u_ref, harvester=ACCURACY_CASE)}
    if _module("harvester_sim.reduction"):
        from ..reduction import nrom
        systems["nrom"] = nrom(u_ref, ACCURACY_CASE, u_ref=u_ref, treatment="reproject")
    settled_res = {"nfom": fom}
    if "nrom" in systems:
        settled_res["nrom"] = march.find_lco(systems["nrom"], keep_history=True)

    def series(tt, xx):
        return {"t": tt, "alpha_deg": np.degrees(xx[:, ALPHA]), "delta_deg": np.degrees(xx[:, DELTA]),
                "v": xx[:, V]}

    growth, settled = {}, {}
    every = 10
    for name, system in systems.items():
        _, z = integrate(system, initial_state(system), GROWTH_STEPS, record_every=every)
        tt = 0.05 * every * np.arange(1, z.shape[0] + 1)
        growth[name] = series(tt, system.reconstruct(z))
    # the settled window: the last SETTLED_CYCLES NFOM periods of each model's last block
    for name, res in settled_res.items():
        th, xh = res.history["t"], res.history["x"]
        keep = th >= th[-1] - SETTLED_CYCLES * fom.period
        settled[name] = series(th[keep], xh[keep])
    run.figures["D"] = {"u_star": u_ref, "growth": growth, "settled": settled,
                        "settled_status": {k: r.status for k, r in settled_res.items()}}


# ---------------------------------------------------------------- the run

PARTS: list[tuple[str, Callable]] = [
    ("tab:modes", modes_part),
    ("verification (chi = 0)", chi0_part),
    ("tab:flutter, Fig. A", flutter_part),
    ("tab:linear, Fig. E", linear_part),
    ("tab:romfom, Fig. C", romfom_part),
    ("tab:basis", basis_part),
    ("tab:coupling", coupling_part),
    ("Section 5.4 projection", projection_part),
    ("power map, Fig. B", power_map_part),
    ("time histories, Fig. D", histories_part),
]


def reproduce(quick: bool = False, *, executor=None, progress: Progress | None = None) -> PaperRun:
    """Compute every cell of the paper's tables (the quick set with ``quick``) and the
    data of its five figures.

    ``executor`` (concurrent.futures style, e.g. a Dask client) is handed to the power
    map; ``progress(done, total)`` is called as the parts complete.
    """
    run = PaperRun(quick=bool(quick))
    ctx: dict = {"executor": executor}
    start = time.perf_counter()
    scale = 100
    total = len(PARTS) * scale
    for i, (name, part) in enumerate(PARTS):
        t0 = time.perf_counter()
        def sub(done, n, _i=i):
            if progress:
                progress(_i * scale + int(scale * done / max(n, 1)), total)
        part(run, ctx, progress=sub)
        sub(1, 1)
        run.part_s[name] = time.perf_counter() - t0
    run.finish()
    run.wall_s = time.perf_counter() - start
    return run
