"""``--wing FILE``: the results of a sizing command in SI units beside the dimensionless ones.

FILE is a params file of the ``sim`` node (config/wind_tunnel_wing.yaml); its physical
wing (``semichord``, ``air_density``, ``capacitance``, ``span``, ``omega_alpha``) gives the
units, while the case (U*, chi, r, mounting) stays the command line's. The results gain,
beside each dimensionless key, its SI image named with its unit
(harvester_sim.model.si_keys), keeping every existing key.
"""
from __future__ import annotations

import argparse
import sys

from ..live.parameters import BY_NAME
from ..model.si_keys import KEYS, add_si
from ..model.wing import WING_KEYS, Wing, to_si, wing_from_parameters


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
