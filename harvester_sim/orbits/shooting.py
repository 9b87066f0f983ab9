"""Periodic orbits by shooting: Newton on (x0, T) with a phase condition.

The residual is R(x0, T) = phi_T(x0) - x0 for a general orbit, or, for an orbit of the
odd-symmetric model (F(-x) = -F(x)) with x(t + T/2) = -x(t), the half-period residual
R = -phi_{T/2}(x0) - x0, which halves the work and keeps the symmetric branch when it
is unstable. The phase condition fixes x0 on the hyperplane through a reference point
orthogonal to the flow there. Newton uses the monodromy matrix from the variational
equations (:mod:`.flow`, analytic spring Jacobian), with damped steps (backtracking on
the residual norm). A converged orbit is checked against multiples of its period (an
orbit that closes at T/k is re-solved with period T/k).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..model.parameters import check_real
from ..model.system import ALPHA, DELTA, XI, PolynomialSystem, V
from .flow import STEP, flow, steps_for

MODES = ("half", "full")


@dataclass(frozen=True, eq=False)
class Orbit:
    """A converged periodic orbit x(t), x(0) = x0, of ``system`` with period ``period``.

    ``symmetric``: x(t + T/2) = -x(t); then ``half_map`` is the Jacobian of the
    half-period map x -> -phi_{T/2}(x), whose square is the monodromy.
    """

    system: PolynomialSystem
    x0: np.ndarray
    period: float
    symmetric: bool
    monodromy: np.ndarray
    half_map: np.ndarray | None = None
    iterations: int = 0
    residual: float = 0.0
    step: float = STEP
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def u_star(self) -> float | None:
        """U* of the orbit's system, or None when it has no case."""
        return None if self.system.case is None else self.system.case.u_star

    @property
    def multipliers(self) -> np.ndarray:
        """Floquet multipliers (eigenvalues of the monodromy), by decreasing modulus."""
        if "mult" not in self._cache:
            mu = (np.linalg.eigvals(self.half_map) ** 2 if self.symmetric
                  else np.linalg.eigvals(self.monodromy))
            self._cache["mult"] = mu[np.argsort(-np.abs(mu), kind="stable")]
        return self._cache["mult"]

    @property
    def half_multipliers(self) -> np.ndarray | None:
        """Multipliers of the half-period map of a symmetric orbit (their squares are the
        Floquet multipliers); None for an asymmetric orbit."""
        if not self.symmetric:
            return None
        mu = np.linalg.eigvals(self.half_map)
        return mu[np.argsort(-np.abs(mu), kind="stable")]

    @property
    def nontrivial(self) -> np.ndarray:
        """The multipliers without the trivial one (the one nearest 1, along the flow)."""
        mu = self.multipliers
        return np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))

    @property
    def leading(self) -> complex:
        """The nontrivial multiplier of largest modulus."""
        return complex(self.nontrivial[0])

    @property
    def stable(self) -> bool:
        """True when the leading multiplier lies inside the unit circle."""
        return bool(abs(self.leading) < 1.0)

    @property
    def decay_time(self) -> float:
        """e-folding time -T / ln|mu| of the slowest transient onto (or off) the orbit;
        infinite when the leading multiplier is on the unit circle."""
        m = abs(self.leading)
        return float("inf") if m == 1.0 else float(-self.period / np.log(m))

    def trajectory(self, steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(t, x) over one period at ``steps`` + 1 equally spaced times (system coordinates)."""
        steps = steps or steps_for(self.period, self.step)
        _, _, x = flow(self.system, self.x0, self.period, steps=steps, record=True)
        return np.linspace(0.0, self.period, steps + 1), x

    def measure(self) -> dict:
        """The paper's LCO quantities over one period of the reconstructed full state:
        amplitudes max|.| (alpha, delta in degrees), alpha_min_deg, period, omega and the
        mean power chi v^2 / r (Eq. (power)) with its common-reference value."""
        if "measure" in self._cache:
            return self._cache["measure"]
        from ..model import power_reference_factor
        _, z = self.trajectory()
        x = self.system.reconstruct(z[:-1])
        case = self.system.case
        out = {"alpha_deg": np.degrees(_peak(np.abs(x[:, ALPHA]))),
               "alpha_min_deg": np.degrees(-_peak(-x[:, ALPHA])),
               "xi": _peak(np.abs(x[:, XI])),
               "delta_deg": np.degrees(_peak(np.abs(x[:, DELTA]))),
               "period": self.period, "omega": 2.0 * np.pi / self.period}
        if x.shape[1] > V and case is not None and case.mounting != "none":
            out["v"] = _peak(np.abs(x[:, V]))
            out["mean_power"] = case.chi * float(np.mean(x[:, V] ** 2)) / case.r
            out["mean_power_ref"] = out["mean_power"] * power_reference_factor(case.mounting)
        else:
            out.update(v=None, mean_power=None, mean_power_ref=None)
        out = {k: (float(v) if v is not None else None) for k, v in out.items()}
        self._cache["measure"] = out
        return out


def _peak(y: np.ndarray) -> float:
    """Maximum of a periodic sampled signal, refined by a parabola through the top three
    samples (the sampling error then falls well below the RK4 error)."""
    i = int(np.argmax(y))
    a, b, c = y[i - 1], y[i], y[(i + 1) % y.size]
    den = a - 2.0 * b + c
    return float(b - (c - a) ** 2 / (8.0 * den)) if den < 0.0 else float(b)


class ShootingError(ValueError):
    """Newton did not converge to a periodic orbit."""


# --- residuals -------------------------------------------------------------------------

def residual(system: PolynomialSystem, x0, period: float, mode: str, *, jac: bool,
             step: float = STEP):
    """Shooting residual R(x0, T) and, with ``jac``, (dR/dx0, dR/dT).

    ``mode`` "full": R = phi_T(x0) - x0; "half": R = -phi_{T/2}(x0) - x0. Also returns
    the half-period Jacobian Phi(T/2) (for the symmetric half map) when ``jac``.
    """
    n = system.n
    half = 0.5 * period
    k = steps_for(half, step)
    xh, p1, _ = flow(system, x0, half, steps=k, variational=jac)
    if mode == "half":
        r = -xh - x0
        if not jac:
            return r, None
        return r, (-p1 - np.eye(n), -0.5 * system.rhs(xh), p1)
    xt, p2, _ = flow(system, xh, half, steps=k, variational=jac)
    r = xt - x0
    if not jac:
        return r, None
    return r, (p2 @ p1 - np.eye(n), system.rhs(xt), p1)


def newton(fun: Callable, y0: np.ndarray, *, tol: float, max_iter: int = 40,
           max_rel_step: float = 0.5, scale: float = 1.0):
    """Damped Newton on a square system: ``fun(y, jac)`` -> (r, J or None).

    Steps are capped at ``max_rel_step`` times the scaled size of y (``scale``) and
    backtracked (halved up to 12 times) until the residual norm falls. Returns
    (y, r, J, iterations); raises :class:`ShootingError` when it cannot converge.
    """
    y = np.array(y0, dtype=float)
    r, J = fun(y, True)
    norm = np.linalg.norm(r)
    for it in range(max_iter):
        if not np.all(np.isfinite(r)):
            raise ShootingError("shooting diverged (non-finite residual)")
        if norm <= tol:
            return y, r, J, it
        try:
            dy = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            dy = -np.linalg.lstsq(J, r, rcond=None)[0]
        size = max(np.linalg.norm(y[:-1]), scale)
        cap = max_rel_step * size / max(np.linalg.norm(dy[:-1]), 1e-300)
        lam = min(1.0, cap)
        for _ in range(12):
            y_new = y + lam * dy
            r_new, _ = fun(y_new, False)
            n_new = np.linalg.norm(r_new)
            if np.isfinite(n_new) and n_new < norm:
                break
            lam *= 0.5
        else:
            raise ShootingError(f"shooting stalled at residual {norm:.3e}")
        y = y_new
        r, J = fun(y, True)
        norm = np.linalg.norm(r)
    if norm <= tol:
        return y, r, J, max_iter
    raise ShootingError(f"shooting did not converge in {max_iter} iterations "
                        f"(residual {norm:.3e})")


def phase_normal(system: PolynomialSystem, x_ref: np.ndarray) -> np.ndarray:
    """Unit normal of the phase hyperplane through ``x_ref``: the flow direction F(x_ref)."""
    c = system.rhs(x_ref)
    return c / np.linalg.norm(c)


def solve(system: PolynomialSystem, x0, period: float, *, mode: str = "auto",
          tol: float = 1e-10, step: float = STEP, max_iter: int = 40,
          check_multiples: bool = True) -> Orbit:
    """Converge a periodic orbit of ``system`` from the guess (``x0``, ``period``).

    ``mode``: "half" (symmetric orbit, half-period residual), "full", or "auto" (full
    shooting, then the orbit is classified symmetric when x(T/2) = -x0 to 1e-7 and
    re-solved on its half map). ``tol`` bounds the residual norm relative to |x0|.
    Raises :class:`ShootingError` (a ValueError) when Newton fails or the orbit collapses
    onto the equilibrium.
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (system.n,):
        raise ValueError(f"x0 must have shape ({system.n},), got {x0.shape}")
    period = check_real("period", period, positive=True)
    if mode not in MODES + ("auto",):
        raise ValueError(f"mode must be half, full or auto, got {mode!r}")
    amp = np.linalg.norm(x0)
    if amp == 0.0:
        raise ValueError("the initial guess is the equilibrium; give a nonzero x0")
    c = phase_normal(system, x0)
    ref = x0.copy()
    run_mode = "full" if mode == "auto" else mode
    last = {}       # Phi(T/2) of the last Jacobian evaluation (the half map)

    def fun(y, jac):
        r, parts = residual(system, y[:-1], y[-1], run_mode, jac=jac, step=step)
        r = np.append(r, c @ (y[:-1] - ref))
        if not jac:
            return r, None
        jx, jt, last["p1"] = parts
        J = np.zeros((system.n + 1, system.n + 1))
        J[:-1, :-1], J[:-1, -1], J[-1, :-1] = jx, jt, c
        return r, J

    y, r, J, its = newton(fun, np.append(x0, period), tol=tol * amp, max_iter=max_iter,
                          scale=amp)
    x, T = y[:-1], float(y[-1])
    if np.linalg.norm(x) < 1e-6 * amp or T <= 0.0:
        raise ShootingError("shooting collapsed onto the equilibrium (no limit cycle here)")
    if check_multiples:
        k = _closes_early(system, x, T, step)
        if k > 1:
            return solve(system, x, T / k, mode=mode, tol=tol, step=step, max_iter=max_iter)
    monodromy = J[:-1, :-1] + np.eye(system.n)
    if run_mode == "half":
        p1 = last["p1"]
        orbit = Orbit(system, x, T, True, monodromy=p1 @ p1, half_map=-p1,
                      iterations=its, residual=float(np.linalg.norm(r)), step=step)
    else:
        orbit = Orbit(system, x, T, False, monodromy=monodromy, iterations=its,
                      residual=float(np.linalg.norm(r)), step=step)
        if mode == "auto" and is_symmetric(orbit):
            return solve(system, x, T, mode="half", tol=tol, step=step, max_iter=max_iter,
                         check_multiples=False)
    return orbit


def is_symmetric(orbit: Orbit, rtol: float = 1e-7) -> bool:
    """x(T/2) = -x(0): the orbit is invariant under the symmetry x -> -x of the model."""
    if orbit.symmetric:
        return True
    xh, _, _ = flow(orbit.system, orbit.x0, 0.5 * orbit.period,
                    steps=steps_for(0.5 * orbit.period, orbit.step))
    return bool(np.linalg.norm(xh + orbit.x0) <= rtol * np.linalg.norm(orbit.x0) + 1e-14)


_LCM = 840     # divisible by every k = 2..8, so T/k falls on a step


def _closes_early(system, x0, period, step, max_k: int = 8) -> int:
    """Largest k <= max_k such that the orbit closes at T/k (its true period is T/k)."""
    steps = max(_LCM, steps_for(period, step) // _LCM * _LCM)
    _, _, xs = flow(system, x0, period, steps=steps, record=True)
    size = np.linalg.norm(x0)
    for k in range(max_k, 1, -1):
        if steps % k == 0 and np.linalg.norm(xs[steps // k] - x0) < 1e-6 * size:
            return k
    return 1
