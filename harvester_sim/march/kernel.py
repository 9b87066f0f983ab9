"""The batched Heun kernel: many cases of x' = A x + g s(p x) + B u, one block of steps each.

Heun's step (paper Section 4) on this structure folds into precomputed operators, so a
step costs one dense matvec instead of two residuals:

    y1 = p x,                                  s1 = s(y1)
    y2 = (p + dt p A) x + dt p g s1 + dt p B u,  s2 = s(y2)     (= p (x + dt F(x, u)))
    x+ = Phi x + G1 s1 + G2 s2 + Gu u,  Phi = I + dt A + dt^2/2 A^2,
                                        G1 = dt/2 (I + dt A) g,  G2 = dt/2 g,
                                        Gu = dt (I + dt/2 A) B

The input u is held constant over each output interval of ``hold`` steps (zero-order
hold, both Heun stages see the same u), so its two terms dt p B u and Gu u are formed
once per interval, not per step; a march without inputs (m = 0) skips them.

The scalars the next step needs first (p x+, (p + dt p A) x+ and the pitch alpha+) are
linear in (x, s1, s2) too, so they are extra rows of the same matvec: the march carries an
extended vector X = (x, p x, (p + dt p A) x, alpha) and a step is

    X+ = M x + H1 s1 + H2 s2,    M = [Phi; p Phi; py Phi; watch Phi], H = likewise,

one vectorised sweep with no scalar dot-product chain on the critical path. This is
algebraically the reference step of :mod:`.heun`; the two differ by rounding only
(test_march checks 1e-12). Cases are independent, so the compiled kernel marches them one
after the other, each with its operators resident in L1, compiled once per shape (state
dimension, springs, inputs or none) so that its loops have fixed lengths; the numpy
fallback (numba missing, or ``backend="numpy"``) vectorises the same step over the batch
axis instead.
Springs are padded to a common count and power set with zero coefficients, and X to a
whole number of SIMD lanes with zero rows, which adds exact zeros only.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model.system import ALPHA, PolynomialSystem

try:
    from numba import njit
except ImportError:  # the numpy fallback keeps everything working, only slower
    njit = None

HAVE_NUMBA = njit is not None
_LANES = 4  # X padded with zero rows to a multiple of this (one AVX2 vector of doubles)
BACKENDS = ("numba", "numpy")


def check_backend(backend: str | None) -> str:
    """Resolve ``backend`` (None = numba when installed, else numpy)."""
    if backend is None:
        return "numba" if HAVE_NUMBA else "numpy"
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "numba" and not HAVE_NUMBA:
        raise ValueError("backend 'numba' requested but numba is not installed")
    return backend


@dataclass(frozen=True)
class StepOperators:
    """Heun step operators of ``b`` cases on the extended vector X, stacked on axis 0.

    m_t (b, n, w) is M transposed (row j: the column of x_j); h1, h2 (b, k, w) are H1, H2
    transposed; pg (b, k, k) = dt p g; coeffs (b, k, J) over ``powers`` (J,); ``lift``
    (b, w, n) maps a state to its X. In X, x sits at [0:n], p x at [n:n+k], py x at
    [n+k:n+2k] and alpha at ``n + 2k``; the rest is zero padding. hu (b, m, w) is the
    input term rows @ Gu transposed and pb (b, k, m) = dt p B, for m inputs (0 when no
    system of the batch has any; fewer inputs are padded with zero columns).
    """

    m_t: np.ndarray
    h1: np.ndarray
    h2: np.ndarray
    pg: np.ndarray
    coeffs: np.ndarray
    powers: np.ndarray
    lift: np.ndarray
    dt: float
    n: int
    hu: np.ndarray
    pb: np.ndarray

    @property
    def size(self) -> int:
        """Number of cases in the batch."""
        return self.m_t.shape[0]

    @property
    def springs(self) -> int:
        """Number of cubic springs."""
        return self.pg.shape[1]

    @property
    def inputs(self) -> int:
        """Number of inputs."""
        return self.hu.shape[1]

    @cached_property
    def shape(self) -> tuple:
        """(n, w, k, powers): what a compiled kernel is specialised to, inputs aside."""
        return (self.n, self.m_t.shape[2], self.springs, tuple(int(pw) for pw in self.powers))

    def extend(self, cases: np.ndarray, x: np.ndarray) -> np.ndarray:
        """X of the states ``x`` (len(cases), n)."""
        # a stacked matvec: the same product per case whatever the batch (einsum's set-up
        # costs more than the product for the live march's one case a piece)
        return np.matmul(self.lift[cases], x[:, :, None])[:, :, 0]


def step_operators(systems: list[PolynomialSystem], dt: float) -> StepOperators:
    """Stack the step operators of ``systems`` (equal state dimension n) for step ``dt``."""
    if not systems:
        raise ValueError("need at least one system")
    n = systems[0].n
    if any(s.n != n for s in systems):
        raise ValueError(f"all systems of a batch need the same state dimension, "
                         f"got {sorted({s.n for s in systems})}")
    powers = sorted({pw for s in systems for pw in s.powers})
    k = max(s.g.shape[1] for s in systems)
    m = max(s.inputs for s in systems)
    b = len(systems)
    w = -(-(n + 2 * k + 1) // _LANES) * _LANES
    m_t = np.zeros((b, n, w))
    h1 = np.zeros((b, k, w))
    h2 = np.zeros((b, k, w))
    pg = np.zeros((b, k, k))
    coeffs = np.zeros((b, k, len(powers)))
    lift = np.zeros((b, w, n))
    hu = np.zeros((b, m, w))
    pb = np.zeros((b, k, m))
    eye = np.eye(n)
    for c, s in enumerate(systems):
        a, kc = s.a, s.g.shape[1]
        p = np.zeros((k, n))
        p[:kc] = s.p
        rows = np.zeros((w, n))  # X = rows @ x
        rows[:n] = eye
        rows[n:n + k] = p
        rows[n + k:n + 2 * k] = p + dt * (p @ a)
        rows[n + 2 * k] = eye[ALPHA] if s.basis is None else s.basis[ALPHA]
        g = np.zeros((n, k))
        g[:, :kc] = s.g
        m_t[c] = (rows @ (eye + dt * a + (0.5 * dt * dt) * (a @ a))).T
        h1[c] = (rows @ (0.5 * dt * (g + dt * (a @ g)))).T
        h2[c] = (rows @ (0.5 * dt * g)).T
        pg[c] = dt * (p @ g)
        for j, pw in enumerate(s.powers):
            coeffs[c, :kc, powers.index(pw)] = s.coeffs[:, j]
        lift[c] = rows
        if s.inputs:
            bm = np.zeros((n, m))
            bm[:, :s.inputs] = s.b
            hu[c] = (rows @ (dt * (bm + (0.5 * dt) * (a @ bm)))).T
            pb[c] = dt * (p @ bm)
    return StepOperators(m_t, h1, h2, pg, coeffs, np.array(powers, dtype=np.int64), lift,
                         float(dt), n, hu, pb)


def input_rows(n_steps: int, hold: int) -> int:
    """Rows of inputs a march of ``n_steps`` needs with each row held ``hold`` steps."""
    return -(-n_steps // hold)


def advance(ops: StepOperators, cases: np.ndarray, x: np.ndarray, n_steps: int,
            record_every: int = 0, backend: str | None = None, inputs: np.ndarray | None = None,
            hold: int | None = None):
    """March cases ``cases`` (indices into ``ops``) ``n_steps`` steps, in place in ``x`` (b, n).

    ``inputs`` (rows, len(cases), m) are zero-order held: row r applies to steps
    r * hold ... (r + 1) * hold - 1, with ``hold`` = ``record_every`` by default (one row
    per output step) or ``n_steps`` when nothing is recorded; ``rows`` is
    :func:`input_rows`. None means u = 0.

    Returns ``(peaks, samples)``: peaks (len(cases),) the largest |alpha| over the steps,
    samples (n_steps // record_every, len(cases), n) the states after every
    ``record_every`` steps (empty when ``record_every`` is 0).
    """
    cases = np.ascontiguousarray(cases, dtype=np.int64)
    rows = n_steps // record_every if record_every else 0
    samples = np.empty((rows, cases.size, ops.n))
    peaks = np.zeros(cases.size)
    every = record_every if record_every else n_steps + 1
    hold = int(hold or record_every or max(n_steps, 1))
    if inputs is None or ops.inputs == 0:
        inputs = np.zeros((0, cases.size, 0))
    else:
        want = (input_rows(n_steps, hold), cases.size, ops.inputs)
        inputs = np.ascontiguousarray(inputs, dtype=float)
        if inputs.shape != want:
            raise ValueError(f"inputs must have shape {want} (one row per {hold} steps), "
                             f"got {inputs.shape}")
    big_x = ops.extend(cases, x[cases])
    if check_backend(backend) == "numba":
        kernel = _compiled(*ops.shape, inputs.shape[2] > 0)
        kernel(ops.m_t, ops.h1, ops.h2, ops.pg, ops.coeffs, cases, big_x, n_steps, every,
               samples, peaks, ops.hu, ops.pb, inputs, hold)
    else:
        _advance_numpy(ops, cases, big_x, n_steps, every, samples, peaks, inputs, hold)
    x[cases] = big_x[:, :ops.n]
    return peaks, samples


def _springs_numpy(y, coeffs, powers):
    out = np.zeros_like(y)
    for j, pw in enumerate(powers):
        out = out + coeffs[..., j] * y ** int(pw)
    return out


def _advance_numpy(ops, cases, big_x, n_steps, every, samples, peaks, inputs, hold):
    n, k = ops.n, ops.springs
    m_t, h1, h2 = ops.m_t[cases], ops.h1[cases], ops.h2[cases]
    pg, coeffs = ops.pg[cases], ops.coeffs[cases]
    forced = inputs.shape[2] > 0
    hu, pb = ops.hu[cases], ops.pb[cases]
    xx = big_x
    for step in range(n_steps):
        if forced and step % hold == 0:
            u = inputs[step // hold]
            cu, cy = np.einsum("bjw,bj->bw", hu, u), np.einsum("bkj,bj->bk", pb, u)
        y2 = xx[:, n + k:n + 2 * k] + cy if forced else xx[:, n + k:n + 2 * k]
        s1 = _springs_numpy(xx[:, n:n + k], coeffs, ops.powers)
        s2 = _springs_numpy(y2 + np.einsum("bkl,bl->bk", pg, s1), coeffs, ops.powers)
        xx = (np.einsum("bjw,bj->bw", m_t, xx[:, :n]) + np.einsum("bkw,bk->bw", h1, s1)
              + np.einsum("bkw,bk->bw", h2, s2))
        if forced:
            xx = xx + cu
        np.maximum(peaks, np.abs(xx[:, n + 2 * k]), out=peaks)
        if (step + 1) % every == 0:
            samples[(step + 1) // every - 1] = xx[:, :n]
    big_x[:] = xx


def _loops(n: int, w: int, k: int, powers: tuple, forced: bool):
    """The per-case march loop of one shape: state dimension ``n``, extended width ``w``,
    ``k`` springs over ``powers``, with inputs (``forced``) or without.

    The shape is baked in as constants so that, compiled, every inner loop has a fixed
    trip count: the matvec unrolls over x and vectorises across the lanes of X with its
    sums in registers, and a march without inputs carries no input work at all. Each lane
    sums its terms in the same order whatever the shape (x_0 .. x_n-1, then each spring's
    H1 s1 + H2 s2, then the input term), so the bits do not depend on how it is compiled.
    The sums start from +0.0 and so never end on -0.0: adding a zero input term leaves
    them unchanged, and zero inputs march bit for bit as no inputs.
    """
    npow = len(powers)
    alpha_at = n + 2 * k

    def loops(m_t, h1, h2, pg, coeffs, cases, big_x, n_steps, every, samples, peaks,
              hu, pb, inputs, hold):
        m = inputs.shape[2]
        xc = np.empty(w)
        xn = np.empty(w)
        s1 = np.empty(k)
        s2 = np.empty(k)
        cu = np.zeros(w)
        cy = np.zeros(k)
        for ci in range(cases.shape[0]):
            c = cases[ci]
            mt, g1, g2, q, cf = m_t[c], h1[c], h2[c], pg[c], coeffs[c]
            for i in range(w):
                xc[i] = big_x[ci, i]
            peak = 0.0
            to_record, row = every, 0
            to_input, row_in = 0, 0
            for _ in range(n_steps):
                if forced:
                    if to_input == 0:           # the next input row: its two terms
                        to_input = hold
                        for i in range(w):
                            cu[i] = 0.0
                        for a in range(k):
                            cy[a] = 0.0
                        for j in range(m):
                            uj = inputs[row_in, ci, j]
                            for i in range(w):
                                cu[i] += hu[c, j, i] * uj
                            for a in range(k):
                                cy[a] += pb[c, a, j] * uj
                        row_in += 1
                    to_input -= 1
                for a in range(k):
                    y = xc[n + a]
                    s = 0.0
                    for j in range(npow):
                        s += cf[a, j] * y ** powers[j]
                    s1[a] = s
                for a in range(k):
                    y = xc[n + k + a]
                    if forced:
                        y += cy[a]
                    for b in range(k):
                        y += q[a, b] * s1[b]
                    s = 0.0
                    for j in range(npow):
                        s += cf[a, j] * y ** powers[j]
                    s2[a] = s
                for i in range(w):
                    acc = 0.0
                    for j in range(n):
                        acc += mt[j, i] * xc[j]
                    for a in range(k):
                        acc += g1[a, i] * s1[a] + g2[a, i] * s2[a]
                    if forced:
                        acc += cu[i]
                    xn[i] = acc
                for i in range(w):
                    xc[i] = xn[i]
                alpha = abs(xc[alpha_at])
                if alpha > peak:
                    peak = alpha
                to_record -= 1
                if to_record == 0:
                    to_record = every
                    for i in range(n):
                        samples[row, ci, i] = xc[i]
                    row += 1
            for i in range(w):
                big_x[ci, i] = xc[i]
            peaks[ci] = peak

    return loops


_KERNELS: dict = {}
"""(n, w, k, powers, forced) -> the compiled :func:`_loops` of that shape."""


def _compiled(n: int, w: int, k: int, powers: tuple, forced: bool):
    """:func:`_loops` of this shape compiled (once per process; numba's cache keeps the
    machine code of each shape on disk, keyed by the shape)."""
    key = (n, w, k, powers, forced)
    if key not in _KERNELS:
        _KERNELS[key] = njit(cache=True, nogil=True)(_loops(*key))
    return _KERNELS[key]


def loaded() -> int:
    """Compiled march kernels loaded in this process (one per shape marched so far)."""
    return sum(len(kernel.signatures) for kernel in _KERNELS.values())


def warm_up(systems=None, dt: float = 0.05, *, inputs: bool = False) -> None:
    """Compile (or load from numba's cache) now the kernels that marches of ``systems``
    (default: the NFOM at U* = 7) use, e.g. before forking workers (they inherit them) or
    before a live clock starts; ``inputs``: the kernels with inputs too, for the systems
    that have any (a kernel is per shape, and inputs are part of it)."""
    if not HAVE_NUMBA:
        return
    if systems is None:
        from ..model import nfom
        systems = [nfom(7.0)]
    for system in systems:
        ops = step_operators([system], dt)
        x = np.zeros((1, ops.n))
        advance(ops, np.arange(1), x, 1)
        if inputs and ops.inputs:
            advance(ops, np.arange(1), x, 1, inputs=np.zeros((1, 1, ops.inputs)))
