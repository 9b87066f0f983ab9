"""The fifteen-state nonlinear full-order model, Eqs. (struct)-(fom), with its inputs.

Every entry follows doc/model.md sections 2-3; the rows of Eq. (struct) are normalised so
that the structural diagonal of M is 1 and time is tau = U t / b. The model is a plant
with two external inputs u = (w_g, u_delta), entering as

    M q'' + C q' + K q + f_nl(q) + W w + kappa e_j v = E u,      x' = A x + f(x) + B u

* **Gust** w_g = w_G / U, the vertical gust velocity at the leading edge (positive up, so
  a steady w_g acts like a pitch angle alpha = w_g) over the flow speed. Its lift follows
  Küssner's function psi(tau) = 1 - psi3 e^{-eps3 tau} - psi4 e^{-eps4 tau} through the
  lag states w7' = -eps3 w7 + w_g, w8' = -eps4 w8 + w_g of Eq. (kussner): by Duhamel's
  integral with psi(0) taken out, the circulatory gust load on row i is

      g_i [psi(0) w_g + psi3 eps3 w7 + psi4 eps4 w8],

  the same row weights g_i as the Wagner terms (doc/model.md 2.1), because the gust lift,
  like the circulatory lift, acts at the quarter chord. So W[i, w7] = g_i psi3 eps3,
  W[i, w8] = g_i psi4 eps4 and E[i, gust] = -g_i psi(0) (zero for the paper's
  coefficients, psi3 + psi4 = 1) on the plunge and pitch rows. The flap row carries no
  gust load, as in the paper (Section 2.1: "the flap equation receives no gust
  contribution"); its gust entries are zero.
* **Flap hinge moment** u_delta = M_delta / K_delta: the moment M_delta applied by an
  actuator between wing and flap (positive trailing edge down, like delta), in units of
  the flap hinge spring K_delta = m b^2 r_delta^2 omega_delta^2 omega_alpha^2 (omega_delta
  the flap/pitch frequency ratio), i.e. the static flap angle in radians that the moment
  would hold against the flap spring alone. It enters the flap row only (an internal
  moment does no work on alpha or xi): with that row divided by m b^2 r_delta^2 (U/b)^2,
  E[flap, flap_moment] = (omega_delta / U*)^2, the flap stiffness k_delta.

With w_g = 0 and u_delta = 0 the Küssner states stay identically zero and every result of
the paper is unchanged (doc/model.md 2.5, 2.7).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .parameters import Aerodynamics, Harvester, Section, check_u_star
from .system import FLAP_MOMENT, GUST, Case, PolynomialSystem
from .theodorsen import theodorsen_constants

_DOF = {"plunge": 0, "pitch": 1, "flap": 2}


@dataclass(frozen=True)
class Matrices:
    """The second-order operators of Eq. (struct) at one U*."""

    M: np.ndarray       # (3, 3) inertia, structural plus non-circulatory
    C: np.ndarray       # (3, 3) damping, non-circulatory plus quasi-steady circulatory
    K: np.ndarray       # (3, 3) stiffness, structural plus circulatory
    W: np.ndarray       # (3, 8) lag-state forcing, Wagner w1..w6 and Küssner w7, w8
    kappa: float        # chi k_j, the transducer back-coupling on row j
    stiffness: np.ndarray  # (3,) linear structural stiffnesses k_xi, k_alpha, k_delta
    E: np.ndarray       # (3, 2) input loads (right-hand side) of u = (w_g, u_delta)


def matrices(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
             harvester: Harvester = Harvester()) -> Matrices:
    """M, C, K, W, kappa and the input loads E of Eq. (struct) at reduced velocity
    ``u_star`` (doc/model.md 2.2-2.5; the Küssner columns and E as in the module docstring)."""
    u = check_u_star(u_star)
    s = section
    T = theodorsen_constants(s.c, s.a_h)
    pi, mu, a, c = math.pi, s.mu, s.a_h, s.c
    ra2, rd2 = s.r_alpha ** 2, s.r_delta ** 2
    phi0, S = aero.phi0, aero.s
    s_ad = rd2 + (c - a) * s.x_delta

    # circulatory row weights g_i and the 3/4-chord downwash Q = qd.q + qv.q' (doc/model.md 2.1)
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

    # lag columns: (coordinate driving it, Wagner term), then the Küssner gust lags, whose
    # load skips the flap row (the paper's simplification)
    W = np.zeros((3, 8))
    for col, (dof, psi, eps) in enumerate(_wagner_lags(aero)):
        W[:, col] = g * psi * eps * (qd[dof] - eps * qv[dof])
    g_gust = g * np.array([1.0, 1.0, 0.0])
    W[:, 6] = g_gust * aero.psi3 * aero.eps3
    W[:, 7] = g_gust * aero.psi4 * aero.eps4
    E = np.zeros((3, 2))
    E[:, GUST] = -g_gust * (1.0 - aero.psi3 - aero.psi4)
    E[2, FLAP_MOMENT] = k[2]

    kappa = harvester.chi * k[_DOF[harvester.mounting]] if harvester.enabled else 0.0
    return Matrices(M=M, C=C, K=K, W=W, kappa=kappa, stiffness=k, E=E)


def _wagner_lags(aero: Aerodynamics):
    """(driving coordinate, psi, eps) for w1..w6, Eq. (wagner): alpha, xi, delta pairs."""
    return [(1, aero.psi1, aero.eps1), (1, aero.psi2, aero.eps2),
            (0, aero.psi1, aero.eps1), (0, aero.psi2, aero.eps2),
            (2, aero.psi1, aero.eps1), (2, aero.psi2, aero.eps2)]


def jacobian(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
             harvester: Harvester = Harvester()) -> np.ndarray:
    """A(U*), the Jacobian of Eq. (fom) at the origin: 15 x 15, or 14 x 14 without harvester.

    Rows (doc/model.md section 3): q' | -M^-1 (K q + C q' + W w + kappa e_j v) | lags | circuit.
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


def input_matrix(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
                 harvester: Harvester = Harvester()) -> np.ndarray:
    """B(U*) of x' = A x + f(x) + B u, u = (w_g, u_delta): n x 2 (n = 15, or 14 without
    harvester). Rows 3-5 are M^-1 E, rows w7 and w8 take w_g (Eq. (kussner)); the gust
    column does not depend on U*, the flap column scales as (omega_delta/U*)^2."""
    u = check_u_star(u_star)
    return _input_matrix(matrices(u, section, aero, harvester), harvester)


def _input_matrix(mats: Matrices, harvester: Harvester) -> np.ndarray:
    B = np.zeros((15 if harvester.enabled else 14, 2))
    B[3:6] = np.linalg.solve(mats.M, mats.E)
    B[12:14, GUST] = 1.0
    return B


def nfom(u_star: float, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
         harvester: Harvester = Harvester()) -> PolynomialSystem:
    """The NFOM x' = A(U*) x + f(x; U*) + B(U*) u of Eq. (fom) as a :class:`PolynomialSystem`.

    f(x) = [0; -M^-1 f_nl(q); 0; 0] with f_nl of Eq. (nonlin); springs whose cubic and
    quintic coefficients both vanish are dropped (only the pitch spring, for the paper).
    B is :func:`input_matrix`.

    Parameters
    ----------
    u_star : float
        Reduced velocity U* = U / (b omega_alpha), in [1, 20].
    section : Section
        The aerofoil section (the paper's by default).
    aero : Aerodynamics
        The Wagner and Küssner coefficients (the paper's by default).
    harvester : Harvester
        Mounting, coupling chi and load r of the transducer (``mounting="none"``: the
        14-state baseline without it).

    Returns
    -------
    PolynomialSystem
        The system, its ``case`` naming the model and the case.

    Examples
    --------
    >>> from harvester_sim.model import Harvester, nfom
    >>> system = nfom(7.0, harvester=Harvester("plunge", chi=0.2, r=1.0))
    >>> system.n, system.case.model, system.inputs
    (15, 'nfom', 2)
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
    case = Case("nfom", u, harvester.mounting, harvester.chi, harvester.r)
    return PolynomialSystem(a=A, g=g, p=p, coeffs=poly[active], powers=(3, 5), case=case,
                            b=_input_matrix(mats, harvester))


def power_reference_factor(mounting: str, section: Section = Section()) -> float:
    """Factor that refers chi v^2/r to the common reference P/(m b^2 omega_alpha^3)
    (paper Section 2.2): omega^2 plunge, r_alpha^2 pitch, r_delta^2 omega_delta^2 flap."""
    return {"plunge": section.omega ** 2, "pitch": section.r_alpha ** 2,
            "flap": section.r_delta ** 2 * section.omega_delta ** 2}[mounting]
