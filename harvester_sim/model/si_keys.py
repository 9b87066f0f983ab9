"""SI keys beside the dimensionless keys of a result (``u_star`` -> ``flow_speed_m_s``,
``mean_power`` -> ``mean_power_w``, ...), the contract of ``--wing`` on the offline tools and
of a result in SI units anywhere (doc/model.md section 8). numpy only.
"""
from __future__ import annotations

import math

from .wing import Wing, to_si

KEYS = {
    "u_star": ("flow_speed_m_s", "flow_speed", 1.0),
    "u_star_flutter": ("flutter_speed_m_s", "flow_speed", 1.0),
    "r": ("load_resistance_ohm", "load_resistance", 1.0),
    "r_star": ("load_resistance_ohm", "load_resistance", 1.0),
    "r_low": ("r_low_ohm", "load_resistance", 1.0),
    "r_high": ("r_high_ohm", "load_resistance", 1.0),
    "xi": ("plunge_m", "plunge", 1.0),
    "v": ("voltage_v", "voltage", 1.0),
    "v_rms": ("voltage_rms_v", "voltage", 1.0),
    "power": ("power_w", "power", 1.0),
    "mean_power": ("mean_power_w", "power", 1.0),
    "mean_power_stderr": ("mean_power_stderr_w", "power", 1.0),
    "std_power": ("std_power_w", "power", 1.0),
    "max_power": ("max_power_w", "power", 1.0),
    "energy": ("energy_j", "energy", 1.0),
    "period": ("period_s", "time", 1.0),
    "omega": ("frequency_hz", "frequency", 1.0 / (2.0 * math.pi)),
    "omega_flutter": ("flutter_frequency_hz", "frequency", 1.0 / (2.0 * math.pi)),
    "growth_rate": ("growth_rate_per_s", "frequency", 1.0),
    "w_g": ("gust_m_s", "gust", 1.0),
}
"""dimensionless key -> (SI key, quantity of :mod:`harvester_sim.model.wing`, factor)."""
SPREADS = ("amplitude", "std")
"""Entries converted where a key of KEYS holds a dict (``"xi": {"amplitude": ...}``)."""
OPAQUE = ("errors", "orbit_analysis", "percentiles", "histogram", "flatness")
"""Entries left alone: per-cent errors, and tables whose numbers are not of one quantity."""



def add_si(wing: Wing, payload, context: dict | None = None):
    """``payload`` with the SI image of each key of :data:`KEYS` beside it, in every
    nested dict and list; the case of a dict (``u_star``, ``chi``, ``mounting``) is its own
    or the enclosing one's."""
    if isinstance(payload, list):
        return [add_si(wing, item, context) for item in payload]
    if not isinstance(payload, dict):
        return payload
    context = dict(context or {})
    context.update({k: payload[k] for k in ("u_star", "chi", "mounting")
                    if isinstance(payload.get(k), (int, float, str))})
    if "u_star_flutter" in payload:
        context.setdefault("u_star", payload["u_star_flutter"])
    out = {}
    for key, value in payload.items():
        out[key] = value if key in OPAQUE else add_si(wing, value, context)
    for key, value in payload.items():
        if key not in KEYS or key in OPAQUE:
            continue
        name, quantity, factor = KEYS[key]
        if name in payload:
            continue
        if isinstance(value, dict):
            spread = {k: _convert(wing, quantity, v, factor, context) for k, v in value.items()
                      if k in SPREADS}
            if spread:
                out[name] = spread
        else:
            converted = _convert(wing, quantity, value, factor, context)
            if converted is not None:
                out[name] = converted
    if "mean_power_ref" in payload and "mean_power_w" not in out:
        # the common reference P/(m b^2 omega_alpha^3) per unit span (paper Section 2.2)
        ref = payload["mean_power_ref"]
        if _number(ref):
            out["mean_power_w"] = float(ref) * wing.span * wing.mass * wing.semichord ** 2 \
                * wing.omega_alpha ** 3
    if "gust" in payload and isinstance(payload["gust"], dict) and "u_star" in context:
        gust = dict(out["gust"])
        if _number(gust.get("amplitude")):
            gust["amplitude_m_s"] = float(to_si(wing, "gust", gust["amplitude"],
                                                u_star=context["u_star"]))
        out["gust"] = gust
    return out


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _convert(wing: Wing, quantity: str, value, factor: float, context: dict):
    """The SI image of one number, or None where it is missing or the case lacks what the
    quantity needs (a voltage without a mounting, a rate without U*)."""
    if not _number(value) or math.isnan(value):
        return None
    case = {}
    if quantity in ("voltage", "power", "energy"):
        mounting = context.get("mounting")
        if mounting not in ("plunge", "pitch", "flap"):
            return None
        case["mounting"] = mounting
        if quantity == "voltage":
            if "chi" not in context:
                return None
            case["chi"] = context["chi"]
    if quantity in ("energy", "time", "frequency", "gust"):
        if "u_star" not in context:
            return None
        case["u_star"] = context["u_star"]
    return float(to_si(wing, quantity, value, **case)) * factor
