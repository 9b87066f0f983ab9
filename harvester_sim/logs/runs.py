"""What a run log holds for the offline analyses: the parameter timeline, its segments of
constant physics, the case of a segment and the logged state series of each model.

The timeline is the initial configuration of the ``harvester_sim`` metadata record, then
each accepted change on ``/parameter_events`` (stamped with simulated time). A segment is a
maximal interval of constant :data:`PHYSICS`; its case (model, U*, mounting, chi, r, and an
NROM's treatment, basis, U*_ref) comes from the log's own configuration and changes, and a
log that does not record it is refused, never given a default.
"""
from __future__ import annotations

import numpy as np

from ..model.system import Case

TOPICS = ("/state", "/nfom/state", "/nrom/state", "/parameter_events")
"""The topics the analyses of a run read."""
PHYSICS = ("model", "u_star", "chi", "r", "mounting", "treatment", "basis", "u_ref", "dt",
           "omega_alpha")
"""The parameters that define the marched systems: a change of any starts a segment (the
node's pacing, sampling and logging parameters do not)."""
HARVESTER_KEYS = ("u_star", "mounting", "chi", "r")
"""The parameters a segment's case cannot do without."""
NROM_KEYS = ("treatment", "basis", "u_ref")
# ParameterValue.type -> field (rcl_interfaces/msg/ParameterType)
_VALUE_FIELD = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value",
                5: "byte_array_value", 6: "bool_array_value", 7: "integer_array_value",
                8: "double_array_value", 9: "string_array_value"}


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
            changes = parameter_values(event)
            if changes:
                timeline.append((_stamp_ns(event.stamp), changes))
    return timeline


def parameter_values(event, new: bool = True) -> dict:
    """{name: value} of a decoded ParameterEvent: its changed parameters, and (``new``)
    its new ones (the node's initial values)."""
    params = (list(event.new_parameters) if new else []) + list(event.changed_parameters)
    changes = {}
    for p in params:
        name = _VALUE_FIELD.get(int(p.value.type))
        if name is not None:
            value = getattr(p.value, name)
            changes[p.name] = list(value) if isinstance(value, (list, tuple)) else value
    return changes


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


def segment_case(params: dict, model: str, where) -> Case:
    """The typed case of ``model`` in a segment with parameters ``params`` (from the log's
    own configuration and changes); ValueError naming what the log does not record."""
    missing = [key for key in HARVESTER_KEYS if params.get(key) is None]
    if missing:
        raise ValueError(f"{where}: the log records no {', '.join(missing)} (the case of its "
                         f"{model.upper()} run), so its cycles cannot be measured")
    extra = {}
    if model == "nrom":
        extra = {key: params[key] for key in NROM_KEYS if params.get(key) is not None}
        if "u_ref" in extra:
            extra["u_ref"] = float(extra["u_ref"])
    return Case(model, float(params["u_star"]), str(params["mounting"]), float(params["chi"]),
                float(params["r"]), **extra)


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
    """{"nfom" | "nrom": states} found in one log (model both, or one model on /state).

    A single-model log says which model it ran in its configuration; without one, the
    state message says it (an NROM state also lists its own coordinates z1..zq)."""
    topics = log.topic_channels()
    runs = {model: _states(log, f"/{model}/state") for model in ("nfom", "nrom")
            if f"/{model}/state" in topics}
    if not runs and "/state" in topics:
        states = _states(log, "/state")
        model = str(log.config.get("model", "")).lower()
        if model not in ("nfom", "nrom"):
            model = "nrom" if states["reduced"] else "nfom"
        runs[model] = states
    if not runs:
        raise ValueError(f"{log.path}: no /state, /nfom/state or /nrom/state topic "
                         "(the comparison needs the logged full states)")
    return runs


def tau_of(states, segment) -> np.ndarray:
    """tau of every sample of ``states``: the logged effort[0], or simulated time times
    U* omega_alpha of the segment's configuration."""
    if states["tau"] is not None:
        return states["tau"]
    omega_alpha = segment["params"].get("omega_alpha")
    u = segment["params"].get("u_star")
    if not omega_alpha or not u:
        raise ValueError("the /state messages carry no tau (effort[0]) and the config has "
                         "no omega_alpha to convert simulated time")
    return states["t_ns"] * 1e-9 * float(u) * float(omega_alpha)
