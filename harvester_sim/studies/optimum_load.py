"""The optimum load r*(mounting, chi, U*): the maximum of the settled LCO power over r.

The mean power of the settled limit cycle, P(r) = <chi v^2 / r> (Eq. (power)), has one
interior maximum in r for every coupling (paper Section 5.3) and is flat around it. Each
P(r) here is the periodic orbit computed by shooting (:func:`harvester_sim.orbits.
find_orbit`, residual 1e-10, each orbit starting from the nearest one already found), so
P is smooth to far below the differences a maximisation has to resolve; the paper's block
march stops at a 0.1 % change of the block amplitude, too coarse for that. The maximum is
bracketed by doubling r away from ``r_start`` uphill, then located by bounded Brent
(:func:`scipy.optimize.minimize_scalar`) in x = ln r. Around it the result gives the
power curve, the flatness P(r* (1 -+ 10 %)) / P(r*) - 1, and the band of r where P stays
within ``tolerance`` of P(r*) (its edges by root finding): the resolution in r that a
tracker needs.

numpy/scipy only.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ..model import Harvester, PolynomialSystem, check_u_star, nfom
from ..model.parameters import check_real

Build = Callable[[float], PolynomialSystem]
"""r -> the system at that load (the other parameters fixed)."""

FLATNESS_FACTORS = (0.9, 1.1)
"""r* (1 -+ 10 %): where the flatness of the curve is reported."""
BRACKET_FACTOR = 2.0
"""Factor on r between the points of the bracketing walk."""


class LoadCurve:
    """P(r) of the settled limit cycle, evaluated on demand and remembered.

    ``build(r)`` gives the system at load r. Each orbit starts from the orbit already
    found nearest in ln r (the first from a short march), so a dense set of evaluations
    costs a few Newton steps each. ``evaluations`` counts the orbits computed.
    """

    def __init__(self, build: Build):
        self.build = build
        self._orbits: dict[float, object] = {}     # ln r -> Orbit (None: the cycle decays)
        self.evaluations = 0

    def orbit(self, r: float):
        """The stable periodic orbit at load ``r``; None when the response decays (no
        cycle, no power). ValueError when no stable orbit is found."""
        from ..orbits import find_orbit
        x = math.log(r)
        if x not in self._orbits:
            known = [k for k, o in self._orbits.items() if o is not None]
            guess = self._orbits[min(known, key=lambda k: abs(k - x))] if known else None
            orbit, status = find_orbit(self.build(r), guess=guess)
            if status == "unconverged" or (orbit is not None and not orbit.stable):
                raise ValueError(f"no stable limit cycle found at r = {r:.6g} (shooting "
                                 f"{status}{', unstable orbit' if orbit is not None else ''})")
            self._orbits[x] = orbit
            self.evaluations += 1
        return self._orbits[x]

    def measure(self, r: float) -> dict | None:
        """The orbit's measurement (alpha_deg, v, period, mean_power, ...), None if decayed."""
        orbit = self.orbit(r)
        return None if orbit is None else orbit.measure()

    def power(self, r: float) -> float:
        """Mean power chi <v^2> / r of the settled cycle at ``r`` (0 when it decays)."""
        m = self.measure(r)
        return 0.0 if m is None else m["mean_power"]


def _bracket(power, x0: float, lo: float, hi: float) -> tuple[float, float]:
    """An interval of x = ln r in [lo, hi] holding the maximum of ``power(x)``: from x0,
    step by ln BRACKET_FACTOR uphill until the power falls (or a bound is reached)."""
    h = math.log(BRACKET_FACTOR)
    clip = lambda x: min(max(x, lo), hi)              # noqa: E731
    b = clip(x0)
    a, c = clip(b - h), clip(b + h)
    while True:
        if c > b and power(c) > power(b):
            a, b, c = b, c, clip(c + h)
        elif a < b and power(a) > power(b):
            a, b, c = clip(a - h), a, b
        else:
            return a, c


def _unimodal(rows) -> bool:
    """True when the power rises, then falls along ``rows`` (sorted by r)."""
    steps = np.sign(np.diff([row["mean_power"] for row in rows]))
    steps = steps[steps != 0]
    return bool(np.all(np.diff(steps) <= 0))


def optimum_load(u_star: float = 7.0, mounting: str = "plunge", chi: float = 0.2, *,
                 bounds: tuple[float, float] = (1e-3, 1e3), r_start: float = 1.0,
                 tolerance: float = 1e-3, span: float = 2.0, points: int = 17,
                 xtol: float = 1e-5, build: Build | None = None) -> dict:
    """The load r* that maximises the settled mean power at (mounting, chi, U*).

    Parameters
    ----------
    u_star, mounting, chi : the case (NFOM); ``build`` (r -> system) replaces the NFOM,
        e.g. by an NROM of the same case.
    bounds : the range of r searched (default the live node's range of ``r``).
    r_start : where the bracketing walk starts.
    tolerance : relative power loss that defines the band of r reported (0.1 %).
    span, points : the curve, ``points`` loads spaced evenly in ln r over
        [r* / span, r* span].
    xtol : absolute tolerance of the maximisation in ln r.

    Returns
    -------
    dict
        The case; r_star, the measurement there (mean_power, mean_power_ref, alpha_deg,
        v, period, omega); at_bound (r* is an end of ``bounds``); flatness ([{factor, r,
        mean_power, relative}] at r* x 0.9 and 1.1, relative = P/P* - 1); band
        {tolerance, r_low, r_high} (None where the band reaches past the curve); curve
        [{r, mean_power, mean_power_ref, relative}]; unimodal (the curve rises, then
        falls: when False, r* is the local maximum found from ``r_start``); evaluations
        (orbits computed).

    Examples
    --------
    The optimum at plunge, chi = 1, U* = 7, searched near it (the full search from
    r = 1 finds the same r*):

    >>> from harvester_sim.studies.optimum_load import optimum_load
    >>> best = optimum_load(7.0, "plunge", 1.0, bounds=(1.7, 2.1), r_start=1.9, points=2,
    ...                     span=1.05, xtol=1e-3)
    >>> round(best["r_star"], 2), f"{best['mean_power']:.4e}"
    (1.91, '2.3424e-03')
    """
    u_star = check_u_star(u_star)
    harvester = Harvester(mounting=mounting, chi=chi)       # validates mounting and chi
    if not harvester.enabled:
        raise ValueError("the optimum load needs a harvester: mounting plunge, pitch or flap")
    if harvester.chi == 0.0:
        raise ValueError("chi = 0 harvests nothing: the optimum load needs chi > 0")
    low, high = (check_real(f"bounds[{i}]", b, positive=True) for i, b in enumerate(bounds))
    if not low < high:
        raise ValueError(f"bounds must satisfy low < high, got {bounds!r}")
    r_start = check_real("r_start", r_start, positive=True)
    if not low <= r_start <= high:
        raise ValueError(f"r_start must lie in [{low:g}, {high:g}], got {r_start!r}")
    tolerance = check_real("tolerance", tolerance, positive=True)
    span = check_real("span", span, positive=True)
    if span <= 1.0:
        raise ValueError(f"span must be > 1, got {span!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    xtol = check_real("xtol", xtol, positive=True)
    if build is None:
        build = lambda r: nfom(u_star, harvester=replace(harvester, r=r))   # noqa: E731

    curve = LoadCurve(build)
    power = lambda x: curve.power(math.exp(x))      # noqa: E731  (in x = ln r)
    lo, hi = math.log(low), math.log(high)
    a, c = _bracket(power, math.log(r_start), lo, hi)
    x_star = float(minimize_scalar(lambda x: -power(x), bounds=(a, c), method="bounded",
                                   options={"xatol": xtol}).x)
    x_star = max((a, x_star, c), key=power)     # Brent never tries the ends of its interval
    r_star = math.exp(x_star)
    best = curve.measure(r_star)
    if best is None:
        raise ValueError(f"no limit cycle at any r in [{low:g}, {high:g}] "
                         f"(U* = {u_star:g}, {mounting}, chi = {harvester.chi:g}): "
                         "nothing to harvest")
    p_star = best["mean_power"]
    to_ref = best["mean_power_ref"] / p_star

    def row(x):
        p = power(x)
        return {"r": math.exp(x), "mean_power": p, "mean_power_ref": p * to_ref,
                "relative": p / p_star - 1.0}

    flatness = [{"factor": f, **row(x_star + math.log(f))} for f in FLATNESS_FACTORS
                if lo <= x_star + math.log(f) <= hi]
    xs = [float(x) for x in np.linspace(x_star - math.log(span), x_star + math.log(span), points)
          if lo <= x <= hi]
    rows = [row(x) for x in xs]
    # band edges: the root of P/P* = 1 - tolerance between r* and the nearest curve point
    # outside the band on each side (P is unimodal, so there is one root on each side)
    edges = []
    for outside in ([x for x in reversed(xs) if x < x_star], [x for x in xs if x > x_star]):
        out = next((x for x in outside if power(x) < (1.0 - tolerance) * p_star), None)
        edges.append(None if out is None else math.exp(brentq(
            lambda x: power(x) / p_star - (1.0 - tolerance), x_star, out, xtol=xtol)))
    return {
        "u_star": u_star, "mounting": mounting, "chi": harvester.chi,
        "model": curve.orbit(r_star).system.case.model,
        "unimodal": _unimodal([row(x) for x in sorted(xs + [x_star])]),
        "r_star": r_star, "at_bound": x_star in (lo, hi),
        **{k: best[k] for k in ("mean_power", "mean_power_ref", "alpha_deg", "v", "period",
                                "omega")},
        "flatness": flatness,
        "band": {"tolerance": tolerance, "r_low": edges[0], "r_high": edges[1]},
        "curve": rows,
        "evaluations": curve.evaluations,
        "method": "shooting, bounded Brent in ln r",
    }
