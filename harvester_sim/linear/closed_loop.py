"""Static output feedback on the flap hinge moment: closed-loop spectrum and flutter boundary.

The law is u_delta = -sum_s K_s y_s = -k . x_full, with y_s any of the full states
(``FULL_STATE_NAMES``: alpha, alpha_dot, xi_dot, ...; rates per unit tau, as the node
publishes them) and u_delta the normalised hinge moment of :mod:`harvester_sim.model.nfom`.
On a system in its own coordinates (x_full = V z for an NROM) the feedback row is
k^T V, so the same code serves every model. Three loop models:

* continuous: x' = (A - b_delta k^T) x;
* ``sample_rate`` given: the loop samples y and holds u (zero-order hold) over
  T = U* omega_alpha / sample_rate units of tau (tau = U* omega_alpha t, ``sample_rate``
  samples per simulated second, as the node's parameter), exactly discretised:
  x_{k+1} = (Phi - Gamma k^T) x_k with (Phi, Gamma) = :func:`.response.zoh` over T;
* and ``delay`` d (a fraction of a sample, 0 < d <= 1): the command computed from
  sample k is applied from t_k + d T, the previous one holding until then, so u_{k-1}
  becomes a state:

      [x; u]_{k+1} = [[Phi - Gamma_b k^T, Gamma_a], [-k^T, 0]] [x; u]_k,
      Gamma_b = zoh over (1 - d) T,   Gamma_a = e^{A (1 - d) T} (zoh over d T).

  d = 1 is the one-sample zero-order-hold delay, the worst latency of a loop through DDS
  that answers within one sample: [[Phi, Gamma], [-k^T, 0]].

A sampled loop is reported by its continuous-equivalent eigenvalues lambda = ln(mu) / T,
so growth rates and the flutter boundary read the same way for all three (Re lambda < 0
is |mu| < 1). :func:`closed_loop_flutter` is the flutter boundary of the closed loop,
:func:`flutter_speed_vs_gain` and :func:`best_gain` answer "which gain raises it most
within an actuator bound".
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Mapping

import numpy as np
from scipy.optimize import minimize_scalar

from ..model.parameters import check_real, check_u_star
from ..model.system import FLAP_MOMENT, FULL_STATE_NAMES, PolynomialSystem
from .flutter import stability_boundary
from .response import output_matrix, zoh

Build = Callable[[float], PolynomialSystem]
"""A system at a given U* (e.g. ``partial(nfom, harvester=h)`` or an NROM factory)."""


def check_gains(gains: Mapping[str, float]) -> dict[str, float]:
    """{state name: K} with names from FULL_STATE_NAMES and finite gains."""
    if not isinstance(gains, Mapping) or not gains:
        raise ValueError("flap feedback needs at least one state=gain")
    out = {}
    for name, k in gains.items():
        if name not in FULL_STATE_NAMES:
            raise ValueError(f"unknown feedback state {name!r}; one of {', '.join(FULL_STATE_NAMES)}")
        out[name] = check_real(f"gain of {name}", k)
    return out


def parse_gains(spec: str | list[str]) -> dict[str, float]:
    """``"alpha_dot=0.5,xi_dot=-0.1"`` (or a list of such items) to {state: K}."""
    items = spec.split(",") if isinstance(spec, str) else [i for s in spec for i in s.split(",")]
    gains = {}
    for item in items:
        name, sep, value = item.strip().partition("=")
        if not sep:
            raise ValueError(f"flap feedback must be STATE=GAIN, got {item!r}")
        try:
            gains[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"gain of {name.strip()} must be a number, got {value!r}") from None
    return check_gains(gains)


@dataclass(frozen=True)
class FlapFeedback:
    """u_delta = -sum K_s y_s, continuous, sampled, or sampled with a delay.

    ``gains`` {state: K}; ``sample_rate`` samples per simulated second (None:
    continuous); ``delay`` the latency in samples, 0 <= d <= 1 (1: one sample; needs a
    sample rate); ``omega_alpha`` the pitch frequency in rad/s that maps tau to seconds.
    """

    gains: Mapping[str, float]
    sample_rate: float | None = None
    delay: float = 0.0
    omega_alpha: float = 10.0

    def __post_init__(self):
        object.__setattr__(self, "gains", check_gains(self.gains))
        delay = check_real("delay", self.delay, nonnegative=True)
        if delay > 1.0:
            raise ValueError(f"delay must be at most one sample, got {self.delay!r}")
        object.__setattr__(self, "delay", delay)
        if self.sample_rate is not None:
            object.__setattr__(self, "sample_rate",
                               check_real("sample_rate", self.sample_rate, positive=True))
        elif delay:
            raise ValueError("a delay needs a sample_rate (it is a fraction of a sample)")
        object.__setattr__(self, "omega_alpha",
                           check_real("omega_alpha", self.omega_alpha, positive=True))

    def with_gains(self, gains: Mapping[str, float]) -> "FlapFeedback":
        """The same loop with the gains ``gains`` {state: K}."""
        return FlapFeedback(gains, self.sample_rate, self.delay, self.omega_alpha)

    def row(self, system: PolynomialSystem) -> np.ndarray:
        """k^T in the system's own coordinates, (n,): u_delta = -row . z."""
        c = output_matrix(system)
        k = np.zeros(c.shape[0])
        for name, gain in self.gains.items():
            k[FULL_STATE_NAMES.index(name)] = gain
        return k @ c

    def period(self, u_star: float) -> float | None:
        """The sample period in tau, U* omega_alpha / sample_rate (None if continuous)."""
        if self.sample_rate is None:
            return None
        return check_u_star(u_star) * self.omega_alpha / self.sample_rate

    def _system_period(self, system: PolynomialSystem) -> float:
        if system.case is None:
            raise ValueError("a sampled loop needs the system's U* (its case) for its period")
        return self.period(system.case.u_star)

    def loop_matrix(self, system: PolynomialSystem) -> np.ndarray:
        """The closed-loop matrix: A - b k^T (continuous), or the discrete transition."""
        if system.inputs <= FLAP_MOMENT:
            raise ValueError("the system has no flap-moment input")
        k = self.row(system)
        if self.sample_rate is None:
            return system.a - np.outer(system.b[:, FLAP_MOMENT], k)
        phi, gamma_a, gamma_b = _sampled_plant(system, self._system_period(system), self.delay)
        if not self.delay:
            return phi - np.outer(gamma_b, k)
        n = system.n
        out = np.zeros((n + 1, n + 1))
        out[:n, :n], out[:n, n], out[n, :n] = phi - np.outer(gamma_b, k), gamma_a, -k
        return out

    def spectrum(self, system: PolynomialSystem) -> np.ndarray:
        """Continuous-equivalent closed-loop eigenvalues (ln(mu) / T when sampled)."""
        lam = np.linalg.eigvals(self.loop_matrix(system))
        if self.sample_rate is None:
            return lam
        t = self._system_period(system)
        # mu = 0 (the delay state without feedback) is an infinitely fast decay
        return (np.log(np.maximum(np.abs(lam), np.finfo(float).tiny)) + 1j * np.angle(lam)) / t


@lru_cache(maxsize=1024)
def _sampled_plant(system: PolynomialSystem, period: float, delay: float):
    """(Phi, Gamma_a, Gamma_b) of the flap input over one sample with the command
    switching at ``delay`` samples; cached, since a gain sweep revisits the same systems
    (systems hash by identity, see :func:`_memo`)."""
    b = system.b[:, FLAP_MOMENT]
    zero = np.zeros(system.n)
    if delay in (0.0, 1.0):
        phi, gamma = zoh(system.a, b, period)
        return (phi, zero, gamma[:, 0]) if delay == 0.0 else (phi, gamma[:, 0], zero)
    phi_a, gamma_a = zoh(system.a, b, delay * period)
    phi_b, gamma_b = zoh(system.a, b, (1.0 - delay) * period)
    return phi_b @ phi_a, phi_b @ gamma_a[:, 0], gamma_b[:, 0]


def _memo(build: Build) -> Build:
    """``build`` returning one system object per U*, so the plant caches hit."""
    cache: dict[float, PolynomialSystem] = {}

    def at(u: float) -> PolynomialSystem:
        if u not in cache:
            cache[u] = build(u)
        return cache[u]
    return at


@dataclass(frozen=True)
class ClosedLoopFlutter:
    """The closed-loop flutter point, or why there is none in the scanned range.

    ``u_star`` None with ``unstable_at_u_min`` True: the loop is unstable already at the
    lowest speed scanned (the gain destabilises it); with False: stable over the range.
    """

    u_star: float | None
    omega: float | None
    unstable_at_u_min: bool = False

    @property
    def speed(self) -> float:
        """U*_F for ranking gains: -inf for a loop unstable at u_min, +inf for no crossing."""
        return self.u_star if self.u_star is not None else (-np.inf if self.unstable_at_u_min else np.inf)


def closed_loop_flutter(build: Build, law: FlapFeedback, u_min: float = 4.0, u_max: float = 10.0,
                        step: float = 0.01, xtol: float = 1e-10) -> ClosedLoopFlutter:
    """The flutter boundary of the closed loop: lowest U* in [u_min, u_max] where the
    largest real part of :meth:`FlapFeedback.spectrum` crosses zero from below."""
    def spectrum(u):
        return law.spectrum(build(u))
    if spectrum(check_u_star(u_min)).real.max() >= 0.0:
        return ClosedLoopFlutter(None, None, unstable_at_u_min=True)
    point = stability_boundary(spectrum, u_min, u_max, step, xtol)
    if point is None:
        return ClosedLoopFlutter(None, None)
    return ClosedLoopFlutter(point.u_star, point.omega)


def flutter_speed_vs_gain(build: Build, law: FlapFeedback, state: str, gains, u_min: float = 4.0,
                          u_max: float = 10.0, step: float = 0.01) -> np.ndarray:
    """U*_F of the law with a single gain K on ``state``, for each K of ``gains``
    (-inf where the loop is unstable at u_min, +inf where stable up to u_max)."""
    build = _memo(build)
    return np.array([closed_loop_flutter(build, law.with_gains({state: float(k)}), u_min, u_max,
                                         step).speed for k in gains])


@dataclass(frozen=True)
class BestGain:
    """The gain in [k_min, k_max] on one state that maximises the closed-loop U*_F."""

    state: str
    gain: float
    flutter: ClosedLoopFlutter
    gains: np.ndarray        # the scan
    speeds: np.ndarray       # U*_F over the scan


def best_gain(build: Build, law: FlapFeedback, state: str, k_min: float, k_max: float,
              n_scan: int = 41, u_min: float = 4.0, u_max: float = 10.0,
              step: float = 0.02) -> BestGain:
    """Maximise the closed-loop flutter speed over a single gain K in [k_min, k_max].

    A scan of ``n_scan`` gains (the flutter speed need not be unimodal: the critical mode
    can change with K) brackets the best one, which Brent's bounded method then refines
    between its scan neighbours. The flutter speeds of the scan use a coarser U* step
    (the crossing itself is always refined to 1e-10).
    """
    k_min, k_max = check_real("k_min", k_min), check_real("k_max", k_max)
    if not k_max > k_min:
        raise ValueError(f"need k_max > k_min, got [{k_min}, {k_max}]")
    build = _memo(build)
    gains = np.linspace(k_min, k_max, n_scan)
    speeds = flutter_speed_vs_gain(build, law, state, gains, u_min, u_max, step)
    i = int(np.argmax(speeds))
    if np.isfinite(speeds[i]):
        lo, hi = gains[max(i - 1, 0)], gains[min(i + 1, n_scan - 1)]

        def loss(k):  # finite for the optimiser: an unstable loop ranks below any flutter
            return -np.clip(flutter_speed_vs_gain(build, law, state, [k], u_min, u_max, step)[0],
                            u_min - 1.0, u_max + 1.0)
        res = minimize_scalar(loss, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4 * (hi - lo)})
        k_best = float(res.x) if -res.fun > speeds[i] else float(gains[i])
    else:
        k_best = float(gains[i])
    flutter = closed_loop_flutter(build, law.with_gains({state: k_best}), u_min, u_max)
    return BestGain(state, k_best, flutter, gains, speeds)


def gain_bound(max_flap_moment: float, amplitude: float) -> float:
    """Largest |K| whose command |K| y stays within ``max_flap_moment`` at the
    amplitude ``amplitude`` of the fed-back state (e.g. on the open-loop LCO)."""
    m = check_real("max_flap_moment", max_flap_moment, positive=True)
    a = check_real("amplitude", amplitude, positive=True)
    return m / a
