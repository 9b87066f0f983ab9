"""Matrix-free Fréchet operators of Eq. (taylor) projected on the basis, Eq. (reduced).

    F(x) = A x + B(x, x)/2 + C(x, x, x)/6 + ...,   C_r(y1, y2, y3) = W^T C(V y1, V y2, V y3)

Only directional derivatives of the residual F along combinations of the basis vectors
are taken, so no tensor is assembled in the full space. Along a direction d

    B(d, d)    = (F(hd) - 2 F(0) + F(-hd)) / h^2
    C(d, d, d) = (F(2hd) - 2 F(hd) + 2 F(-hd) - F(-2hd)) / (2 h^3)

both exact for a cubic F, and the off-diagonal entries follow by polarisation. C_r is
symmetric in its three arguments, so only the entries with i <= j <= k are formed and
stored (q(q+1)(q+2)/6 of them instead of q^3).
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations_with_replacement
from typing import Callable

import numpy as np

Residual = Callable[[np.ndarray], np.ndarray]

DEFAULT_STEP = 0.5
"""Step along each (unnormalised) basis direction: the stencils are exact for a cubic,
so a step of order one keeps the cancellation of the linear part small."""


def _check(V, W, step):
    V, W = np.asarray(V, dtype=float), np.asarray(W, dtype=float)
    if V.ndim != 2 or V.shape != W.shape:
        raise ValueError(f"V and W must be (N, q) of equal shape, got {V.shape} and {W.shape}")
    if not np.isfinite(step) or step <= 0.0:
        raise ValueError(f"step must be > 0, got {step!r}")
    return V, W


def quadratic_operator(residual: Residual, V, W, step: float = DEFAULT_STEP) -> np.ndarray:
    """B_r[l, i, j] = (W^T B(V e_i, V e_j))_l, by central differences and polarisation
    B(a, b) = (B(a+b, a+b) - B(a-b, a-b)) / 4. For this model it vanishes identically
    (the residual is odd in x)."""
    V, W = _check(V, W, step)
    q = V.shape[1]
    pairs = list(combinations_with_replacement(range(q), 2))
    signs = np.array([1.0, -1.0])
    dirs = np.array([V[:, i] + s * V[:, j] for i, j in pairs for s in signs])     # (2P, N)
    f0 = residual(np.zeros(V.shape[0]))
    second = (residual(step * dirs) - 2.0 * f0 + residual(-step * dirs)) / step ** 2
    second = (second @ W).reshape(len(pairs), 2, q)
    out = np.empty((q, q, q))
    for t, (i, j) in enumerate(pairs):
        out[:, i, j] = out[:, j, i] = (second[t, 0] - second[t, 1]) / 4.0
    return out


@dataclass(frozen=True, eq=False)
class SymmetricCubic:
    """C_r stored by its independent entries: ``values[:, t]`` = C_r(e_i, e_j, e_k) for
    the t-th triple i <= j <= k of ``triples``."""

    triples: np.ndarray     # (T, 3) int
    values: np.ndarray      # (q, T)

    @property
    def q(self) -> int:
        """Number of reduced coordinates."""
        return self.values.shape[0]

    @property
    def multiplicity(self) -> np.ndarray:
        """Number of distinct orderings of each triple (1, 3 or 6)."""
        i, j, k = self.triples.T
        return np.where((i == j) & (j == k), 1.0, np.where((i == j) | (j == k), 3.0, 6.0))

    def __call__(self, z: np.ndarray) -> np.ndarray:
        """C_r(z, z, z)/6, the cubic term of Eq. (reduced), batched over leading axes."""
        z = np.asarray(z, dtype=float)
        i, j, k = self.triples.T
        mono = z[..., i] * z[..., j] * z[..., k] * (self.multiplicity / 6.0)
        return mono @ self.values.T

    def dense(self) -> np.ndarray:
        """The full (q, q, q, q) tensor C_r[l, i, j, k], for checks and display."""
        q = self.q
        out = np.empty((q, q, q, q))
        for t, (i, j, k) in enumerate(self.triples):
            for a, b, c in {(i, j, k), (i, k, j), (j, i, k), (j, k, i), (k, i, j), (k, j, i)}:
                out[:, a, b, c] = self.values[:, t]
        return out


def cubic_operator(residual: Residual, V, W, step: float = DEFAULT_STEP) -> SymmetricCubic:
    """C_r of Eq. (reduced) from third directional differences of ``residual`` along
    the basis (``residual`` batched over leading axes, e.g. ``PolynomialSystem.rhs``).

    Polarisation: C(a, b, c) = [C(s++) - C(s+-) - C(s-+) + C(s--)] / 24 with
    s(+-) = a + b - c etc. and C(d) = C(d, d, d); it holds for repeated indices too.
    """
    V, W = _check(V, W, step)
    q = V.shape[1]
    triples = np.array(list(combinations_with_replacement(range(q), 3)), dtype=int)
    signs = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=float)
    weight = np.array([1.0, -1.0, -1.0, 1.0])
    i, j, k = triples.T
    dirs = (V[:, i].T[:, None, :] + signs[None, :, 0, None] * V[:, j].T[:, None, :]
            + signs[None, :, 1, None] * V[:, k].T[:, None, :])                     # (T, 4, N)
    h = step
    third = (residual(2 * h * dirs) - 2.0 * residual(h * dirs)
             + 2.0 * residual(-h * dirs) - residual(-2 * h * dirs)) / (2.0 * h ** 3)
    values = np.einsum("tsn,s,nl->lt", third, weight, W) / 24.0
    values.setflags(write=False)
    return SymmetricCubic(triples=triples, values=values)
