"""The node's march: one system, or the NFOM and the NROM in lockstep, step by step.

ROS-free. ``LiveMarch`` owns the systems, their states, the dimensionless time tau and
the simulated time, and applies parameter changes between steps:

* U*, r, treatment, u_ref, basis: the new system continues from the current state (a
  reduced state is carried through the full state, z' = W'^T V z, when the basis changes);
* chi: the same, the voltage included (same transducer, its capacitor keeps its charge);
* mounting: the mechanical and aerodynamic states are kept and the voltage is set to 0
  (the transducer moved to another degree of freedom starts discharged);
* dt, omega_alpha, divergence_bound: only the stepping changes.

Every output step of dt is marched as the sub-steps that keep Heun inside its stability
region for the current spectrum and amplitude (:mod:`harvester_sim.march.stability`):
one wherever dt is stable (the paper's dtau = 0.05 in its cases), more for a stiff case
(a small r, a large amplitude at a small U*), always on the same output grid.

Simulated time is piecewise uniform: within a segment of constant step length
h = dt / (U* omega_alpha) step j lies at segment_start + j h (an integer j, never a running
sum), and a change of U*, dt or omega_alpha starts a new segment at the current time, so a
run with changing U* still maps tau to wall seconds exactly (tau = U* omega_alpha t).

The inputs u = (w_g, u_delta) (:data:`~harvester_sim.model.system.INPUT_NAMES`) are the
held ``command`` plus, with ``gust_model: dryden``, the node's own turbulence (one value of
:class:`~harvester_sim.model.turbulence.DrydenGenerator` per output step, at the step dt
in tau), each held over its output step and all its sub-steps (zero-order hold); every
model gets the same u through its own B. A change of a gust_* parameter starts the
sequence of ``gust_seed`` afresh; a change of dt continues from the filter state and the
random stream at the new step; U* does not enter (the turbulence is generated in tau, its intensity is per U).
``records`` receives a :class:`Record` wherever what the march applies changes (the held
command, the sub-steps of a model), on every change of the configuration and on every
reset: with the logged configuration these repeat the march exactly
(``advance(n, substeps=...)``, :mod:`harvester_sim.logs.resimulate`).

``advance(n, ahead=k)`` marches up to k steps beyond the n it returns and hands them out
to the next calls: one march of many steps costs about what a march of a few does. What
the march shows (states, times, records, history, fault) is that of the steps handed out;
a change, a new command or a reset drops the steps marched ahead, and the guards, the
records and the turbulence continue from the last step handed out.

The running limit-cycle estimate (:meth:`LiveMarch.lco`) applies the package's one rule
(:func:`harvester_sim.march.measure.settled_cycle`, the same as the log comparison) to the
recent history of the march: the last HISTORY_TAU (or HISTORY_CYCLES of the cycle last
measured, where that is shorter), kept at HISTORY_SAMPLES states a period of the fastest
oscillation in the spectra the step guard last used (every output step, when faster).
The rule reads whole cycles only, so the estimate is evaluated again once per completed
cycle (an upward zero crossing of the cycle's reference, with SETTLE_SAMPLES remembered
after it for the interpolants there) and otherwise repeated; a response with no cycle
(decayed, or before its first) is evaluated at every call.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from ..march import initial_state, integrate
from ..march.measure import WINDOW_TAU, settled_cycle
from ..march.stability import StabilityError, StepGuard, march_stable
from ..model import Harvester, nfom
from ..model.system import ALPHA, GUST, INPUT_NAMES, PolynomialSystem, V
from ..model.turbulence import Dryden, DrydenGenerator
from .history import History
from .parameters import GUST_KEYS, MODEL_KEYS, check

REBUILD_KEYS = ("u_star", "chi", "r", "mounting", "treatment", "basis", "u_ref")
HISTORY_TAU = 1.5 * WINDOW_TAU
"""Length (in tau) of the history the running limit-cycle estimate reads: the paper's
measurement block (1000 tau, ~13 cycles at U* = 7) and the cycles before it."""
HISTORY_CYCLES = 40
"""... or this many cycles, where that is shorter (a fast cycle: 1 tau at U* = 1)."""
HISTORY_SAMPLES = 32
"""States remembered a period of the fastest mode (every output step, when it is faster)."""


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


@dataclass(frozen=True)
class Record:
    """From step ``step`` on (after ``step`` steps of the run, at ``sim_time`` and ``tau``)
    the march applies the held ``command`` (one value per input, turbulence excluded) with
    ``substeps`` {model: Heun sub-steps per output step}; ``reset``: the state was reset
    to the initial condition here."""

    step: int
    sim_time: float
    tau: float
    command: tuple[float, ...]
    substeps: dict
    reset: bool = False


class Chunk:
    """The steps marched by one ``advance``: times (n,) and, per model, states.

    Step i lies at ``sim_time[i] = segment_start + step_seconds * (first + i)`` (``first``:
    the segment step number of the first step); ``block`` is the chunk of the steps
    marched together that these were handed out of.
    """

    __slots__ = ("_arrays", "_parent", "_start", "_n", "segment_start", "step_seconds",
                 "first", "block")

    def __init__(self, tau: np.ndarray, sim_time: np.ndarray, full: dict, reduced: dict,
                 segment_start: float = 0.0, step_seconds: float = 0.0, first: int = 0,
                 block: Chunk | None = None):
        self._arrays = (tau, sim_time, full, reduced)
        self._parent, self._start, self._n = None, 0, tau.size
        self.segment_start, self.step_seconds, self.first = segment_start, step_seconds, first
        self.block = block

    @property
    def tau(self) -> np.ndarray:
        """tau of each step (n,)."""
        return self._views()[0]

    @property
    def sim_time(self) -> np.ndarray:
        """Simulated seconds of each step (n,)."""
        return self._views()[1]

    @property
    def full(self) -> dict[str, np.ndarray]:
        """Model -> (n, 15) reconstructed full states."""
        return self._views()[2]

    @property
    def reduced(self) -> dict[str, np.ndarray]:
        """Model -> (n, q) the system's own coordinates."""
        return self._views()[3]

    def __len__(self) -> int:
        return self._n

    def rows(self, start: int, stop: int) -> "Chunk":
        """Steps ``start`` to ``stop`` (rows of this chunk) as a chunk of their own. Its
        arrays are views sliced when first read: a tick hands steps out and, their samples
        encoded with the block's, seldom reads them."""
        start, stop, _ = slice(start, stop).indices(self._n)
        chunk = Chunk.__new__(Chunk)
        chunk._arrays, chunk._parent = None, self
        chunk._start, chunk._n = start, max(0, stop - start)
        chunk.segment_start, chunk.step_seconds = self.segment_start, self.step_seconds
        chunk.first, chunk.block = self.first + start, None
        return chunk

    def _views(self) -> tuple:
        if self._arrays is None:
            tau, sim_time, full, reduced = self._parent._views()
            part = slice(self._start, self._start + self._n)
            self._arrays = (tau[part], sim_time[part], {n: x[part] for n, x in full.items()},
                            {n: z[part] for n, z in reduced.items()})
        return self._arrays


@dataclass
class _Ahead:
    """Steps marched beyond those :meth:`LiveMarch.advance` has handed out, and what the
    march needs to continue from the last one handed out instead."""

    chunk: Chunk                  # every step of the block
    fault: str | None             # the march's fault once the last step is handed out
    traces: dict                  # model -> [(row, count, m)]: march_stable's stretches
    guards: dict                  # the step guards as they were before the block
    recorded: tuple | None        # LiveMarch._recorded as of the steps handed out
    turbulence: dict | None       # the turbulence generator's state before the block
    records: list = field(default_factory=list)    # the block's, not yet handed out
    tau: list = field(default_factory=list)        # chunk.tau as floats, for the hand-out
    handed: int = 0               # rows handed out

    @property
    def left(self) -> int:
        return len(self.chunk) - self.handed


class LiveMarch:
    """The real-time march (see the module docstring for the change rules).

    Parameters
    ----------
    config : dict
        The node's parameters (:func:`harvester_sim.live.parameters.defaults` and
        changes); the keys of :data:`~harvester_sim.live.parameters.MODEL_KEYS` are read.
    systems : dict, optional
        {model name: PolynomialSystem} already built for ``config``.

    Examples
    --------
    >>> from harvester_sim.live.march import LiveMarch
    >>> from harvester_sim.live.parameters import defaults
    >>> march = LiveMarch(defaults())
    >>> chunk = march.advance(1400)          # at U* = 7, omega_alpha = 10: one second
    >>> len(chunk), round(march.sim_time, 9), march.tau, chunk.full["nfom"].shape
    (1400, 1.0, 70.0, (1400, 15))
    """

    def __init__(self, config: dict, systems: dict[str, PolynomialSystem] | None = None):
        self.config = checked_config(config)
        self.systems = systems or build_systems(self.config)
        self.tau = 0.0
        self.segment_start, self.segment_steps = 0.0, 0
        self.steps = 0
        self.command = np.zeros(len(INPUT_NAMES))
        self.records: list[Record] = []
        self._recorded = None
        self._turbulence = self._new_turbulence()
        self._guards = self._new_guards()
        self._ahead: _Ahead | None = None
        self._undisturbed = 0            # steps handed out since a change dropped a block
        self.reset()

    # -- state -----------------------------------------------------------------
    @property
    def config(self) -> dict:
        """The march's keys of the node's parameters, as last applied."""
        return self._config

    @config.setter
    def config(self, config: dict) -> None:
        self._config = config
        self.step_seconds = _step_seconds(config)     # dtau / (U* omega_alpha), per step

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

    @property
    def substeps(self) -> dict[str, int]:
        """Heun sub-steps per output step of each model at the moment (those of the last
        step handed out, while steps marched ahead wait)."""
        ahead = self._ahead
        if ahead is None:
            return {name: guard.m for name, guard in self._guards.items()}
        if ahead.handed == 0:
            return {name: guard.m for name, guard in ahead.guards.items()}
        row = ahead.handed - 1
        return {name: next(m for pos, count, m in trace if pos <= row < pos + count)
                for name, trace in ahead.traces.items()}

    def _new_guards(self) -> dict[str, StepGuard]:
        return {name: StepGuard(s, self.config["dt"]) for name, s in self.systems.items()}

    def _new_turbulence(self) -> DrydenGenerator | None:
        if self.config["gust_model"] == "none":
            return None
        return Dryden(self.config["gust_intensity"], self.config["gust_length_scale"]).generator(
            self.config["dt"], self.config["gust_seed"])

    def reset(self) -> None:
        """Back to the paper's initial condition; tau and the clock keep running forward
        (and so do the command and the turbulence: they are the air, not the wing)."""
        self._drop_ahead(changed=True)
        self.states = {name: initial_state(s) for name, s in self.systems.items()}
        self.fault: str | None = None
        self._clear_history()
        self._record(0, self.substeps, reset=True)

    def set_command(self, command) -> None:
        """Hold ``command`` (one value per input) from the next step on."""
        command = np.array(command, dtype=float).reshape(len(INPUT_NAMES))
        if not np.all(np.isfinite(command)):
            raise ValueError(f"command must be finite, got {command.tolist()}")
        if not np.array_equal(command, self.command):
            self._drop_ahead(changed=True)
        self.command = command

    def _record(self, offset: int, substeps: dict, *, force: bool = False,
                reset: bool = False) -> None:
        """Append a Record for the step ``offset`` steps from now, if anything changed."""
        key = (tuple(self.command.tolist()), tuple(substeps.items()))
        if force or reset or key != self._recorded:
            self._recorded = key
            self.records.append(Record(
                step=self.steps + offset,
                sim_time=self.segment_start + self.step_seconds * (self.segment_steps + offset),
                tau=self.tau + self.config["dt"] * offset, command=key[0],
                substeps=dict(substeps), reset=reset))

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
        self._drop_ahead(changed=True)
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
        dt_changed = config["dt"] != self.config["dt"]
        gust_changed = any(config[k] != self.config[k] for k in GUST_KEYS)
        if _step_seconds(config) != self.step_seconds:
            self.segment_start, self.segment_steps = self.sim_time, 0
        self.config = config
        if gust_changed:
            self._turbulence = self._new_turbulence()
        elif dt_changed and self._turbulence is not None:   # the same realisation, new step
            self._turbulence = DrydenGenerator.from_state({**self._turbulence.state(),
                                                           "dt": config["dt"]})
        if systems is not None or dt_changed:
            self._guards = self._new_guards()
        self._record(0, self.substeps, force=True)

    # -- stepping ----------------------------------------------------------------
    def warm_up(self) -> None:
        """Load the compiled march kernels of every model, without and with inputs
        (numba loads each from its cache on first use, 0.2-1.6 s in a new process), so
        that neither the first tick nor the first command stalls; nothing of the march
        changes."""
        from ..march.kernel import warm_up
        warm_up(list(self.systems.values()), self.config["dt"], inputs=True)

    def advance(self, n_steps: int, substeps: dict[str, int] | None = None, *,
                ahead: int = 0) -> Chunk:
        """March ``n_steps`` steps of dt (fewer if the state diverges: then ``fault`` is set),
        with the inputs held over each step (module doc). ``substeps`` {model: m}: march
        every step as exactly m Heun sub-steps instead of the step guard's choice (to
        repeat a logged run from its records).

        ``ahead``: march up to this many steps more while at it, and hand them out to the
        next calls (one march of many steps costs about what one of a few does). What the
        march shows (states, times, records, history, fault) is always that of the steps
        handed out; a change, a new command or a reset drops the steps marched ahead, and
        the march continues from the last step handed out. Up to ``ahead`` more are marched
        only once as many have been handed out undisturbed since the last drop, so that a
        march changed every few steps marches no more than it hands out.
        """
        block = self._ahead
        if substeps is not None or block is None or (block.left < n_steps and block.fault is None):
            self._drop_ahead()
            more = 0 if substeps is not None else min(ahead, self._undisturbed)
            self._ahead = self._march(n_steps + more, substeps)
        return self._hand_out(n_steps)

    def _march(self, n_steps: int, substeps: dict[str, int] | None) -> _Ahead:
        """March ``n_steps`` from the last step handed out, as a block to hand out."""
        if self.fault is not None:
            n_steps = 0
        dt, bound = self.config["dt"], self.config["divergence_bound"]
        guards = {name: copy.copy(guard) for name, guard in self._guards.items()}
        u, turbulence = self._inputs(n_steps)
        reduced, full, valid, traces, fault = {}, {}, n_steps, {}, None
        for name, system in self.systems.items():
            traces[name] = []
            try:
                if substeps is None:
                    _, z, _ = march_stable(system, self.states[name], n_steps, dt,
                                           self._guards[name], bound=bound, inputs=u,
                                           trace=traces[name])
                else:
                    m = int(substeps[name])
                    with np.errstate(over="ignore", invalid="ignore"):
                        z = integrate(system, self.states[name], n_steps * m, dt / m,
                                      record_every=m, inputs=u)[1]
            except StabilityError as exc:
                z = exc.samples if exc.samples is not None else np.zeros((0, system.n))
                valid = min(valid, z.shape[0])
                fault = (f"{name} cannot be marched on from tau = "
                         f"{self.tau + dt * z.shape[0]:.2f}: {exc}"
                         f"{self._own_growth(name)}; the march is stopped, ~/reset "
                         "restarts it")
            x = system.reconstruct(z)
            # march_stable stops at its first state outside the bound: only its last can be
            first = max(z.shape[0] - 1, 0) if substeps is None else 0
            inside = (np.abs(x[first:]) <= bound).all(axis=1)     # NaN compares False: outside
            if not inside.all() and first + int(np.argmin(inside)) < valid:
                valid = first + int(np.argmin(inside))
                why = ("is not finite" if not np.all(np.isfinite(x[valid]))
                       else f"exceeds divergence_bound = {bound:g}")
                fault = (f"{name} state diverged at tau = {self.tau + dt * (valid + 1):.2f} "
                         f"(it {why}){self._own_growth(name)}; the march is stopped, "
                         "~/reset restarts it")
            reduced[name], full[name] = z, x
        k = np.arange(1, valid + 1)
        chunk = Chunk(tau=self.tau + dt * k,
                      sim_time=self.segment_start + self.step_seconds * (self.segment_steps + k),
                      full={n: x[:valid] for n, x in full.items()},
                      reduced={n: z[:valid] for n, z in reduced.items()},
                      segment_start=self.segment_start, step_seconds=self.step_seconds,
                      first=self.segment_steps + 1)
        if valid < n_steps and turbulence is not None:   # drawn for the steps marched only
            self._turbulence = DrydenGenerator.from_state(turbulence)
            self._turbulence.sample(valid)
        self._stage_history(chunk)
        block = _Ahead(chunk, fault, traces, guards, self._recorded, turbulence,
                       tau=chunk.tau.tolist())
        if substeps is None:       # the block's records wait until their steps are handed out
            kept, self.records = self.records, block.records
            self._record_runs(traces, valid)
            self.records = kept
        return block

    def _hand_out(self, n_steps: int) -> Chunk:
        """The next ``n_steps`` steps of the block (fewer where it ends on a fault), made
        the march's own: its states, times, records and history."""
        block = self._ahead
        start = block.handed
        block.handed = min(start + n_steps, len(block.chunk))
        chunk = block.chunk.rows(start, block.handed)
        chunk.block = block.chunk
        valid = len(chunk)
        if valid:
            last = block.handed - 1
            for name, z in block.chunk.reduced.items():
                self.states[name] = z[last].copy()
            self._history.commit(block.handed)
            self.tau = block.tau[last]
            self.segment_steps += valid
            self.steps += valid
            self._undisturbed += valid
        while block.records and block.records[0].step < self.steps:
            record = block.records.pop(0)
            self.records.append(record)
            block.recorded = (record.command, tuple(record.substeps.items()))
        if block.left == 0:
            self._ahead = None
            if block.fault is not None:
                self.fault = block.fault
        return chunk

    def _drop_ahead(self, *, changed: bool = False) -> None:
        """Forget the steps marched ahead: the guards, the records and the turbulence
        continue from the last step handed out. ``changed``: for a change of the march
        (the next blocks grow again from nothing)."""
        if changed:
            self._undisturbed = 0
        block, self._ahead = self._ahead, None
        if block is None:
            return
        self._guards, self._recorded = block.guards, block.recorded
        if block.turbulence is not None:
            self._turbulence = DrydenGenerator.from_state(block.turbulence)
            self._turbulence.sample(block.handed)

    def _inputs(self, n_steps: int) -> tuple[np.ndarray | None, dict | None]:
        """(u for the next ``n_steps`` steps: None for u = 0, one held row, or one row per
        step with turbulence; the turbulence generator's state before it drew them)."""
        if self._turbulence is None:
            return (self.command.copy() if self.command.any() else None), None
        before = self._turbulence.state()
        u = np.tile(self.command, (n_steps, 1))
        u[:, GUST] += self._turbulence.sample(n_steps)
        return u, before

    def _record_runs(self, traces: dict, valid: int) -> None:
        """Records for the runs of constant sub-steps of the first ``valid`` steps."""
        starts = sorted({pos for trace in traces.values() for pos, _, _ in trace if pos < valid})
        for start in starts:
            self._record(start, {name: next(m for pos, count, m in trace
                                            if pos <= start < pos + count)
                                 for name, trace in traces.items()})

    def _own_growth(self, name: str) -> str:
        """Why a divergence is the model's own, not the step's (the step is guarded)."""
        return (f"; every step was inside Heun's stability region, so the growth is the "
                f"model's own (max Re eig of its linear part: {self.flutter_margin(name):+.3g})")

    # -- running limit-cycle estimate --------------------------------------------
    def _clear_history(self) -> None:
        self._history = History(self.systems)
        self._period = None                      # of the cycle last measured
        self._estimates: dict[str, tuple] = {}   # model -> (cycles, estimate) last evaluated

    def _reference(self) -> int:
        """The column whose upward zero crossings delimit the cycles (as the rule's)."""
        return V if self.config["mounting"] != "none" else ALPHA

    def _horizon(self) -> float:
        """tau of history kept."""
        return HISTORY_TAU if self._period is None else min(HISTORY_TAU,
                                                            HISTORY_CYCLES * self._period)

    def _stage_history(self, block: Chunk) -> None:
        """What the history keeps of a block marched from the last step handed out: every
        state whose global step count is a multiple of the stride, remembered as its step
        is handed out (:class:`~harvester_sim.live.history.History`)."""
        fastest = max(guard.fastest for guard in self._guards.values())
        spacing = 2 * np.pi / fastest / HISTORY_SAMPLES if fastest > 0 else HISTORY_TAU
        stride = max(1, int(spacing / self.config["dt"]))
        self._history.forget_before(self.tau - HISTORY_TAU)
        self._history.stage(block.tau, block.full, first=(-self.steps - 1) % stride,
                            stride=stride, reference=self._reference())

    def lco(self, name: str) -> dict | None:
        """The running estimate of model ``name``: :func:`~harvester_sim.march.measure.
        settled_cycle` on the history (the settled tail, else the last cycles), with
        ``status``, ``settled`` and ``period_two``; a response below the decay floor is
        "decayed" only where the rest state is stable (else "growing"). None before one
        whole cycle (unless decayed)."""
        if not len(self._history):
            return None
        cycles, estimate = self._estimates.get(name, (None, None))
        if cycles == self._history.cycles and estimate is not None and estimate["period"]:
            return estimate                  # a cycle's estimate holds until the next cycle
        estimate = self._evaluate(name)
        self._estimates[name] = (self._history.cycles, estimate)
        return estimate

    def _evaluate(self, name: str) -> dict | None:
        """:meth:`lco` evaluated on the history as it is."""
        t, x = self._history.tau, self._history.full(name)
        keep = slice(int(np.searchsorted(t, self.tau - self._horizon())), None)   # t increases
        case = {k: self.config[k] for k in ("chi", "r", "mounting")}
        found = settled_cycle(t[keep], x[keep], **case)
        if found["measure"] is not None and found["measure"]["period"]:
            self._period = found["measure"]["period"]
        status = found["status"]
        if status == "decayed" and self.flutter_margin(name) >= 0:
            status = "growing"              # at rest, but the rest state is unstable
        flags = {"status": status, "settled": status == "settled",
                 "period_two": status == "period-two"}
        return None if found["measure"] is None else {**found["measure"], **flags}
