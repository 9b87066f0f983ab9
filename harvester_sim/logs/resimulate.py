"""Re-simulating a run log: the logged configuration marched again with the logged inputs.

The node logs on ``/inputs`` a record wherever what its march applies changes
(:class:`harvester_sim.live.march.Record`: the step, the held command of each input, the
Heun sub-steps of each model, a reset), one before each accepted parameter change, and
the change itself on ``/parameter_events``. :func:`resimulate` builds the same
:class:`~harvester_sim.live.march.LiveMarch` from the log's configuration and walks these
events in log order: it marches up to each record's step with the sub-steps and command
in force (``LiveMarch.advance(n, substeps=...)``: the node's kernel, the node's held
inputs, the node's turbulence generator, regenerated from its seed), applies each change
and each reset where the node did, and compares every logged state sample (matched by its
simulated-time stamp) with the state marched at that instant. The node's arithmetic is
repeated step for step, so the difference is rounding (the kernel restarts its extended
state where the node's pieces and the records' runs split the march differently).
"""
from __future__ import annotations

import math

import numpy as np

from ..model.system import INPUT_NAMES
from .runs import _stamp_ns, parameter_values

INPUTS_TOPIC = "/inputs"
BLOCK = 100_000
"""Steps marched per call after the last record (memory stays bounded)."""


def _record(msg) -> dict:
    fields = dict(zip(msg.name, msg.position))
    missing = [k for k in (*INPUT_NAMES, "step", "reset") if k not in fields]
    if missing:
        raise ValueError(f"an {INPUTS_TOPIC} message lacks {', '.join(missing)}")
    return {"step": int(fields["step"]), "reset": fields["reset"] == 1.0,
            "command": [fields[n] for n in INPUT_NAMES],
            "substeps": {k.split("/", 1)[1]: int(v) for k, v in fields.items()
                         if k.startswith("substeps/")}}


def _logged_states(log, models) -> dict:
    """{model: (stamps ns (k,), states (k, width))}: every logged state sample, all its
    positions (the full state, then an NROM's own coordinates)."""
    topics = log.topic_channels()
    out = {}
    for name in models:
        topic = f"/{name}/state" if len(models) > 1 else "/state"
        if topic not in topics:
            raise ValueError(f"{log.path}: no {topic} topic (the logged states to compare)")
        rows = log.decode(topic)
        out[name] = (np.array([_stamp_ns(m.header.stamp) for _, m in rows], dtype=np.int64),
                     [np.array(m.position, dtype=float) for _, m in rows])
    return out


class _Comparison:
    """The marched states at the logged stamps, against the logged ones."""

    def __init__(self, logged: dict):
        self.logged = logged
        self.order = {n: np.argsort(t, kind="stable") for n, (t, _) in logged.items()}
        self.sorted = {n: t[self.order[n]] for n, (t, _) in logged.items()}
        self.best = {n: np.full(t.size, np.inf) for n, (t, _) in logged.items()}
        self.where = {n: [None] * t.size for n, (t, _) in logged.items()}

    def add(self, name: str, stamps: np.ndarray, full: np.ndarray, reduced, tau) -> None:
        """States (rows) marched at ``stamps`` (ns); each logged sample keeps the closest
        state marched at its stamp (a reset can leave two states at one instant)."""
        t = self.sorted[name]
        lo, hi = np.searchsorted(t, stamps, "left"), np.searchsorted(t, stamps, "right")
        for row in np.nonzero(hi > lo)[0]:
            state = full[row] if reduced is None else np.concatenate([full[row], reduced[row]])
            for j in self.order[name][lo[row]:hi[row]]:
                x = self.logged[name][1][j]
                diff = (float(np.max(np.abs(state - x))) if state.size == x.size
                        else math.inf)
                if diff < self.best[name][j]:
                    self.best[name][j] = diff
                    self.where[name][j] = float(tau[row])

    def last_stamp(self) -> int:
        return max((int(t[-1]) for t in self.sorted.values() if t.size), default=0)

    def result(self) -> dict:
        models = {}
        for name, best in self.best.items():
            found = np.isfinite(best)
            worst = int(np.argmax(np.where(found, best, -1.0))) if found.any() else None
            models[name] = {
                "samples": int(best.size), "compared": int(found.sum()),
                "unmatched": int(best.size - found.sum()),
                "max_abs_diff": float(best[found].max()) if found.any() else None,
                "worst_tau": self.where[name][worst] if worst is not None else None}
        return models


def _add_chunk(comparison: _Comparison, march, chunk) -> None:
    if not len(chunk):
        return
    stamps = np.array([round(1e9 * t) for t in chunk.sim_time.tolist()], dtype=np.int64)
    for name, system in march.systems.items():
        comparison.add(name, stamps, chunk.full[name],
                       chunk.reduced[name] if system.basis is not None else None, chunk.tau)


def resimulate(log, progress=None) -> dict:
    """March the configuration of ``log`` (a :class:`~harvester_sim.logs.Log`) again with
    its logged inputs and compare with its logged states (module doc).

    Returns {"max_abs_diff" (over every logged state of every model), "models": {model:
    {"samples", "compared", "unmatched", "max_abs_diff", "worst_tau"}}, "steps",
    "records", "parameter_changes", "resets"}. ValueError for a log without the records
    (a node that logged no inputs) or without the case record (the configuration the node
    marched), or one the march cannot follow.
    """
    from ..live.march import LiveMarch
    from ..live.parameters import MODEL_KEYS, defaults

    if INPUTS_TOPIC not in log.topic_channels():
        raise ValueError(f"{log.path}: no {INPUTS_TOPIC} topic: the node that wrote this log "
                         "did not record its inputs and sub-steps, so it cannot be "
                         "re-simulated exactly")
    missing = [key for key in MODEL_KEYS if key not in log.config]
    if missing:     # a default in its place would march another case and report a mismatch
        raise ValueError(f"{log.path}: the log's case record lacks {', '.join(missing)} (the "
                         "configuration the node marched), so it cannot be re-simulated")
    config = {**defaults(), **log.config}
    march = LiveMarch(config)
    march.records = []
    comparison = _Comparison(_logged_states(log, list(march.systems)))
    _add_chunk(comparison, march, march.current())
    decode = {topic: log.decoder(topic) for topic in (INPUTS_TOPIC, "/parameter_events")
              if topic in log.topic_channels()}
    events = log.select(list(decode))
    by_id = {c.id: c.topic for c in log.channels.values()}
    substeps = None
    counts = {"records": 0, "parameter_changes": 0, "resets": 0}

    def march_to(step: int) -> None:
        while march.steps < step:
            if march.fault:
                raise ValueError(f"the re-simulation stopped at step {march.steps} "
                                 f"({march.fault}) where the logged run went on to step {step}")
            _add_chunk(comparison, march, march.advance(min(BLOCK, step - march.steps),
                                                        substeps))

    for done, (channel, _, _, data) in enumerate(events):
        topic = by_id[channel]
        msg = decode[topic](data)
        if topic == INPUTS_TOPIC:
            record = _record(msg)
            if record["step"] < march.steps:
                raise ValueError(f"{log.path}: an {INPUTS_TOPIC} record at step "
                                 f"{record['step']} after step {march.steps}")
            march_to(record["step"])
            if record["reset"]:
                march.reset()
                counts["resets"] += counts["records"] > 0    # not the start
                _add_chunk(comparison, march, march.current())
            if set(record["substeps"]) != set(march.systems):
                raise ValueError(f"{log.path}: an {INPUTS_TOPIC} record gives sub-steps of "
                                 f"{', '.join(record['substeps'])}, the run marched "
                                 f"{', '.join(march.systems)}")
            march.set_command(record["command"])
            substeps = record["substeps"]
            counts["records"] += 1
        else:
            changes = parameter_values(msg, new=False)
            if changes:
                march.apply(*march.candidate(changes))
                counts["parameter_changes"] += 1
                _add_chunk(comparison, march, march.current())
        march.records = []
        if progress is not None:
            progress(done + 1, len(events) + 1)
    if substeps is None:
        raise ValueError(f"{log.path}: no {INPUTS_TOPIC} record")
    # on to the last logged sample
    last = comparison.last_stamp()
    while not march.fault and round(1e9 * march.sim_time) < last:
        remaining = math.ceil((last * 1e-9 - march.sim_time) / march.step_seconds) + 1
        _add_chunk(comparison, march, march.advance(min(BLOCK, max(1, remaining)), substeps))
    if progress is not None:
        progress(len(events) + 1, len(events) + 1)
    models = comparison.result()
    diffs = [m["max_abs_diff"] for m in models.values() if m["max_abs_diff"] is not None]
    return {"max_abs_diff": max(diffs) if diffs else None, "models": models,
            "steps": march.steps, **counts}
