"""Heun's explicit second-order Runge-Kutta march with a fixed step (paper Section 4).

Reference implementation (numpy); the API is what every caller uses.
"""
from __future__ import annotations

import numpy as np

from ..model.system import PolynomialSystem


def heun_step(system: PolynomialSystem, x: np.ndarray, dt: float) -> np.ndarray:
    """One Heun step: predictor x + dt F(x), corrector with the mean slope."""
    k1 = system.rhs(x)
    k2 = system.rhs(x + dt * k1)
    return x + 0.5 * dt * (k1 + k2)


def integrate(system: PolynomialSystem, x0: np.ndarray, n_steps: int, dt: float = 0.05,
              record_every: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """March ``n_steps`` Heun steps of ``dt`` from ``x0`` (system coordinates).

    Returns ``(x_end, samples)``, with ``samples[i]`` the state after
    ``(i + 1) * record_every`` steps (shape (n_steps // record_every, n)).
    """
    if n_steps < 0 or record_every < 1:
        raise ValueError("n_steps must be >= 0 and record_every >= 1")
    x = np.array(x0, dtype=float)
    samples = np.empty((n_steps // record_every,) + x.shape)
    for i in range(n_steps):
        x = heun_step(system, x, dt)
        if (i + 1) % record_every == 0:
            samples[(i + 1) // record_every - 1] = x
    return x, samples
