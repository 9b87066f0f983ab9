"""The nonlinear reduced-order model as a PolynomialSystem, Eq. (reduced).

    z' = A_r(U*) z + W^T g s(p V z) + W^T B(U*) u,    x = V z,    z0 = W^T x0

The projected springs keep the structured form of the NFOM (g -> W^T g, p -> p V), so
the reduced model is marched, measured and logged by exactly the code that serves the
NFOM. The inputs u = (w_g, u_delta) enter through the projected input matrix W^T B(U*)
at the marched U* under either treatment (B is exact and cheap; only A_r carries a
velocity treatment). The gust reaches the retained modes through the w7/w8 components
of their left eigenvectors. The general matrix-free C_r of :mod:`.frechet` equals this form for a cubic F
(checked in the tests) and is available from :func:`reduced_cubic`.

Conventions (doc/model.md section 4.1, the paper's defaults): the cubic is taken at U*_ref
under Eq. (aexp) and at the marched U* under Eq. (areproj) (``cubic_at=None``), and the
eigenvalue derivatives use five-point stencils with ``fd_step`` = 0.05.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache, partial

import numpy as np

from ..model import (
    Aerodynamics,
    Harvester,
    PolynomialSystem,
    Section,
    check_u_star,
    input_matrix,
    jacobian,
    nfom,
)
from ..model.parameters import check_real
from ..model.system import Case
from .basis import Basis, modal_basis, parse_basis
from .frechet import DEFAULT_STEP, SymmetricCubic, cubic_operator
from .treatments import (
    DEFAULT_FD_STEP,
    check_order,
    check_treatment,
    eigenvalue_derivatives,
    expanded_operator,
    reprojected_operator,
)

CUBIC_AT = (None, "u_ref", "u_star")


@dataclass(frozen=True, eq=False)
class Reduction:
    """What is frozen at U*_ref: the basis and the eigenvalue derivatives of Eq. (aexp)."""

    harvester: Harvester
    section: Section
    aero: Aerodynamics
    basis: Basis
    derivatives: np.ndarray     # (order + 1, modes)

    @property
    def u_ref(self) -> float:
        """The construction point U*_ref of the basis."""
        return self.basis.u_ref

    def full_jacobian(self, u_star: float) -> np.ndarray:
        """The full model's Jacobian A(U*)."""
        return jacobian(u_star, self.section, self.aero, self.harvester)

    def operator(self, u_star: float, treatment: str) -> np.ndarray:
        """A_r(U*) of Eq. (aexp) or Eq. (areproj)."""
        if check_treatment(treatment) == "expand":
            return expanded_operator(self.basis, self.derivatives, u_star - self.u_ref)
        return reprojected_operator(self.full_jacobian(u_star), self.basis)


@lru_cache(maxsize=64)
def _reduction(harvester: Harvester, u_ref: float, names: tuple[str, ...], section: Section,
               aero: Aerodynamics, order: int, fd_step: float) -> Reduction:
    jac = partial(jacobian, section=section, aero=aero, harvester=harvester)
    pole = -1.0 / (u_ref * harvester.r) if harvester.enabled else None
    basis = modal_basis(jac(u_ref), names, u_ref=u_ref, electrical_pole=pole, aero=aero)
    derivs = eigenvalue_derivatives(jac, u_ref, [m.eigenvalue for m in basis.modes], order, fd_step)
    derivs.setflags(write=False)
    return Reduction(harvester, section, aero, basis, derivs)


def reduction(harvester: Harvester = Harvester(), *, basis="critical,second", u_ref: float = 7.0,
              order: int = 3, fd_step: float = DEFAULT_FD_STEP, section: Section = Section(),
              aero: Aerodynamics = Aerodynamics()) -> Reduction:
    """The cached construction-point data (basis, eigenvalue derivatives) of an NROM."""
    if not isinstance(harvester, Harvester):
        raise ValueError(f"harvester must be a Harvester, got {type(harvester).__name__}")
    return _reduction(harvester, check_u_star(u_ref), parse_basis(basis), section, aero,
                      check_order(order), check_real("fd_step", fd_step, positive=True))


def _cubic_u(treatment: str, cubic_at, u_star: float, u_ref: float) -> float:
    if cubic_at not in CUBIC_AT:
        raise ValueError(f"cubic_at must be None, 'u_ref' or 'u_star', got {cubic_at!r}")
    if cubic_at is None:
        cubic_at = "u_ref" if treatment == "expand" else "u_star"
    return u_ref if cubic_at == "u_ref" else u_star


def reduced_jacobian(u_star: float, harvester: Harvester = Harvester(), *, basis="critical,second",
                     u_ref: float = 7.0, treatment: str = "reproject", order: int = 3,
                     fd_step: float = DEFAULT_FD_STEP, section: Section = Section(),
                     aero: Aerodynamics = Aerodynamics()) -> np.ndarray:
    """A_r(U*) of Eq. (aexp) (``treatment="expand"``, order K) or Eq. (areproj)."""
    u = check_u_star(u_star)
    treatment = check_treatment(treatment)
    return reduction(harvester, basis=basis, u_ref=u_ref, order=order, fd_step=fd_step,
                     section=section, aero=aero).operator(u, treatment)


def nrom(u_star: float, harvester: Harvester = Harvester(), *, basis="critical,second",
         u_ref: float = 7.0, treatment: str = "reproject", order: int = 3,
         fd_step: float = DEFAULT_FD_STEP, cubic_at=None, section: Section = Section(),
         aero: Aerodynamics = Aerodynamics()) -> PolynomialSystem:
    """The NROM of Eq. (reduced) at ``u_star`` as a :class:`PolynomialSystem`.

    Parameters
    ----------
    u_star : float
        The marched reduced velocity.
    harvester : Harvester
        The case; the basis is built from A(U*_ref) of this same system.
    basis : str
        Mode sets by mechanism, ``"critical,second"`` (the paper's four states) or any
        comma list of critical, second, flap, electrical, full.
    u_ref : float
        Construction point U*_ref.
    treatment : {"reproject", "expand"}
        Eq. (areproj) or Eq. (aexp).
    order : int
        Expansion order K of Eq. (aexp).
    fd_step : float
        Step h of the five-point eigenvalue-derivative stencils.
    cubic_at : {"u_ref", "u_star"} or None
        U* of the cubic operator; None for the paper's convention (U*_ref under expand,
        U* under reproject).
    section, aero : Section, Aerodynamics
        As for :func:`~harvester_sim.model.nfom.nfom`.

    Returns
    -------
    PolynomialSystem
        The reduced system, with ``basis`` = V (N, q), ``projector`` = W^T (q, N) and
        input matrix ``b`` = W^T B(U*) (q, 2).

    Examples
    --------
    >>> from harvester_sim.model import Harvester
    >>> from harvester_sim.reduction import nrom
    >>> rom = nrom(7.5, Harvester("plunge", 0.2, 1.0))
    >>> rom.n, rom.basis.shape, rom.case.treatment
    (4, (15, 4), 'reproject')
    """
    u = check_u_star(u_star)
    treatment = check_treatment(treatment)
    red = reduction(harvester, basis=basis, u_ref=u_ref, order=order, fd_step=fd_step,
                    section=section, aero=aero)
    a_r = red.operator(u, treatment)
    u_cubic = _cubic_u(treatment, cubic_at, u, red.u_ref)
    full = nfom(u_cubic, section, aero, harvester)
    V, W = red.basis.V, red.basis.W
    case = Case("nrom", u, harvester.mounting, harvester.chi, harvester.r, treatment=treatment,
                basis=red.basis.spec, u_ref=red.u_ref, q=red.basis.q, order=int(order),
                u_cubic=u_cubic)
    b = W.T @ input_matrix(u, section, aero, harvester)
    return PolynomialSystem(a=a_r, g=W.T @ full.g, p=full.p @ V, coeffs=full.coeffs,
                            powers=full.powers, basis=V, projector=W.T, case=case, b=b)


def reduced_cubic(system: PolynomialSystem, section: Section = Section(),
                  aero: Aerodynamics = Aerodynamics(), step: float = DEFAULT_STEP) -> SymmetricCubic:
    """The general matrix-free C_r of Eq. (reduced) for an NROM built by :func:`nrom`,
    from the NFOM residual at the NROM's cubic U* (``system.case.u_cubic``);
    ``section`` and ``aero`` must be those the NROM was built with."""
    case = system.case
    if case is None or case.model != "nrom":
        raise ValueError("reduced_cubic needs an NROM built by nrom()")
    full = nfom(case.u_cubic, section, aero, case.harvester)
    return cubic_operator(full.rhs, system.basis, system.projector.T, step)
