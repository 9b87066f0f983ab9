"""One command input of the node (``gust`` or ``flap_moment``): validated, limited, timed out.

ROS-free. A command is a number in the normalisation of the model's input u
(:data:`~harvester_sim.model.system.INPUT_NAMES`): a value that is not finite is refused
and counted, never held; one beyond the limit is clamped to it and counted; the value
held returns to 0 when no valid command came for ``timeout`` wall seconds (0: never), and
stays ``timed_out`` until the next valid command.
"""
from __future__ import annotations

import math


class Command:
    """The held value of one input and its counts (received, refused, clamped, timeouts)."""

    def __init__(self, name: str, limit: float, timeout: float):
        self.name, self.limit, self.timeout = name, float(limit), float(timeout)
        self.value = 0.0
        self.received = self.refused = self.clamped = self.timeouts = 0
        self.last: float | None = None      # wall time of the last valid command
        self.timed_out = False

    def receive(self, value: float, now: float) -> bool:
        """Take a command at wall time ``now``; False (and counted) when refused."""
        value = float(value)
        if not math.isfinite(value):
            self.refused += 1
            return False
        self.received += 1
        if abs(value) > self.limit:
            self.clamped += 1
            value = math.copysign(self.limit, value)
        self.value, self.last, self.timed_out = value, now, False
        return True

    @property
    def held(self) -> bool:
        """A valid command is held and has not timed out (it may still)."""
        return self.last is not None and not self.timed_out

    def expire(self, now: float) -> bool:
        """Return the value to 0 if the input has been silent for longer than the timeout;
        True when it timed out just now."""
        if self.timeout > 0 and self.held and now - self.last > self.timeout:
            self.value, self.timed_out = 0.0, True
            self.timeouts += 1
            return True
        return False

    def set_limits(self, limit: float, timeout: float) -> None:
        """New limit (the value held is clamped to it, not counted) and timeout."""
        self.limit, self.timeout = float(limit), float(timeout)
        if abs(self.value) > self.limit:
            self.value = math.copysign(self.limit, self.value)

    def counts(self) -> dict:
        """The value held and the counts, keyed by ``<name>_...`` for /diagnostics."""
        return {self.name: self.value, f"{self.name}_received": self.received,
                f"{self.name}_refused": self.refused, f"{self.name}_clamped": self.clamped,
                f"{self.name}_timeouts": self.timeouts, f"{self.name}_timed_out": self.timed_out}
