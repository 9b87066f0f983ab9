"""The node's parameters: one table of names, defaults, ranges and descriptions.

The table drives the ROS declarations (descriptors with ranges and descriptions, so
``ros2 param describe`` is useful), the defaults of config/harvester_sim.yaml and the
validation of a change. ``check`` is ROS-free: it returns the reason a value is refused,
or None; rclpy adds its own type and range checks before the node's callback runs. The
descriptors and the declaration on a node are :mod:`harvester_sim.ros.descriptors`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ..model.parameters import MOUNTINGS, TREATMENTS

MODELS = ("nfom", "nrom", "both")
GUST_MODELS = ("none", "dryden")
SEED_MAX = 2**31 - 1
DEFAULT_OMEGA_ALPHA = 10.0
"""Pitch natural frequency omega_alpha [rad/s] of the default wing (1.59 Hz): with
U* = 7 the flutter cycle (omega0 = 0.0845 per unit tau) is at 0.94 Hz of wall time."""


@dataclass(frozen=True)
class Spec:
    """One parameter: default (its type is the parameter type), closed range, choices
    (listed with the default first, :attr:`listed`)."""

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    constraints: str = ""

    @property
    def listed(self) -> tuple[str, ...]:
        """The choices as a user reads them: the default first, the others in order."""
        return tuple(sorted(self.choices, key=lambda c: c != self.default))

    def check(self, value) -> str | None:
        """Why ``value`` is refused, or None when it is acceptable."""
        kind = type(self.default)
        if kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                return f"{self.name} must be an integer, got {type(value).__name__} {value!r}"
            if not self.low <= value <= self.high:
                return f"{self.name} must lie in [{self.low}, {self.high}], got {value!r}"
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{self.name} must be a double, got {type(value).__name__} {value!r}"
            if not math.isfinite(value):
                return f"{self.name} must be finite, got {value!r}"
            if value == 0 and math.copysign(1.0, value) < 0:
                return f"{self.name} is a signed zero (-0.0), whose sign means nothing: write 0.0"
            if not self.low <= value <= self.high:
                return f"{self.name} must lie in [{self.low:g}, {self.high:g}], got {value!r}"
        elif not isinstance(value, kind):
            return f"{self.name} must be a {kind.__name__}, got {type(value).__name__} {value!r}"
        elif self.choices and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.listed)}, got {value!r}"
        elif self.name == "frame_id" and not value.strip():
            return "frame_id must not be empty"
        elif self.name == "basis":
            from ..reduction import parse_basis
            try:
                parse_basis(value)
            except ValueError as exc:
                return f"basis: {exc}"
        return None


def default_log_path() -> str:
    """runs/harvester_sim-<UTC time stamp to the millisecond>, a rosbag2 bag folder relative
    to the working directory (its file is harvester_sim-<stamp>_0.mcap); two harvesters
    started together get two folders."""
    now = time.time()
    stamp = time.strftime("%Y%m%dT%H%M%S", time.gmtime(now))
    return f"runs/harvester_sim-{stamp}.{int(now * 1000) % 1000:03d}Z"


PARAMETERS: tuple[Spec, ...] = (
    Spec("model", "nfom", "model marched: nfom (15 states, Eq. (fom)), nrom (Eq. (reduced)) or "
         "both in lockstep from the same state, publishing under nfom/ and nrom/",
         choices=MODELS, read_only=True),
    Spec("u_star", 7.0, "reduced velocity U* = U/(b omega_alpha); a change continues from the "
         "current state; follows flow_speed with units si", 1.0, 20.0),
    Spec("chi", 0.2, "transducer coupling chi (Eq. (groups)); a change rebuilds the model, "
         "keeps the state and the voltage", 0.0, 5.0),
    Spec("r", 1.0, "dimensionless load resistance r = R C_p omega_alpha (Eq. (circuit)); a "
         "change continues from the current state; follows load_resistance with units si", 1e-3, 1e3),
    Spec("mounting", "plunge", "degree of freedom carrying the transducer; a change rebuilds "
         "the model, keeps the mechanical state and sets the voltage to 0",
         choices=MOUNTINGS),
    Spec("treatment", "reproject", "NROM velocity treatment: reproject (Eq. (areproj)) or "
         "expand (Eq. (aexp))", choices=TREATMENTS),
    Spec("basis", "critical,second", "NROM basis, comma list of mode sets",
         constraints="comma list of critical, second, flap, electrical, full"),
    Spec("u_ref", 7.0, "NROM construction point U*_ref (the basis comes from A(U*_ref))",
         1.0, 20.0),
    Spec("dt", 0.05, "Heun step in tau = U t / b (the paper's 0.05)", 1e-3, 0.5),
    Spec("omega_alpha", DEFAULT_OMEGA_ALPHA, "pitch natural frequency omega_alpha [rad/s]: "
         "tau = U* omega_alpha t maps the model to wall-clock seconds", 0.01, 1e4),
    Spec("semichord", 0.1, "semichord b [m] of the physical wing (doc/model.md section 8): "
         "lengths are per unit b", 1e-3, 10.0, read_only=True),
    Spec("air_density", 1.225, "air density rho [kg/m^3]: the mass per unit span is "
         "m = mu pi rho b^2", 1e-2, 2e3, read_only=True),
    Spec("capacitance", 1e-7, "transducer capacitance C_p [F] of the whole wing: the load is "
         "R = r/(omega_alpha C_p)", 1e-12, 1e-3, read_only=True),
    Spec("span", 1.0, "span s [m] of the physical wing (1: per metre of span); C_p and R are "
         "those of the whole span", 1e-3, 100.0, read_only=True),
    Spec("units", "paper", "units of voltage, power and joint_states: paper (the paper's "
         "dimensionless v, chi v^2/r, xi and tau-rates) or si (V, W, m and rad, per second); "
         "the parameters of the chosen units are set, the others follow (live/units.py)",
         choices=("paper", "si"), read_only=True),
    Spec("flow_speed", 7.0, "flow speed U = U* b omega_alpha [m/s]; the range that applies is "
         "U* in [1, 20] with this wing", 0.0, 1e6),
    Spec("load_resistance", 1e6, "load resistance R = r/(omega_alpha C_p) [ohm]; the range "
         "that applies is r in [1e-3, 1e3] with this wing", 0.0, 1e15),
    Spec("real_time_factor", 1.0, "simulated seconds per wall second (1 = real time); "
         "0 = as fast as possible", 0.0, 1000.0),
    Spec("sample_rate", 50.0, "publications per simulated second [Hz] of voltage, power, "
         "joint_states and state", 0.1, 1000.0),
    Spec("divergence_bound", 1e4, "the march stops with an error when any state exceeds "
         "this magnitude or is not finite; ~/reset recovers", 1e-6, 1e6),
    Spec("start_paused", False, "start with the march paused (resume with ~/pause false)",
         read_only=True),
    Spec("marker_rate", 30.0, "publications per wall second [Hz] of the section markers "
         "(visualization_msgs/MarkerArray on markers); 0 disables them", 0.0, 120.0,
         read_only=True),
    Spec("frame_id", "harvester", "header frame of the markers (the drawing plane is its "
         "X-Z plane, Z up)", read_only=True, constraints="a non-empty frame name"),
    Spec("command_timeout", 0.5, "wall seconds after the last valid command on gust or "
         "flap_moment at which that input returns to 0 (WARN on /diagnostics until commands "
         "come again); 0 holds the last command forever", 0.0, 3600.0),
    Spec("max_gust", 0.1, "largest |w_g| a gust command may ask (vertical gust velocity / U); "
         "beyond it the command is clamped and counted", 0.0, 1.0),
    Spec("max_flap_moment", 0.1, "largest |u_delta| a flap_moment command may ask (hinge "
         "moment / flap hinge stiffness, the static flap angle in rad it would hold); beyond "
         "it the command is clamped and counted", 0.0, 10.0),
    Spec("gust_model", "none", "turbulence the node generates and adds to the commanded gust: "
         "none, or dryden (vertical Dryden turbulence, seeded)", choices=GUST_MODELS),
    Spec("gust_intensity", 0.01, "Dryden intensity sigma_w / U", 0.0, 1.0),
    Spec("gust_length_scale", 10.0, "Dryden length scale L_w / b (per unit semi-chord)",
         0.1, 1e5),
    Spec("gust_seed", 0, "seed of the generated turbulence (a change starts a new sequence)",
         0, SEED_MAX),
    Spec("log_path", "", "MCAP log of the run: a bag folder (default runs/harvester_sim-<UTC>, "
         "rosbag2's layout) or a file ending in .mcap; empty disables logging; read-only so "
         "nobody can redirect the node's writes",
         read_only=True),
)
BY_NAME = {spec.name: spec for spec in PARAMETERS}
WING_PARAMETERS = ("semichord", "air_density", "capacitance", "span", "omega_alpha")
"""The physical wing (harvester_sim.model.wing.Wing) among the parameters."""
SI_PARAMETERS = tuple(BY_NAME[name] for name in ("units", "flow_speed", "load_resistance"))
"""The node in SI (issue 25, harvester_sim.live.units): the units and the SI pair."""
SI_BY_NAME = {spec.name: spec for spec in SI_PARAMETERS}
GUST_KEYS = ("gust_model", "gust_intensity", "gust_length_scale", "gust_seed")
"""The parameters of the turbulence the node generates."""
MODEL_KEYS = ("model", "u_star", "chi", "r", "mounting", "treatment", "basis", "u_ref", "dt",
              "omega_alpha", "divergence_bound") + GUST_KEYS
"""The parameters the march itself reads (the rest belong to the node)."""


def defaults() -> dict:
    """{name: default} of the table, log_path a fresh time-stamped folder."""
    values = {spec.name: spec.default for spec in PARAMETERS}
    values["log_path"] = default_log_path()
    return values


def check(name: str, value) -> str | None:
    """Why ``name := value`` is refused (unknown, read-only excluded), or None."""
    spec = BY_NAME.get(name)
    if spec is None:
        return f"unknown parameter {name!r}"
    return spec.check(value)


def doubles(specs=PARAMETERS) -> frozenset:
    """The names of the double parameters of ``specs``."""
    return frozenset(spec.name for spec in specs if type(spec.default) is float)


def refusal(changes: dict, by_name: dict) -> str | None:
    """Why :meth:`Spec.check` of the table ``by_name`` refuses one of ``changes`` {name:
    value}, or None (names outside the table, rclpy's own, are not checked here)."""
    for name, value in changes.items():
        reason = by_name[name].check(value) if name in by_name else None
        if reason:
            return reason
    return None
