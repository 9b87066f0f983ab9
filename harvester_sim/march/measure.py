"""The paper's limit-cycle measurement on a window of samples (Section 4, MODEL.md 4).

Between the first and the last upward zero crossing of the voltage (of the pitch when
there is no harvester), crossing times linearly interpolated: amplitudes max |.|, period
= window / whole cycles, omega0 = 2 pi / period, mean power = mean of chi v^2 / r over
the samples in the window (Eq. (power)), and the common reference (x omega^2 plunge,
x r_alpha^2 pitch, x r_delta^2 omega_delta^2 flap). A response whose per-cycle pitch
peaks or cycle lengths split into two alternating levels is flagged period-two.
"""
from __future__ import annotations

import math

import numpy as np

from ..model.nfom import power_reference_factor
from ..model.parameters import Harvester, Section
from ..model.system import ALPHA, DELTA, V, XI

PERIOD_TWO_TOL = 1e-3
"""Relative gap between the even and odd cycles above which a cycle is period-two."""


def upward_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times where ``y`` crosses zero upwards (y[i] < 0 <= y[i+1]), linearly interpolated."""
    i = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    return t[i] + (t[i + 1] - t[i]) * (-y[i]) / (y[i + 1] - y[i])


def alternates(values: np.ndarray, tol: float = PERIOD_TWO_TOL) -> bool:
    """True when ``values`` (per cycle) split into two interleaved levels: the even and odd
    entries differ by more than ``tol`` (relative) and by more than their own spread."""
    values = np.asarray(values, dtype=float)
    if values.size < 4:
        return False
    even, odd = values[0::2], values[1::2]
    gap = abs(even.mean() - odd.mean())
    spread = np.ptp(even) + np.ptp(odd)
    return bool(gap > tol * abs(values.mean()) and gap > spread)


def measure_cycle(t: np.ndarray, x_full: np.ndarray, *, chi: float, r: float, mounting: str,
                  section: Section = Section(), period_two_tol: float = PERIOD_TWO_TOL
                  ) -> dict | None:
    """Measure the cycle in samples ``x_full`` (m, 15 or 14) at times ``t`` (m,).

    Returns a dict with alpha_deg, xi, delta_deg, v (amplitudes), period, omega,
    mean_power, mean_power_ref, crest_factor (of v, or of alpha without harvester),
    cycles, period_two (bool); v and the powers are None without harvester. Returns None
    when the window holds less than one whole cycle.
    """
    harvester = Harvester(mounting=mounting, chi=chi, r=r)  # validates the case
    t = np.asarray(t, dtype=float)
    x = np.asarray(x_full, dtype=float)
    width = 15 if harvester.enabled else 14
    if t.ndim != 1 or x.shape != (t.size, width):
        raise ValueError(f"need t (m,) and x_full (m, {width}) for mounting {mounting!r}, "
                         f"got {t.shape} and {x.shape}")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("sample times must increase strictly")
    ref = x[:, V] if harvester.enabled else x[:, ALPHA]
    crossings = upward_crossings(t, ref)
    if crossings.size < 2:
        return None
    cycles = crossings.size - 1
    period = (crossings[-1] - crossings[0]) / cycles
    # samples with crossings[0] <= t <= crossings[-1] (t increases: a slice, no copy)
    lo, hi = np.searchsorted(t, crossings[0], "left"), np.searchsorted(t, crossings[-1], "right")
    tw, xw, ref_w = t[lo:hi], x[lo:hi], ref[lo:hi]
    amp = np.maximum(xw.max(axis=0), -xw.min(axis=0))

    # per-cycle (upper) pitch peaks and cycle lengths, for the period-two test
    starts = np.searchsorted(tw, crossings[:-1])
    peaks = np.maximum.reduceat(xw[:, ALPHA], starts)[:cycles]
    period_two = alternates(peaks, period_two_tol) or alternates(np.diff(crossings),
                                                                 period_two_tol)
    out = {
        "alpha_deg": math.degrees(amp[ALPHA]),
        "xi": float(amp[XI]),
        "delta_deg": math.degrees(amp[DELTA]),
        "v": float(amp[V]) if harvester.enabled else None,
        "period": float(period),
        "omega": 2.0 * math.pi / period,
        "mean_power": None,
        "mean_power_ref": None,
        "crest_factor": float(np.max(np.abs(ref_w)) / np.sqrt(np.mean(ref_w ** 2))),
        "cycles": int(cycles),
        "period_two": period_two,
    }
    if harvester.enabled:
        power = float(np.mean(chi * xw[:, V] ** 2 / r))
        out["mean_power"] = power
        out["mean_power_ref"] = power * power_reference_factor(mounting, section)
    return out
