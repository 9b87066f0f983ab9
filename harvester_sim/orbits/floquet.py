"""Floquet test functions of a periodic orbit: where its stability can change.

For a symmetric orbit of the odd model (x(t + T/2) = -x(t)) the half-period map
x -> -phi_{T/2}(x) has multipliers m with m^2 = mu (the Floquet multipliers); its trivial
multiplier is +1. A real half-map multiplier through -1 is a symmetry-breaking
(pitchfork) bifurcation: mu = +1 with an antisymmetric eigenvector, and a pair of
asymmetric orbits x(t), -x(t + T/2) is born. A fold of the symmetric branch has m = +1
and shows as a turning point of the parameter along the arclength. An asymmetric orbit
(full map) period-doubles when a real mu passes -1 (generically impossible on a
symmetric orbit, whose mu = m^2 reaches -1 only through a complex m = +-i). A complex
pair leaving the unit circle is a Neimark-Sacker (torus) bifurcation.

Each test function below is a real number that changes sign at its bifurcation; the
continuation brackets sign changes and bisects them.
"""
from __future__ import annotations

import numpy as np

from .shooting import Orbit

_REAL = 1e-9


def _sign_product(mu: np.ndarray, shift: float) -> float:
    """Sign of det(M - shift I) computed from the eigenvalues (complex pairs contribute
    |mu - shift|^2 > 0, so only real multipliers crossing ``shift`` flip it)."""
    real = mu[np.abs(mu.imag) <= _REAL * np.maximum(1.0, np.abs(mu))].real
    return float(np.prod(np.sign(real - shift))) if real.size else 1.0


def symmetry_breaking_test(orbit: Orbit) -> float:
    """Sign of det(H + I) of the half map H of a symmetric orbit (0 if asymmetric)."""
    return _sign_product(orbit.half_multipliers, -1.0) if orbit.symmetric else 0.0


def period_doubling_test(orbit: Orbit) -> float:
    """Sign of det(M + I) of an asymmetric orbit (0 for a symmetric one, where a real
    Floquet multiplier m^2 cannot pass -1)."""
    return 0.0 if orbit.symmetric else _sign_product(orbit.multipliers, -1.0)


def torus_count(orbit: Orbit) -> int:
    """Number of complex nontrivial multipliers outside the unit circle."""
    mu = orbit.nontrivial
    cplx = np.abs(mu.imag) > _REAL * np.maximum(1.0, np.abs(mu))
    return int(np.count_nonzero(cplx & (np.abs(mu) > 1.0)))


def critical_vector(orbit: Orbit, kind: str) -> np.ndarray:
    """Eigenvector of the multiplier that crosses -1: of the half map ("symmetry-breaking")
    or of the monodromy ("period-doubling"); real, unit norm."""
    mat = orbit.half_map if kind == "symmetry-breaking" else orbit.monodromy
    lam, vec = np.linalg.eig(mat)
    i = int(np.argmin(np.abs(lam + 1.0)))
    w = np.real(vec[:, i])
    return w / np.linalg.norm(w)


def multipliers_json(orbit: Orbit) -> list[list[float]]:
    """[[re, im], ...] by decreasing modulus (the JSON form)."""
    return [[float(m.real), float(m.imag)] for m in orbit.multipliers]
