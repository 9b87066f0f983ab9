"""The limit cycle in turbulence: harvested power above flutter with a Dryden gust.

The system (NFOM or NROM) is marched from the paper's initial condition with the seeded
Dryden gust of :mod:`harvester_sim.model.turbulence` held over each Heun step, chunk by
chunk (the generator continues its sequence across chunks, exactly as in one go). After
``settle`` tau (the growth onto the cycle; the paper's cycles settle within 3000) the
instantaneous power chi v^2 / r is collected over ``duration`` tau: its mean (with the
standard error by batch means, the samples being correlated), standard deviation,
percentiles and histogram, beside the same march without gust (the calm cycle), so the
effect of the turbulence is read against the same window and step.
"""
from __future__ import annotations

import numpy as np

from ..march import initial_state, integrate
from ..model.parameters import check_real
from ..model.system import ALPHA, GUST, PolynomialSystem, V
from ..model.turbulence import Dryden
from .gust_response import MAX_STEPS, batch_mean

CHUNK_STEPS = 20000
PERCENTILES = (5, 50, 95)


def _march(system, dt, n_settle, n_keep, gust=None):
    """(alpha, v) after the settle steps, marched chunk by chunk, and the gust kept."""
    z = initial_state(system)
    kept = {"alpha": [], "v": [], "w_g": []}
    done = 0
    while done < n_settle + n_keep:
        n = min(CHUNK_STEPS, n_settle + n_keep - done)
        u = None
        w = np.zeros(n)
        if gust is not None:
            w = gust.sample(n)
            u = np.zeros((n, system.inputs))
            u[:, GUST] = w
        z, zs = integrate(system, z, n, dt, record_every=1, inputs=u)
        first = max(n_settle - done, 0)
        if first < n:
            x = system.reconstruct(zs[first:])
            kept["alpha"].append(x[:, ALPHA])
            kept["v"].append(x[:, V])
            kept["w_g"].append(w[first:])
        done += n
    return {key: np.concatenate(val) for key, val in kept.items()}


def _stats(series: dict, factor: float, bins: int) -> dict:
    p = factor * series["v"] ** 2
    mean, stderr = batch_mean(p)
    counts, edges = np.histogram(p, bins=bins, range=(0.0, float(p.max()) or 1.0))
    return {"mean_power": mean, "mean_power_stderr": stderr, "std_power": float(p.std()),
            "max_power": float(p.max()),
            "percentiles": {str(q): float(v) for q, v in zip(PERCENTILES, np.percentile(p, PERCENTILES))},
            "histogram": {"edges": edges, "counts": counts},
            "alpha_rms_deg": float(np.degrees(np.sqrt(np.mean(series["alpha"] ** 2)))),
            "alpha_max_deg": float(np.degrees(np.max(np.abs(series["alpha"])))),
            "v_rms": float(np.sqrt(np.mean(series["v"] ** 2)))}


def turbulent_lco(system: PolynomialSystem, dryden: Dryden, seed: int, *, duration: float = 20000.0,
                  settle: float = 3000.0, dt: float = 0.05, bins: int = 40,
                  history_every: int = 10) -> dict:
    """Harvested power of ``system`` in Dryden turbulence; see the module docstring.

    Returns {"turbulent": stats, "calm": stats, "gust": {intensity, length_scale, seed,
    sample std}, "history": {"tau", "alpha_deg", "v", "power", "w_g"} every
    ``history_every`` steps of the turbulent march}.
    """
    duration = check_real("duration", duration, positive=True)
    settle = check_real("settle", settle, nonnegative=True)
    dt = check_real("dt", dt, positive=True)
    if isinstance(bins, bool) or int(bins) != bins or bins < 1:
        raise ValueError(f"bins must be an integer >= 1, got {bins!r}")
    case = system.case
    if case is None or case.mounting == "none" or system.full_dim <= V:
        raise ValueError("the harvested power needs a transducer (mounting is 'none')")
    if system.inputs <= GUST:
        raise ValueError("the system has no gust input")
    factor = case.power_factor
    n_settle, n_keep = int(round(settle / dt)), int(round(duration / dt))
    if n_keep > MAX_STEPS:
        raise ValueError(f"duration {duration:g} at dt = {dt:g} is {n_keep} steps, more than "
                         f"the {MAX_STEPS} a recorded history holds")
    if n_keep < 2 * 20:
        raise ValueError(f"duration {duration:g} is too short for statistics at dt = {dt:g}")
    turbulent = _march(system, dt, n_settle, n_keep, dryden.generator(dt, seed))
    calm = _march(system, dt, n_settle, n_keep)
    tau = dt * (n_settle + 1 + np.arange(n_keep))
    sl = slice(None, None, history_every)
    return {"u_star": case.u_star, "dt": dt, "settle": settle, "duration": duration,
            "gust": {"kind": "dryden", "intensity": dryden.intensity,
                     "length_scale": dryden.length_scale, "seed": seed,
                     "sample_std": float(np.std(turbulent["w_g"]))},
            "turbulent": _stats(turbulent, factor, bins), "calm": _stats(calm, factor, bins),
            "history": {"tau": tau[sl], "alpha_deg": np.degrees(turbulent["alpha"][sl]),
                        "v": turbulent["v"][sl], "power": factor * turbulent["v"][sl] ** 2,
                        "w_g": turbulent["w_g"][sl], "calm_v": calm["v"][sl]}}
