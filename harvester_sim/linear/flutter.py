"""The linear flutter boundary and the flutter branch (paper Section 5.2, tab:linear).

Both take any callable ``jacobian(u_star) -> (n, n)`` so the same code serves the NFOM
and either reduced operator; :func:`stability_boundary` takes any spectrum (e.g. the
continuous-equivalent eigenvalues of a sampled closed loop, linear.closed_loop), and
:func:`nfom_flutter` is the boundary of the NFOM of one harvester.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from ..model.nfom import jacobian as nfom_jacobian
from ..model.parameters import Aerodynamics, Harvester, Section, check_u_star

Jacobian = Callable[[float], np.ndarray]
Spectrum = Callable[[float], np.ndarray]


def growth_rate(jacobian: Jacobian, u_star: float) -> float:
    """Largest real part of the spectrum of A(U*)."""
    return float(np.linalg.eigvals(jacobian(u_star)).real.max())


@dataclass(frozen=True)
class FlutterPoint:
    """A flutter point: U*_F and the flutter frequency per unit tau."""

    u_star: float
    omega: float          # flutter frequency |Im lambda| per unit tau


def flutter_boundary(jacobian: Jacobian, u_min: float = 4.0, u_max: float = 10.0,
                     step: float = 0.01, xtol: float = 1e-10) -> FlutterPoint | None:
    """Lowest U* in [u_min, u_max] where max Re eig A(U*) crosses zero from below.

    Brackets the crossing by a scan of ``step`` and refines it with Brent's method to
    ``xtol`` (doc/model.md section 5). Returns None if no crossing lies in the range.
    """
    return stability_boundary(lambda u: np.linalg.eigvals(jacobian(u)), u_min, u_max, step, xtol)


def nfom_flutter(harvester: Harvester = Harvester(), u_min: float = 4.0, u_max: float = 10.0,
                 section: Section = Section(),
                 aero: Aerodynamics = Aerodynamics()) -> FlutterPoint | None:
    """:func:`flutter_boundary` of the NFOM Jacobian A(U*) of ``harvester``."""
    return flutter_boundary(lambda u: nfom_jacobian(u, section, aero, harvester), u_min, u_max)


def stability_boundary(spectrum: Spectrum, u_min: float = 4.0, u_max: float = 10.0,
                       step: float = 0.01, xtol: float = 1e-10) -> FlutterPoint | None:
    """Lowest U* in [u_min, u_max] where the largest real part of ``spectrum(U*)``
    crosses zero from below (the scan and refinement of :func:`flutter_boundary`)."""
    u_min, u_max = check_u_star(u_min), check_u_star(u_max)
    if not u_max > u_min or not step > 0:
        raise ValueError("need u_max > u_min and step > 0")

    def rate(u):
        return float(spectrum(u).real.max())
    grid = np.linspace(u_min, u_max, int(round((u_max - u_min) / step)) + 1)
    rates = np.array([rate(u) for u in grid])
    up = np.nonzero((rates[:-1] < 0.0) & (rates[1:] >= 0.0))[0]
    if up.size == 0:
        return None
    lo, hi = grid[up[0]], grid[up[0] + 1]
    u_f = brentq(rate, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps)
    lam = spectrum(u_f)
    crit = lam[np.argmax(lam.real)]
    return FlutterPoint(u_star=float(u_f), omega=float(abs(crit.imag)))


def follow_branch(jacobian: Jacobian, u_start: float, lam_start: complex,
                  targets: Sequence[float], max_step: float = 0.005) -> np.ndarray:
    """Follow one eigenvalue in U* from (u_start, lam_start) to each target U*.

    Continuation in steps of at most ``max_step``, taking the nearest eigenvalue at each
    step (doc/model.md section 5); returns the complex eigenvalue at every target, in the
    order given. Targets on either side of ``u_start`` are reached by separate sweeps.
    """
    targets = [check_u_star(u) for u in targets]
    out = np.empty(len(targets), dtype=complex)
    for side in (1.0, -1.0):
        idx = [i for i, u in enumerate(targets) if (u - u_start) * side >= 0.0]
        idx.sort(key=lambda i: abs(targets[i] - u_start))
        u, lam = u_start, complex(lam_start)
        for i in idx:
            n = max(1, int(np.ceil(abs(targets[i] - u) / max_step - 1e-9)))
            for uu in np.linspace(u, targets[i], n + 1)[1:]:
                eig = np.linalg.eigvals(jacobian(uu))
                lam = eig[np.argmin(np.abs(eig - lam))]
            u = targets[i]
            out[i] = lam
    return out


def critical_eigenvalue(a: np.ndarray) -> complex:
    """The least-stable eigenvalue with positive imaginary part (the flutter pair)."""
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 0]
    return complex(lam[np.argmax(lam.real)])
