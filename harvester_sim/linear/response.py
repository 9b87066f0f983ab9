"""The linear plant x' = A x + B u: exact sampled march, frequency response, stationary
response to turbulence.

All take a :class:`~harvester_sim.model.PolynomialSystem` (NFOM or any NROM: its linear
part ``a``, its input matrix ``b``) and return full states (reconstructed, x = V z, for
a reduced model).

* :func:`zoh` discretises exactly for inputs held over each step (zero-order hold):
  x_{k+1} = Phi x_k + Gamma u_k with Phi = e^{A dt}, Gamma = int_0^dt e^{A s} ds B.
* :func:`frequency_response` is C (i k I - A)^{-1} B for a sinusoidal input e^{i k tau}.
* :func:`stationary_covariance` solves the Lyapunov equation of the plant driven through
  the Dryden shaping filter, so the variance of every state in stationary turbulence is
  exact, not sampled.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from ..model.parameters import check_real
from ..model.system import GUST, PolynomialSystem
from ..model.turbulence import Dryden


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of the exact zero-order-hold discretisation of x' = A x + B u over dt."""
    dt = check_real("dt", dt, positive=True)
    a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.asarray(b, dtype=float)
    n = a.shape[0]
    b = b.reshape(n, -1)
    m = b.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = scipy.linalg.expm(block * dt)
    return e[:n, :n], e[:n, n:]


def output_matrix(system: PolynomialSystem) -> np.ndarray:
    """(N, n): the full state of the system's own coordinates (I, or V for an NROM)."""
    return system.reconstruct(np.eye(system.n)).T


def linear_march(system: PolynomialSystem, x0: np.ndarray, inputs: np.ndarray,
                 dt: float) -> np.ndarray:
    """Full states after each of len(inputs) steps of dt of the linear plant, exact for
    inputs (steps, m) held over each step; x0 in system coordinates."""
    inputs = np.asarray(inputs, dtype=float).reshape(-1, system.inputs)
    phi, gamma = zoh(system.a, system.b, dt)
    forcing = inputs @ gamma.T
    z = np.array(x0, dtype=float)
    out = np.empty((inputs.shape[0], system.n))
    for k in range(inputs.shape[0]):
        z = phi @ z + forcing[k]
        out[k] = z
    return out @ output_matrix(system).T


def frequency_response(system: PolynomialSystem, k, input: int = GUST) -> np.ndarray:
    """Full-state response per unit sinusoidal input e^{i k tau}, (len(k), N) complex:
    the state is Re[H e^{i k tau}] for the input Re e^{i k tau}."""
    ks = np.atleast_1d(np.asarray(k, dtype=float))
    c = output_matrix(system)
    eye = np.eye(system.n)
    return np.array([c @ np.linalg.solve(1j * kk * eye - system.a, system.b[:, input]) for kk in ks])


def stationary_covariance(system: PolynomialSystem, dryden: Dryden, input: int = GUST) -> np.ndarray:
    """(N, N) covariance of the full state in stationary Dryden turbulence on ``input``
    (the linear plant must be stable): A_aug P + P A_aug^T + G G^T = 0 for the plant in
    series with the shaping filter."""
    if np.linalg.eigvals(system.a).real.max() >= 0.0:
        raise ValueError("the linear plant is unstable at this U* (at or above flutter): "
                         "it has no stationary response")
    af, bf, cf = dryden.shaping_filter()
    n = system.n
    a = np.block([[system.a, system.b[:, [input]] @ cf], [np.zeros((2, n)), af]])
    g = np.vstack([np.zeros((n, 1)), bf])
    p = scipy.linalg.solve_continuous_lyapunov(a, -g @ g.T)
    c = output_matrix(system)
    return c @ p[:n, :n] @ c.T
