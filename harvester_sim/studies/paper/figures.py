"""The data of the paper's Figures A-E, from the studies the table parts ran.

Each part is ``part(run, ctx, progress)`` and runs after the table parts: it reads their
results from ``ctx``, computes what only the figure needs (a finer grid, time
histories) and stores the figure's data in ``run.figures`` for :mod:`harvester_sim.plots`,
which draws exactly that.
"""
from __future__ import annotations

import numpy as np

from ...linear import critical_eigenvalue, follow_branch
from ...march import find_lco, initial_state, integrate
from ...model import Harvester, nfom
from ...model.system import ALPHA, DELTA, V
from ...paper_values import load
from ...reduction import nrom
from .. import romfom as study
from ..flutter_table import flutter_speed
from .cycle_cells import TREATMENT_NAMES, errors
from .run import PaperRun

FIG_A_RS = np.logspace(-2.0, 2.0, 33)
FIG_E_SPEEDS = np.round(np.arange(6.0, 8.5001, 0.05), 10)
GROWTH_STEPS = 20000          # one block from rest, 1000 tau
RECORD_EVERY = 10
SETTLED_CYCLES = 4


def fig_a(run: PaperRun, ctx: dict, progress=None) -> None:
    """Fig. A: U*_F(r) for every (mounting, chi) row of tab:flutter; the quick set draws
    the table's own cells, the full run a finer grid in r."""
    result = ctx["flutter"]
    keys = sorted({(r["mounting"], r["chi"]) for r in result["rows"]},
                  key=lambda k: (k[0] != "plunge", k[1]))
    curves = []
    for n, (mounting, chi) in enumerate(keys):
        if run.quick:
            cells = [r for r in result["rows"] if (r["mounting"], r["chi"]) == (mounting, chi)]
            rs = np.array([r["r"] for r in cells])
            u_f = np.array([r["u_star_flutter"] for r in cells])
        else:
            rs = FIG_A_RS
            u_f = np.array([flutter_speed(Harvester(mounting, chi, r)) for r in rs])
        curves.append({"mounting": mounting, "chi": chi, "r": rs, "u_star_flutter": u_f})
        if progress:
            progress(n + 1, len(keys))
    run.figures["A"] = {"baseline": result["baseline"], "curves": curves,
                        "table": [(r["mounting"], r["chi"], r["r"], r["u_star_flutter"])
                                  for r in result["rows"]]}


def fig_b(run: PaperRun, ctx: dict, progress=None) -> None:
    """Fig. B: the two power maps of the power-map part."""
    from ..power_map import figure_map

    maps = ctx["maps"]
    run.figures["B"] = {"u_star": maps["pitch"]["u_star"],
                        "maps": [figure_map(r) for r in maps.values()]}


def fig_c_e(run: PaperRun, ctx: dict, progress=None) -> None:
    """Fig. C (the tab:romfom sweep with the Hopf points of tab:linear) and Fig. E (the
    flutter branch on a finer grid than tab:linear, beside the limit-cycle amplitudes)."""
    result = ctx["romfom"]
    by = {(r["u_star"], r["treatment"]): r for r in result["rows"]}
    us = sorted({r["u_star"] for r in result["rows"]})
    nan = float("nan")

    def arr(values):
        return np.array([nan if v is None else v for v in values], dtype=float)

    data = {"u_star": np.array(us),
            "nfom": {"alpha": arr(by[(u, "reproject")]["alpha_nfom_deg"]
                                  if by[(u, "reproject")]["nfom_status"] != "decayed" else nan
                                  for u in us)},
            "nrom": {}, "errors": {}, "hopf": dict(ctx["linear"]["hopf"])}
    for t in TREATMENT_NAMES:
        data["nrom"][t] = {"alpha": arr(by[(u, t)]["alpha_deg"] if by[(u, t)]["status"] != "decayed"
                                        else nan for u in us)}
        data["errors"][t] = {q: arr(errors(by[(u, t)], q) for u in us) for q in ("alpha", "v")}
    run.figures["C"] = data

    paper = load()["tab:linear"]
    speeds = np.array([float(r["u_star"]) for r in paper["rows"]]) if run.quick else FIG_E_SPEEDS
    u_ref = float(paper["u_ref"])
    jacs = study.branch_jacobians(study.CASE, u_ref)
    start = critical_eigenvalue(jacs["fom"](u_ref))
    branch = {"u_star": speeds, **{k: follow_branch(j, u_ref, start, speeds) for k, j in jacs.items()}}
    run.figures["E"] = {"branch": branch,
                        "lco": {"u_star": data["u_star"], "nfom": data["nfom"]["alpha"],
                                **{t: data["nrom"][t]["alpha"] for t in TREATMENT_NAMES}}}


def _series(t, x):
    return {"t": t, "alpha_deg": np.degrees(x[:, ALPHA]), "delta_deg": np.degrees(x[:, DELTA]),
            "v": x[:, V]}


def fig_d(run: PaperRun, ctx: dict, progress=None) -> None:
    """Fig. D: NFOM and the four-state NROM at U*_ref, growth from rest (the first block)
    and the settled cycle (the last SETTLED_CYCLES NFOM periods of each model's last block)."""
    u_ref = study.U_REF
    fom = ctx["nfom_cycles"][u_ref]
    systems = {"nfom": nfom(u_ref, harvester=study.CASE),
               "nrom": nrom(u_ref, study.CASE, u_ref=u_ref, treatment="reproject")}
    settled_res = {"nfom": fom, "nrom": find_lco(systems["nrom"], keep_history=True)}
    growth, settled = {}, {}
    for name, system in systems.items():
        _, z = integrate(system, initial_state(system), GROWTH_STEPS, record_every=RECORD_EVERY)
        tt = 0.05 * RECORD_EVERY * np.arange(1, z.shape[0] + 1)
        growth[name] = _series(tt, system.reconstruct(z))
    for name, res in settled_res.items():
        th, xh = res.history["t"], res.history["x"]
        keep = th >= th[-1] - SETTLED_CYCLES * fom.period
        settled[name] = _series(th[keep], xh[keep])
    run.figures["D"] = {"u_star": u_ref, "growth": growth, "settled": settled,
                        "settled_status": {k: r.status for k, r in settled_res.items()}}
