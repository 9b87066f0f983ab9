"""Offline NROM-versus-NFOM comparison of run logs, in the layout of tab:romfom.

A log of a ``model: both`` run (topics ``/nfom/state`` and ``/nrom/state``), or two logs
(an NFOM run and an NROM run, each on ``/state``), are split into segments of constant
parameters (:mod:`.runs`); the NFOM and the NROM segments of equal case (U*, r, chi,
mounting) are paired. In each segment and model the settled limit cycle is found by the
package's one rule (:func:`harvester_sim.march.measure.settled_cycle`: the paper's 0.1 %
on the per-cycle pitch and voltage peaks and cycle lengths of the last cycles, each refined
by local interpolation, so that the verdict does not depend on the sample rate); the
measurement (:func:`harvester_sim.march.measure_cycle`) is taken on the settled tail, at
most the last ``WINDOW_TAU`` (the paper's block of 20000 steps of 0.05), in tau (``/state``
effort[0]). Errors are :func:`harvester_sim.march.measure.relative_errors`.
"""
from __future__ import annotations

import numpy as np

from ..march.cycles import SETTLE_CYCLES, SETTLE_TOL
from ..march.measure import ERROR_KEYS, WINDOW_TAU, relative_errors, settled_cycle
from ..model.system import ALPHA, DELTA, Case, V
from .runs import NROM_KEYS, TOPICS, parameter_timeline, runs_of, segment_case, segments_of, tau_of

__all__ = ["TOPICS", "compare", "figure_data", "measure_segment", "public", "settle"]

CASE_KEYS = ("u_star", "r", "chi", "mounting")
"""What pairs an NFOM segment with an NROM segment, in the order of a row."""
NFOM_KEYS = tuple(ERROR_KEYS.values())
SETTLED_PERIODS = 3
"""Periods of the last settled segment drawn by :func:`figure_data`."""


def settle(tau, x, *, mounting, chi, r):
    """Status ("settled" | "period-two" | "decayed" | "unsettled") and the sample slice of
    the measured window (None unless settled or period-two), by the package's one rule
    (:func:`harvester_sim.march.measure.settled_cycle`): per-cycle features refined by
    local interpolation, so the verdict does not depend on the sample rate."""
    found = settled_cycle(tau, x, chi=chi, r=r, mounting=mounting, window=WINDOW_TAU,
                          count=SETTLE_CYCLES, tol=SETTLE_TOL)
    status = {"growing": "unsettled", "decaying": "decayed"}.get(found["status"],
                                                                 found["status"])
    keep = status in ("settled", "period-two") and found["measure"] is not None
    return status, (found["window"] if keep else None), (found["measure"] if keep else None)


def measure_segment(states, segment, case: Case) -> dict:
    """Status and measurement of one model in one segment, for its ``case``."""
    t = states["t_ns"]
    end = np.iinfo(np.int64).max if segment["end_ns"] is None else segment["end_ns"]
    sel = (t >= segment["start_ns"]) & (t < end)
    x = states["x"][sel]
    tau = tau_of(states, segment)[sel]
    status, window, measure = settle(tau, x, mounting=case.mounting, chi=case.chi, r=case.r)
    if status == "settled" and measure["period_two"]:
        status = "period-two"
    return {"status": status, "samples": int(x.shape[0]), "tau": tau, "x": x, "window": window,
            "measure": measure}


def _pairing(case: Case) -> tuple:
    return tuple(getattr(case, key) for key in CASE_KEYS)


def compare(logs) -> dict:
    """Compare one ``model: both`` log or an NFOM log and an NROM log (see module doc).

    ``logs`` are :class:`~harvester_sim.logs.reader.Log` objects. Returns
    ``{"segments": [...]}`` with, per segment, the case (u_star, r, chi, mounting, plus
    treatment/basis/u_ref when known), ``status`` (settled, period-two, unsettled,
    decayed, or nfom-decayed / nrom-decayed when only one model has a limit cycle), the
    NFOM amplitudes ``nfom`` and the NROM ``errors`` in per cent (None where not both
    settled); the per-model status and raw measurements under ``nfom_status``,
    ``nrom_status`` and ``nrom``. A log that does not record the case of its runs
    (U*, mounting, chi, r) is a ValueError.
    """
    sources = []          # (model, states, [(segment, case)])
    for log in logs:
        segs = segments_of(parameter_timeline(log))
        for model, states in runs_of(log).items():
            sources.append((model, states, segs, log))
    models = [s[0] for s in sources]
    if sorted(models) != ["nfom", "nrom"]:
        raise ValueError("the comparison needs exactly one NFOM and one NROM run (a "
                         f"`model: both` log or two logs); found {models or 'none'}")
    runs = {}
    for model, states, segs, log in sources:
        runs[model] = (states, [(seg, segment_case(seg["params"], model, log.path))
                                for seg in segs])
    (fom_states, fom_segs), (rom_states, rom_segs) = runs["nfom"], runs["nrom"]
    used = set()
    segments = []
    for seg, fom_case in fom_segs:
        match = next((i for i, (_, c) in enumerate(rom_segs)
                      if i not in used and _pairing(c) == _pairing(fom_case)), None)
        if match is None:
            continue
        used.add(match)
        rom_seg, rom_case = rom_segs[match]
        fom = measure_segment(fom_states, seg, fom_case)
        rom = measure_segment(rom_states, rom_seg, rom_case)
        fm, rm = fom["measure"], rom["measure"]
        both = fm is not None and rm is not None
        statuses = (fom["status"], rom["status"])
        if both:
            status = "period-two" if "period-two" in statuses else "settled"
        elif "unsettled" in statuses:
            status = "unsettled"
        elif statuses == ("decayed", "decayed"):
            status = "decayed"
        else:                       # a limit cycle in one model only (e.g. a spurious one)
            status = "nfom-decayed" if fom["status"] == "decayed" else "nrom-decayed"
        row = {**{key: getattr(fom_case, key) for key in CASE_KEYS},
               **rom_case.as_dict(NROM_KEYS),
               "start_s": seg["start_ns"] * 1e-9,
               "end_s": None if seg["end_ns"] is None else seg["end_ns"] * 1e-9,
               "status": status, "nfom_status": fom["status"], "nrom_status": rom["status"],
               "nfom": {k: (fm or {}).get(k) for k in NFOM_KEYS},
               "nrom": {k: (rm or {}).get(k) for k in NFOM_KEYS},
               "errors": relative_errors(rm if both else None, fm if both else None),
               "_series": {"nfom": fom, "nrom": rom}}
        segments.append(row)
    if not segments:
        raise ValueError("the NFOM and NROM runs share no segment of equal parameters "
                         "(u_star, r, chi, mounting)")
    return {"segments": segments}


def public(result: dict) -> dict:
    """The result without the sample series (the ``--json`` payload)."""
    return {"segments": [{k: v for k, v in s.items() if not k.startswith("_")}
                         for s in result["segments"]]}


def _series(tau, x) -> dict:
    out = {"t": tau, "alpha_deg": np.degrees(x[:, ALPHA]), "delta_deg": np.degrees(x[:, DELTA])}
    if x.shape[1] > V:
        out["v"] = x[:, V]
    return out


def figure_data(result: dict) -> dict:
    """What :func:`harvester_sim.plots.compare.fig_compare` draws: both models during
    growth (the first WINDOW_TAU of the first segment) and on the last SETTLED_PERIODS
    periods of the last segment where both settled, and the errors of every segment."""
    segs = result["segments"]
    settled = [s for s in segs if s["_series"]["nfom"]["window"] is not None
               and s["_series"]["nrom"]["window"] is not None]
    phases = {"growth": segs[0], "settled": settled[-1] if settled else None}
    data = {"u_star": {}, "errors": {key: [np.nan if s["errors"][key] is None else s["errors"][key]
                                           for s in segs] for key in ERROR_KEYS},
            "segments": [s["u_star"] for s in segs]}
    for phase, seg in phases.items():
        data[phase] = {}
        data["u_star"][phase] = None if seg is None else seg["u_star"]
        if seg is None:
            continue
        for model in ("nfom", "nrom"):
            series = seg["_series"][model]
            tau, x = series["tau"], series["x"]
            if x.shape[0] == 0:
                continue
            if phase == "growth":
                win = tau <= tau[0] + min(WINDOW_TAU, tau[-1] - tau[0])
            else:
                win = tau >= tau[-1] - SETTLED_PERIODS * (seg["nfom"]["period"]
                                                          or seg["nrom"]["period"])
            data[phase][model] = _series(tau[win], x[win])
    return data
