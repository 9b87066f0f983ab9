"""What a long march says about the attractor, as an independent check of the orbit
analysis: the per-cycle pitch peaks after a long Heun march (harvester_sim.march, the
paper's integrator; nothing from the shooting code), their period multiple, the
asymmetry of the response, and the decay rate of an alternation.
"""
from __future__ import annotations

import numpy as np

from ..march import initial_state, integrate_batch
from ..model.system import ALPHA, PolynomialSystem


def cycle_peaks(t: np.ndarray, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(time, value) of the largest alpha in each cycle between upward zero crossings,
    refined by a parabola through the top three samples."""
    up = np.flatnonzero((alpha[:-1] < 0.0) & (alpha[1:] >= 0.0)) + 1
    times, values = [], []
    for a, b in zip(up[:-1], up[1:]):
        i = a + int(np.argmax(alpha[a:b]))
        y0, y1, y2 = alpha[i - 1], alpha[i], alpha[i + 1]
        den = y0 - 2.0 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den < 0 else 0.0
        times.append(t[i] + shift * (t[1] - t[0]))
        values.append(y1 - 0.25 * (y0 - y2) * shift)
    return np.array(times), np.array(values)


def period_multiple(peaks: np.ndarray, rtol: float = 1e-4, max_k: int = 16) -> int | None:
    """Smallest k with peaks[i] = peaks[i + k] to ``rtol`` over the window; None if the
    peaks repeat with no period up to ``max_k`` (aperiodic, or still settling)."""
    scale = np.abs(peaks).mean()
    for k in range(1, max_k + 1):
        if peaks.size > 2 * k and np.abs(peaks[k:] - peaks[:-k]).max() <= rtol * scale:
            return k
    return None


def march_attractors(systems: list[PolynomialSystem], x0=None, *, settle: float = 40000.0,
                     window: float = 3000.0, dt: float = 0.05, rtol: float = 1e-4) -> list[dict]:
    """March every case (batched) for ``settle`` + ``window`` time units from ``x0`` (the
    paper's initial state by default) and describe the last ``window``: sorted distinct
    peak levels of alpha [deg], the period multiple (1 period-one, 2 period-two, ...,
    None aperiodic), max and min of alpha [deg], and the cycle period."""
    systems = list(systems)
    x = (np.array([initial_state(s) for s in systems]) if x0 is None
         else np.asarray(x0, dtype=float))
    n_settle = int(round(settle / dt))
    if n_settle:
        x, _ = integrate_batch(systems, x, n_settle, dt, record_every=n_settle)
    n_window = int(round(window / dt))
    _, samples = integrate_batch(systems, x, n_window, dt)
    t = dt * np.arange(1, n_window + 1)
    out = []
    for j, system in enumerate(systems):
        alpha = np.degrees(system.reconstruct(samples[:, j])[:, ALPHA])
        times, peaks = cycle_peaks(t, alpha)
        k = period_multiple(peaks, rtol) if peaks.size else None
        levels = np.sort(peaks[:k]) if k else np.sort(peaks)
        out.append({"u_star": None if system.case is None else system.case.u_star,
                    "period_multiple": k,
                    "levels_deg": levels.tolist(), "alpha_max_deg": float(alpha.max()),
                    "alpha_min_deg": float(alpha.min()),
                    "cycle": float(np.diff(times).mean()) if times.size > 1 else None,
                    "peaks_deg": peaks.tolist(), "peak_times": times.tolist()})
    return out


def alternation_decay(peak_times: np.ndarray, peaks: np.ndarray) -> float:
    """e-folding time of the alternation |p[i+1] - p[i]| of per-cycle peaks (a least-squares
    fit of its logarithm against time): the march's measure of a flip multiplier."""
    d = np.abs(np.diff(peaks))
    slope = np.polyfit(peak_times[1:], np.log(d), 1)[0]
    return float(-1.0 / slope)
