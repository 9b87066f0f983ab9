"""Offline NROM-versus-NFOM comparison of run logs, in the layout of tab:romfom.

A log of a ``model: both`` run (topics ``/nfom/state`` and ``/nrom/state``), or two logs
(an NFOM run and an NROM run, each on ``/state``), are split into segments of constant
parameters: the initial configuration of the ``harvester_sim`` metadata record, then each
accepted change on ``/parameter_events`` (stamped with simulated time). In each segment
and model the settled limit cycle is found by the package's one rule
(:func:`harvester_sim.march.measure.settled_cycle`: the paper's 0.1 % on the per-cycle
pitch and voltage peaks and cycle lengths of the last cycles, each refined by local
interpolation, so that the verdict does not depend on the sample rate); the measurement
(:func:`harvester_sim.march.measure_cycle`) is taken on the settled tail, at most the last
``WINDOW_TAU`` (the paper's block of 20000 steps of 0.05), in tau (``/state`` effort[0]).
Errors are 100 (NROM / NFOM - 1).
"""
from __future__ import annotations

import math

import numpy as np

from ..march.cycles import SETTLE_CYCLES, SETTLE_TOL
from ..march.measure import WINDOW_TAU
from ..model.system import ALPHA, DELTA, V

CASE_KEYS = ("u_star", "r", "chi", "mounting")
ERROR_KEYS = {"alpha": "alpha_deg", "xi": "xi", "delta": "delta_deg", "v": "v",
              "mean_power": "mean_power", "period": "period"}
NFOM_KEYS = ("alpha_deg", "xi", "delta_deg", "v", "mean_power", "period")
# the parameters that define the marched systems: a change of any starts a segment (the
# node's pacing, sampling and logging parameters do not)
PHYSICS = ("model", "u_star", "chi", "r", "mounting", "treatment", "basis", "u_ref", "dt",
           "omega_alpha")
TOPICS = ("/state", "/nfom/state", "/nrom/state", "/parameter_events")
"""The topics the comparison reads."""
# ParameterValue.type -> field (rcl_interfaces/msg/ParameterType)
_VALUE_FIELD = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
                5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
                8: "double_array_value", 9: "string_array_value"}


# -- reading runs out of logs ---------------------------------------------------------
def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def parameter_timeline(log) -> list[tuple[int, dict]]:
    """``[(sim_time_ns, {name: value})]``: the initial config at the log's first time,
    then every accepted change on /parameter_events."""
    span = log.time_range()
    start = span[0] if span else 0
    timeline = [(start, dict(log.config))]
    if "/parameter_events" in log.topic_channels():
        for _, event in log.decode("/parameter_events"):
            changes = {}
            for p in list(event.new_parameters) + list(event.changed_parameters):
                name = _VALUE_FIELD.get(int(p.value.type))
                if name is not None:
                    value = getattr(p.value, name)
                    changes[p.name] = list(value) if isinstance(value, (list, tuple)) else value
            if changes:
                timeline.append((_stamp_ns(event.stamp), changes))
    return timeline


def segments_of(timeline) -> list[dict]:
    """Maximal intervals of constant physics: [{"start_ns", "end_ns", "params"}]."""
    out = []
    params: dict = {}
    for t, changes in sorted(timeline, key=lambda e: e[0]):
        new = {**params, **changes}
        physics_changed = any(new.get(k) != params.get(k) for k in changes if k in PHYSICS)
        if not out or physics_changed:
            if out:
                out[-1]["end_ns"] = t
            out.append({"start_ns": t, "end_ns": None, "params": new})
        else:
            out[-1]["params"] = new
        params = new
    return out


def _states(log, topic):
    """Times (ns, the header stamps), tau (effort[0]) and full states of a /state topic."""
    rows = log.decode(topic)
    if not rows:
        raise ValueError(f"{log.path}: topic {topic} has no messages")
    names = list(rows[0][1].name)
    width = 15 if "v" in names else 14
    short = sum(len(m.position) < width for _, m in rows)
    if short:
        raise ValueError(f"{log.path}: {short} of {len(rows)} messages on {topic} hold fewer "
                         f"than the {width} positions of a full state")
    t = np.array([_stamp_ns(m.header.stamp) for _, m in rows], dtype=np.int64)
    x = np.array([m.position[:width] for _, m in rows], dtype=float)
    tau = (np.array([m.effort[0] for _, m in rows], dtype=float)
           if all(len(m.effort) for _, m in rows) else None)
    return {"t_ns": t, "tau": tau, "x": x, "reduced": any(n.startswith("z") for n in names)}


def runs_of(log) -> dict:
    """{"nfom" | "nrom": states} found in one log (model both, or one model on /state)."""
    topics = log.topic_channels()
    runs = {model: _states(log, f"/{model}/state") for model in ("nfom", "nrom")
            if f"/{model}/state" in topics}
    if not runs and "/state" in topics:
        states = _states(log, "/state")
        model = str(log.config.get("model", "")).lower()
        if model not in ("nfom", "nrom"):       # no config: an NROM state lists z1..zq
            model = "nrom" if states["reduced"] else "nfom"
        runs[model] = states
    if not runs:
        raise ValueError(f"{log.path}: no /state, /nfom/state or /nrom/state topic "
                         "(the comparison needs the logged full states)")
    return runs


# -- settling and measuring ------------------------------------------------------------
def _tau_of(states, segment) -> np.ndarray:
    if states["tau"] is not None:
        return states["tau"]
    omega_alpha = segment["params"].get("omega_alpha")
    u = segment["params"].get("u_star")
    if not omega_alpha or not u:
        raise ValueError("the /state messages carry no tau (effort[0]) and the config has "
                         "no omega_alpha to convert simulated time")
    return states["t_ns"] * 1e-9 * float(u) * float(omega_alpha)


def settle(tau, x, *, mounting, chi=0.2, r=1.0):
    """Status ("settled" | "period-two" | "decayed" | "unsettled") and the sample slice of
    the measured window (None unless settled or period-two), by the package's one rule
    (:func:`harvester_sim.march.measure.settled_cycle`): per-cycle features refined by
    local interpolation, so the verdict does not depend on the sample rate."""
    from ..march.measure import settled_cycle

    found = settled_cycle(tau, x, chi=chi, r=r, mounting=mounting, window=WINDOW_TAU,
                          count=SETTLE_CYCLES, tol=SETTLE_TOL)
    status = {"growing": "unsettled", "decaying": "decayed"}.get(found["status"],
                                                                 found["status"])
    keep = status in ("settled", "period-two") and found["measure"] is not None
    return status, (found["window"] if keep else None), (found["measure"] if keep else None)


def measure_segment(states, segment) -> dict:
    """Status and measurement of one model in one segment."""
    p = segment["params"]
    t = states["t_ns"]
    end = np.iinfo(np.int64).max if segment["end_ns"] is None else segment["end_ns"]
    sel = (t >= segment["start_ns"]) & (t < end)
    x = states["x"][sel]
    tau = _tau_of(states, segment)[sel]
    mounting, chi, r = str(p.get("mounting", "plunge")), float(p.get("chi", 0.2)), \
        float(p.get("r", 1.0))
    status, window, measure = settle(tau, x, mounting=mounting, chi=chi, r=r)
    if status == "settled" and measure["period_two"]:
        status = "period-two"
    return {"status": status, "samples": int(x.shape[0]), "tau": tau, "x": x, "window": window,
            "measure": measure}


def _error(rom, fom):
    if rom is None or fom is None or fom == 0:
        return None
    return 100.0 * (rom / fom - 1.0)


def _case(params) -> dict:
    case = {}
    for key in CASE_KEYS:
        value = params.get(key)
        case[key] = value if key == "mounting" else (None if value is None else float(value))
    return case


def compare(logs) -> dict:
    """Compare one ``model: both`` log or an NFOM log and an NROM log (see module doc).

    ``logs`` are :class:`~harvester_sim.logs.reader.Log` objects. Returns
    ``{"segments": [...]}`` with, per segment, the case (u_star, r, chi, mounting, plus
    treatment/basis/u_ref when known), ``status`` (settled, period-two, unsettled,
    decayed, or nfom-decayed / nrom-decayed when only one model has a limit cycle), the
    NFOM amplitudes ``nfom`` and the NROM ``errors`` in per cent (None where not both
    settled); the per-model status and raw measurements under ``nfom_status``,
    ``nrom_status`` and ``nrom``.
    """
    sources = []          # (model, states, segments)
    for log in logs:
        segs = segments_of(parameter_timeline(log))
        for model, states in runs_of(log).items():
            sources.append((model, states, segs, log))
    models = [s[0] for s in sources]
    if sorted(models) != ["nfom", "nrom"]:
        raise ValueError("the comparison needs exactly one NFOM and one NROM run (a "
                         f"`model: both` log or two logs); found {models or 'none'}")
    (_, fom_states, fom_segs, _), = [s for s in sources if s[0] == "nfom"]
    (_, rom_states, rom_segs, _), = [s for s in sources if s[0] == "nrom"]
    used = set()
    segments = []
    for seg in fom_segs:
        case = _case(seg["params"])
        match = next((i for i, s in enumerate(rom_segs)
                      if i not in used and _case(s["params"]) == case), None)
        if match is None:
            continue
        used.add(match)
        fom = measure_segment(fom_states, seg)
        rom = measure_segment(rom_states, rom_segs[match])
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
        row = {**case,
               **{k: rom_segs[match]["params"].get(k) for k in ("treatment", "basis", "u_ref")
                  if k in rom_segs[match]["params"]},
               "start_s": seg["start_ns"] * 1e-9,
               "end_s": None if seg["end_ns"] is None else seg["end_ns"] * 1e-9,
               "status": status, "nfom_status": fom["status"], "nrom_status": rom["status"],
               "nfom": {k: (fm or {}).get(k) for k in NFOM_KEYS},
               "nrom": {k: (rm or {}).get(k) for k in NFOM_KEYS},
               "errors": {k: (_error(rm[q], fm[q]) if both else None)
                          for k, q in ERROR_KEYS.items()},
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


def _fmt(x, spec):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def table(result: dict) -> str:
    """The tab:romfom layout: NFOM pitch amplitude and NROM errors [%] per segment."""
    head = (f"{'U*':>6} {'chi':>5} {'r':>6} {'mounting':8} {'alpha_NFOM':>10} "
            f"{'alpha %':>8} {'xi %':>8} {'delta %':>8} {'v %':>8} {'power %':>8} "
            f"{'period %':>8}  status")
    lines = ["NROM relative to NFOM per segment of constant parameters (errors in %)", head]
    for s in result["segments"]:
        e = s["errors"]
        lines.append(
            f"{_fmt(s['u_star'], '6.2f')} {_fmt(s['chi'], '5.2f')} {_fmt(s['r'], '6.3g')} "
            f"{str(s['mounting']):8} {_fmt(s['nfom']['alpha_deg'], '10.4f')} "
            + " ".join(_fmt(e[k], '+8.2f') for k in ERROR_KEYS)
            + f"  {s['status']}"
            + ("" if s["status"] in ("settled", "period-two")
               else f" (NFOM {s['nfom_status']}, NROM {s['nrom_status']})"))
    return "\n".join(lines)


# -- Figure D style plot -------------------------------------------------------------
def plot(result: dict, path) -> None:
    """Pitch, flap and voltage, NROM over NFOM, during growth (start of the first segment)
    and on the settled window of the last settled segment, and the errors per segment."""
    from ..plots.style import NFOM_STYLE, NROM_STYLE, figure, save

    segs = result["segments"]
    settled = [s for s in segs if s["_series"]["nfom"]["window"] is not None
               and s["_series"]["nrom"]["window"] is not None]
    fig, axes = figure(2, height=9.0, nrows=4)
    quantities = ((ALPHA, "pitch α [deg]", 180 / math.pi), (DELTA, "flap δ [deg]", 180 / math.pi),
                  (V, "voltage v", 1.0))
    for col, (title, seg) in enumerate((("growth", segs[0]),
                                        ("settled", settled[-1] if settled else None))):
        for row, (k, label, scale) in enumerate(quantities):
            ax = axes[2 * row + col]
            ax.set_ylabel(label)
            if seg is None:
                continue
            for model, style in (("nfom", NFOM_STYLE), ("nrom", NROM_STYLE)):
                series = seg["_series"][model]
                if series["x"].shape[0] == 0 or series["x"].shape[1] <= k:
                    continue
                tau = series["tau"]
                if title == "growth":
                    win = tau <= tau[0] + min(WINDOW_TAU, tau[-1] - tau[0])
                else:                         # the last three cycles of the segment
                    win = tau >= tau[-1] - 3 * (seg["nfom"]["period"] or seg["nrom"]["period"])
                ax.plot(tau[win], scale * series["x"][win, k],
                        label=model.upper(), **style)
            if row == 0:
                ax.set_title(f"{title}, U* = {seg['u_star']:g}")
                ax.legend(fontsize=8)
            if row == 2:
                ax.set_xlabel("τ")
    ax = axes[6]
    labels = [f"{s['u_star']:g}" for s in segs]
    width = 0.8 / len(ERROR_KEYS)
    for j, key in enumerate(ERROR_KEYS):
        values = [np.nan if s["errors"][key] is None else s["errors"][key] for s in segs]
        ax.bar(np.arange(len(segs)) + (j - len(ERROR_KEYS) / 2 + 0.5) * width, values,
               width, label=key)
    ax.set_xticks(np.arange(len(segs)), labels)
    ax.set_xlabel("segment U*")
    ax.set_ylabel("NROM error [%]")
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.legend(fontsize=7, ncol=3)
    axes[7].axis("off")
    save(fig, path)
