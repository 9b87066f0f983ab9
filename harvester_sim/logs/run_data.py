"""One run log as arrays: the full states of each logged model and the parameter timeline
(what :mod:`harvester_sim.plots.animation` draws)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .runs import HARVESTER_KEYS


@dataclass
class RunData:
    """The states of each logged model and the parameter timeline of one log.

    ``models``: name -> {"t": (n,) simulated seconds, "x": (n, 15) full states};
    ``timeline``: [(t, changes)], the first entry the initial configuration.
    """

    path: Path
    models: dict
    timeline: list

    @property
    def span(self) -> tuple[float, float]:
        """First and last time of a logged state."""
        return (min(m["t"][0] for m in self.models.values()),
                max(m["t"][-1] for m in self.models.values()))

    @property
    def changes(self) -> list[tuple[float, dict]]:
        """The accepted parameter changes after the start."""
        return self.timeline[1:]

    def case_at(self, t: float) -> dict:
        """u_star, mounting, chi, r in force at time ``t``."""
        case: dict = {}
        for when, changes in self.timeline:
            if when > t and case:
                break
            case.update({k: v for k, v in changes.items() if k in HARVESTER_KEYS})
        return case

    def index_at(self, model: str, t: float) -> int:
        """Index of the last state of ``model`` at or before ``t`` (the first if none)."""
        i = int(np.searchsorted(self.models[model]["t"], t + 1e-12, side="right")) - 1
        return max(i, 0)


def load_run(path) -> RunData:
    """The full states (``/state``, or ``/nfom/state`` and ``/nrom/state``) and the
    parameter timeline of the log ``path``; ValueError (one line) when it has none."""
    from .reader import read_log
    from .runs import TOPICS, parameter_timeline, runs_of

    log = read_log(path, TOPICS)
    runs = runs_of(log)
    models = {}
    for name in ("nfom", "nrom"):
        if name in runs:
            t = runs[name]["t_ns"] * 1e-9
            order = np.argsort(t, kind="stable")
            models[name] = {"t": t[order], "x": runs[name]["x"][order]}
    timeline = [(t_ns * 1e-9, changes) for t_ns, changes in parameter_timeline(log)]
    missing = [key for key in HARVESTER_KEYS if timeline[0][1].get(key) is None]
    if missing:
        raise ValueError(f"{path}: the log records no {', '.join(missing)} (the case of the "
                         "section drawn)")
    timeline[0] = (min(timeline[0][0], min(m["t"][0] for m in models.values())),
                   timeline[0][1])
    return RunData(Path(path), models, timeline)
