"""Validated parameters of the section, the aerodynamics and the harvester.

Every value object checks itself on construction and raises ``ValueError`` with a
one-line message, so a bad input never reaches the matrices. The defaults are the
paper's values (Section 2 of the paper, doc/model.md section 1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

MOUNTINGS = ("plunge", "pitch", "flap")
"""Degrees of freedom that can carry the transducer; ``"none"`` disables it."""
TREATMENTS = ("expand", "reproject")
"""The velocity treatments of a reduced operator: Eq. (aexp) and Eq. (areproj)."""
TREATMENT_EQUATIONS = {"expand": "Eq. (aexp)", "reproject": "Eq. (areproj)"}


def check_real(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a float, or raise ValueError naming the parameter."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and x <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if nonnegative and x < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return x


def check_u_star(u_star) -> float:
    """The reduced velocity U* = U/(b omega_alpha) must be a finite positive number."""
    return check_real("u_star", u_star, positive=True)


def check_mounting(mounting) -> str:
    """``mounting`` checked: one of MOUNTINGS, or "none" (also for None)."""
    if mounting is None:
        return "none"
    if not isinstance(mounting, str) or mounting not in MOUNTINGS + ("none",):
        raise ValueError(
            f"mounting must be one of {', '.join(MOUNTINGS + ('none',))}, got {mounting!r}")
    return mounting


class _Validated:
    """Mixin: validate every float field on construction."""

    _positive: tuple[str, ...] = ()
    _nonnegative: tuple[str, ...] = ()

    def __post_init__(self):
        for f in fields(self):
            if f.type in ("float", float):
                value = check_real(f.name, getattr(self, f.name),
                                   positive=f.name in self._positive,
                                   nonnegative=f.name in self._nonnegative)
                object.__setattr__(self, f.name, value)


@dataclass(frozen=True)
class Section(_Validated):
    """Pitch-plunge-flap section, per unit semi-chord b (paper Section 2.1).

    ``omega`` and ``omega_delta`` are the plunge/pitch and flap/pitch frequency
    ratios; ``zeta_*`` viscous structural damping ratios (zero in the paper);
    ``beta_*`` and ``beta_*5`` the cubic and quintic coefficients of Eq. (nonlin).
    """

    mu: float = 100.0
    omega: float = 0.2
    omega_delta: float = 3.5
    a_h: float = -0.5
    c: float = 0.5
    x_alpha: float = 0.25
    r_alpha: float = 0.5
    x_delta: float = 0.0125
    r_delta: float = 0.0791
    zeta_xi: float = 0.0
    zeta_alpha: float = 0.0
    zeta_delta: float = 0.0
    beta_xi: float = 0.0
    beta_alpha: float = 100.0
    beta_delta: float = 0.0
    beta_xi5: float = 0.0
    beta_alpha5: float = 0.0
    beta_delta5: float = 0.0

    _positive = ("mu", "omega", "omega_delta", "r_alpha", "r_delta")
    _nonnegative = ("zeta_xi", "zeta_alpha", "zeta_delta")

    def __post_init__(self):
        super().__post_init__()
        if not -1.0 < self.c < 1.0:
            raise ValueError(f"c (hinge, x/b from mid-chord) must lie in (-1, 1), got {self.c}")
        if not -1.0 <= self.a_h < self.c:
            raise ValueError(f"a_h must lie in [-1, c), got {self.a_h}")


@dataclass(frozen=True)
class Aerodynamics(_Validated):
    """Two-exponential Wagner (psi1, psi2, eps1, eps2) and Küssner (psi3, psi4,
    eps3, eps4) indicial functions (paper Section 2.1)."""

    psi1: float = 0.165
    psi2: float = 0.335
    eps1: float = 0.0455
    eps2: float = 0.300
    psi3: float = 0.5792
    psi4: float = 0.4208
    eps3: float = 0.1393
    eps4: float = 1.802

    _positive = ("eps1", "eps2", "eps3", "eps4")

    @property
    def phi0(self) -> float:
        """Wagner function at tau = 0."""
        return 1.0 - self.psi1 - self.psi2

    @property
    def s(self) -> float:
        """S = psi1 eps1 + psi2 eps2 (doc/model.md section 1)."""
        return self.psi1 * self.eps1 + self.psi2 * self.eps2


@dataclass(frozen=True)
class Harvester:
    """Resistively shunted transducer, Eqs. (circuit) and (groups).

    ``mounting`` is the degree of freedom carrying it (plunge, pitch, flap) or
    ``"none"`` for the 14-state baseline; ``chi`` >= 0 the coupling, ``r`` > 0 the
    dimensionless load resistance R C_p omega_alpha.
    """

    mounting: str = "plunge"
    chi: float = 0.2
    r: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "mounting", check_mounting(self.mounting))
        object.__setattr__(self, "chi", check_real("chi", self.chi, nonnegative=True))
        object.__setattr__(self, "r", check_real("r", self.r, positive=True))

    @property
    def enabled(self) -> bool:
        """True when a transducer is mounted."""
        return self.mounting != "none"


BASELINE = Harvester(mounting="none")
