"""Heun's explicit second-order Runge-Kutta march with a fixed step (paper Section 4).

:func:`integrate_reference` is the plain numpy transcription (two residuals per step),
kept as the reference the fast path is checked against. :func:`integrate` and
:func:`integrate_batch` march with the compiled kernel of :mod:`.kernel` (numpy
fallback without numba) and agree with the reference to rounding.

Inputs u (the system's ``b`` columns, e.g. the gust and the flap moment) are given per
output step and held constant over it (zero-order hold, both Heun stages see the same
u): ``inputs[i]`` applies to the ``record_every`` steps that end at ``samples[i]``. A
long march can therefore be fed chunk by chunk, each call continuing from the last
state with the next rows of inputs.
"""
from __future__ import annotations

import weakref

import numpy as np

from ..model.system import PolynomialSystem
from .kernel import advance, input_rows, step_operators

_OPERATORS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""system -> {dt: its StepOperators}: a march continued piece by piece (the live node, the
step guard's stretches) builds the operators of a step once, not per piece."""


def _operators(systems: list[PolynomialSystem], dt: float):
    if len(systems) != 1:
        return step_operators(systems, dt)
    by_dt = _OPERATORS.setdefault(systems[0], {})
    if dt not in by_dt:
        if len(by_dt) >= 8:         # sub-step counts come and go: keep the recent few
            del by_dt[next(iter(by_dt))]
        by_dt[dt] = step_operators(systems, dt)
    return by_dt[dt]


def heun_step(system: PolynomialSystem, x: np.ndarray, dt: float,
              u: np.ndarray | None = None) -> np.ndarray:
    """One Heun step: predictor x + dt F(x, u), corrector with the mean slope (u held)."""
    k1 = system.rhs(x, u)
    k2 = system.rhs(x + dt * k1, u)
    return x + 0.5 * dt * (k1 + k2)


def _check(n_steps, dt, record_every):
    if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < 0:
        raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
    if isinstance(record_every, bool) or int(record_every) != record_every or record_every < 1:
        raise ValueError(f"record_every must be an integer >= 1, got {record_every!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
    return int(n_steps), float(dt), int(record_every)


def _state(x0, shape, what="x0"):
    x = np.array(x0, dtype=float)
    if x.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{what} must be finite")
    return x


def _inputs(inputs, n_steps: int, record_every: int, b: int, m: int) -> np.ndarray | None:
    """``inputs`` as (rows, b, m), one row per output step (the last one may be partial);
    a single row (b, m) or (m,) for b = 1 is held over the whole march."""
    if inputs is None:
        return None
    u = np.array(inputs, dtype=float)
    rows = input_rows(n_steps, record_every)
    if u.ndim == 2 and u.shape == (b, m):
        u = np.broadcast_to(u, (rows, b, m))
    if u.shape != (rows, b, m):
        raise ValueError(f"inputs must have shape ({rows}, {b}, {m}) (one row of the {m} "
                         f"inputs per output step of {record_every} steps) or ({b}, {m}), "
                         f"got {np.shape(inputs)}")
    if not np.all(np.isfinite(u)):
        raise ValueError("inputs must be finite")
    return u


def _one_case(inputs):
    """Inputs of one system, (m,) or (rows, m), in the batch layout of :func:`_inputs`."""
    if inputs is None:
        return None
    inputs = np.asarray(inputs, dtype=float)
    return inputs[None] if inputs.ndim == 1 else inputs[:, None]


def integrate_reference(system: PolynomialSystem, x0: np.ndarray, n_steps: int,
                        dt: float = 0.05, record_every: int = 1, *, inputs=None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The reference march: ``n_steps`` Heun steps by :func:`heun_step` (numpy, slow);
    ``inputs`` as for :func:`integrate`."""
    n_steps, dt, record_every = _check(n_steps, dt, record_every)
    x = _state(x0, (system.n,))
    u = _inputs(_one_case(inputs), n_steps, record_every, 1, system.inputs)
    samples = np.empty((n_steps // record_every,) + x.shape)
    for i in range(n_steps):
        x = heun_step(system, x, dt, None if u is None else u[i // record_every, 0])
        if (i + 1) % record_every == 0:
            samples[(i + 1) // record_every - 1] = x
    return x, samples


def integrate(system: PolynomialSystem, x0: np.ndarray, n_steps: int, dt: float = 0.05,
              record_every: int = 1, *, inputs=None, backend: str | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """March ``n_steps`` Heun steps of ``dt`` from ``x0`` (system coordinates).

    Returns ``(x_end, samples)``, with ``samples[i]`` the state after
    ``(i + 1) * record_every`` steps (shape (n_steps // record_every, n)).
    ``inputs``: None (u = 0), one row (m,) held throughout, or (ceil(n_steps /
    record_every), m), row i held over the steps that end at ``samples[i]``.
    ``backend``: None (numba when installed), "numba" or "numpy".
    """
    x_end, samples = integrate_batch([system], np.asarray(x0, dtype=float)[None], n_steps, dt,
                                     record_every, inputs=_one_case(inputs), backend=backend)
    return x_end[0], samples[:, 0]


def march_piece(system: PolynomialSystem, x: np.ndarray, n_steps: int, dt: float,
                record_every: int, inputs: np.ndarray | None = None,
                backend: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`integrate` without its checks, for a march continued piece by piece from
    states it produced (the step guard's stretches): ``x`` (n,) finite, ``inputs`` None
    or (rows, m) finite, one row per output step."""
    ops = _operators([system], dt)
    x = x[None].copy()
    _, samples = advance(ops, _ONE_CASE, x, n_steps, record_every, backend,
                         inputs=None if inputs is None else inputs[:, None], hold=record_every)
    return x[0], samples[:, 0]


_ONE_CASE = np.zeros(1, dtype=np.int64)


def integrate_batch(systems: list[PolynomialSystem], x0: np.ndarray, n_steps: int,
                    dt: float = 0.05, record_every: int = 1, *, inputs=None,
                    backend: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """March a batch of cases (different U*, chi, r, mounting; equal state dimension n).

    ``x0`` is (b, n); ``inputs`` None, (b, m) held throughout, or (ceil(n_steps /
    record_every), b, m) per output step. Returns
    ``(x_end (b, n), samples (n_steps // record_every, b, n))``.
    """
    n_steps, dt, record_every = _check(n_steps, dt, record_every)
    systems = list(systems)
    ops = _operators(systems, dt)
    x = _state(x0, (len(systems), ops.n))
    u = _inputs(inputs, n_steps, record_every, len(systems), ops.inputs)
    _, samples = advance(ops, np.arange(len(systems)), x, n_steps, record_every, backend,
                         inputs=u, hold=record_every)
    return x, samples
