"""The node's march: one system, or the NFOM and the NROM in lockstep, step by step.

ROS-free. ``LiveMarch`` owns the systems, their states, the dimensionless time tau and
the simulated time, and applies parameter changes between steps:

* U*, r, treatment, u_ref, basis: the new system continues from the current state (a
  reduced state is carried through the full state, z' = W'^T V z, when the basis changes);
* chi: the same, the voltage included (same transducer, its capacitor keeps its charge);
* mounting: the mechanical and aerodynamic states are kept and the voltage is set to 0
  (the transducer moved to another degree of freedom starts discharged);
* dt, omega_alpha, divergence_bound: only the stepping changes.

Simulated time is piecewise uniform: within a segment of constant step length
h = dt / (U* omega_alpha) step j lies at segment_start + j h (an integer j, never a running
sum), and a change of U*, dt or omega_alpha starts a new segment at the current time, so a
run with changing U* still maps tau to wall seconds exactly (tau = U* omega_alpha t).
"""
from __future__ import annotations

import collections
from dataclasses import dataclass

import numpy as np

from ..march import initial_state, integrate, measure_cycle
from ..model import Harvester, nfom
from ..model.system import V, PolynomialSystem
from .parameters import MODEL_KEYS, check

REBUILD_KEYS = ("u_star", "chi", "r", "mounting", "treatment", "basis", "u_ref")
HISTORY_TAU = 600.0
"""Length (in tau) of the window of the running limit-cycle estimate (~8 cycles at U* = 7)."""
SETTLED_TOL = 1e-3
"""The paper's 0.1 % criterion, applied to the two halves of the window."""


def build_systems(config: dict) -> dict[str, PolynomialSystem]:
    """{"nfom": ..., "nrom": ...} for ``config["model"]`` (nfom, nrom or both)."""
    harvester = Harvester(mounting=config["mounting"], chi=config["chi"], r=config["r"])
    names = ("nfom", "nrom") if config["model"] == "both" else (config["model"],)
    systems = {}
    for name in names:
        if name == "nfom":
            systems[name] = nfom(config["u_star"], harvester=harvester)
        else:
            from ..reduction import nrom
            systems[name] = nrom(config["u_star"], harvester, basis=config["basis"],
                                 u_ref=config["u_ref"], treatment=config["treatment"])
    return systems


def _step_seconds(config: dict) -> float:
    return config["dt"] / (config["u_star"] * config["omega_alpha"])


def checked_config(config: dict) -> dict:
    """The march's keys of ``config``, each validated (ValueError with the reason)."""
    out = {}
    for key in MODEL_KEYS:
        reason = check(key, config[key])
        if reason:
            raise ValueError(reason)
        out[key] = config[key]
    return out


@dataclass
class Chunk:
    """The steps marched by one ``advance``: times (n,) and, per model, states."""

    tau: np.ndarray
    sim_time: np.ndarray
    full: dict[str, np.ndarray]      # (n, 15) reconstructed full states
    reduced: dict[str, np.ndarray]   # (n, q) the system's own coordinates
    segment_start: float = 0.0       # sim_time[i] = segment_start + step_seconds * (first + i)
    step_seconds: float = 0.0
    first: int = 0                   # segment step number of the first step

    def __len__(self) -> int:
        return self.tau.size


class LiveMarch:
    """The real-time march of issue 5 (see the module docstring for the change rules)."""

    def __init__(self, config: dict, systems: dict[str, PolynomialSystem] | None = None):
        self.config = checked_config(config)
        self.systems = systems or build_systems(self.config)
        self.tau = 0.0
        self.segment_start, self.segment_steps = 0.0, 0
        self.steps = 0
        self.reset()

    # -- state -----------------------------------------------------------------
    @property
    def step_seconds(self) -> float:
        """Simulated seconds per step: dtau / (U* omega_alpha)."""
        return _step_seconds(self.config)

    @property
    def sim_time(self) -> float:
        """Simulated seconds: segment_start + segment_steps * step_seconds."""
        return self.segment_start + self.step_seconds * self.segment_steps

    def current(self) -> Chunk:
        """The current state as a chunk of one step (step segment_steps of the segment)."""
        return Chunk(tau=np.array([self.tau]), sim_time=np.array([self.sim_time]),
                     full={n: s.reconstruct(self.states[n])[None] for n, s in self.systems.items()},
                     reduced={n: np.array(z, dtype=float)[None] for n, z in self.states.items()},
                     segment_start=self.segment_start, step_seconds=self.step_seconds,
                     first=self.segment_steps)

    def reset(self) -> None:
        """Back to the paper's initial condition; tau and the clock keep running forward."""
        self.states = {name: initial_state(s) for name, s in self.systems.items()}
        self.fault: str | None = None
        self._clear_history()

    def flutter_margin(self, name: str) -> float:
        """Largest real part of the current spectrum of A (> 0: beyond flutter)."""
        return float(np.max(self.systems[name].eigenvalues().real))

    # -- changes -----------------------------------------------------------------
    def candidate(self, changes: dict, base: dict | None = None) -> tuple[dict, dict | None]:
        """Validate ``changes`` to ``base`` (default: the current config, else the last
        change still waiting to be applied): (new config, new systems or None).

        Raises ValueError with the reason; builds the new systems here, so that a change
        that cannot be built is refused before it is accepted.
        """
        base = self.config if base is None else base
        config = checked_config({**base, **changes})
        rebuild = any(config[k] != base[k] for k in REBUILD_KEYS)
        return config, (build_systems(config) if rebuild else None)

    def apply(self, config: dict, systems: dict | None = None) -> None:
        """Switch to ``config`` (from :meth:`candidate`) between two steps."""
        if systems is not None:
            moved = config["mounting"] != self.config["mounting"]
            for name, new in systems.items():
                old, z = self.systems[name], self.states[name]
                same_basis = (old.basis is None and new.basis is None) or (
                    old.basis is not None and new.basis is not None
                    and np.array_equal(old.basis, new.basis))
                if moved or not same_basis:
                    x = old.reconstruct(z)
                    if moved:
                        x[V] = 0.0
                    z = new.project(x)
                self.states[name] = np.array(z, dtype=float)
            self.systems = systems
            self._clear_history()
        if _step_seconds(config) != self.step_seconds:
            self.segment_start, self.segment_steps = self.sim_time, 0
        self.config = config

    # -- stepping ----------------------------------------------------------------
    def advance(self, n_steps: int) -> Chunk:
        """March ``n_steps`` Heun steps (fewer if the state diverges: then ``fault`` is set)."""
        if self.fault is not None:
            n_steps = 0
        dt, bound = self.config["dt"], self.config["divergence_bound"]
        reduced, full, valid = {}, {}, n_steps
        for name, system in self.systems.items():
            _, z = integrate(system, self.states[name], n_steps, dt)
            x = system.reconstruct(z)
            with np.errstate(invalid="ignore"):
                bad = ~np.all(np.abs(x) <= bound, axis=1)     # NaN compares False: bad too
            if bad.any() and int(np.argmax(bad)) < valid:
                valid = int(np.argmax(bad))
                why = ("is not finite" if not np.all(np.isfinite(x[valid]))
                       else f"exceeds divergence_bound = {bound:g}")
                self.fault = (f"{name} state diverged at tau = {self.tau + dt * (valid + 1):.2f} "
                              f"(it {why}); the march is stopped, ~/reset restarts it")
            reduced[name], full[name] = z, x
        k = np.arange(1, valid + 1)
        j = self.segment_steps + k
        chunk = Chunk(tau=self.tau + dt * k,
                      sim_time=self.segment_start + self.step_seconds * j,
                      full={n: x[:valid] for n, x in full.items()},
                      reduced={n: z[:valid] for n, z in reduced.items()},
                      segment_start=self.segment_start, step_seconds=self.step_seconds,
                      first=self.segment_steps + 1)
        if valid:
            for name in self.systems:
                self.states[name] = reduced[name][valid - 1].copy()
            self.tau = float(chunk.tau[-1])
            self.segment_steps += valid
            self.steps += valid
            self._remember(chunk)
        return chunk

    # -- running limit-cycle estimate --------------------------------------------
    def _clear_history(self) -> None:
        self._history = collections.deque()

    def _remember(self, chunk: Chunk) -> None:
        self._history.append((chunk.tau, chunk.full))
        while self._history and self._history[0][0][-1] < self.tau - HISTORY_TAU:
            self._history.popleft()

    def lco(self, name: str) -> dict | None:
        """Measurement (march.measure_cycle) over the last half of the window, with
        ``settled``: both halves agree to 0.1 % in pitch and voltage. None before one
        whole cycle."""
        if not self._history:
            return None
        t = np.concatenate([tau for tau, _ in self._history])
        x = np.concatenate([full[name] for _, full in self._history])
        keep = t >= self.tau - HISTORY_TAU
        t, x = t[keep], x[keep]
        case = {k: self.config[k] for k in ("chi", "r", "mounting")}
        middle = 0.5 * (t[0] + t[-1])
        first = measure_cycle(t[t < middle], x[t < middle], **case)
        last = measure_cycle(t[t >= middle], x[t >= middle], **case)
        if last is None:
            last = measure_cycle(t, x, **case)
            if last is None:
                return None
        settled = first is not None and all(
            abs(last[key] - first[key]) <= SETTLED_TOL * abs(last[key])
            for key in ("alpha_deg", "v"))
        return {**last, "settled": bool(settled)}

