"""The harvester below flutter driven by a gust: step, sine or Dryden turbulence.

The response is the linear one (``method="linear"``: the plant x' = A x + B u marched
exactly for inputs held over each output step, :func:`harvester_sim.linear.response.linear_march`),
or the NFOM/NROM march itself (``method="march"``: Heun with the same held inputs, what
the node does), from rest. Besides the history, each gust has its exact summary:

* step (a sharp-edged gust of w_g = ``amplitude`` reaching the leading edge at tau = 0):
  the static deflection -C A^{-1} B w_g the linear plant settles to; from the history the
  peaks, the final state and the energy harvested int chi v^2 / r dtau (the voltage
  returns to zero: v' = q_j' - v / (U* r));
* sine (w_g = ``amplitude`` sin(k tau) at the leading edge): the steady amplitude and
  phase of every quantity from the frequency response and the mean power chi |V|^2 / (2 r);
  from the history the amplitudes and the mean power over the last half (whole periods).
  The input is held at its mid-step value, so the hold adds no phase lag to first order;
* dryden: the stationary standard deviations and the mean power chi E[v^2] / r from the
  Lyapunov equation (linear.response.stationary_covariance); from the history of a
  seeded realisation the sample values, the mean power with its standard error by batch
  means.

``summary`` holds these as {"linear": exact values of the linear plant, "history":
values measured on the marched history}; with ``method="march"`` the two differ by the
nonlinearity (the cubic pitch spring) and the Heun error.
"""
from __future__ import annotations

import math

import numpy as np

from ..linear.response import frequency_response, linear_march, output_matrix, stationary_covariance
from ..march import integrate
from ..model.parameters import check_real
from ..model.system import ALPHA, DELTA, GUST, INPUT_NAMES, XI, PolynomialSystem, V
from ..model.turbulence import Dryden

GUSTS = ("step", "sine", "dryden")
METHODS = ("linear", "march")
QUANTITIES = {"xi": (XI, 1.0), "alpha_deg": (ALPHA, 180.0 / math.pi),
              "delta_deg": (DELTA, 180.0 / math.pi), "v": (V, 1.0)}
BATCHES = 20


def default_duration(kind: str, k: float = 0.1) -> float:
    """tau marched by default: 600 for a step (the flutter mode decays over ~50 tau
    below flutter), 20 periods and at least 600 for a sine, 20000 for turbulence."""
    if kind == "step":
        return 600.0
    if kind == "sine":
        return max(600.0, 20 * 2 * math.pi / k)
    return 20000.0


def gust_inputs(kind: str, n: int, dt: float, *, amplitude: float = 0.01, k: float = 0.1,
                dryden: Dryden | None = None, seed: int = 0) -> np.ndarray:
    """w_g over ``n`` output steps of ``dt`` from tau = 0 (one value per step, held)."""
    if kind == "step":
        return np.full(n, amplitude)
    if kind == "sine":
        return amplitude * np.sin(k * dt * (np.arange(n) + 0.5))
    if kind == "dryden":
        return dryden.generator(dt, seed).sample(n)
    raise ValueError(f"gust must be one of {', '.join(GUSTS)}, got {kind!r}")


MAX_STEPS = 2_000_000
"""Most output steps of a recorded history (about 350 MB of states and series)."""


def _check(kind, method, amplitude, k, duration, dt):
    if kind not in GUSTS:
        raise ValueError(f"gust must be one of {', '.join(GUSTS)}, got {kind!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    amplitude = check_real("amplitude", amplitude)
    k = check_real("k (reduced frequency)", k, positive=True)
    dt = check_real("dt", dt, positive=True)
    duration = default_duration(kind, k) if duration is None else check_real("duration", duration,
                                                                             positive=True)
    n = int(round(duration / dt))
    if n < 2:
        raise ValueError(f"duration {duration:g} is shorter than two steps of {dt:g}")
    if n > MAX_STEPS:
        raise ValueError(f"duration {duration:g} at dt = {dt:g} is {n} steps, more than the "
                         f"{MAX_STEPS} a recorded history holds")
    return amplitude, k, duration, dt, n


def _power_factor(system: PolynomialSystem) -> float | None:
    """chi / r of the transducer, None without one (mounting none, or no case)."""
    if system.full_dim <= V or system.case is None:
        return None
    return system.case.power_factor


def _quantities(x_full: np.ndarray, factor: float | None) -> dict:
    out = {name: x_full[..., idx] * scale for name, (idx, scale) in QUANTITIES.items()
           if idx < x_full.shape[-1]}
    if factor is not None:
        out["power"] = factor * x_full[..., V] ** 2
    return out


def gust_response(system: PolynomialSystem, kind: str, *, amplitude: float = 0.01, k: float = 0.1,
                  dryden: Dryden | None = None, seed: int = 0, duration: float | None = None,
                  dt: float = 0.05, method: str = "linear") -> dict:
    """The response of ``system`` (below flutter) to the gust ``kind``; see the module docstring.

    Parameters
    ----------
    system : PolynomialSystem
        NFOM or NROM, linearly stable (below flutter).
    kind : {"step", "sine", "dryden"}
        The gust.
    amplitude, k : float
        Step or sine amplitude of w_g, and the sine's reduced frequency.
    dryden : Dryden, optional
        The turbulence of a ``"dryden"`` gust; ``seed`` its realisation.
    duration, dt : float
        Length of the history and its step, in tau.
    method : {"linear", "march"}
        The exact linear plant, or the Heun march of the nonlinear system.

    Returns
    -------
    dict
        {"gust", "method", "dt", "duration", "growth_rate", "summary", "history": {"tau",
        "w_g", "xi", "alpha_deg", "delta_deg", "v", "power"}}; ``summary`` holds the exact
        linear results beside those measured on the history.

    Examples
    --------
    >>> from harvester_sim.model import nfom
    >>> from harvester_sim.studies.gust_response import gust_response
    >>> out = gust_response(nfom(6.0), "step", amplitude=0.01, duration=300.0)
    >>> out["summary"]["linear"]["static"]["xi"], round(out["summary"]["history"]["peak"]["v"], 4)
    (-0.18, 0.0421)
    """
    amplitude, k, duration, dt, n = _check(kind, method, amplitude, k, duration, dt)
    if kind == "dryden" and not isinstance(dryden, Dryden):
        raise ValueError("a dryden gust needs the turbulence (intensity, length scale)")
    growth = float(np.linalg.eigvals(system.a).real.max())
    if growth >= 0.0:
        u_star = None if system.case is None else system.case.u_star
        raise ValueError(f"U* = {u_star} is at or above the flutter boundary "
                         f"(growth rate {growth:+.3g}): the linear gust response is unbounded; "
                         f"for the limit cycle in turbulence use lco --gust dryden")
    if system.inputs <= GUST:
        raise ValueError("the system has no gust input")
    w = gust_inputs(kind, n, dt, amplitude=amplitude, k=k, dryden=dryden, seed=seed)
    u = np.zeros((n, system.inputs))
    u[:, GUST] = w
    x0 = np.zeros(system.n)
    if method == "linear":
        x = linear_march(system, x0, u, dt)
    else:
        x = system.reconstruct(integrate(system, x0, n, dt, record_every=1, inputs=u)[1])
    factor = _power_factor(system)
    tau = dt * np.arange(1, n + 1)
    history = {"tau": tau, "w_g": w, **_quantities(x, factor)}
    summary = {"step": _step_summary, "sine": _sine_summary,
               "dryden": _dryden_summary}[kind](system, history, factor, amplitude, k, dryden, dt)
    gust = {"kind": kind, "input": INPUT_NAMES[GUST]}
    gust.update({"step": {"amplitude": amplitude}, "sine": {"amplitude": amplitude, "k": k},
                 "dryden": {"intensity": getattr(dryden, "intensity", None),
                            "length_scale": getattr(dryden, "length_scale", None),
                            "seed": seed}}[kind])
    return {"gust": gust, "method": method, "dt": dt, "duration": duration,
            "growth_rate": growth, "summary": summary, "history": history}


def _step_summary(system, history, factor, amplitude, k, dryden, dt) -> dict:
    static = -output_matrix(system) @ np.linalg.solve(system.a, system.b[:, GUST] * amplitude)
    marched = {"peak": {name: float(np.max(np.abs(history[name]))) for name in QUANTITIES
                        if name in history},
               "final": {name: float(history[name][-1]) for name in QUANTITIES if name in history}}
    if factor is not None:
        marched["peak"]["power"] = float(np.max(history["power"]))
        # trapezoid from v(0) = 0
        marched["energy"] = float(dt * (np.sum(history["power"]) - 0.5 * history["power"][-1]))
    linear = {"static": {name: float(static[idx] * scale) for name, (idx, scale) in QUANTITIES.items()
                         if name != "v" and idx < static.size}}
    return {"linear": linear, "history": marched}


def _sine_summary(system, history, factor, amplitude, k, dryden, dt) -> dict:
    h = frequency_response(system, k)[0] * amplitude
    linear = {name: {"amplitude": float(abs(h[idx]) * scale),
                     "phase_deg": float(np.degrees(np.angle(h[idx])))}
              for name, (idx, scale) in QUANTITIES.items() if idx < h.size}
    period = 2 * math.pi / k
    cycles = int(history["tau"][-1] / period) // 2       # the second half, whole periods
    window = history["tau"] > history["tau"][-1] - cycles * period
    marched = {"cycles": cycles}
    if cycles:
        marched.update({name: {"amplitude": float(np.max(np.abs(history[name][window])))}
                        for name in QUANTITIES if name in history})
    if factor is not None:
        linear["mean_power"] = float(factor * abs(h[V]) ** 2 / 2.0)
        marched["mean_power"] = float(np.mean(history["power"][window])) if cycles else None
    return {"linear": linear, "history": marched}


def batch_mean(values: np.ndarray, batches: int = BATCHES) -> tuple[float, float]:
    """(mean, standard error) of a correlated series by the method of batch means."""
    values = np.asarray(values, dtype=float)
    size = values.size // batches
    means = values[:size * batches].reshape(batches, size).mean(axis=1)
    return float(values.mean()), float(means.std(ddof=1) / math.sqrt(batches))


def _dryden_summary(system, history, factor, amplitude, k, dryden, dt) -> dict:
    cov = stationary_covariance(system, dryden)
    linear = {name: {"std": float(math.sqrt(cov[idx, idx]) * scale)}
              for name, (idx, scale) in QUANTITIES.items() if idx < cov.shape[0]}
    # the sample: after the start-up transient (ten e-folds of the slowest mode)
    slowest = -np.linalg.eigvals(system.a).real.max()
    start = min(10.0 / slowest, 0.5 * history["tau"][-1])
    keep = history["tau"] > start
    marched = {"from_tau": float(start),
               "w_g": {"std": float(np.std(history["w_g"][keep]))},
               **{name: {"std": float(np.std(history[name][keep]))} for name in linear}}
    linear["w_g"] = {"std": dryden.intensity}
    if factor is not None:
        linear["mean_power"] = float(factor * cov[V, V])
        marched["mean_power"], marched["mean_power_stderr"] = batch_mean(history["power"][keep])
    return {"linear": linear, "history": marched}
