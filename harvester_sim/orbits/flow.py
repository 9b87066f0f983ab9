"""The flow of x' = A x + g s(p x) and its variational equations, for shooting.

A classical fourth-order Runge-Kutta march with ``steps`` equal steps over [0, t] (a
compiled kernel when numba is installed; otherwise, or with ``backend="numpy"``, the same
stages as numpy matrix products, slower and equal to rounding). With ``variational=True`` the monodromy-type matrix
Phi = dx(t)/dx0 is marched with the same stages, using the analytic Jacobian
A + g diag(s'(p x)) p of the polynomial springs (Eq. (fom) or (reduced)): Phi is then
the exact derivative of the discrete map, so Newton on the shooting residual converges
quadratically. RK4 at ``STEP`` = 0.05 closes one NFOM period to about 2e-11 (relative),
five orders below the O(dtau^2) error of Heun at the same step (about 5e-6 in the
amplitudes), which is what lets a test see the march's own error.
"""
from __future__ import annotations

import math

import numpy as np

from ..march.kernel import HAVE_NUMBA, check_backend
from ..model.system import PolynomialSystem

if HAVE_NUMBA:
    from numba import njit
else:                       # the compiled path is then never taken (check_backend)
    def njit(**_):
        """Without numba the decorator leaves the function as it is."""
        return lambda fn: fn

STEP = 0.05
"""Default RK4 step in tau."""


def steps_for(t: float, step: float = STEP) -> int:
    """Number of equal RK4 steps covering ``t`` with steps of at most ``step``."""
    return max(8, int(math.ceil(abs(t) / step)))


@njit(cache=True)
def _springs(y, coeffs, powers, out, dout):
    for i in range(y.shape[0]):
        s = 0.0
        d = 0.0
        for j in range(powers.shape[0]):
            pw = powers[j]
            c = coeffs[i, j]
            s += c * y[i] ** pw
            d += pw * c * y[i] ** (pw - 1)
        out[i] = s
        dout[i] = d


@njit(cache=True)
def _stage(a, g, p, coeffs, powers, x, phi, variational, dx, dphi, y, s, ds, py):
    n = x.shape[0]
    k = g.shape[1]
    for i in range(k):
        acc = 0.0
        for j in range(n):
            acc += p[i, j] * x[j]
        y[i] = acc
    _springs(y, coeffs, powers, s, ds)
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += a[i, j] * x[j]
        for m in range(k):
            acc += g[i, m] * s[m]
        dx[i] = acc
    if variational:
        # J Phi = A Phi + g (s'(p x) * (p Phi))
        dphi[:, :] = a @ phi
        for m in range(k):
            for c in range(n):
                acc = 0.0
                for j in range(n):
                    acc += p[m, j] * phi[j, c]
                py[m, c] = acc * ds[m]
        for i in range(n):
            for m in range(k):
                gim = g[i, m]
                if gim != 0.0:
                    for c in range(n):
                        dphi[i, c] += gim * py[m, c]


@njit(cache=True)
def _rk4(a, g, p, coeffs, powers, x0, t, steps, variational, record):
    n = x0.shape[0]
    k = g.shape[1]
    h = t / steps
    x = x0.copy()
    phi = np.eye(n)
    nv = n if variational else 1
    samples = np.empty((steps + 1 if record else 1, n))
    samples[0] = x
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    q1 = np.empty((nv, nv))
    q2 = np.empty((nv, nv))
    q3 = np.empty((nv, nv))
    q4 = np.empty((nv, nv))
    xs = np.empty(n)
    ps = np.empty((nv, nv))
    y = np.empty(k)
    s = np.empty(k)
    ds = np.empty(k)
    py = np.empty((k, nv))
    for step in range(steps):
        _stage(a, g, p, coeffs, powers, x, phi, variational, k1, q1, y, s, ds, py)
        xs[:] = x + 0.5 * h * k1
        if variational:
            ps[:, :] = phi + 0.5 * h * q1
        _stage(a, g, p, coeffs, powers, xs, ps, variational, k2, q2, y, s, ds, py)
        xs[:] = x + 0.5 * h * k2
        if variational:
            ps[:, :] = phi + 0.5 * h * q2
        _stage(a, g, p, coeffs, powers, xs, ps, variational, k3, q3, y, s, ds, py)
        xs[:] = x + h * k3
        if variational:
            ps[:, :] = phi + h * q3
        _stage(a, g, p, coeffs, powers, xs, ps, variational, k4, q4, y, s, ds, py)
        x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if variational:
            phi += (h / 6.0) * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
        if record:
            samples[step + 1] = x
    return x, phi, samples


def _rk4_numpy(a, g, p, coeffs, powers, x0, t, steps, variational, record):
    """:func:`_rk4` with the stages as matrix products (the fallback without numba)."""
    h = t / steps

    def stage(x, phi):
        y = p @ x
        s = (coeffs * y[:, None] ** powers).sum(axis=1)
        dx = a @ x + g @ s
        if not variational:
            return dx, None
        ds = (powers * coeffs * y[:, None] ** (powers - 1)).sum(axis=1)
        return dx, a @ phi + g @ (ds[:, None] * (p @ phi))

    x = x0.copy()
    phi = np.eye(x.size) if variational else None
    samples = np.empty((steps + 1 if record else 1, x.size))
    samples[0] = x
    for step in range(steps):
        k1, q1 = stage(x, phi)
        k2, q2 = stage(x + 0.5 * h * k1, phi + 0.5 * h * q1 if variational else None)
        k3, q3 = stage(x + 0.5 * h * k2, phi + 0.5 * h * q2 if variational else None)
        k4, q4 = stage(x + h * k3, phi + h * q3 if variational else None)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if variational:
            phi = phi + (h / 6.0) * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
        if record:
            samples[step + 1] = x
    return x, phi, samples


def _arrays(system: PolynomialSystem):
    return (np.ascontiguousarray(system.a), np.ascontiguousarray(system.g),
            np.ascontiguousarray(system.p), np.ascontiguousarray(system.coeffs),
            np.asarray(system.powers, dtype=np.int64))


def flow(system: PolynomialSystem, x0, t: float, *, steps: int | None = None,
         variational: bool = False, record: bool = False, backend: str | None = None):
    """March ``x0`` over ``t`` time units with RK4.

    Returns ``(x_t, phi, samples)``: ``phi`` = dx_t/dx0 (n, n) when ``variational`` (else
    None), ``samples`` (steps + 1, n) the states at the step points when ``record`` (else
    None). ``steps`` defaults to :func:`steps_for` (t). ``backend``: None (numba when
    installed), "numba" or "numpy".
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (system.n,):
        raise ValueError(f"x0 must have shape ({system.n},), got {x0.shape}")
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"integration time must be finite and >= 0, got {t!r}")
    steps = steps_for(t) if steps is None else int(steps)
    if steps < 1:
        raise ValueError("steps must be >= 1")
    march = _rk4 if check_backend(backend) == "numba" else _rk4_numpy
    x, phi, samples = march(*_arrays(system), np.ascontiguousarray(x0), float(t), steps,
                            bool(variational), bool(record))
    return x, (phi if variational else None), (samples if record else None)
