"""The ``units`` rule of the node: one source of truth between the paper's case and SI.

ROS-free. The flow and the load each have two parameters, ``u_star`` / ``flow_speed``
[m/s] and ``r`` / ``load_resistance`` [ohm], tied by the physical wing
(harvester_sim.model.wing: U = U* b omega_alpha, R = r/(omega_alpha C_p)). The
parameters of the node's ``units`` are the ones a user sets (``u_star`` and ``r`` with
``paper``, ``flow_speed`` and ``load_resistance`` with ``si``); the other two follow and
are shown, and setting them is refused with the name of the one to set. A change of
``omega_alpha`` keeps the set pair and moves the followers. At start-up a parameters file
may give either parameter of a pair, or both if they agree.
"""
from __future__ import annotations

import math

from ..model.parameters import Harvester
from ..model.si_keys import add_si
from ..model.wing import Wing, sample_scales
from .parameters import BY_NAME, SI_BY_NAME, WING_PARAMETERS

PAIRS = (("u_star", "flow_speed", "flow_speed"), ("r", "load_resistance", "load_resistance"))
"""(paper parameter, SI parameter, quantity of harvester_sim.model.wing)."""
CASE_KEYS = ("u_star", "chi", "r", "mounting", "omega_alpha")
"""The parameters the per-sample SI factors (:func:`scales`) depend on."""
AGREEMENT = 1e-9
"""Relative difference under which a pair given together agrees."""
ROUNDING = 1e-12
"""Relative difference of a paper value worked out from SI to its range's end that is the
end (the rounding of the scale and back)."""


def wing_of(values: dict) -> Wing:
    """The physical wing of the node's parameter values."""
    return Wing(**{name: values[name] for name in WING_PARAMETERS},
                harvester=Harvester(values["mounting"], values["chi"], values["r"]))


def startup(values: dict, given) -> dict:
    """``values`` with both parameters of each pair consistent: the one ``given`` (names
    set by a parameters file or ``-p``) wins, both given must agree. ValueError with the
    reason."""
    for name in ("units", "flow_speed", "load_resistance"):
        reason = SI_BY_NAME[name].check(values[name])
        if reason:
            raise ValueError(reason)
    wing = wing_of(values)
    out = dict(values)
    for paper, si, quantity in PAIRS:
        scale = float(wing.scale(quantity))
        if paper in given and si in given:
            if not math.isclose(values[paper] * scale, values[si], rel_tol=AGREEMENT):
                raise ValueError(
                    f"{paper} {values[paper]:g} and {si} {values[si]:g} disagree with this "
                    f"wing ({si} = {values[paper] * scale:.6g}): give one of them")
        elif si in given:
            out[paper] = _paper_value(paper, values[si] / scale)
        else:
            out[si] = values[paper] * scale
        _check_follower(paper, out[paper], si, out[si])
    return out


def changes(values: dict, requested: dict) -> dict:
    """The full change set of a runtime request ``requested`` {name: value} on the node's
    ``values``: the request with the followers it moves. ValueError with the reason when
    a follower is set or a follower falls outside its range."""
    units = values["units"]
    for paper, si, _ in PAIRS:
        follower, source = (si, paper) if units == "paper" else (paper, si)
        if follower in requested:
            raise ValueError(f"{follower} follows {source} with units {units}: set {source}")
    new = {**values, **requested}
    wing = wing_of(new)
    out = dict(requested)
    for paper, si, quantity in PAIRS:
        scale = float(wing.scale(quantity))
        if units == "paper":
            new[si] = new[paper] * scale
        else:
            new[paper] = _paper_value(paper, new[si] / scale)
        _check_follower(paper, new[paper], si, new[si])
        follower = si if units == "paper" else paper
        if new[follower] != values[follower]:
            out[follower] = new[follower]
    return out


def ranges(values: dict) -> dict:
    """{SI parameter: (low, high)}: the model's range of its paper parameter through the
    wing of ``values`` (for the descriptors of ``flow_speed`` and ``load_resistance``)."""
    wing = wing_of(values)
    out = {}
    for paper, si, quantity in PAIRS:
        scale = float(wing.scale(quantity))
        out[si] = (BY_NAME[paper].low * scale, BY_NAME[paper].high * scale)
    return out


def _paper_value(paper: str, value: float) -> float:
    """A paper value worked out from SI, on its range's end where it lies within rounding
    of it: the ends of an SI range (:func:`ranges`) are the paper range's ends, scaled."""
    spec = BY_NAME[paper]
    for end in (spec.low, spec.high):
        if end is not None and math.isclose(value, end, rel_tol=ROUNDING, abs_tol=0.0):
            return float(end)
    return value


def _check_follower(paper: str, paper_value: float, si: str, si_value: float) -> None:
    reason = BY_NAME[paper].check(paper_value)
    if reason:
        raise ValueError(f"{si} {si_value:g} is {paper} = {paper_value:.6g} with this wing: "
                         f"{reason}")
    reason = SI_BY_NAME[si].check(si_value)
    if reason:
        raise ValueError(reason)


def scales(values: dict):
    """The per-sample SI factors (harvester_sim.model.wing.SampleScales) of the node's
    current case; None with units paper (the samples are published as marched)."""
    if values["units"] != "si":
        return None
    return sample_scales(wing_of(values), values["u_star"])


def si_keys(values: dict, payload: dict) -> dict:
    """The SI keys (harvester_sim.model.si_keys) of the flat ``payload`` with the wing of
    ``values``, without the keys ``payload`` has."""
    return {k: v for k, v in add_si(wing_of(values), payload).items() if k not in payload}
