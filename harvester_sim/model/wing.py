"""The physical wing: the paper's dimensionless case in SI units (REP 103).

Four physical quantities besides the dimensionless set fix the harvester (doc/model.md
section 8): the semichord b [m], the air density rho [kg/m^3], the transducer
capacitance C_p [F] and the pitch natural frequency omega_alpha [rad/s]; a span s [m]
sizes the wing. Every conversion is a product, ``SI = scale * dimensionless``, so
:func:`to_si` and :func:`from_si` are exact inverses and take numpy arrays (the case
arguments ``u_star`` and ``chi`` broadcast against the values).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .parameters import MOUNTINGS, Harvester, Section, check_real
from .system import ALPHA, ALPHA_DOT, DELTA, DELTA_DOT, XI, XI_DOT, V

WING_KEYS = ("semichord", "air_density", "capacitance", "span", "omega_alpha")
"""The physical constants of a wing, by their node-parameter names."""

UNITS = {
    "flow_speed": "m/s", "load_resistance": "ohm", "voltage": "V", "power": "W",
    "energy": "J", "time": "s", "frequency": "rad/s", "gust": "m/s",
    "plunge": "m", "pitch": "rad", "flap": "rad",
    "plunge_rate": "m/s", "pitch_rate": "rad/s", "flap_rate": "rad/s",
}
"""Every quantity :func:`to_si` converts, with its SI unit. The dimensionless images are
U*, r, v, chi v^2/r, its integral over tau, tau, a frequency per unit tau, w_g, xi, alpha,
delta and their tau-rates."""

NEEDS_U_STAR = frozenset({"energy", "time", "frequency", "gust",
                          "plunge_rate", "pitch_rate", "flap_rate"})


@dataclass(frozen=True)
class Wing:
    """A physical wing: the section (``section``) and transducer (``harvester``) of the
    paper, with the semichord b [m], air density rho [kg/m^3], capacitance C_p [F] and
    pitch natural frequency omega_alpha [rad/s] that give them units.

    ``capacitance`` and the load resistance are those of the whole wing of ``span``
    metres (default 1 m: the results are then per metre of span).
    """

    semichord: float
    air_density: float
    capacitance: float
    omega_alpha: float
    span: float = 1.0
    section: Section = field(default_factory=Section)
    harvester: Harvester = field(default_factory=Harvester)

    def __post_init__(self):
        for name in WING_KEYS:
            object.__setattr__(self, name, check_real(name, getattr(self, name), positive=True))
        if not isinstance(self.section, Section):
            raise ValueError(f"section must be a Section, got {type(self.section).__name__}")
        if not isinstance(self.harvester, Harvester):
            raise ValueError(f"harvester must be a Harvester, got {type(self.harvester).__name__}")

    @property
    def mass(self) -> float:
        """Mass per unit span m = mu pi rho b^2 [kg/m]."""
        return self.section.mu * math.pi * self.air_density * self.semichord ** 2

    def generalised_mass(self, mounting: str | None = None) -> float:
        """M_j of the whole wing: s m [kg] (plunge), s m b^2 r_alpha^2 or s m b^2 r_delta^2
        [kg m^2] (pitch, flap)."""
        radius = {"plunge": None, "pitch": self.section.r_alpha,
                  "flap": self.section.r_delta}[self._mounting(mounting)]
        whole = self.span * self.mass
        return whole if radius is None else whole * (self.semichord * radius) ** 2

    def natural_frequency(self, mounting: str | None = None) -> float:
        """omega_j [rad/s]: omega omega_alpha, omega_alpha or omega_delta omega_alpha."""
        ratio = {"plunge": self.section.omega, "pitch": 1.0,
                 "flap": self.section.omega_delta}[self._mounting(mounting)]
        return ratio * self.omega_alpha

    def stiffness(self, mounting: str | None = None) -> float:
        """K_j = M_j omega_j^2 of the whole wing [N/m plunge, N m/rad pitch and flap]."""
        return self.generalised_mass(mounting) * self.natural_frequency(mounting) ** 2

    def dof_length(self, mounting: str | None = None) -> float:
        """L_j: b for the plunge (q = h/b), 1 for the angles."""
        return self.semichord if self._mounting(mounting) == "plunge" else 1.0

    def coupling(self, chi=None, mounting: str | None = None):
        """theta_j = sqrt(chi K_j C_p) [N/V plunge, N m/V pitch and flap], Eq. (groups)."""
        chi = _chi(self.harvester.chi if chi is None else chi)
        return np.sqrt(chi * self.stiffness(mounting) * self.capacitance)

    def scale(self, quantity: str, *, u_star=None, chi=None, mounting: str | None = None):
        """The factor of ``SI = scale * dimensionless`` for ``quantity`` (a key of
        :data:`UNITS`) in the case ``u_star``, ``chi``, ``mounting`` (``chi`` and
        ``mounting`` default to the wing's harvester; ``u_star`` is needed by rates,
        times, frequencies, energies and gusts). doc/model.md section 8."""
        if quantity not in UNITS:
            raise ValueError(f"unknown quantity {quantity!r}: one of {', '.join(UNITS)}")
        b, w_a = self.semichord, self.omega_alpha
        if quantity in NEEDS_U_STAR:
            if u_star is None:
                raise ValueError(f"{quantity} needs u_star")
            rate = _positive("u_star", u_star) * w_a          # d/dt = U* omega_alpha d/dtau
        if quantity == "flow_speed":
            return b * w_a
        if quantity == "load_resistance":
            return 1.0 / (w_a * self.capacitance)
        if quantity in ("plunge", "pitch", "flap"):
            return self.dof_length(quantity)
        if quantity in ("plunge_rate", "pitch_rate", "flap_rate"):
            return self.dof_length(quantity[:-5]) * rate
        if quantity == "time":
            return 1.0 / rate
        if quantity == "frequency":
            return rate
        if quantity == "gust":
            return b * rate
        mounting = self._mounting(mounting)
        length = self.dof_length(mounting)
        if quantity == "voltage":                         # V = theta_j L_j v / C_p
            return self.coupling(chi, mounting) * length / self.capacitance
        power = self.stiffness(mounting) * length ** 2 * w_a      # P = p K_j L_j^2 omega_alpha
        return power if quantity == "power" else power / rate          # E = int P dt

    def _mounting(self, mounting: str | None) -> str:
        mounting = self.harvester.mounting if mounting is None else mounting
        if mounting not in MOUNTINGS:
            raise ValueError(f"mounting must be one of {', '.join(MOUNTINGS)} for a physical "
                             f"scale, got {mounting!r}")
        return mounting


def to_si(wing: Wing, quantity: str, value, **case):
    """``value`` (dimensionless, scalar or array) of ``quantity`` in SI units
    (:data:`UNITS`); ``case``: ``u_star``, ``chi``, ``mounting`` as in :meth:`Wing.scale`."""
    return np.asarray(value, dtype=float) * wing.scale(quantity, **case)


def from_si(wing: Wing, quantity: str, value, **case):
    """The dimensionless image of ``value`` (SI, scalar or array): the inverse of
    :func:`to_si`. A voltage has none when chi = 0 (the transducer is decoupled)."""
    scale = np.asarray(wing.scale(quantity, **case), dtype=float)
    if np.any(scale == 0.0):
        raise ValueError(f"{quantity} has no dimensionless image when chi = 0")
    return np.asarray(value, dtype=float) / scale


@dataclass(frozen=True)
class SampleScales:
    """Factors that take one sample of the fifteen states to SI by multiplication.

    ``row * x`` gives (h [m], alpha, delta [rad], their rates per second, the lag and
    gust states unchanged, V [V]); ``power * x[V]**2`` is P = V^2/R [W], equal to
    ``row[V]**2 * x[V]**2 / load_resistance`` to rounding.
    """

    row: np.ndarray
    power: float
    load_resistance: float
    flow_speed: float


def sample_scales(wing: Wing, u_star: float, harvester: Harvester | None = None) -> SampleScales:
    """The per-sample factors of the case ``u_star``, ``harvester`` (default the
    wing's): recompute when U*, chi, r, the mounting or omega_alpha changes."""
    harvester = wing.harvester if harvester is None else harvester
    case = {"u_star": check_real("u_star", u_star, positive=True), "chi": harvester.chi,
            "mounting": harvester.mounting}
    row = np.ones(V + 1)
    for name, position, rate in (("plunge", XI, XI_DOT), ("pitch", ALPHA, ALPHA_DOT),
                                 ("flap", DELTA, DELTA_DOT)):
        row[position] = wing.scale(name, **case)
        row[rate] = wing.scale(name + "_rate", **case)
    row[V] = wing.scale("voltage", **case)
    resistance = float(wing.scale("load_resistance") * harvester.r)
    row.flags.writeable = False
    return SampleScales(row=row, power=float(row[V] ** 2 / resistance),
                        load_resistance=resistance,
                        flow_speed=float(wing.scale("flow_speed") * case["u_star"]))


def wing_from_parameters(params: dict) -> Wing:
    """The wing of a node parameter set {name: value}: ``semichord``, ``air_density``,
    ``capacitance``, ``omega_alpha`` required, ``span`` (default 1 m), and the harvester's
    ``mounting``, ``chi``, ``r`` (default the paper's). ValueError naming the first bad
    or missing entry."""
    missing = [name for name in WING_KEYS if name != "span" and name not in params]
    if missing:
        raise ValueError(f"missing {', '.join(missing)}")
    for name in WING_KEYS + ("chi", "r"):
        value = params.get(name, 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    harvester = Harvester(**{k: params[k] for k in ("mounting", "chi", "r") if k in params})
    return Wing(**{k: params[k] for k in WING_KEYS if k in params}, harvester=harvester)


def _positive(name: str, value):
    x = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(x) & (x > 0.0)):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return x if x.ndim else float(x)


def _chi(value):
    x = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(x) & (x >= 0.0)):
        raise ValueError(f"chi must be finite and >= 0, got {value!r}")
    return x if x.ndim else float(x)
