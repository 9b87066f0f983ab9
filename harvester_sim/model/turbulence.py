"""Dryden vertical turbulence: the spectrum and a seeded, stateful shaping-filter generator.

Frozen turbulence convected past the section at U gives the gust w_g(tau) = w_G(b tau)/U
(tau = U t / b), so with the intensity sigma = sigma_w / U and the length scale
L = L_w / b (per unit semi-chord) the Dryden vertical spectrum over the reduced frequency
k (rad per unit tau, k = Omega b for the spatial frequency Omega) is, one-sided,

    Phi(k) = sigma^2 (L / pi) (1 + 3 L^2 k^2) / (1 + L^2 k^2)^2,    int_0^inf Phi dk = sigma^2,

with the autocorrelation R(s) = sigma^2 (1 - s / (2 L)) e^{-s / L} (MIL-HDBK-1797). Unit
white noise eta (E eta(t) eta(t') = delta(t - t')) through the standard shaping filter

    H(s) = sigma sqrt(L) (1 + sqrt(3) L s) / (1 + L s)^2

gives exactly this spectrum (Phi = |H(ik)|^2 / pi). Its realisation here, in Jordan form
with p = 1/L,

    x1' = -p x1 + eta,   x2' = -p x2 + x1,   w_g = sigma L^{-3/2} (sqrt(3) L x1 + (1 - sqrt(3)) x2),

is discretised exactly over the output step dt (transition Phi = e^{-p dt} [[1, 0], [dt, 1]]
and the noise covariance Q_d by Van Loan's method), so the sequence has exactly the
autocorrelation R at the sample instants, whatever dt, and starts in the stationary
state (covariance P). Each value is the gust held over one output step (zero-order hold).

:class:`DrydenGenerator` draws from a seeded numpy ``Generator`` (PCG64) and keeps the
filter state between calls: ``sample(n1)`` then ``sample(n2)`` returns bit for bit what
``sample(n1 + n2)`` returns, and :meth:`DrydenGenerator.state` /
:meth:`DrydenGenerator.from_state` resume a sequence anywhere.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .parameters import check_real

VAN_LOAN_MAX = 5.0
"""dt / L up to which :meth:`Dryden.discrete` takes Q_d from Van Loan's exponential (to
4e-13 there; the node's dt <= 0.5 and L >= 0.1 stay within it, so its gusts keep their bits)."""


@dataclass(frozen=True)
class Dryden:
    """Dryden vertical turbulence of intensity sigma_w / U and length scale L_w / b."""

    intensity: float
    length_scale: float

    def __post_init__(self):
        object.__setattr__(self, "intensity",
                           check_real("intensity (sigma_w / U)", self.intensity, nonnegative=True))
        object.__setattr__(self, "length_scale",
                           check_real("length_scale (L_w / b)", self.length_scale, positive=True))

    def psd(self, k) -> np.ndarray:
        """One-sided spectral density Phi(k) of w_g over the reduced frequency k >= 0."""
        s, L = self.intensity, self.length_scale
        x2 = (L * np.asarray(k, dtype=float)) ** 2
        return s * s * (L / math.pi) * (1.0 + 3.0 * x2) / (1.0 + x2) ** 2

    def autocorrelation(self, lag) -> np.ndarray:
        """R(s) = E w_g(tau) w_g(tau + s) = sigma^2 (1 - |s| / (2 L)) e^{-|s| / L}."""
        s, L = self.intensity, self.length_scale
        lag = np.abs(np.asarray(lag, dtype=float))
        return s * s * (1.0 - lag / (2.0 * L)) * np.exp(-lag / L)

    def shaping_filter(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of the shaping filter x' = A x + B eta, w_g = C x (Jordan form)."""
        L = self.length_scale
        p = 1.0 / L
        a = np.array([[-p, 0.0], [1.0, -p]])
        b = np.array([[1.0], [0.0]])
        c = self.intensity * L ** -1.5 * np.array([[math.sqrt(3.0) * L, 1.0 - math.sqrt(3.0)]])
        return a, b, c

    def stationary_covariance(self) -> np.ndarray:
        """P of the filter state in its stationary regime (A P + P A^T + B B^T = 0)."""
        p = 1.0 / self.length_scale
        return np.array([[1.0 / (2 * p), 1.0 / (4 * p * p)], [1.0 / (4 * p * p), 1.0 / (4 * p ** 3)]])

    def discrete(self, dt: float) -> tuple[float, np.ndarray]:
        """(e^{-p dt}, Q_d): the exact transition factor and the noise covariance over dt.

        Q_d from Van Loan's exponential up to dt / L = VAN_LOAN_MAX; beyond, where the
        e^{dt / L} inside it cancels against e^{-dt / L} (not even positive definite at
        dt / L = 30), as P - Phi P Phi^T, whose own cancellation is negligible there.
        """
        dt = check_real("dt", dt, positive=True)
        a, b, _ = self.shaping_filter()
        decay = math.exp(-dt / self.length_scale)
        if dt / self.length_scale > VAN_LOAN_MAX:
            phi = decay * np.array([[1.0, 0.0], [dt, 1.0]])
            p = self.stationary_covariance()
            q = p - phi @ p @ phi.T
        else:
            van_loan = scipy.linalg.expm(np.block([[-a, b @ b.T], [np.zeros((2, 2)), a.T]]) * dt)
            phi = van_loan[2:, 2:].T
            q = phi @ van_loan[:2, 2:]
        return decay, 0.5 * (q + q.T)

    def generator(self, dt: float, seed: int) -> "DrydenGenerator":
        """A seeded generator of this turbulence at the step ``dt``."""
        return DrydenGenerator(self, dt, seed)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


class DrydenGenerator:
    """The gust sequence w_g of :class:`Dryden` turbulence at output step ``dt`` (tau),
    seeded and stateful; see the module docstring.

    >>> gen = Dryden(0.01, 10.0).generator(0.05, seed=1)
    >>> w = gen.sample(1000)          # the next 1000 output steps
    """

    def __init__(self, dryden: Dryden, dt: float, seed: int, *, _state: dict | None = None):
        self.dryden = dryden
        self.dt = check_real("dt", dt, positive=True)
        self.seed = _check_seed(seed)
        self._decay, q = dryden.discrete(self.dt)
        self._noise = np.linalg.cholesky(q)
        self._c = dryden.shaping_filter()[2][0]
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        if _state is None:
            # start in the stationary regime: x0 ~ N(0, P), from the same stream
            chol_p = np.linalg.cholesky(dryden.stationary_covariance())
            self._x = chol_p @ self._rng.standard_normal(2)
            self.count = 0
        else:
            self._rng.bit_generator.state = _state["rng"]
            self._x = np.array(_state["x"], dtype=float)
            self.count = int(_state["count"])

    def sample(self, n: int) -> np.ndarray:
        """The gust w_g over the next ``n`` output steps (n,), advancing the state."""
        if isinstance(n, bool) or int(n) != n or n < 0:
            raise ValueError(f"n must be an integer >= 0, got {n!r}")
        n = int(n)
        z = self._rng.standard_normal((n, 2))
        # elementwise (not a matrix product, whose kernel and rounding depend on n)
        (l00, _), (l10, l11) = self._noise
        e = np.stack([l00 * z[:, 0], l10 * z[:, 0] + l11 * z[:, 1]], axis=1)
        # x1[k+1] = a x1[k] + e1[k], x2[k+1] = a x2[k] + a dt x1[k] + e2[k]; each an
        # lfilter whose internal state is exactly the filter state, so chunks join bitwise
        # imported here: scipy.signal costs ~1 s and 40 MB, which a node without turbulence saves
        from scipy.signal import lfilter
        a = self._decay
        x1, z1 = lfilter([0.0, 1.0], [1.0, -a], e[:, 0], zi=[self._x[0]])
        x2, z2 = lfilter([0.0, 1.0], [1.0, -a], a * self.dt * x1 + e[:, 1], zi=[self._x[1]])
        self._x = np.array([z1[0], z2[0]]) if n else self._x
        self.count += n
        return self._c[0] * x1 + self._c[1] * x2

    def state(self) -> dict:
        """A JSON-able snapshot from which :meth:`from_state` continues the same sequence."""
        return {"intensity": self.dryden.intensity, "length_scale": self.dryden.length_scale,
                "dt": self.dt, "seed": self.seed, "count": self.count,
                "x": [float(v) for v in self._x], "rng": self._rng.bit_generator.state}

    @classmethod
    def from_state(cls, state: dict) -> "DrydenGenerator":
        """The generator that continues from ``state`` (:meth:`state`)."""
        return cls(Dryden(state["intensity"], state["length_scale"]), state["dt"], state["seed"],
                   _state=state)
