"""Limit cycles by shooting for one case (``harvester-sim lco --method shooting``), and the
orbit analysis behind a marched result (:func:`crosscheck`).

:func:`lco_shooting` needs only the system: it starts from a short RK4 march from the
paper's initial condition (or from ``guess``, or, given the family ``build``, from the
Hopf point's normal form continued to U*), converges the orbit by shooting, and, when
that orbit is flip-unstable (leading multiplier < -1), looks for the period-two orbit
from the march state with twice the period.
"""
from __future__ import annotations

import numpy as np

from ..march import initial_state
from ..march.measure import upward_crossings
from ..model.system import ALPHA, CASE_KEYS, PolynomialSystem
from . import floquet
from .flow import STEP, flow
from .shooting import Orbit, ShootingError, solve

MARCH_CHUNK = 1000.0
"""Time units per chunk of the starting march (one paper block)."""


def short_march(system: PolynomialSystem, x0=None, *, chunks: int = 20, settle: float = 0.02,
                floor: float = 1e-9, step: float = 0.05):
    """March from ``x0`` (the paper's initial state by default) in chunks of
    :data:`MARCH_CHUNK` until the chunk maximum of |alpha| changes by less than ``settle``
    (relative) or ``chunks`` are spent. Returns (x_end, period estimate or None, status)
    with status "decayed" (below ``floor``, or A stable and falling) or "running"."""
    x = initial_state(system) if x0 is None else np.asarray(x0, dtype=float)
    stable_a = np.linalg.eigvals(system.a).real.max() < 0.0
    steps = int(round(MARCH_CHUNK / step))
    prev = None
    for _ in range(chunks):
        x_new, _, xs = flow(system, x, MARCH_CHUNK, steps=steps, record=True)
        alpha = system.reconstruct(xs)[:, ALPHA]
        peak = np.abs(alpha).max()
        if not np.isfinite(peak):
            raise ValueError("the starting march diverged")
        x = x_new
        if peak < floor or (stable_a and prev is not None and peak < prev):
            return x, None, "decayed"
        if prev is not None and abs(peak - prev) <= settle * prev:
            break
        prev = peak
    ups = upward_crossings(np.linspace(0.0, MARCH_CHUNK, steps + 1), alpha)
    period = float(np.diff(ups).mean()) if ups.size >= 2 else None
    return x, period, "running"


def _from_hopf(build, u_star: float) -> Orbit:
    from .continuation import branch_from_hopf
    _, branches, _ = branch_from_hopf(build, u_star, switch=False)
    point, orbit = branches[0].points[-1]
    if abs(point - u_star) > 1e-9:
        raise ShootingError(f"the branch from the Hopf point did not reach U* = {u_star:g}")
    return orbit


def find_orbit(system: PolynomialSystem, *, guess=None, build=None, step: float = STEP,
               tol: float = 1e-10) -> tuple[Orbit | None, str]:
    """The attracting orbit of ``system`` by shooting, and a status: "converged",
    "period-two", "decayed" (no orbit; the march decayed) or "unconverged"."""
    candidates = []
    if guess is not None:
        x0, period = (guess.x0, guess.period) if isinstance(guess, Orbit) else guess
        candidates.append(("guess", np.asarray(x0, dtype=float), float(period)))
    orbit = None
    if build is not None and guess is None and system.case is not None:
        try:
            orbit = _from_hopf(build, system.case.u_star)
        except (ShootingError, ValueError):
            orbit = None
        if orbit is not None and orbit.stable:
            return orbit, "converged"
    x_march, period, status = None, None, "unconverged"
    if orbit is None or not orbit.stable:
        x_march, period, status = short_march(system)
        if status == "decayed" and orbit is None and guess is None:
            return None, "decayed"
        if period is not None:
            candidates.append(("march", x_march, period))
    for _, x0, T in candidates:
        try:
            found = solve(system, x0, T, step=step, tol=tol)
        except ShootingError:
            continue
        if found.stable or orbit is None:
            orbit = found
        if orbit.stable:
            break
    if orbit is None:
        return None, "unconverged"
    if not orbit.stable and orbit.leading.real < -1.0 and x_march is not None:
        # flip-unstable: the attractor near it has twice the period
        try:
            doubled = solve(system, x_march, 2.0 * orbit.period, mode="full", step=step, tol=tol)
            if doubled.period > 1.5 * orbit.period and doubled.stable:
                return doubled, "period-two"
        except ShootingError:
            pass
    return orbit, "converged"


def orbit_dict(orbit: Orbit | None, status: str, system: PolynomialSystem) -> dict:
    """The ``lco`` JSON keys for a shot orbit, plus multipliers and stability."""
    keys = ("alpha_deg", "xi", "delta_deg", "v", "period", "omega", "mean_power",
            "mean_power_ref")
    out = {"status": status, **{k: None for k in keys},
           "growth_rate": float(np.linalg.eigvals(system.a).real.max()), "blocks": None,
           "method": "shooting", "multipliers": [], "stable": None}
    if orbit is not None:
        m = orbit.measure()
        out.update({k: m[k] for k in keys})
        out.update(alpha_min_deg=m["alpha_min_deg"], multipliers=floquet.multipliers_json(orbit),
                   stable=orbit.stable, symmetric=orbit.symmetric,
                   leading_multiplier=[orbit.leading.real, orbit.leading.imag],
                   decay_time=orbit.decay_time)
    if system.case is not None:
        out.update(system.case.as_dict(CASE_KEYS))
    return out


def lco_shooting(system: PolynomialSystem, *, guess=None, dt: float | None = None,
                 build=None, tol: float = 1e-10) -> dict:
    """The limit cycle of ``system`` by shooting, as the marched ``lco`` JSON keys plus
    ``multipliers`` [[re, im], ...] (Floquet, by decreasing modulus) and ``stable``.

    ``guess``: an :class:`Orbit` or (x0, period) to start from; ``dt``: RK4 step of the
    shooting (default :data:`.flow.STEP`); ``build``: the family U* -> system, to start
    from the Hopf point's normal form instead of a short march.

    ``status`` is "converged" (a periodic orbit), "period-two" (the stable orbit found
    has twice the period of a flip-unstable one), "decayed" (no orbit: the start march
    decays) or "unconverged" (shooting failed). ``stable`` False means the orbit found
    is not an attractor (e.g. past a period-doubling cascade, where the response is
    chaotic).
    """
    if not isinstance(system, PolynomialSystem):
        raise ValueError(f"system must be a PolynomialSystem, got {type(system).__name__}")
    step = STEP if dt is None else float(dt)
    if not (np.isfinite(step) and step > 0):
        raise ValueError(f"dt must be > 0, got {dt!r}")
    orbit, status = find_orbit(system, guess=guess, build=build, step=step, tol=tol)
    return orbit_dict(orbit, status, system)


def crosscheck(system: PolynomialSystem, lco_result, *, build=None,
               block: float = MARCH_CHUNK, march_tol: float = 1e-3) -> dict:
    """What the orbit analysis says about a marched limit cycle ``lco_result`` (an
    LcoResult or its ``as_dict()``): the attractor type, its leading Floquet multiplier
    and the e-folding time of the transient, and, when the march ended unconverged or
    period-two, why (a multiplier near +1 is a slow approach, one near -1 a slowly
    decaying flip alternation that the block march reads as period two). ``block`` and
    ``march_tol`` are the march's block length (tau) and convergence tolerance."""
    march = lco_result.as_dict() if hasattr(lco_result, "as_dict") else dict(lco_result)
    orbit, status = find_orbit(system, build=build)
    out = {"march_status": march.get("status"), "orbit_status": status}
    if orbit is None:
        out.update(attractor="equilibrium" if status == "decayed" else "unknown",
                   leading_multiplier=None, decay_time=None, explanation=(
                       "no limit cycle found; the march decays onto the equilibrium"
                       if status == "decayed" else "shooting did not converge"))
        return out
    lead = orbit.leading
    kind = ("period-two limit cycle" if status == "period-two" else
            "symmetric limit cycle" if orbit.symmetric else "asymmetric limit cycle")
    if not orbit.stable:
        kind = "unstable " + kind
    m = orbit.measure()
    out.update(attractor=kind, stable=orbit.stable, period=orbit.period,
               alpha_deg=m["alpha_deg"], alpha_min_deg=m["alpha_min_deg"],
               leading_multiplier=[lead.real, lead.imag], decay_time=orbit.decay_time,
               decay_blocks=orbit.decay_time / block)
    if march.get("alpha_deg") and orbit.stable:
        out["march_alpha_error"] = (march["alpha_deg"] - m["alpha_deg"]) / m["alpha_deg"]
    if march.get("status") in ("unconverged", "period-two") and orbit.stable:
        if abs(lead.imag) < 1e-12 and lead.real < 0:
            out["explanation"] = (
                f"the attractor is a period-one {kind} with leading multiplier {lead.real:.5f}: "
                f"the alternation the march sees is its flip transient, decaying with e-folding "
                f"time {orbit.decay_time:.0f} tau ({orbit.decay_time / block:.1f} blocks)")
        else:
            out["explanation"] = (
                f"leading multiplier {abs(lead):.5f} close to 1: the approach to the cycle "
                f"decays with e-folding time {orbit.decay_time:.0f} tau "
                f"({orbit.decay_time / block:.1f} blocks), so the march settles slowly")
            if "march_alpha_error" in out:
                # a deviation d changes by d (1 - exp(-block / tau_d)) per block: the
                # march's test passes once that falls below its tolerance
                shrink = 1.0 - np.exp(-block / orbit.decay_time)
                left = abs(out["march_alpha_error"]) * shrink / march_tol
                out["more_blocks_needed"] = float(max(0.0, orbit.decay_time / block * np.log(left)))
                out["explanation"] += (f"; it is {100 * out['march_alpha_error']:+.2f} % off the "
                                       f"cycle and needs about {out['more_blocks_needed']:.0f} "
                                       f"more blocks to pass the {100 * march_tol:g} % test")
    return out
