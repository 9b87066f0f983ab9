"""Cycles of a sampled response, measured independently of where the samples fall.

A sampled maximum falls short of the true one by up to 1 - cos(pi/N) with N samples a
cycle (0.2 % at N = 50), and a linearly interpolated zero crossing is off by O(1/N^2) of a
cycle, both depending on the phase of the samples. Here every zero crossing and every
per-cycle extremum is refined by the interpolating polynomial through the samples around
it (Lagrange, on the samples' own times, so irregular spacing is fine): 8 samples around a
crossing (degree 7), 9 around an extremum (degree 8). A smooth response sampled at
N >= 16 a cycle (harmonics of a few per cent) then gives its cycle lengths and peaks to
about 1e-4 (a sinusoid: 1e-7) whatever the rate and the phase of the samples.

The one settled / period-two rule of the package (:func:`classify`; the live march, the
log comparison and the period-two flag of the block march all use it) reads per-cycle
features: the cycle lengths between upward zero crossings of the reference (the voltage;
the pitch without harvester) and the upper peak of the pitch and of the reference in each
cycle. Over the last ``count`` cycles:

* settled: every feature varies by at most ``tol`` (max - min <= tol |mean|), the paper's
  0.1 % (doc/model.md section 5) applied cycle by cycle;
* period-two: a feature splits into two interleaved levels (:func:`alternates`);
* growing / decaying: the pitch peak rises / falls from every cycle to the next;
* unsettled otherwise, and with fewer than ``count`` whole cycles.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SETTLE_TOL = 1e-3
"""The paper's 0.1 % criterion."""
SETTLE_CYCLES = 6
"""Whole cycles the rule reads (three of each parity for the period-two test)."""
CROSSING_POINTS = 8
EXTREMUM_POINTS = 9
_NEWTON = 12


# -- local interpolation -----------------------------------------------------------------
def _windows(m: int, anchors: np.ndarray, points: int, first: int) -> np.ndarray:
    """Start index of a window of ``points`` samples for each anchor (``first`` samples
    before it), shifted inwards at the ends of the series."""
    return np.clip(anchors - first, 0, max(m - points, 0))


def _fit(t, ys, anchors, series, points, first):
    """Ascending coefficients (k, p) of the interpolating polynomials in s = (t - t_a) / h_a
    (t_a = t[anchor], h_a = t[anchor + 1] - t[anchor]) through ``points`` (>= 2) samples of
    the column ``series[j]`` of ``ys`` (m, q) around each ``anchors[j]``, solved all at once."""
    points = min(points, t.size)
    lo = _windows(t.size, anchors, points, first)
    idx = lo[:, None] + np.arange(points)
    h = t[anchors + 1] - t[anchors]
    s = (t[idx] - t[anchors][:, None]) / h[:, None]
    # s^0 = 1 and s^1 = s are what pow returns (its error, under one ulp, leaves s itself):
    # pow, the costly part of the fit, only for the higher powers
    vander = np.empty(s.shape + (points,))
    vander[:, :, 0], vander[:, :, 1] = 1.0, s
    vander[:, :, 2:] = s[:, :, None] ** np.arange(2, points)
    return np.linalg.solve(vander, ys[idx, series[:, None]][:, :, None])[:, :, 0]


def _horner(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Values at ``s`` of the polynomials with ascending coefficients along the first axis
    of ``c`` (p >= 2, ...), broadcast against ``s``."""
    out = c[-1] * s                      # a new array, then updated in place
    out += c[-2]
    for j in range(c.shape[0] - 3, -1, -1):
        out *= s
        out += c[j]
    return out


def _derivative(c: np.ndarray) -> np.ndarray:
    return c[:, 1:] * np.arange(1, c.shape[1])


def _iterate(update, s: np.ndarray, count: int) -> np.ndarray:
    """``count`` applications of ``update`` to ``s``, cut short once the iterates repeat
    (a fixed point, or the two neighbouring floats that rounding can leave Newton's
    method alternating between): the rest would only repeat them, so the result is the
    same bits as the full count."""
    before = None
    for done in range(count):
        new = update(s)
        if before is not None and np.array_equal(new, before):
            return new if (count - done - 1) % 2 == 0 else s
        before, s = s, new
    return s


def _newton(c: np.ndarray, s: np.ndarray, lo: float, hi: float, rising: bool) -> np.ndarray:
    """A root in [lo, hi] of each polynomial of ``c`` (k, p) by _NEWTON steps of Newton's
    method from ``s`` (k,), a step taken only where the slope is positive (``rising``) or
    negative (otherwise), every polynomial at once (per polynomial the same bits as alone:
    the iterates repeat per element once :func:`_iterate` stops)."""
    # the value and the slope by one Horner pass over (p, 2 k) coefficients (same-shape
    # contiguous steps are the fastest): the derivative's padded with a leading zero
    # (0 s + c is c exactly)
    k = c.shape[0]
    pair = np.zeros((c.shape[1], 2 * k))
    pair[:, :k], pair[:-1, k:] = c.T, _derivative(c).T

    def update(s):
        both = _horner(pair, np.concatenate([s, s]))
        value, slope = both[:k], both[k:]
        step = np.divide(value, slope, out=np.zeros_like(s),
                         where=slope > 0 if rising else slope < 0)
        return np.minimum(np.maximum(s - step, lo), hi)

    return _iterate(update, s, _NEWTON)


def _crossing_indices(y: np.ndarray) -> np.ndarray:
    """Indices i with y[i] < 0 <= y[i+1]."""
    return np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))


def upward_crossings(t: np.ndarray, y: np.ndarray, *, refine: bool = True) -> np.ndarray:
    """Times where ``y`` crosses zero upwards (y[i] < 0 <= y[i+1]).

    Refined by the degree-7 interpolant through the eight samples around each crossing;
    ``refine=False``: linear interpolation between the two samples (the paper's).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    i = _crossing_indices(y)
    s = -y[i] / (y[i + 1] - y[i])
    if refine and i.size and t.size >= 3:
        c = _fit(t, y[:, None], i, np.zeros_like(i), CROSSING_POINTS, CROSSING_POINTS // 2 - 1)
        s = _newton(c, s, 0.0, 1.0, rising=True)
    return t[i] + (t[i + 1] - t[i]) * s


def _tail_crossings(t: np.ndarray, y: np.ndarray, known: np.ndarray) -> np.ndarray:
    """:func:`upward_crossings` of (t, y), a slice of a longer series that holds the last
    of that series' refined crossings ``known``: the last of ``known`` when every crossing
    of the slice has its eight samples inside it (refined on the same samples as in the
    series: the same bits), else refined afresh."""
    i = _crossing_indices(np.asarray(y, dtype=float))
    before = CROSSING_POINTS // 2 - 1
    if 0 < i.size <= known.size and i[0] >= before and i[-1] + CROSSING_POINTS - before <= y.size:
        return known[known.size - i.size:]
    return upward_crossings(t, y)


def refined_maxima(t: np.ndarray, y: np.ndarray, anchors: np.ndarray) -> np.ndarray:
    """The maximum of ``y`` near each sample index in ``anchors`` (a sample larger than
    its neighbours): the largest value of the degree-8 interpolant through the nine
    samples around it, within one sample spacing of the anchor."""
    anchors = np.asarray(anchors, dtype=np.int64)
    return _maxima(t, y[:, None], anchors, np.zeros_like(anchors))


def _maxima(t, ys, anchors, series):
    """:func:`refined_maxima` near each ``anchors[j]`` of the column ``series[j]`` of ``ys``
    (m, q), all at once."""
    if anchors.size == 0 or t.size < 3:
        return ys[anchors, series]
    anchors = np.clip(anchors, 0, t.size - 2)
    c = _fit(t, ys, anchors, series, EXTREMUM_POINTS, EXTREMUM_POINTS // 2)
    # start from the vertex of the parabola through the anchor and its neighbours
    a, b = c[:, 2], c[:, 1]
    start = np.clip(np.divide(-b, 2 * a, out=np.zeros_like(b), where=a < 0), -1.0, 1.0)
    s = _newton(_derivative(c), start, -1.0, 1.0, rising=False)
    at_s, at_start = _horner(c.T, np.stack([s, start]))
    return np.maximum.reduce([at_s, at_start, ys[anchors, series]])


def integral(t: np.ndarray, y: np.ndarray, a: float, b: float) -> float:
    """The integral of ``y`` over [a, b] (t[0] <= a < b <= t[-1]): on each sample interval,
    of the cubic through the four samples around it (O(h^4), irregular spacing allowed)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 4:
        raise ValueError(f"need at least 4 samples to integrate, got {t.size}")
    first = max(int(np.searchsorted(t, a, "right")) - 1, 0)
    last = min(int(np.searchsorted(t, b, "left")), t.size - 1)      # t[last] >= b
    j = np.arange(first, last)                                        # intervals [t_j, t_j+1]
    idx = _windows(t.size, j, 4, 1) + np.arange(4)[:, None]      # (4, intervals): node major
    h = t[j + 1] - t[j]
    nodes = (t[idx] - t[j]) / h                              # in s = (t - t_j) / h_j
    # the cubic's integral as sum_i y_i int L_i ds, L_i the Lagrange basis polynomial of
    # node i: (s - p)(s - q)(s - r) / its value at s_i, integrated by its elementary
    # symmetric functions e1, e2, e3 of (p, q, r) (explicit: no 4 x 4 solve per interval),
    # all four nodes of all intervals at once
    p, q, r = nodes[_OTHER_NODES.T]
    e1, e2, e3 = p + q + r, p * q + p * r + q * r, p * q * r
    # over s in [0, 1] on all but the first and the last interval: the antiderivative at 1
    # without its products with one (the same bits), less its value 0 at 0
    weight = ((0.25 - e1 / 3.0) + 0.5 * e2) - e3
    weight[:, -1] = _basis_integral((b - t[j[-1]]) / h[-1], e1[:, -1], e2[:, -1], e3[:, -1])
    weight[:, 0] -= _basis_integral((a - t[j[0]]) / h[0], e1[:, 0], e2[:, 0], e3[:, 0])
    weight /= (nodes - p) * (nodes - q) * (nodes - r)
    terms = weight * y[idx]
    value = terms[0] + terms[1] + terms[2] + terms[3]                  # node after node
    return float(np.sum(value * h))


_OTHER_NODES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
"""The other three of the four nodes of a cubic, for each node."""


def _basis_integral(s, e1, e2, e3):
    """The antiderivative s^4/4 - e1 s^3/3 + e2 s^2/2 - e3 s of (s - p)(s - q)(s - r)."""
    return s * (s * (s * (0.25 * s - e1 / 3.0) + 0.5 * e2) - e3)


# -- per-cycle features --------------------------------------------------------------------
def cycle_peaks(t: np.ndarray, y: np.ndarray, crossings: np.ndarray, *, refine: bool = True
                ) -> tuple[np.ndarray, np.ndarray]:
    """The upper peak of ``y`` in each cycle between ``crossings``: (cycle indices, peaks).

    The windows are the cycles shifted so that ``y``'s peak lies in their middle (a peak
    near a window edge could otherwise be counted in two cycles or in none); windows not
    wholly inside the samples are left out, so a cycle index k (window around
    crossings[k]..crossings[k+1]) may be missing at either end.
    """
    return _peaks(t, y[:, None], crossings, refine)[0]


def _peaks(t, ys, crossings, refine):
    """:func:`cycle_peaks` of each column of ``ys`` (m, q): a list of q (cycle indices,
    peaks), the peaks of all the columns refined at once."""
    q = ys.shape[1]
    none = [(np.zeros(0, dtype=np.int64), np.zeros(0)) for _ in range(q)]
    n_cycles = crossings.size - 1
    if n_cycles < 1:
        return none
    length = (crossings[-1] - crossings[0]) / n_cycles
    lo, hi = np.searchsorted(t, crossings[:2])
    if hi <= lo:
        return none
    phase = t[lo + np.argmax(ys[lo:hi], axis=0)] - crossings[0]
    bounds = crossings + (phase - 0.5 * length)[:, None]                 # (q, n_cycles + 1)
    series, k = np.nonzero((bounds[:, :-1] >= t[0]) & (bounds[:, 1:] <= t[-1]))
    starts = np.searchsorted(t, bounds[series, k])
    stops = np.searchsorted(t, bounds[series, k + 1])
    whole = stops > starts
    series, k, starts, stops = series[whole], k[whole], starts[whole], stops[whole]
    arg = _window_argmax(ys, series, starts, stops)
    peaks = _maxima(t, ys, arg, series) if refine else ys[arg, series]
    ends = np.searchsorted(series, np.arange(q + 1))         # series is sorted
    return [(k[a:b], peaks[a:b]) for a, b in zip(ends[:-1], ends[1:])]


def _window_argmax(ys, series, starts, stops):
    """Index of the first largest sample of the column ``series[j]`` of ``ys`` in each
    window starts[j]:stops[j] (non-empty), all windows as the rows of one array."""
    if starts.size == 0:
        return starts
    idx = starts[:, None] + np.arange(int((stops - starts).max()))
    # the padding past a window's end is -inf: never before the window's first maximum
    values = np.where(idx < stops[:, None], ys[np.minimum(idx, ys.shape[0] - 1), series[:, None]],
                      -np.inf)
    return starts + np.argmax(values, axis=1)


@dataclass(frozen=True)
class Cycles:
    """Upward zero crossings of the reference and the per-cycle features of a response.

    ``features`` maps a name to (cycle indices, values): "length" (cycle k: crossings[k]
    to crossings[k+1]), "alpha" (upper pitch peak) and "ref" (upper peak of the reference)
    when it is not the pitch.
    """

    crossings: np.ndarray
    features: dict

    @property
    def count(self) -> int:
        """Number of whole cycles (crossings less one, at least 0)."""
        return max(self.crossings.size - 1, 0)


def find_cycles(t: np.ndarray, alpha: np.ndarray, ref: np.ndarray | None = None, *,
                refine: bool = True) -> Cycles:
    """The cycles of a response: upward zero crossings of ``ref`` (the voltage; None: the
    pitch) and the per-cycle features the settled / period-two rule reads."""
    t = np.asarray(t, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    ref = None if ref is None else np.asarray(ref, dtype=float)
    crossings = upward_crossings(t, alpha if ref is None else ref, refine=refine)
    return _cycles(t, alpha, ref, crossings, refine)


def _cycles(t, alpha, ref, crossings, refine):
    """:func:`find_cycles` with the crossings of the reference given."""
    n = max(crossings.size - 1, 0)
    ys = alpha[:, None] if ref is None else np.column_stack([alpha, ref])
    peaks = _peaks(t, ys, crossings, refine)
    features = {"length": (np.arange(n), np.diff(crossings)), "alpha": peaks[0]}
    if ref is not None:
        features["ref"] = peaks[1]
    return Cycles(crossings, features)


# -- the rule ------------------------------------------------------------------------------
def alternates(values: np.ndarray, tol: float = SETTLE_TOL) -> bool:
    """True when per-cycle ``values`` split into two interleaved levels: the even and odd
    entries differ by more than ``tol`` (relative) and by more than their own spread."""
    values = np.asarray(values, dtype=float)
    if values.size < 4:
        return False
    even, odd = values[0::2], values[1::2]
    gap = abs(even.mean() - odd.mean())
    spread = np.ptp(even) + np.ptp(odd)
    return bool(gap > tol * abs(values.mean()) and gap > spread)


def _steady_from(values: np.ndarray, tol: float) -> int:
    """Smallest k such that values[k:] vary by at most tol |mean| (len(values) if none)."""
    if values.size == 0:
        return 0
    rev = values[::-1]
    hi = np.maximum.accumulate(rev)
    lo = np.minimum.accumulate(rev)
    mean = np.abs(np.cumsum(rev) / np.arange(1, rev.size + 1))
    ok = (hi - lo) <= tol * mean
    # the longest run of passes from the end
    run = rev.size if ok.all() else int(np.argmin(ok))
    return values.size - run


@dataclass(frozen=True)
class Verdict:
    """``status`` (settled, period-two, growing, decaying, unsettled) and ``start``, the
    first cycle of the steady tail (crossings[start:] bound its whole cycles; None unless
    settled or period-two)."""

    status: str
    start: int | None = None


def _tail_start(cycles: Cycles, tol: float, parity: bool) -> int:
    """First cycle from which every feature is steady (``parity``: its even and its odd
    cycles each are, counted from the last cycle)."""
    start = 0
    for k, v in cycles.features.values():
        groups = ((k[::-1][0::2][::-1], v[::-1][0::2][::-1]),
                  (k[::-1][1::2][::-1], v[::-1][1::2][::-1])) if parity else ((k, v),)
        for kk, vv in groups:
            j = _steady_from(vv, tol)
            start = max(start, int(kk[j]) if j < vv.size else cycles.count)
    return start


def classify(cycles: Cycles, *, tol: float = SETTLE_TOL, count: int = SETTLE_CYCLES) -> Verdict:
    """The package's settled / period-two rule on the last ``count`` cycles (module doc)."""
    if cycles.count < count:
        return Verdict("unsettled")
    last = cycles.count - count                       # first of the last ``count`` cycles
    recent = {name: v[k >= last] for name, (k, v) in cycles.features.items()}
    if any(v.size < count - 1 for v in recent.values()):
        return Verdict("unsettled")            # a feature missing in the last cycles
    if all(np.ptp(v) <= tol * abs(v.mean()) for v in recent.values()):
        return Verdict("settled", min(_tail_start(cycles, tol, False), last))
    if any(alternates(v[v.size % 2:], tol) for v in recent.values()):
        start = min(_tail_start(cycles, tol, True), last)
        return Verdict("period-two", start + (cycles.count - start) % 2)
    steps = np.diff(recent["alpha"])
    if np.all(steps > 0):
        return Verdict("growing")
    if np.all(steps < 0):
        return Verdict("decaying")
    return Verdict("unsettled")
