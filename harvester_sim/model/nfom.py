"""The fifteen-state nonlinear full-order model, Eqs. (struct)-(fom).

Every entry follows MODEL.md sections 2-3; the rows of Eq. (struct) are normalised so
that the structural diagonal of M is 1 and time is tau = U t / b.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import Aerodynamics, Harvester, Section, check_u_star
from .system import PolynomialSystem
from .theodorsen import theodorsen_constants

_DOF = {"plunge": 0, "pitch": 1, "flap": 2}


@dataclass(frozen=True)
class Matrices:
    """The second-order operators of Eq. (struct) at one U*."""

    M: np.ndarray       # (3, 3) inertia, structural plus non-circulatory
    C: np.ndarray       # (3, 3) damping, non-circulatory plus quasi-steady circulatory
    K: np.ndarray       # (3, 3) stiffness, structural plus circulatory
    W: np.ndarray       # (3, 8) lag-state forcing (Küssner columns zero, w_g = 0)
    kappa: float        # chi k_j, the transducer back-coupling on row j
    stiffness: np.ndarray  # (3,) linear structural stiffnesses k_xi, k_alpha, k_delta


def matrices(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
             harvester: Harvester = Harvester()) -> Matrices:
    """M, C, K, W and kappa of Eq. (struct) at reduced velocity ``u_star`` (MODEL.md 2.2-2.5)."""
    u = check_u_star(u_star)
    s = section
    T = theodorsen_constants(s.c, s.a_h)
    pi, mu, a, c = math.pi, s.mu, s.a_h, s.c
    ra2, rd2 = s.r_alpha ** 2, s.r_delta ** 2
    phi0, S = aero.phi0, aero.s
    s_ad = rd2 + (c - a) * s.x_delta

    # circulatory row weights g_i and the 3/4-chord downwash Q = qd.q + qv.q' (MODEL.md 2.1)
    g = np.array([2.0 / mu, -(1.0 + 2.0 * a) / (mu * ra2), T.T12 / (pi * mu * rd2)])
    qd = np.array([0.0, 1.0, T.T10 / pi])
    qv = np.array([1.0, 0.5 - a, T.T11 / (2.0 * pi)])

    M = np.array([
        [1.0 + 1.0 / mu, s.x_alpha - a / mu, s.x_delta - T.T1 / (pi * mu)],
        [(s.x_alpha - a / mu) / ra2, 1.0 + (0.125 + a * a) / (mu * ra2),
         (s_ad - (T.T7 + (c - a) * T.T1) / (pi * mu)) / ra2],
        [(s.x_delta - T.T1 / (pi * mu)) / rd2, (s_ad + 2.0 * T.T13 / (pi * mu)) / rd2,
         1.0 - T.T3 / (pi * pi * mu * rd2)],
    ])
    k = np.array([(s.omega / u) ** 2, 1.0 / u ** 2, (s.omega_delta / u) ** 2])

    C_nc = np.array([
        [0.0, 1.0 / mu, -T.T4 / (pi * mu)],
        [0.0, (0.5 - a) / (mu * ra2), (T.T1 - T.T8 - (c - a) * T.T4 + T.T11 / 2.0) / (pi * mu * ra2)],
        [0.0, (-2.0 * T.T9 - T.T1 + T.T4 * (a - 0.5)) / (pi * mu * rd2),
         -T.T4 * T.T11 / (2.0 * pi * pi * mu * rd2)],
    ])
    zeta = np.array([s.zeta_xi, s.zeta_alpha, s.zeta_delta])
    C = C_nc + phi0 * np.outer(g, qv) + np.diag(2.0 * zeta * np.sqrt(k))

    K_nc = np.zeros((3, 3))
    K_nc[1, 2] = (T.T4 + T.T10) / (pi * mu * ra2)
    K_nc[2, 2] = (T.T5 - T.T4 * T.T10) / (pi * pi * mu * rd2)
    K = np.diag(k) + K_nc + np.outer(g, phi0 * qd + S * qv)

    # lag columns: (coordinate driving it, Wagner term); Küssner columns stay zero
    W = np.zeros((3, 8))
    for col, (dof, psi, eps) in enumerate(_wagner_lags(aero)):
        W[:, col] = g * psi * eps * (qd[dof] - eps * qv[dof])

    kappa = harvester.chi * k[_DOF[harvester.mounting]] if harvester.enabled else 0.0
    return Matrices(M=M, C=C, K=K, W=W, kappa=kappa, stiffness=k)


def _wagner_lags(aero: Aerodynamics):
    """(driving coordinate, psi, eps) for w1..w6, Eq. (wagner): alpha, xi, delta pairs."""
    return [(1, aero.psi1, aero.eps1), (1, aero.psi2, aero.eps2),
            (0, aero.psi1, aero.eps1), (0, aero.psi2, aero.eps2),
            (2, aero.psi1, aero.eps1), (2, aero.psi2, aero.eps2)]


def jacobian(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
             harvester: Harvester = Harvester()) -> np.ndarray:
    """A(U*), the Jacobian of Eq. (fom) at the origin: 15 x 15, or 14 x 14 without harvester.

    Rows (MODEL.md section 3): q' | -M^-1 (K q + C q' + W w + kappa e_j v) | lags | circuit.
    """
    return _assemble(matrices(u_star, section, aero, harvester), check_u_star(u_star), aero,
                     harvester)


def _assemble(mats: Matrices, u: float, aero: Aerodynamics, harvester: Harvester) -> np.ndarray:
    """A(U*) of :func:`jacobian` from the operators ``mats`` at ``u``."""
    n = 15 if harvester.enabled else 14
    A = np.zeros((n, n))
    A[0:3, 3:6] = np.eye(3)
    Minv = np.linalg.inv(mats.M)
    A[3:6, 0:3] = -Minv @ mats.K
    A[3:6, 3:6] = -Minv @ mats.C
    A[3:6, 6:14] = -Minv @ mats.W
    for col, (dof, _, eps) in enumerate(_wagner_lags(aero)):
        A[6 + col, dof] = 1.0
        A[6 + col, 6 + col] = -eps
    A[12, 12] = -aero.eps3
    A[13, 13] = -aero.eps4
    if harvester.enabled:
        j = _DOF[harvester.mounting]
        A[3:6, 14] = -Minv[:, j] * mats.kappa
        A[14, 3 + j] = 1.0
        A[14, 14] = -1.0 / (u * harvester.r)
    return A


def nfom(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
         harvester: Harvester = Harvester()) -> PolynomialSystem:
    """The NFOM x' = A(U*) x + f(x; U*) of Eq. (fom) as a :class:`PolynomialSystem`.

    f(x) = [0; -M^-1 f_nl(q); 0; 0] with f_nl of Eq. (nonlin); springs whose cubic and
    quintic coefficients both vanish are dropped (only the pitch spring, for the paper).
    """
    u = check_u_star(u_star)
    mats = matrices(u, section, aero, harvester)
    A = _assemble(mats, u, aero, harvester)
    n = A.shape[0]
    s = section
    poly = np.array([[s.beta_xi, s.beta_xi5], [s.beta_alpha, s.beta_alpha5],
                     [s.beta_delta, s.beta_delta5]]) * mats.stiffness[:, None]
    active = [i for i in range(3) if np.any(poly[i] != 0.0)]
    Minv = np.linalg.inv(mats.M)
    g = np.zeros((n, len(active)))
    p = np.zeros((len(active), n))
    for col, dof in enumerate(active):
        g[3:6, col] = -Minv[:, dof]
        p[col, dof] = 1.0
    info = {"model": "nfom", "u_star": u, "mounting": harvester.mounting,
            "chi": harvester.chi, "r": harvester.r}
    return PolynomialSystem(a=A, g=g, p=p, coeffs=poly[active], powers=(3, 5), info=info)


def power_reference_factor(mounting: str, section: Section = Section()) -> float:
    """Factor that refers chi v^2/r to the common reference P/(m b^2 omega_alpha^3)
    (paper Section 2.2): omega^2 plunge, r_alpha^2 pitch, r_delta^2 omega_delta^2 flap."""
    return {"plunge": section.omega ** 2, "pitch": section.r_alpha ** 2,
            "flap": section.r_delta ** 2 * section.omega_delta ** 2}[mounting]
