"""The one system type shared by the NFOM and every NROM.

Both models have the form (DESIGN.md; Eqs. (fom) and (reduced))

    x' = A x + sum_k g_k s_k(p_k . x) + B u(tau),     s_k(y) = sum_j c_kj y**powers[j]

with each polynomial spring acting along one coordinate: ``p`` (k, n) picks the
coordinate, ``g`` (n, k) is the column of -M^-1 lifted to the state (projected by W^T
for a reduced model), ``coeffs`` (k, len(powers)) the spring polynomial. ``b`` (n, m) is
the input matrix of the external inputs u = (w_g, u_delta) (:data:`INPUT_NAMES`; W^T B
for a reduced model), see :func:`harvester_sim.model.input_matrix`. Everything downstream
(march, measurement, node, log, orbits, linear analyses) takes a ``PolynomialSystem`` and
never asks which model it is.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

# Layout of the full (NFOM) state x = (xi, alpha, delta, xi', alpha', delta', w1..w8, v).
XI, ALPHA, DELTA = 0, 1, 2
XI_DOT, ALPHA_DOT, DELTA_DOT = 3, 4, 5
LAGS = slice(6, 14)
V = 14
FULL_STATE_NAMES = ("xi", "alpha", "delta", "xi_dot", "alpha_dot", "delta_dot",
                    "w1", "w2", "w3", "w4", "w5", "w6", "w7", "w8", "v")
# The external inputs u, columns of B: the gust w_g = (vertical gust velocity, positive
# up)/U and the flap hinge moment u_delta = M_delta / K_delta (see model.nfom).
GUST, FLAP_MOMENT = 0, 1
INPUT_NAMES = ("gust", "flap_moment")


@dataclass(frozen=True, eq=False)
class PolynomialSystem:
    """x' = A x + g s(p x): a linear part plus polynomial springs.

    Parameters
    ----------
    a : (n, n) linear operator (the Jacobian at the origin).
    g : (n, k) spring input columns.
    p : (k, n) spring coordinate rows.
    coeffs : (k, len(powers)) polynomial coefficients of each spring.
    powers : odd powers of the spring polynomials (3, 5 for Eq. (nonlin)).
    basis : (N, n) reconstruction x_full = basis @ z; identity (None) for the NFOM.
    projector : (n, N) projection z = projector @ x_full (W^T for an NROM); None for the NFOM.
    info : case description (model, u_star, mounting, chi, r, ...), for logs and output.
    b : (n, m) input matrix of x' = ... + B u; None for a system without inputs (m = 0).
    """

    a: np.ndarray
    g: np.ndarray
    p: np.ndarray
    coeffs: np.ndarray
    powers: tuple[int, ...] = (3, 5)
    basis: np.ndarray | None = None
    projector: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    b: np.ndarray | None = None

    def __post_init__(self):
        a = np.asarray(self.a, dtype=float)
        n = a.shape[0]
        if a.shape != (n, n):
            raise ValueError(f"A must be square, got shape {a.shape}")
        g = np.asarray(self.g, dtype=float).reshape(n, -1)
        k = g.shape[1]
        p = np.asarray(self.p, dtype=float).reshape(k, n)
        coeffs = np.asarray(self.coeffs, dtype=float).reshape(k, len(self.powers))
        b = np.zeros((n, 0)) if self.b is None else np.asarray(self.b, dtype=float).reshape(n, -1)
        for name, value in (("a", a), ("g", g), ("p", p), ("coeffs", coeffs), ("b", b)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if self.basis is not None:
            basis = np.asarray(self.basis, dtype=float)
            if basis.ndim != 2 or basis.shape[1] != n:
                raise ValueError(f"basis must have shape (N, {n}), got {basis.shape}")
            basis.setflags(write=False)
            object.__setattr__(self, "basis", basis)
        if self.projector is not None:
            proj = np.asarray(self.projector, dtype=float)
            if proj.shape != (n, self.full_dim):
                raise ValueError(f"projector must have shape ({n}, {self.full_dim}), got {proj.shape}")
            proj.setflags(write=False)
            object.__setattr__(self, "projector", proj)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.a.shape[0]

    @property
    def inputs(self) -> int:
        """Number of external inputs m (columns of B)."""
        return self.b.shape[1]

    @property
    def full_dim(self) -> int:
        """Dimension of the reconstructed full state."""
        return self.n if self.basis is None else self.basis.shape[0]

    def springs(self, y: np.ndarray) -> np.ndarray:
        """s_k(y_k) for spring coordinates ``y`` of shape (..., k)."""
        out = np.zeros_like(y)
        for j, power in enumerate(self.powers):
            out = out + self.coeffs[:, j] * y ** power
        return out

    def springs_derivative(self, y: np.ndarray) -> np.ndarray:
        """s_k'(y_k), for the analytic Jacobian."""
        out = np.zeros_like(y)
        for j, power in enumerate(self.powers):
            out = out + power * self.coeffs[:, j] * y ** (power - 1)
        return out

    def nonlinear(self, x: np.ndarray) -> np.ndarray:
        """The polynomial part f(x), batched over leading axes of ``x`` (..., n)."""
        return self.springs(x @ self.p.T) @ self.g.T

    def rhs(self, x: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """The residual F(x) = A x + f(x) (+ B u) of Eq. (fom) or (reduced); ``x`` is
        (..., n), the inputs ``u`` (..., m) or None for u = 0."""
        x = np.asarray(x, dtype=float)
        out = x @ self.a.T + self.nonlinear(x)
        return out if u is None else out + np.asarray(u, dtype=float) @ self.b.T

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """dF/dx at ``x`` (..., n) -> (..., n, n); analytic, from the springs."""
        x = np.asarray(x, dtype=float)
        d = self.springs_derivative(x @ self.p.T)          # (..., k)
        return self.a + np.einsum("ik,...k,kj->...ij", self.g, d, self.p)

    def reconstruct(self, z: np.ndarray) -> np.ndarray:
        """Full state from the system's own coordinates (x = V z for an NROM)."""
        z = np.asarray(z, dtype=float)
        return z if self.basis is None else z @ self.basis.T

    def project(self, x_full: np.ndarray) -> np.ndarray:
        """System coordinates of a full state (z = W^T x for an NROM, Eq. (reduced))."""
        x_full = np.asarray(x_full, dtype=float)
        return x_full if self.projector is None else x_full @ self.projector.T

    def with_info(self, **info) -> "PolynomialSystem":
        return replace(self, info={**self.info, **info})

    def eigenvalues(self) -> np.ndarray:
        """Spectrum of the linear part A."""
        return np.linalg.eigvals(self.a)
