"""The flap damper's law, u_delta = -K y clamped to +-max_flap_moment, and its loop (ROS-free).

y is one of the six states a harvester publishes on ``joint_states`` (plunge, pitch and
flap: positions xi, alpha, delta; velocities their tau-rates), u_delta the normalised flap
hinge moment of :mod:`harvester_sim.model.nfom`. :class:`FlapLaw` is the arithmetic the
``flap_damper`` node applies to every sample; :func:`march_loop` closes the same loop
offline around a system, nonlinear and clamped as the node is: the state is sampled at
``sample_rate`` per simulated second (the first step at or after each instant, as the
node publishes it), and the command computed from a sample is held from ``delay``
samples later until the next command lands. Its linearisation is
:class:`harvester_sim.linear.closed_loop.FlapFeedback` with the same sample rate and delay.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from ..march import initial_state, integrate
from ..model.system import FLAP_MOMENT, FULL_STATE_NAMES

FEEDBACK_STATES = {"xi": ("position", "plunge"), "alpha": ("position", "pitch"),
                   "delta": ("position", "flap"), "xi_dot": ("velocity", "plunge"),
                   "alpha_dot": ("velocity", "pitch"), "delta_dot": ("velocity", "flap")}
"""State name -> (field, joint) of a sensor_msgs/JointState from the harvester."""
MAX_GAIN = 1000.0
"""Largest |K| (the range of the CLI's flap gains)."""
MAX_FLAP_MOMENT = 10.0
"""Largest clamp on |u_delta| (the range of the CLI's --max-flap-moment)."""


def _real(name: str, value, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            low <= value <= high):
        raise ValueError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


@dataclass(frozen=True)
class FlapLaw:
    """u_delta = -``gain`` y, y the ``state`` (a key of FEEDBACK_STATES), clamped to
    +-``max_flap_moment``."""

    state: str
    gain: float
    max_flap_moment: float = 0.1

    def __post_init__(self):
        if self.state not in FEEDBACK_STATES:
            raise ValueError(f"state must be one of {', '.join(FEEDBACK_STATES)}, got "
                             f"{self.state!r}")
        object.__setattr__(self, "gain", _real("gain", self.gain, -MAX_GAIN, MAX_GAIN))
        moment = _real("max_flap_moment", self.max_flap_moment, 0.0, MAX_FLAP_MOMENT)
        if moment == 0.0:
            raise ValueError("max_flap_moment must be > 0")
        object.__setattr__(self, "max_flap_moment", moment)

    def command(self, y: float) -> tuple[float, bool]:
        """(u_delta, clamped) for the measured ``y``; y must be finite."""
        if not math.isfinite(y):
            raise ValueError(f"{self.state} is not finite: {y!r}")
        u = -self.gain * y
        if abs(u) <= self.max_flap_moment:
            return u + 0.0, False            # + 0.0: no -0.0 on the wire
        return math.copysign(self.max_flap_moment, u), True

    def read(self, names, position, velocity) -> float:
        """y from a joint_states message's fields (names, position, velocity): the value
        of the law's joint in its field; ValueError with the reason when it is missing."""
        field, joint = FEEDBACK_STATES[self.state]
        names = list(names)
        if joint not in names:
            raise ValueError(f"joint_states has no joint {joint!r} (names {names})")
        values = position if field == "position" else velocity
        i = names.index(joint)
        if len(values) <= i:
            raise ValueError(f"joint_states has no {field} for {joint!r} ({len(values)} "
                             f"values for {len(names)} joints)")
        return float(values[i])


@dataclass(frozen=True)
class LoopHistory:
    """:func:`march_loop`'s samples: tau (k,), full states x (k, 15), commands u (k,)
    computed from them, and how many of those were clamped."""

    tau: np.ndarray
    x: np.ndarray
    u: np.ndarray
    clamped: int

    def column(self, name: str) -> np.ndarray:
        """The samples of the full state ``name``."""
        return self.x[:, FULL_STATE_NAMES.index(name)]

    def amplitude(self, name: str, t0: float, t1: float) -> float:
        """max |state| over the samples with t0 <= tau < t1."""
        within = (self.tau >= t0) & (self.tau < t1)
        return float(np.abs(self.column(name)[within]).max())


def march_loop(system, law: FlapLaw | None, tau: float, *, sample_rate: float = 50.0,
               delay: float = 1.0, omega_alpha: float = 10.0, dt: float = 0.05,
               x0=None) -> LoopHistory:
    """March ``system`` over ``tau`` with the damper's loop closed (``law`` None: open).

    Samples are the first steps at or after the instants k / ``sample_rate`` simulated
    seconds (tau = U* ``omega_alpha`` t); the command from a sample is held from the step
    nearest to ``delay`` samples after it until the next one lands (0: over the step that
    starts at the sample, as the node does when the command arrives before its next step
    is due). ``x0``: system coordinates, default the paper's initial condition.
    """
    u_star = system.case.u_star
    period = u_star * omega_alpha / sample_rate / dt        # steps per sample
    lag = round(delay * period)
    n = int(round(tau / dt))
    x = initial_state(system) if x0 is None else np.asarray(x0, dtype=float)
    row = np.zeros(system.inputs)
    pending: list[tuple[int, int, float]] = []              # (step, sample, u)
    taus, states, commands, clamped = [], [], [], 0
    step, k = 0, 0
    next_sample = 0
    while True:
        if step == next_sample:
            x_full = system.reconstruct(x)
            taus.append(step * dt)
            states.append(x_full)
            if law is not None:
                y = x_full[FULL_STATE_NAMES.index(law.state)]
                u, was = law.command(float(y))
                clamped += was
                commands.append(u)
                heapq.heappush(pending, (step + lag, k, u))
            else:
                commands.append(0.0)
            k += 1
            next_sample = max(step + 1, math.ceil(k * period - 1e-6))  # the Sampler's tolerance
        while pending and pending[0][0] <= step:            # the latest command due holds
            row[FLAP_MOMENT] = heapq.heappop(pending)[2]
        if step >= n:
            break
        stop = min(next_sample, n, pending[0][0] if pending else n)
        x, _ = integrate(system, x, stop - step, dt, stop - step, inputs=row)
        step = stop
    return LoopHistory(np.array(taus), np.array(states), np.array(commands), clamped)
