"""The one system type shared by the NFOM and every NROM, and the case it was built for.

Both models have the form (Eqs. (fom) and (reduced), doc/model.md sections 3-4)

    x' = A x + sum_k g_k s_k(p_k . x) + B u(tau),     s_k(y) = sum_j c_kj y**powers[j]

with each polynomial spring acting along one coordinate: ``p`` (k, n) picks the
coordinate, ``g`` (n, k) is the column of -M^-1 lifted to the state (projected by W^T
for a reduced model), ``coeffs`` (k, len(powers)) the spring polynomial. ``b`` (n, m) is
the input matrix of the external inputs u = (w_g, u_delta) (:data:`INPUT_NAMES`; W^T B
for a reduced model), see :func:`harvester_sim.model.input_matrix`. Everything downstream
(march, measurement, node, log, orbits, linear analyses) takes a ``PolynomialSystem`` and
never asks which model it is; what it needs to know of the physics (the mounting, chi
and r that turn v into power, U* for time in seconds) it reads from the typed
:class:`Case` in ``system.case``.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .parameters import TREATMENTS, Harvester, check_real, check_u_star

# Layout of the full (NFOM) state x = (xi, alpha, delta, xi', alpha', delta', w1..w8, v).
XI, ALPHA, DELTA = 0, 1, 2
XI_DOT, ALPHA_DOT, DELTA_DOT = 3, 4, 5
V = 14
FULL_STATE_NAMES = ("xi", "alpha", "delta", "xi_dot", "alpha_dot", "delta_dot",
                    "w1", "w2", "w3", "w4", "w5", "w6", "w7", "w8", "v")
# The external inputs u, columns of B: the gust w_g = (vertical gust velocity, positive
# up)/U and the flap hinge moment u_delta = M_delta / K_delta (see model.nfom).
GUST, FLAP_MOMENT = 0, 1
INPUT_NAMES = ("gust", "flap_moment")
MODELS = ("nfom", "nrom")
CASE_KEYS = ("model", "treatment", "basis", "u_ref", "u_star", "mounting", "chi", "r")
"""The fields of a case that every result reports (the ``lco`` JSON keys of the case)."""


@dataclass(frozen=True)
class Case:
    """The physics case of a system: which model, at which U*, with which transducer.

    ``model`` is "nfom" or "nrom"; ``mounting``, ``chi`` and ``r`` the harvester
    (Eqs. (circuit) and (groups); mounting "none" for the 14-state baseline). An NROM
    adds its ``treatment`` (Eq. (aexp) "expand" or Eq. (areproj) "reproject"), ``basis``
    (the mode sets), ``u_ref`` (the construction point), ``q`` (its states), ``order``
    (K of Eq. (aexp)) and ``u_cubic`` (the U* of its cubic); these are None for the NFOM.
    Every field is validated on construction.
    """

    model: str
    u_star: float
    mounting: str
    chi: float
    r: float
    treatment: str | None = None
    basis: str | None = None
    u_ref: float | None = None
    q: int | None = None
    order: int | None = None
    u_cubic: float | None = None

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {', '.join(MODELS)}, got {self.model!r}")
        harvester = Harvester(self.mounting, self.chi, self.r)   # validates the harvester
        object.__setattr__(self, "mounting", harvester.mounting)
        object.__setattr__(self, "chi", harvester.chi)
        object.__setattr__(self, "r", harvester.r)
        object.__setattr__(self, "u_star", check_u_star(self.u_star))
        if self.treatment is not None and self.treatment not in TREATMENTS:
            raise ValueError(f"treatment must be one of {', '.join(TREATMENTS)}, "
                             f"got {self.treatment!r}")
        for name in ("u_ref", "u_cubic"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_real(name, getattr(self, name),
                                                          positive=True))

    @property
    def harvester(self) -> Harvester:
        """The transducer of the case (mounting, chi, r)."""
        return Harvester(self.mounting, self.chi, self.r)

    @property
    def power_factor(self) -> float | None:
        """chi / r, the factor of v^2 in the harvested power (Eq. (power)); None without a
        transducer (mounting none)."""
        return self.chi / self.r if self.mounting != "none" else None

    def as_dict(self, keys=None) -> dict:
        """The fields that apply (not None), in field order; only ``keys`` when given
        (e.g. :data:`CASE_KEYS`)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if getattr(self, f.name) is not None and (keys is None or f.name in keys)}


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
    case : the :class:`Case` the system was built for (:func:`~harvester_sim.model.nfom`
        and :func:`~harvester_sim.reduction.nrom` set it); None for a system that stands
        for no harvester case (an analytic test oscillator, say).
    b : (n, m) input matrix of x' = ... + B u; None for a system without inputs (m = 0).
    """

    a: np.ndarray
    g: np.ndarray
    p: np.ndarray
    coeffs: np.ndarray
    powers: tuple[int, ...] = (3, 5)
    basis: np.ndarray | None = None
    projector: np.ndarray | None = None
    case: Case | None = None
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
        if self.case is not None and not isinstance(self.case, Case):
            raise ValueError(f"case must be a Case, got {type(self.case).__name__}")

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

    def eigenvalues(self) -> np.ndarray:
        """Spectrum of the linear part A."""
        return np.linalg.eigvals(self.a)
