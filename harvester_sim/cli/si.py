"""``--wing FILE``: the results of a sizing command in SI units beside the dimensionless ones.

FILE is a params file of the ``sim`` node (config/wind_tunnel_wing.yaml); its physical
wing (``semichord``, ``air_density``, ``capacitance``, ``span``, ``omega_alpha``) gives the
units, while the case (U*, chi, r, mounting) stays the command line's. :func:`add_si`
adds, beside each dimensionless key of a result, its SI image named with its unit
(``u_star`` -> ``flow_speed_m_s``, ``mean_power`` -> ``mean_power_w``, ...), keeping every
existing key. The relations are docs/model.md section 8.
"""
from __future__ import annotations

import argparse
import math
import sys

from ..live.parameters import BY_NAME
from ..model.wing import WING_KEYS, Wing, to_si, wing_from_parameters

# dimensionless key -> (SI key, quantity of harvester_sim.model.wing, extra factor)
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
SPREADS = ("amplitude", "std")
"""Entries converted where a key of KEYS holds a dict (``"xi": {"amplitude": ...}``)."""
OPAQUE = ("errors", "orbit_analysis", "percentiles", "histogram", "flatness")
"""Entries left alone: per-cent errors, and tables whose numbers are not of one quantity."""


def wing_file(path: str) -> dict:
    """The argparse type of --wing: {"wing": Wing, "file": path, "params": the file's
    parameters}; a bad file is one line (argparse: exit status 2)."""
    import yaml
    try:
        with open(path) as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"cannot read {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise argparse.ArgumentTypeError(f"{path} is not valid YAML{where}") from None
    try:
        params = _parameters(data)
        known = set(BY_NAME) | set(WING_KEYS)
        unknown = sorted(set(params) - known)
        if unknown:
            raise ValueError(f"unknown parameter{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(unknown)}")
        wing = wing_from_parameters({"omega_alpha": BY_NAME["omega_alpha"].default, **params})
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{path}: {exc}") from None
    return {"wing": wing, "file": path, "params": params}


def _parameters(data) -> dict:
    """The ros__parameters of a params file (``/**:`` or a node name)."""
    if not isinstance(data, dict) or len(data) != 1:
        raise ValueError("expected one node entry, e.g. '/**: ros__parameters: {...}'")
    (entry,) = data.values()
    params = entry.get("ros__parameters") if isinstance(entry, dict) else None
    if not isinstance(params, dict):
        raise ValueError("expected 'ros__parameters:' with the wing's parameters under the node")
    return params


def add_wing_argument(parser) -> None:
    parser.add_argument("--wing", type=wing_file, default=None, metavar="FILE",
                        help="a params file with the physical wing (semichord, air_density, "
                             "capacitance, span, omega_alpha; config/wind_tunnel_wing.yaml): "
                             "add the results in SI units (m/s, mm, V, mW, kohm); the case "
                             "stays the command line's")


def wing_payload(wing: Wing, source: str) -> dict:
    return {"file": source, "semichord_m": wing.semichord, "air_density_kg_m3": wing.air_density,
            "capacitance_f": wing.capacitance, "span_m": wing.span,
            "omega_alpha_rad_s": wing.omega_alpha, "mass_per_span_kg_m": wing.mass}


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


def with_wing(args, payload: dict) -> dict:
    """``payload`` with its SI keys and the ``wing`` it used (``args.wing`` set); the case
    of the command line (--mounting, --chi, --u-star where single) is the context, and a
    line on stderr says where the file's case differs from it."""
    given = {k: getattr(args, k) for k in ("mounting", "chi", "r", "u_star")
             if isinstance(getattr(args, k, None), (int, float, str))}
    for name in ("chi", "r", "u_star"):     # lists of one value are that value
        value = getattr(args, name, None)
        if isinstance(value, list) and len(value) == 1:
            given[name] = value[0]
    note = case_note(args, {k: v for k, v in given.items() if k != "u_star"})
    if note:
        print(note, file=sys.stderr)
    out = add_si(args.wing["wing"], payload, {k: v for k, v in given.items() if k != "r"})
    for key, (name, quantity, _) in KEYS.items():     # the case's own, where single
        if key in ("u_star", "r") and key in given and name not in out \
                and not (key == "r" and given.get("mounting") == "none"):  # no transducer
            out[name] = float(to_si(args.wing["wing"], quantity, given[key]))
    out["wing"] = wing_payload(args.wing["wing"], args.wing["file"])
    return out


def case_note(args, given: dict) -> str | None:
    """A line saying where the wing file's case differs from the command line's, which
    the command uses (``given``: the command line's {name: value})."""
    params = args.wing["params"]
    differ = [f"{k} {params[k]!r} in the file, {v!r} here" for k, v in given.items()
              if k in params and params[k] != v]
    return (f"note: the case is the command line's ({'; '.join(differ)})" if differ else None)


def headline(wing_arg: dict) -> str:
    w = wing_arg["wing"]
    return (f"wing {wing_arg['file']}: b = {w.semichord:g} m, rho = {w.air_density:g} kg/m^3, "
            f"C_p = {w.capacitance * 1e9:g} nF, span {w.span:g} m, "
            f"omega_alpha = {w.omega_alpha:g} rad/s (m = {w.mass:.4g} kg/m)")


def si_text(si: dict, keys) -> str:
    """``name value unit`` pairs of an SI payload for the text output: ``keys`` are
    (SI key, label, multiplier, unit, format); missing keys are skipped."""
    parts = [f"{label} {si[key] * mult:{fmt}} {unit}" for key, label, mult, unit, fmt in keys
             if si.get(key) is not None]
    return ", ".join(parts)
