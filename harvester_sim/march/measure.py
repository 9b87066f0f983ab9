"""Limit-cycle measurement on a window of samples (paper Section 4; doc/model.md
section 5, "LCO measurement"), and the relative errors of one measurement against another.

The window runs between the first and the last upward zero crossing of the voltage (of
the pitch when there is no harvester): period = window / whole cycles, omega0 =
2 pi / period, amplitudes max |.|, mean power = mean of chi v^2 / r (Eq. (power)) and its
common reference (x omega^2 plunge, x r_alpha^2 pitch, x r_delta^2 omega_delta^2 flap).

Two ways to take them:

* ``refine=False``, the paper's, for a march recorded at every Heun step: crossing times
  linearly interpolated, amplitudes the largest sample, power the sample mean.
* ``refine=True`` (the default), for a sampled series at any rate with >= ~16 samples a
  cycle: crossings refined by local interpolation (:mod:`.cycles`); on a window that the
  package's rule (:func:`.cycles.classify`) calls periodic (settled, or period-two), the
  amplitudes are the extrema of a least-squares Fourier series of the window's period
  (twice the cycle for period-two) with as many harmonics as the samples a period
  resolve, otherwise the largest of the refined per-cycle extrema; the power is the
  integral of chi v^2 / r between the crossings by local cubics (:func:`.cycles.integral`).

A window whose per-cycle pitch or reference peaks, or cycle lengths, split into two
alternating levels is flagged ``period_two`` (:func:`.cycles.alternates`, on the refined
per-cycle features in both ways).

:func:`relative_errors` is the one comparison of an NROM cycle with the NFOM's (the
tables, ``lco --compare`` and the log comparison use it): 100 (NROM - NFOM) / NFOM of
each quantity of :data:`ERROR_KEYS`.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..model.nfom import power_reference_factor
from ..model.parameters import Harvester, Section
from ..model.system import ALPHA, DELTA, XI, V
from .cycles import (
    SETTLE_CYCLES,
    SETTLE_TOL,
    _cycles,
    _peaks,
    _tail_crossings,
    alternates,
    classify,
    find_cycles,
    integral,
    upward_crossings,
)

PERIOD_TWO_TOL = SETTLE_TOL
"""Relative gap between the even and odd cycles above which a cycle is period-two."""
MAX_HARMONICS = 16
_AMPLITUDE_COLUMNS = (XI, ALPHA, DELTA, V)
ERROR_KEYS = {"alpha": "alpha_deg", "xi": "xi", "delta": "delta_deg", "v": "v",
              "mean_power": "mean_power", "period": "period"}
"""The quantities of tab:romfom (and the period): error name -> measurement key."""


def _fourier_basis(theta: np.ndarray, harmonics: int) -> np.ndarray:
    """[1, cos k theta, sin k theta] for k = 1..harmonics (powers of e^{i theta}), (m, 2
    harmonics + 1), each column contiguous."""
    out = np.empty((2 * harmonics + 1, theta.size))
    e = np.exp(1j * theta)
    out[0], out[1], out[harmonics + 1] = 1.0, e.real, e.imag
    cos, sin = out[1], out[harmonics + 1]
    # e^{i k theta} = e^{i (k-1) theta} e^{i theta} in real arithmetic on contiguous rows
    # (no complex temporaries)
    for k in range(2, harmonics + 1):
        c, s = out[k - 1], out[harmonics + k - 1]
        np.subtract(c * cos, s * sin, out=out[k])
        np.add(c * sin, s * cos, out=out[harmonics + k])
    return out.T


@functools.lru_cache(maxsize=MAX_HARMONICS)
def _grid_basis(harmonics: int) -> np.ndarray:
    """:func:`_fourier_basis` on 64 harmonics equally spaced phases in [0, 2 pi), read-only
    (built once for each number of harmonics)."""
    basis = _fourier_basis(np.linspace(0.0, 2.0 * np.pi, 64 * harmonics + 1)[:-1], harmonics)
    basis.flags.writeable = False
    return basis


_ROWS_PER_PRODUCT = 64
"""Rows of a thin matrix per BLAS product in :func:`_crossprod`: small enough that the
product stays on one thread (a threaded BLAS stalls on a loaded machine for these
shapes), large enough that the products cost little more than one."""


def _crossprod(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a^T b for tall a (m, j) and b (m, k), summed over blocks of rows in order."""
    whole = a.shape[0] - a.shape[0] % _ROWS_PER_PRODUCT
    blocks = lambda z: z[:whole].reshape(-1, _ROWS_PER_PRODUCT, z.shape[1])   # views
    # the blocks' products in one stacked product, then added up block after block (a
    # reduction over the first axis is sequential), the partial block last
    out = np.add.reduce(np.matmul(blocks(a).transpose(0, 2, 1), blocks(b)), axis=0)
    return out + a[whole:].T @ b[whole:]


def fourier_extrema(t: np.ndarray, x: np.ndarray, start: float, period: float,
                    periods: int) -> np.ndarray:
    """max |.| of each column of ``x`` from a least-squares Fourier series of ``period``
    over the samples in [start, start + periods * period], with the harmonics that the
    fewest samples a period can carry without aliasing (at most MAX_HARMONICS; beyond
    8 MAX_HARMONICS samples a period, every k-th sample is enough)."""
    inside = np.flatnonzero((t >= start) & (t <= start + periods * period))
    per_period = inside.size / periods
    inside = inside[::max(1, int(per_period // (8 * MAX_HARMONICS)))]
    harmonics = int(max(min(MAX_HARMONICS, (inside.size / periods - 1) // 2), 1))
    design = _fourier_basis(2.0 * np.pi * (t[inside] - start) / period, harmonics)
    # normal equations, well conditioned with >= 2 K + 1 phases a period
    gram = _crossprod(design, design)
    coef = np.linalg.solve(gram, _crossprod(design, x[inside]))
    values = np.abs(_grid_basis(harmonics) @ coef)
    # refine the largest |value| on the grid by the parabola through it and its neighbours
    i = np.argmax(values, axis=0)
    cols = np.arange(x.shape[1])
    y0, y1, y2 = values[i - 1, cols], values[i, cols], values[(i + 1) % values.shape[0], cols]
    curv = y0 - 2 * y1 + y2
    return np.where(curv < 0, y1 - 0.125 * (y2 - y0) ** 2 / np.where(curv < 0, curv, -1.0), y1)


def measure_cycle(t: np.ndarray, x_full: np.ndarray, *, chi: float, r: float, mounting: str,
                  section: Section = Section(), period_two_tol: float = PERIOD_TWO_TOL,
                  refine: bool = True) -> dict | None:
    """Measure the cycle in samples ``x_full`` (m, 15 or 14) at times ``t`` (m,).

    Returns a dict with alpha_deg, xi, delta_deg, v (amplitudes), period, omega,
    mean_power, mean_power_ref, crest_factor (of v, or of alpha without harvester),
    cycles, period_two (bool); v and the powers are None without harvester. Returns None
    when the window holds less than one whole cycle. ``refine``: see the module doc.
    """
    return _measure(t, x_full, None, chi=chi, r=r, mounting=mounting, section=section,
                    period_two_tol=period_two_tol, refine=refine)


def _measure(t, x_full, known, *, chi, r, mounting, section=Section(),
             period_two_tol=PERIOD_TWO_TOL, refine=True):
    """:func:`measure_cycle`, given ``known``, the refined crossings of a longer series of
    which the window is a slice holding its last crossing (None: found here)."""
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
    refined = upward_crossings(t, ref) if known is None else _tail_crossings(t, ref, known)
    found = _cycles(t, x[:, ALPHA], x[:, V] if harvester.enabled else None, refined, True)
    crossings = found.crossings if refine else upward_crossings(t, ref, refine=False)
    if crossings.size < 2:
        return None
    cycles = crossings.size - 1
    period = (crossings[-1] - crossings[0]) / cycles
    period_two = any(alternates(v, period_two_tol) for _, v in found.features.values())
    # samples with crossings[0] <= t <= crossings[-1] (t increases: a slice, no copy)
    lo, hi = np.searchsorted(t, crossings[0], "left"), np.searchsorted(t, crossings[-1], "right")
    xw, ref_w = x[lo:hi], ref[lo:hi]
    if refine:
        amp, peak_ref, mean_v2, mean_ref2 = _refined(t, x, ref, found, crossings, width,
                                                     harvester.enabled, period_two_tol)
        power = float(chi * mean_v2 / r) if harvester.enabled else None
    else:
        amp = np.zeros(width)
        for col in (col for col in _AMPLITUDE_COLUMNS if col < width):   # the ones reported
            amp[col] = max(xw[:, col].max(), -xw[:, col].min())
        peak_ref = float(np.max(np.abs(ref_w)))
        mean_ref2 = float(np.mean(ref_w ** 2))
        power = float(np.mean(chi * xw[:, V] ** 2 / r)) if harvester.enabled else None
    out = {
        "alpha_deg": math.degrees(amp[ALPHA]),
        "xi": float(amp[XI]),
        "delta_deg": math.degrees(amp[DELTA]),
        "v": float(amp[V]) if harvester.enabled else None,
        "period": float(period),
        "omega": 2.0 * math.pi / period,
        "mean_power": None,
        "mean_power_ref": None,
        "crest_factor": float(peak_ref / np.sqrt(mean_ref2)),
        "cycles": int(cycles),
        "period_two": period_two,
    }
    if harvester.enabled:
        out["mean_power"] = power
        out["mean_power_ref"] = power * power_reference_factor(mounting, section)
    return out


def relative_errors(rom, fom) -> dict:
    """100 (NROM - NFOM) / NFOM [%] of each :data:`ERROR_KEYS` quantity, from two
    measurements (mappings of measurement keys: :func:`measure_cycle`'s, an
    ``LcoResult.as_dict()``). None where either value is missing or the NFOM's is 0; every
    error None when either measurement is None (no cycle to compare)."""
    out = {}
    for name, key in ERROR_KEYS.items():
        a = None if rom is None else rom.get(key)
        b = None if fom is None else fom.get(key)
        out[name] = None if a is None or b is None or b == 0 else 100.0 * (a - b) / b
    return out


def _refined(t, x, ref, found, crossings, width, harvester, tol):
    """Amplitudes (width,), peak of the reference, mean v^2 and mean ref^2 (module doc)."""
    cycles = crossings.size - 1
    period = (crossings[-1] - crossings[0]) / cycles
    amp = np.zeros(width)
    columns = [col for col in _AMPLITUDE_COLUMNS if col < width]
    status = classify(found, tol=tol, count=cycles).status if cycles >= 2 else "unsettled"
    if status in ("settled", "period-two"):
        per = 2 if status == "period-two" and cycles >= 4 else 1
        amp[columns] = fourier_extrema(t, x[:, columns], crossings[0], per * period,
                                       cycles // per)
    else:
        lo, hi = np.searchsorted(t, crossings[[0, -1]])
        upper = x[:, columns]
        peaks = _peaks(t, np.hstack([upper, -upper]), crossings, True)
        for j, col in enumerate(columns):
            y = upper[:, j]
            amp[col] = max(_largest(peaks[j][1], y[lo:hi]),
                           _largest(peaks[len(columns) + j][1], -y[lo:hi]))
    mean_ref2 = integral(t, ref ** 2, crossings[0], crossings[-1]) / (cycles * period)
    peak_ref = float(amp[V] if harvester else amp[ALPHA])
    return amp, peak_ref, (mean_ref2 if harvester else None), mean_ref2


def _largest(peaks: np.ndarray, samples: np.ndarray) -> float:
    """The largest refined per-cycle peak, or the largest sample when no whole window."""
    return float(peaks.max()) if peaks.size else float(samples.max())


WINDOW_TAU = 1000.0
"""The paper's measurement block (20000 steps of 0.05) in tau: the longest window measured."""
FLOOR = 1e-9
"""rad: a pitch below this over the last tenth of a series has decayed (the paper's floor)."""
_MARGIN = 3  # samples kept beyond the window's end crossings (for the local fits there)


def settled_cycle(tau: np.ndarray, x_full: np.ndarray, *, chi: float, r: float, mounting: str,
                  window: float = WINDOW_TAU, count: int = SETTLE_CYCLES,
                  tol: float = SETTLE_TOL) -> dict:
    """Status and measurement of a sampled response (a run log, the live march's history).

    ``tau`` (m,) in dimensionless time, ``x_full`` (m, 15 or 14). Returns {"status",
    "window", "measure"}: status "decayed" (|alpha| < FLOOR over the last tenth), else
    :func:`.cycles.classify` of the last ``count`` cycles (settled, period-two, growing,
    decaying, unsettled); window, the slice of samples measured: the whole cycles of the
    steady tail within the last ``window`` for settled and period-two, the last tenth for
    decayed, else the last ``count`` cycles (fewer when there are fewer); measure,
    :func:`measure_cycle` of that slice (None before one whole cycle; for decayed, the
    largest |.| of the last tenth, no period).
    """
    harvester = Harvester(mounting=mounting, chi=chi, r=r)
    tau = np.asarray(tau, dtype=float)
    x = np.asarray(x_full, dtype=float)
    alpha = x[:, ALPHA] if x.size else np.zeros(0)
    tail = slice(alpha.size - max(1, alpha.size // 10), alpha.size)
    if alpha.size and np.abs(alpha[tail]).max() < FLOOR:
        return {"status": "decayed", "window": tail,
                "measure": _decayed(x[tail], chi, r, mounting, harvester.enabled)}
    found = find_cycles(tau, alpha, x[:, V] if harvester.enabled else None)
    verdict = classify(found, tol=tol, count=count)
    c = found.crossings
    if c.size < 2:
        return {"status": verdict.status, "window": None, "measure": None}
    if verdict.start is None:
        first = max(c.size - 1 - count, 0)
    else:
        recent = int(np.searchsorted(c, c[-1] - window * (1 + 1e-12)))
        first = max(verdict.start, recent)
        if verdict.status == "period-two":
            first += (c.size - 1 - first) % 2
    lo = max(int(np.searchsorted(tau, c[first])) - 1 - _MARGIN, 0)
    if first > 0:       # keep the previous crossing out of the window
        lo = max(lo, int(np.searchsorted(tau, c[first - 1])))
    hi = min(int(np.searchsorted(tau, c[-1])) + 1 + _MARGIN, tau.size)
    sel = slice(lo, hi)
    m = _measure(tau[sel], x[sel], c, chi=chi, r=r, mounting=mounting, period_two_tol=tol)
    return {"status": verdict.status, "window": sel, "measure": m}


def _decayed(x, chi, r, mounting, harvester) -> dict:
    """The measurement keys for a decayed response: max |.| and the mean power of ``x``."""
    amp = np.abs(x).max(axis=0)
    power = float(np.mean(chi * x[:, V] ** 2 / r)) if harvester else None
    return {"alpha_deg": math.degrees(amp[ALPHA]), "xi": float(amp[XI]),
            "delta_deg": math.degrees(amp[DELTA]), "v": float(amp[V]) if harvester else None,
            "period": None, "omega": None, "mean_power": power,
            "mean_power_ref": None if power is None else power * power_reference_factor(mounting),
            "crest_factor": None, "cycles": 0, "period_two": False}
