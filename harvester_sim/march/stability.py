"""Heun's stability region, and the sub-steps that keep a march inside it.

Heun's step multiplies a mode x' = lambda x by R(z) = 1 + z + z^2 / 2, z = lambda h, so a
decaying mode stays decaying only where |R(z)| <= 1, Heun's stability region. The rule:

* the step h is checked against the spectrum of the linear part A and of the Jacobian at
  the current amplitude, A + g diag(s'(Y)) p with Y = GROWTH x the largest |spring
  coordinate| reached (for the cubic pitch spring s(alpha) = (1/U*)^2 beta_alpha alpha^3,
  the local stiffness 3 (1/U*)^2 beta_alpha Y^2 joins the linear one);
* every eigenvalue with Re lambda < 0 needs |R(lambda h)| <= 1. Along the ray
  z = u e^{i theta} the region ends at the one positive root u* of
  u^3 / 4 + s u^2 + 2 s^2 u + 2 s = 0, s = cos theta = Re lambda / |lambda|, so
  h <= SAFETY u*(s) / |lambda| (a real eigenvalue: h <= 2 SAFETY / |lambda|);
* an oscillating eigenvalue (|Im lambda| > |Re lambda|) needs its decay rate right:
  Heun's amplification adds |lambda|^4 h^3 / 8 to it, which may be DAMPING_TOL of
  |Re lambda| or DAMPING_FLOOR per unit tau, whichever is larger. Near the imaginary
  axis the region's edge is where that error equals |Re lambda| itself: a lightly damped
  stiff oscillation (the pitch at large amplitude and small U*) needs this, not just the
  region, for its limit cycle to come out right;
* an eigenvalue with Re lambda >= 0 (a growing mode: no step can make it decay) needs
  |lambda| h <= 1, where Heun's growth is within |z|^3 / 6 of the exact one;
* the largest step allowed by every eigenvalue is h*. An output step dt <= h* is marched
  as it is (m = 1: the paper's march at dtau = 0.05 in every case of the paper); a larger
  one as m = ceil(dt / h*) sub-steps of dt / m, so the output grid stays the requested
  one.

:class:`StepGuard` keeps m in step with the amplitude during a march (a new Jacobian only
when the amplitude leaves the band it was evaluated for); :func:`march_stable` marches
with it, re-marching a stretch with more sub-steps when the amplitude it reached needs
them, and stopping where the solution itself leaves a bound (its own growth: every step
was inside the region, and twice the sub-steps leave it too).
"""
from __future__ import annotations

import math

import numpy as np

from ..model.system import ALPHA, PolynomialSystem
from .heun import march_piece

SAFETY = 0.9
"""Fraction of the region's largest stable step the march uses."""
DAMPING_TOL = 0.05
"""An oscillating mode's decay rate may be off by this fraction (Heun adds |lambda|^4 h^3 / 8)."""
DAMPING_FLOOR = 1e-5
"""... or by this much per unit tau, whichever is larger (the paper's march at dtau = 0.05
errs by 6e-6 on its flap mode)."""
MAX_SUBSTEPS = 100_000
"""More sub-steps than this per output step is refused (a step that cannot be made stable)."""
GROWTH = 1.5
"""The Jacobian is evaluated at GROWTH x the amplitude reached, a margin for its growth."""
DIVERGED = 1e6
"""A full state beyond this has diverged, whatever the model (march_stable's default bound)."""
STRETCH = 1000
"""Output steps marched between two checks of the amplitude (so m follows it)."""
_BAND = 4.0      # re-evaluated when the amplitude falls below 1 / _BAND of that amplitude
MEMORY_TAU = 100.0
"""tau over which the guard forgets an amplitude (about a flutter cycle)."""


class StabilityError(ValueError):
    """The requested step is outside Heun's stability region and may not be sub-stepped
    (or would need more than MAX_SUBSTEPS sub-steps). ``samples``: the output steps
    marched before it, when raised by :func:`march_stable`."""

    samples = None


def amplification(z):
    """Heun's amplification factor R(z) = 1 + z + z^2 / 2."""
    return 1.0 + z + 0.5 * z * z


def _boundary(s: np.ndarray) -> np.ndarray:
    """The positive root u* of u^3/4 + s u^2 + 2 s^2 u + 2 s = 0 for s in [-1, 0): where the
    ray from 0 at cos(angle) = s leaves the region, in units of |z|. The cubic increases
    monotonically (its derivative 3u^2/4 + 2 s u + 2 s^2 has no real root), so u* is its one
    real root, in (0, 3]: Cardano's formula, polished by two Newton steps to rounding."""
    s = np.asarray(s, dtype=float)
    # u = t - 4 s / 3 gives t^3 + p t + q = 0 with p = 8 s^2 / 3 > 0: one real root
    p3 = (8.0 / 9.0) * s * s                                    # p / 3
    half_q = s * (4.0 - (80.0 / 27.0) * s * s)                  # q / 2
    root = np.sqrt(half_q * half_q + p3 ** 3)
    w = np.cbrt(-half_q - np.copysign(root, half_q))            # the larger of the two cubes
    u = w - p3 / w - (4.0 / 3.0) * s
    for _ in range(2):
        f = ((0.25 * u + s) * u + 2.0 * s * s) * u + 2.0 * s
        u = u - f / ((0.75 * u + 2.0 * s) * u + 2.0 * s * s)
    return u


def region_steps(eigenvalues: np.ndarray) -> np.ndarray:
    """For each decaying eigenvalue the largest h with |R(lambda h)| <= 1 (the edge of
    Heun's region along its ray); inf for the others."""
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    size = np.abs(lam)
    out = np.full(lam.size, np.inf)
    decaying = (size > 0) & (lam.real < 0)
    out[decaying] = _boundary(lam.real[decaying] / size[decaying]) / size[decaying]
    return out


def _limits(eigenvalues):
    """(largest allowed step, why) per eigenvalue: "region", "damping" or "growth"."""
    lam = np.asarray(eigenvalues, dtype=complex).ravel()
    size = np.abs(lam)
    limit = SAFETY * region_steps(lam)
    why = np.full(lam.size, "region", dtype=object)
    growing = (size > 0) & (lam.real >= 0)
    limit[growing], why[growing] = 1.0 / size[growing], "growth"
    osc = (size > 0) & (np.abs(lam.imag) > np.abs(lam.real))
    rate = np.maximum(DAMPING_TOL * np.abs(lam.real[osc]), DAMPING_FLOOR)
    h = (8.0 * rate / size[osc] ** 4) ** (1.0 / 3.0)
    # near the imaginary axis the floor may allow a slight anti-damping (<= DAMPING_FLOOR)
    floor = rate > DAMPING_TOL * np.abs(lam.real[osc])
    sub = np.where(floor, h, np.minimum(limit[osc], h))
    why_osc = np.where(sub < limit[osc], "damping", why[osc])
    why_osc[floor] = "damping"
    limit[osc], why[osc] = sub, why_osc
    return limit, why


def step_limits(eigenvalues: np.ndarray) -> np.ndarray:
    """The largest step each eigenvalue allows by the rule of the module doc (inf for
    lambda = 0)."""
    return _limits(eigenvalues)[0]


def spring_amplitude(system: PolynomialSystem, states: np.ndarray) -> np.ndarray:
    """max |p_k x| over ``states`` (..., n) for each spring k: the amplitude the local
    stiffness is evaluated at."""
    y = np.abs(np.asarray(states, dtype=float).reshape(-1, system.n) @ system.p.T)
    return y.max(axis=0) if y.shape[0] else np.zeros(system.p.shape[0])


def local_jacobian(system: PolynomialSystem, amplitude) -> np.ndarray:
    """A + g diag(s'(Y)) p: the Jacobian with every spring at amplitude Y (k,)."""
    y = np.broadcast_to(np.asarray(amplitude, dtype=float), (system.p.shape[0],))
    return system.a + (system.g * system.springs_derivative(y)) @ system.p


def substeps_for(step_limit: float, dt: float) -> int:
    """Sub-steps of one output step dt for the largest allowed step ``step_limit``."""
    stable = step_limit
    if dt <= stable:
        return 1
    return int(math.ceil(dt / stable * (1 - 1e-12))) if stable * MAX_SUBSTEPS >= dt \
        else MAX_SUBSTEPS + 1


_WHY = {"region": "outside Heun's stability region |1 + z + z^2/2| <= 1 for",
        "damping": "too coarse for the damping (Heun's error |z|^4 / 8 h) of",
        "growth": "too coarse (|z| > 1) for the growing mode"}


def describe(system: PolynomialSystem, dt: float, amplitude=0.0) -> str:
    """Why ``dt`` needs sub-steps (or '' when it does not): the limiting eigenvalue."""
    parts = [("the linear part A", np.linalg.eigvals(system.a))]
    y = np.broadcast_to(np.asarray(amplitude, dtype=float), (system.p.shape[0],))
    if np.any(y > 0):
        jac = local_jacobian(system, y)
        if np.all(np.isfinite(jac)):
            parts.append((f"the Jacobian at the spring amplitude {float(y.max()):.4g}",
                          np.linalg.eigvals(jac)))
    worst = None
    for what, lam in parts:
        limits, why = _limits(lam)
        i = int(np.argmin(limits))
        if worst is None or limits[i] < worst[0]:
            worst = (limits[i], why[i], what, lam[i])
    limit, why, what, lam = worst
    m = substeps_for(limit, dt)
    if m == 1:
        return ""
    described = {} if system.case is None else system.case.as_dict(
        ("model", "u_star", "mounting", "chi", "r"))
    case = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                     for k, v in described.items())
    return (f"dtau = {dt:g} is {_WHY[why]} the eigenvalue {lam.real:.4g}{lam.imag:+.4g}i of "
            f"{what} ({case}): steps up to {limit:.4g} are allowed, a march needs {m} "
            f"sub-steps of dtau/{m}")


class StepGuard:
    """The sub-steps per output step ``dt`` of one system's march, kept up to date with
    the amplitude (module doc). ``strict``: never sub-step; raise StabilityError instead.

    The amplitude it answers for is the largest reached, forgotten over MEMORY_TAU (so
    m follows a decay without flickering over a cycle); ``fastest`` is the largest
    |Im lambda| of the spectra the current m was chosen for."""

    def __init__(self, system: PolynomialSystem, dt: float, *, strict: bool = False):
        self.system, self.dt, self.strict = system, float(dt), strict
        lam = np.linalg.eigvals(system.a)
        self.linear_limit = float(step_limits(lam).min())
        self.linear_fastest = float(np.abs(lam.imag).max())
        self.fastest = self.linear_fastest
        self.bound = np.zeros(system.p.shape[0])      # amplitudes the current m covers
        self.recent = np.zeros(system.p.shape[0])     # the amplitude remembered
        self.m = self._check(substeps_for(self.linear_limit, self.dt), self.bound)

    def _check(self, m: int, amplitude) -> int:
        if m > 1 and (self.strict or m > MAX_SUBSTEPS):
            why = describe(self.system, self.dt, amplitude) or (
                f"dtau = {self.dt:g} needs {m} sub-steps where the solution grows fast")
            raise StabilityError(why + (" (not sub-stepped: the integrator is fixed as the "
                                        "paper's)" if self.strict
                                        else f", more than {MAX_SUBSTEPS}: refused"))
        return m

    def _spectrum(self, y):
        """(largest allowed step, fastest |Im lambda|) at spring amplitudes ``y``."""
        if np.any(y > 0) and np.any(self.system.coeffs):
            jac = local_jacobian(self.system, y)
            lam = np.linalg.eigvals(jac) if np.all(np.isfinite(jac)) else np.array([np.inf])
            return (min(self.linear_limit, float(step_limits(lam).min())),
                    max(self.linear_fastest, float(np.abs(lam.imag[np.isfinite(lam)]).max(
                        initial=0.0))))
        return self.linear_limit, self.linear_fastest

    def _amplitude(self, amplitude) -> np.ndarray:
        y = np.asarray(amplitude, dtype=float)
        if y.shape != self.bound.shape:
            y = np.broadcast_to(y, self.bound.shape)
        if not np.isfinite(y).all():
            raise StabilityError(f"the state is not finite (dtau = {self.dt:g}, "
                                 f"{self.m} sub-steps)")
        return y

    def needed(self, amplitude) -> int:
        """Sub-steps amplitudes ``amplitude`` need (the guard's state unchanged; may
        exceed MAX_SUBSTEPS)."""
        if (np.asarray(amplitude) <= self.bound).all():     # NaN fails: _amplitude raises
            return self.m
        y = self._amplitude(amplitude)
        return substeps_for(self._spectrum(GROWTH * y)[0], self.dt)

    def substeps(self, amplitude, span: float = 0.0) -> int:
        """Sub-steps for spring amplitudes ``amplitude`` (k,) (or a scalar for all) reached
        over the last ``span`` of tau; the remembered amplitude fades over MEMORY_TAU."""
        if span == 0.0 and (np.asarray(amplitude) <= self.recent).all():
            return self.m        # nothing new to remember, so the band test holds as it did
        y = self._amplitude(amplitude)
        self.recent = np.maximum(y, self.recent * math.exp(-span / MEMORY_TAU))
        y = self.recent
        if (y > self.bound).any() or (y * _BAND < self.bound).all():
            bound = GROWTH * y
            limit, self.fastest = self._spectrum(bound)
            self.m = self._check(substeps_for(limit, self.dt), bound)
            self.bound = bound
        return self.m


def march_stable(system: PolynomialSystem, x0: np.ndarray, n_steps: int, dt: float,
                 guard: StepGuard | None = None, *, bound: float = DIVERGED,
                 backend: str | None = None, inputs=None, trace: list | None = None
                 ) -> tuple[np.ndarray, np.ndarray, int]:
    """March ``n_steps`` output steps of ``dt``, each as the guard's m Heun sub-steps.

    ``inputs``: None (u = 0), one row (m,) or one row per output step (n_steps, m), held
    over all the sub-steps of its output step (zero-order hold). ``trace``: a list that
    receives ``(first output step, count, m)`` for each stretch kept, so that a march
    with exactly these sub-steps (:func:`harvester_sim.march.integrate` at dt / m,
    ``record_every=m``) repeats this one.

    Returns ``(x_end, samples (k, n) after every output step, the largest m used)``,
    checking the amplitude every STRETCH output steps. A stretch whose amplitude needs
    more sub-steps than it was marched with is marched again from its start, shorter,
    with the m for up to _BAND x the amplitude before it (the amplitude a too coarse
    step reached is no measure of the true one). A full state beyond ``bound`` (or not
    finite) with every step inside the region is the solution's own growth: confirmed by
    a march at twice the sub-steps, the march stops there, the offending state being the
    last of the k < n_steps samples. StabilityError when the amplitude needs more than
    MAX_SUBSTEPS (or, with a strict guard, as soon as m > 1 would be needed).
    """
    guard = guard or StepGuard(system, dt)
    x = np.array(x0, dtype=float)
    if inputs is not None:
        inputs = np.broadcast_to(np.asarray(inputs, dtype=float), (n_steps, system.inputs))
    samples = np.empty((n_steps, system.n))
    start = spring_amplitude(system, x)
    pos, stretch, used, least, outside = 0, STRETCH, 1, 1, False
    while pos < n_steps:
        k = min(stretch, n_steps - pos)
        try:
            m = max(guard.substeps(start), guard._check(least, start))
        except StabilityError as exc:
            exc.samples = samples[:pos]
            raise
        with np.errstate(over="ignore", invalid="ignore"):
            x_end, s = march_piece(system, x, k * m, dt / m, m, backend=backend,
                                   inputs=None if inputs is None else inputs[pos:pos + k])
            size = np.abs(system.reconstruct(s))
        if size.max() <= bound:                # the usual stretch (NaN compares False)
            first_out = k
        else:
            inside = (size <= bound).all(axis=1)                         # NaN: outside
            first_out = k if inside.all() else int(np.argmin(inside))
        reached = np.maximum(spring_amplitude(system, s[:first_out]), start)
        if guard.needed(reached) > m:                        # too few sub-steps: again,
            grown = np.minimum(reached, np.maximum(guard.recent, start) * _BAND)
            if k == 1:                                       # one step: more sub-steps
                least = max(least, guard.needed(grown), 2 * m)
            elif guard.needed(grown) <= MAX_SUBSTEPS:        # shorter, and more if it can
                least = max(least, guard.needed(grown))
            stretch = max(1, k // 4)
            continue
        if first_out < k and not outside:                   # confirm at twice the sub-steps
            outside, least = True, 2 * m
            continue
        samples[pos:pos + first_out + (first_out < k)] = s[:first_out + 1]
        used = max(used, m)
        if trace is not None:
            trace.append((pos, min(k, first_out + 1), m))
        guard.substeps(reached, span=k * dt)
        if first_out < k:                                    # the solution's own growth
            return s[first_out], samples[:pos + first_out + 1], used
        x, pos, stretch, outside, least = x_end, pos + k, STRETCH, False, 1
        if pos < n_steps:
            start = spring_amplitude(system, x)
    return x, samples, used


def needs_alpha_only(system: PolynomialSystem) -> bool:
    """True when every spring acts on the pitch (the batched block march can then bound
    the spring amplitude by its running maximum of |alpha|)."""
    watch = np.eye(system.full_dim)[ALPHA] if system.basis is None else system.basis[ALPHA]
    return all(np.allclose(row, watch, rtol=0, atol=1e-14 * np.abs(watch).max())
               for row in system.p)
