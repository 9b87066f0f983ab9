"""What the live node reports on /diagnostics and ``lco``, assembled without ROS.

The node holds a :class:`Report`; it turns each :class:`Status` into a
diagnostic_msgs/DiagnosticStatus (``harvester_sim.ros.messages.status``). The statuses
are, in order: the march (timing, counts, the case), one per model (flutter margin,
states, substeps), the inputs (commands held, their counts, turbulence) and the log.

>>> from harvester_sim.live.commands import Command
>>> inputs_status([Command("gust", 0.1, 1.0)], {"gust_model": "none", "command_timeout": 1.0,
...                                             "max_gust": 0.1, "max_flap_moment": 0.1}).text
'gust 0'
"""
from __future__ import annotations

import time
from typing import NamedTuple

from ..march.block_march import MEASURED_KEYS
from . import units

RECOVERY_PERIOD = 2.0       # wall seconds without a missed deadline before the WARN clears
RATE_WINDOW = 0.2           # wall seconds between two marches' ends for a new achieved rate


class Status(NamedTuple):
    """One status of a report: its name, level (ok, warn, error), text and key-values."""

    name: str
    level: str
    text: str
    values: dict


class Report:
    """The achieved rates and the statuses of the node's /diagnostics.

    The achieved real-time factor and steps per second are measured between the ends of
    two marches (:meth:`marched`), not between two reports, which jitter with the ticks.

    Parameters
    ----------
    now, sim_time : float
        Wall (monotonic) and simulated seconds at the start.
    steps : int
        Steps marched at the start.
    """

    def __init__(self, now: float, sim_time: float, steps: int):
        self.rebase(now, sim_time, steps)
        self.achieved = (0.0, 0.0)          # real-time factor, steps per second

    def rebase(self, now: float, sim_time: float, steps: int) -> None:
        """The achieved rates start again from this point."""
        self._mark = self._marched = (now, sim_time, steps)

    def marched(self, now: float, sim_time: float, steps: int) -> None:
        """A march ended at wall time ``now``."""
        self._marched = (now, sim_time, steps)

    def _update_achieved(self, idle: bool) -> None:
        (wall0, t0, steps0), (wall1, t1, steps1) = self._mark, self._marched
        if wall1 - wall0 > RATE_WINDOW:
            self.achieved = ((t1 - t0) / (wall1 - wall0), (steps1 - steps0) / (wall1 - wall0))
            self._mark = self._marched
        elif idle:
            self.achieved = (0.0, 0.0)

    def statuses(self, node) -> list[Status]:
        """march, one per model, inputs, log, of ``node`` (a HarvesterNode: its march,
        values, pacer, counters, commands and log)."""
        march, values = node.march, node.values
        self._update_achieved(node.paused or bool(march.fault))
        statuses = [self._march_status(node)]
        for name, system in march.systems.items():
            case = {"u_star": system.case.u_star, "mounting": system.case.mounting,
                    "chi": system.case.chi, "r": system.case.r}
            statuses.append(Status(
                f"harvester_sim: {name}", "error" if march.fault else "ok",
                march.fault or "marching", {
                    "flutter_margin": march.flutter_margin(name), "states": system.n,
                    "substeps": march.substeps[name], **case, "units": values["units"],
                    **si_keys(values, case)}))
        statuses.append(inputs_status(node.commands.values(), values))
        statuses.append(log_status(node.log))
        return statuses

    def _march_status(self, node) -> Status:
        march, rtf = node.march, node.rtf
        behind = (not node.pacer.unpaced
                  and time.monotonic() - node.last_missed < RECOVERY_PERIOD)
        if march.fault:
            level, text = "error", march.fault
        elif node.paused:
            level, text = "ok", "paused"
        elif behind:
            level, text = "warn", (f"cannot keep up: real_time_factor {self.achieved[0]:.3g} of "
                                   f"{rtf:g}, {node.missed} missed deadlines")
        else:
            level, text = "ok", "running"
        config = march.config
        return Status("harvester_sim: march", level, text, {
            "sim_time": march.sim_time, "tau": march.tau, "steps": march.steps,
            "real_time_factor": rtf, "achieved_real_time_factor": self.achieved[0],
            "steps_per_second": self.achieved[1], "step_seconds": march.step_seconds,
            "lag_steps": node.lag_steps, "max_lag_steps": node.max_lag_steps,
            "missed_deadlines": node.missed, "ticks": node.ticks, "paused": node.paused,
            "parameter_changes_accepted": node.accepted,
            "parameter_changes_applied": node.applied, "internal_errors": node.internal_errors,
            **config, "units": node.values["units"], **si_keys(node.values, config)})


def inputs_status(commands, values: dict) -> Status:
    """The commands held, their counts, the turbulence; WARN while an input is silent."""
    commands = list(commands)
    silent = [c for c in commands if c.timed_out]
    counts = {k: v for c in commands for k, v in c.counts().items()}
    if silent:
        level, text = "warn", "; ".join(
            f"{c.name} silent for more than command_timeout = {c.timeout:g} s: returned "
            "to 0" for c in silent)
    else:
        level = "ok"
        text = ", ".join(f"{c.name} {c.value:g}" for c in commands)
    turbulence = values["gust_model"]
    if turbulence != "none":
        text += (f"; {turbulence} turbulence sigma_w/U {values['gust_intensity']:g}, "
                 f"L_w/b {values['gust_length_scale']:g}, seed {values['gust_seed']}")
    return Status("harvester_sim: inputs", level, text, {
        **counts, "command_timeout": values["command_timeout"],
        "max_gust": values["max_gust"], "max_flap_moment": values["max_flap_moment"],
        "gust_model": turbulence})


def log_status(log) -> Status:
    """The MCAP log (an McapLogger, or None when disabled): its path, or its error."""
    if log is None:
        return Status("harvester_sim: log", "ok", "disabled", {})
    return Status("harvester_sim: log", "error" if log.error else "ok",
                  log.error or "logging", {"path": str(log.path)})


def si_keys(values: dict, case: dict, estimate: dict | None = None) -> dict:
    """With units si, the SI keys of ``case`` (and of the LCO ``estimate``) for ``lco`` and
    /diagnostics (harvester_sim.model.si_keys); none with units paper.

    Only the measured keys of ``estimate`` that are not None are converted.
    """
    if values["units"] != "si":
        return {}
    found = {} if estimate is None else {k: float(estimate[k]) for k in MEASURED_KEYS
                                         if estimate.get(k) is not None}
    return units.si_keys(values, {**found, **case})


def lco_line(name: str, estimate: dict) -> str:
    """A model's estimate in the node's periodic status line on the terminal."""
    return (f"{name} alpha {estimate['alpha_deg']:.3f} deg, v {estimate['v']:.4f}, "
            f"<p> {estimate['mean_power']:.3e}{' (settled)' if estimate['settled'] else ''}")
