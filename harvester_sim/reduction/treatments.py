"""The two velocity treatments of the reduced operator A_r(U*) (paper Section 3).

* Eq. (aexp): each retained eigenvalue Taylor-expanded to order K in dU* = U* - U*_ref,
  the derivatives by five-point central differences re-solving the eigenproblem
  (doc/model.md section 4.1: step h = 0.05, nearest-eigenvalue matching), reassembled
  block-diagonally. No inter-mode entry is ever formed.
* Eq. (areproj): A_r = W^T A(U*) V on the frozen basis.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from ..model.parameters import TREATMENTS
from .basis import Basis

MAX_ORDER = 4
DEFAULT_FD_STEP = 0.05


def check_order(order) -> int:
    """``order`` checked: an integer in 0 .. MAX_ORDER."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order <= MAX_ORDER:
        raise ValueError(f"order K must be an integer in 0..{MAX_ORDER}, got {order!r}")
    return int(order)


def check_treatment(treatment) -> str:
    """``treatment`` checked: one of TREATMENTS."""
    if treatment not in TREATMENTS:
        raise ValueError(f"treatment must be one of {', '.join(TREATMENTS)}, got {treatment!r}")
    return treatment


def eigenvalue_derivatives(jacobian: Callable[[float], np.ndarray], u_ref: float,
                           eigenvalues: Sequence[complex], order: int = 3,
                           step: float = DEFAULT_FD_STEP) -> np.ndarray:
    """d^k lambda_i / dU*^k at U*_ref for k = 0..order, shape (order + 1, len(eigenvalues)).

    Five-point central stencils on lambda(U*_ref + m h), m = -2..2, each eigenvalue
    matched to the nearest eigenvalue of the re-solved problem:
    d1 = (-f2 + 8f1 - 8f-1 + f-2)/(12h), d2 = (-f2 + 16f1 - 30f0 + 16f-1 - f-2)/(12h^2),
    d3 = (f2 - 2f1 + 2f-1 - f-2)/(2h^3), d4 = (f2 - 4f1 + 6f0 - 4f-1 + f-2)/h^4.
    """
    order = check_order(order)
    if not np.isfinite(step) or step <= 0.0:
        raise ValueError(f"fd_step must be > 0, got {step!r}")
    lam0 = np.asarray(eigenvalues, dtype=complex)
    f = {0: lam0}
    for m in (-2, -1, 1, 2):
        eig = np.linalg.eigvals(jacobian(u_ref + m * step))
        f[m] = eig[np.argmin(np.abs(eig[None, :] - lam0[:, None]), axis=1)]
    h = step
    stencils = [
        f[0],
        (-f[2] + 8 * f[1] - 8 * f[-1] + f[-2]) / (12 * h),
        (-f[2] + 16 * f[1] - 30 * f[0] + 16 * f[-1] - f[-2]) / (12 * h ** 2),
        (f[2] - 2 * f[1] + 2 * f[-1] - f[-2]) / (2 * h ** 3),
        (f[2] - 4 * f[1] + 6 * f[0] - 4 * f[-1] + f[-2]) / h ** 4,
    ]
    return np.array(stencils[:order + 1])


def expanded_eigenvalues(derivatives: np.ndarray, du: float, order: int | None = None) -> np.ndarray:
    """lambda_i(U*) = sum_k d^k lambda_i / k! du^k for k <= order, Eq. (aexp)."""
    order = derivatives.shape[0] - 1 if order is None else check_order(order)
    if order > derivatives.shape[0] - 1:
        raise ValueError(f"order {order} needs derivatives up to that order")
    return sum(derivatives[k] * du ** k / math.factorial(k) for k in range(order + 1))


def expanded_operator(basis: Basis, derivatives: np.ndarray, du: float,
                      order: int | None = None) -> np.ndarray:
    """A_r of Eq. (aexp): blkdiag [[Re l, -Im l], [Im l, Re l]] (a 1x1 [l] for a real mode)."""
    lam = expanded_eigenvalues(derivatives, du, order)
    a = np.zeros((basis.q, basis.q))
    for mode, l in zip(basis.modes, lam):
        s = mode.columns
        if mode.is_pair:
            a[s, s] = [[l.real, -l.imag], [l.imag, l.real]]
        else:
            a[s, s] = l.real
    return a


def reprojected_operator(a_full: np.ndarray, basis: Basis) -> np.ndarray:
    """A_r = W^T A(U*) V of Eq. (areproj)."""
    return basis.W.T @ np.asarray(a_full, dtype=float) @ basis.V
