"""Pseudo-arclength continuation of limit-cycle branches, with bifurcation detection.

The unknowns are y = (x0, T, P) with P the continuation parameter (U*, or r or chi at
fixed U*: any callable ``build(P) -> PolynomialSystem``, so the NFOM and every NROM go
through the same code). Each step predicts along the unit tangent t (in the scaled
variables Y = y / scale) and corrects with Newton on

    R(x0, T
    P) = 0,   c . (x0 - x0_prev) = 0,   t . (Y - Y_prev) = ds,

R the shooting residual (:mod:`.shooting`
the half-period one on symmetric branches),
c the flow direction at the previous point (phase condition), dR/dP by central
differences of ``build``. The Floquet test functions of :mod:`.floquet` are evaluated at
every point
a sign change (or a turning point of P, a fold) is located by bisection
on the arclength. New branches are entered at symmetry-breaking and period-doubling
points by a step along the critical eigenvector.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..model.system import PolynomialSystem
from . import floquet
from .flow import STEP
from .hopf import HopfPoint, hopf_point
from .shooting import Orbit, ShootingError, is_symmetric, newton, phase_normal, residual, solve

Build = Callable[[float], PolynomialSystem]


@dataclass
class Bifurcation:
    """A bifurcation found on a branch: its type, parameter, orbit and tangent."""

    type: str                 # fold | symmetry-breaking | period-doubling | torus
    parameter: float
    orbit: Orbit
    tangent: np.ndarray       # scaled branch tangent at the point
    branch: int = 0           # index of the branch it lies on

    def as_dict(self, name: str = "u_star") -> dict:
        """The point as JSON, the parameter under ``name``."""
        return {"type": self.type, name: self.parameter, "period": self.orbit.period,
                "branch": self.branch, "multiplier": _json(self._crossing())}

    def _crossing(self) -> complex:
        mu = (self.orbit.half_multipliers if self.type in ("fold", "symmetry-breaking")
              and self.orbit.symmetric else self.orbit.nontrivial)
        target = {"fold": 1.0, "symmetry-breaking": -1.0, "period-doubling": -1.0}.get(self.type)
        if target is None:      # torus: the complex pair nearest the unit circle
            cplx = mu[np.abs(mu.imag) > 1e-9]
            return complex(cplx[np.argmin(np.abs(np.abs(cplx) - 1.0))]) if cplx.size else 0j
        if self.type == "fold" and self.orbit.symmetric:
            mu = np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))  # drop the trivial one
        return complex(mu[np.argmin(np.abs(mu - target))])


@dataclass
class Branch:
    """Points (orbits) along one branch, in continuation order, and its bifurcations."""

    name: str                              # the continuation parameter, e.g. "u_star"
    points: list[tuple[float, Orbit]] = field(default_factory=list)
    bifurcations: list[Bifurcation] = field(default_factory=list)
    index: int = 0
    parent: int | None = None
    stop_reason: str = ""


def _json(z: complex) -> list[float]:
    return [float(z.real), float(z.imag)]


def point_dict(name: str, parameter: float, orbit: Orbit, branch: int = 0) -> dict:
    """One branch point in the ``branch-lco`` JSON form."""
    m = orbit.measure()
    return {name: parameter, **{k: m[k] for k in ("alpha_deg", "alpha_min_deg", "xi",
                                                  "delta_deg", "v", "period", "omega",
                                                  "mean_power", "mean_power_ref")},
            "stable": orbit.stable, "symmetric": orbit.symmetric,
            "leading_multiplier": _json(orbit.leading), "decay_time": orbit.decay_time,
            "multipliers": floquet.multipliers_json(orbit), "branch": branch}


class Continuation:
    """Pseudo-arclength continuation of limit cycles of the family ``build(P)``.

    ``scale`` = (x_scale, T_scale, P_scale) sets the arclength metric
    ``ds`` the initial
    step, bounded by ``ds_min``/``ds_max``, and ``max_dp`` caps |Delta P| per step so the
    points resolve the branch. ``locate_tol`` is the bracket on P at which bisection
    stops.
    """

    def __init__(self, build: Build, *, name: str = "u_star", scale=(0.1, 10.0, 1.0),
                 ds: float = 0.02, ds_min: float = 1e-5, ds_max: float = 0.2,
                 max_dp: float = 0.05, locate_tol: float = 1e-5, step: float = STEP,
                 tol: float = 1e-10, fd: float = 1e-6, progress=None):
        if not (0 < ds_min <= ds <= ds_max) or max_dp <= 0:
            raise ValueError("need 0 < ds_min <= ds <= ds_max and max_dp > 0")
        self.build, self.name = build, name
        self.scale = np.asarray(scale, dtype=float)
        self.ds, self.ds_min, self.ds_max, self.max_dp = ds, ds_min, ds_max, max_dp
        self.locate_tol, self.step, self.tol, self.fd = locate_tol, step, tol, fd
        self.progress = progress
        self.branches: list[Branch] = []

    # -- scaled variables ---------------------------------------------------------------
    def _w(self, n):
        return np.concatenate([np.full(n, 1.0 / self.scale[0]),
                               [1.0 / self.scale[1], 1.0 / self.scale[2]]])

    def _pack(self, orbit: Orbit, p: float) -> np.ndarray:
        return np.concatenate([orbit.x0, [orbit.period, p]])

    # -- the corrector ------------------------------------------------------------------
    def _system(self, y, mode, c, x_ref, row, rhs, jac):
        """Residual and Jacobian of the bordered system at y = (x0, T, P)."""
        n = y.size - 2
        x0, T, p = y[:n], y[n], y[n + 1]
        system = self.build(p)
        r, parts = residual(system, x0, T, mode, jac=jac, step=self.step)
        g = np.concatenate([r, [c @ (x0 - x_ref), row @ y - rhs]])
        if not jac:
            return g, None
        h = self.fd * max(1.0, abs(p))
        rp = (residual(self.build(p + h), x0, T, mode, jac=False, step=self.step)[0]
              - residual(self.build(p - h), x0, T, mode, jac=False, step=self.step)[0]) / (2 * h)
        J = np.zeros((n + 2, n + 2))
        J[:n, :n], J[:n, n], J[:n, n + 1] = parts[0], parts[1], rp
        J[n, :n] = c
        J[n + 1] = row
        self._last = (system, parts, mode)
        return g, J

    def _orbit(self, y) -> Orbit:
        """The Orbit at a converged y, from the last Jacobian evaluation (made there)."""
        system, (jx, _, p1), mode = self._last
        n = y.size - 2
        x0, T = y[:n].copy(), float(y[n])
        if mode == "half":
            return Orbit(system, x0, T, True, monodromy=p1 @ p1, half_map=-p1, step=self.step)
        return Orbit(system, x0, T, False, monodromy=jx + np.eye(n), step=self.step)

    def correct(self, y_pred, mode, c, x_ref, row, rhs, max_iter=10):
        """Newton from ``y_pred`` on R = 0, the phase condition c.(x0 - x_ref) = 0 and the
        constraint row.y = rhs (arclength, or a fixed parameter). Returns (y, J, iterations)."""
        fun = lambda y, jac: self._system(y, mode, c, x_ref, row, rhs, jac)
        size = np.linalg.norm(y_pred[:-2])
        y, _, J, its = newton(fun, y_pred, tol=self.tol * max(1e-3, size), max_iter=max_iter,
                              scale=size)
        return y, J, its

    def tangent(self, J, w, t_prev):
        """Unit tangent in scaled variables, oriented along ``t_prev``."""
        B = J.copy()
        B[-1] = t_prev * w           # bordering row on unscaled y: t_prev . (w * dy) = 1
        e = np.zeros(J.shape[0])
        e[-1] = 1.0
        dy = np.linalg.solve(B, e)
        t = w * dy
        t /= np.linalg.norm(t)
        return t if t @ t_prev >= 0 else -t

    # -- one branch ---------------------------------------------------------------------
    def run(self, orbit: Orbit, p0: float, p_end: float, *, max_points: int = 400,
            tangent: np.ndarray | None = None, parent: int | None = None) -> Branch:
        """Continue from ``orbit`` (converged at P = ``p0``) towards ``p_end``."""
        mode = "half" if orbit.symmetric else "full"
        branch = Branch(self.name, index=len(self.branches), parent=parent)
        self.branches.append(branch)
        n = orbit.system.n
        w = self._w(n)
        y = self._pack(orbit, p0)
        direction = np.sign(p_end - p0) or 1.0
        if tangent is None:
            tangent = np.zeros(n + 2)
            tangent[-1] = direction
        # re-correct at fixed P to get the bordered Jacobian, then the tangent
        row = np.zeros(n + 2)
        row[-1] = 1.0
        c = phase_normal(orbit.system, orbit.x0)
        y, J, _ = self.correct(y, mode, c, y[:n].copy(), row, p0)
        t = self.tangent(J, w, tangent)
        orbit = self._orbit(y)
        branch.points.append((float(y[-1]), orbit))
        tests = self._tests(orbit, t)
        ds = self.ds
        total = abs(p_end - p0)
        while len(branch.points) < max_points:
            p_prev = y[-1]
            # step length: metric ds, but never more than max_dp in P nor past p_end
            dp_per_ds = abs(t[-1]) * self.scale[2]
            ds_eff = min(ds, self.max_dp / dp_per_ds) if dp_per_ds > 0 else ds
            remaining = (p_end - p_prev) * direction
            last = dp_per_ds > 0 and t[-1] * direction > 0 and ds_eff * dp_per_ds >= remaining
            c = phase_normal(orbit.system, y[:n])
            try:
                if last:        # land exactly on p_end
                    row = np.zeros(n + 2)
                    row[-1] = 1.0
                    y_pred = y + (remaining / dp_per_ds) * t / w
                    y_new, J, its = self.correct(y_pred, mode, c, y[:n], row, p_end)
                else:
                    y_pred = y + ds_eff * t / w
                    y_new, J, its = self.correct(y_pred, mode, c, y[:n], t * w,
                                                 t @ (w * y) + ds_eff)
            except ShootingError:
                ds = ds_eff / 2
                if ds < self.ds_min:
                    branch.stop_reason = f"step size below {self.ds_min:g} at {self.name} = {p_prev:.6f}"
                    break
                continue
            if not last and (y_new[-1] - p_end) * direction > 0:
                # stepped past p_end (the branch turned within the step): land on it
                row = np.zeros(n + 2)
                row[-1] = 1.0
                try:
                    y_new, J, its = self.correct(y_new, mode, c, y[:n], row, p_end)
                    last = True
                except ShootingError:
                    pass
            new_orbit = self._orbit(y_new)
            if np.linalg.norm(new_orbit.x0) < 1e-6 * self.scale[0]:
                branch.stop_reason = "branch returned to the equilibrium (a second Hopf point)"
                break
            t_new = self.tangent(J, w, t)
            new_tests = self._tests(new_orbit, t_new)
            for kind in new_tests:
                if tests[kind] * new_tests[kind] < 0:
                    bif = self._locate(kind, y, t, ds_eff if not last else None, y_new,
                                       mode, tests[kind], branch.index)
                    if bif is not None:
                        branch.bifurcations.append(bif)
            y, t, orbit, tests = y_new, t_new, new_orbit, new_tests
            branch.points.append((float(y[-1]), orbit))
            if self.progress:
                self.progress(min(total, abs(y[-1] - p0)), total)
            if last or (y[-1] - p_end) * direction >= 0:
                branch.stop_reason = f"reached {self.name} = {p_end:g}"
                break
            if (y[-1] - p0) * direction < -total:
                branch.stop_reason = "branch turned back past its start"
                break
            ds = min(self.ds_max, ds_eff * (1.5 if its <= 3 else 0.7 if its >= 6 else 1.0))
        else:
            branch.stop_reason = f"{max_points} points"
        return branch

    def _tests(self, orbit: Orbit, t) -> dict:
        return {"fold": float(np.sign(t[-1])),
                "symmetry-breaking": floquet.symmetry_breaking_test(orbit),
                "period-doubling": floquet.period_doubling_test(orbit),
                "torus": float((-1) ** floquet.torus_count(orbit))}

    def _locate(self, kind, y0, t0, ds_hi, y1, mode, test0, index) -> Bifurcation | None:
        """Bisection on the arclength from (y0, t0) until the bracket on P is below
        ``locate_tol``; returns the bifurcation at the bracket's midpoint solution."""
        n = y0.size - 2
        w = self._w(n)
        if ds_hi is None:
            ds_hi = float(t0 @ (w * (y1 - y0)))
        lo, hi = 0.0, ds_hi
        p_lo, p_hi = y0[-1], y1[-1]
        c = phase_normal(self.build(y0[-1]), y0[:n])
        best = None
        for _ in range(60):
            if abs(p_hi - p_lo) < self.locate_tol and best is not None:
                break
            mid = 0.5 * (lo + hi)
            try:
                y, J, _ = self.correct(y0 + mid * t0 / w, mode, c, y0[:n], t0 * w,
                                       t0 @ (w * y0) + mid)
            except ShootingError:
                return None
            orbit = self._orbit(y)
            t = self.tangent(J, w, t0)
            best = (y, orbit, t)
            if self._tests(orbit, t)[kind] * test0 > 0:
                lo, p_lo = mid, y[-1]
            else:
                hi, p_hi = mid, y[-1]
        y, orbit, t = best
        return Bifurcation(kind, float(y[-1]), orbit, t, branch=index)

    # -- branch switching ---------------------------------------------------------------
    def switch(self, bif: Bifurcation, p_end: float, *, amplitude: float = 0.01,
               max_points: int = 400) -> Branch:
        """Enter the branch born at a symmetry-breaking or period-doubling point and
        continue it towards ``p_end``: the first point is corrected on the hyperplane
        orthogonal to the critical eigenvector, a step ``amplitude`` (scaled) along it."""
        if bif.type not in ("symmetry-breaking", "period-doubling"):
            raise ValueError(f"no branch switching at a {bif.type} point")
        orbit = bif.orbit
        n = orbit.system.n
        w = self._w(n)
        vec = floquet.critical_vector(orbit, bif.type)
        period = orbit.period * (2.0 if bif.type == "period-doubling" else 1.0)
        y0 = np.concatenate([orbit.x0, [period, bif.parameter]])
        t = np.concatenate([vec / w[:n], [0.0, 0.0]]) * w
        t /= np.linalg.norm(t)
        c = phase_normal(orbit.system, orbit.x0)
        y, J, _ = self.correct(y0 + amplitude * t / w, "full", c, orbit.x0, t * w,
                               t @ (w * y0) + amplitude)
        first = self._orbit(y)
        if is_symmetric(first, rtol=1e-5):
            raise ShootingError(f"branch switching at {self.name} = {bif.parameter:.6f} "
                                "fell back onto the symmetric branch")
        t_new = self.tangent(J, w, t)
        return self.run(first, float(y[-1]), p_end, max_points=max_points, tangent=t_new,
                        parent=bif.branch)


def branch_from_hopf(build: Build, p_end: float, *, hopf: HopfPoint | None = None,
                     u_min: float = 4.0, u_max: float = 10.0, offset: float = 0.005,
                     switch: bool = True, max_depth: int = 3, max_points: int = 400,
                     **options) -> tuple[HopfPoint, list[Branch], Continuation]:
    """The LCO branch born at the Hopf point of ``build(U*)``, continued to ``p_end``.

    The first orbit is shot at U*_H + ``offset`` from the normal-form guess (Hopf
    eigenvector, normal-form amplitude and frequency). With ``switch`` the branches born
    at symmetry-breaking and period-doubling points are followed too (up to
    ``max_depth`` generations). Returns (hopf point, branches, the Continuation).
    """
    hopf = hopf or hopf_point(build, u_min, u_max)
    if hopf.type != "supercritical":
        offset = -abs(offset)
    u0 = hopf.u_star + offset
    x0, period = hopf.guess(u0)
    first = solve(build(u0), x0, period, mode="auto")
    amp_unit = np.linalg.norm(first.x0) / np.sqrt(abs(offset))   # |x| one unit of U* away
    options.setdefault("scale", (amp_unit, 10.0 * period / 75.0, 1.0))
    cont = Continuation(build, **options)
    # leave the Hopf point: orient the first tangent towards growing amplitude
    away = np.concatenate([first.x0 / cont.scale[0], [0.0, 0.0]])
    queue = [(cont.run(first, u0, p_end, max_points=max_points, tangent=away / np.linalg.norm(away)),
              0)]
    while queue:
        branch, depth = queue.pop(0)
        if not switch or depth >= max_depth:
            continue
        for bif in branch.bifurcations:
            if bif.type in ("symmetry-breaking", "period-doubling"):
                try:
                    queue.append((cont.switch(bif, p_end, max_points=max_points), depth + 1))
                except ShootingError:
                    continue
    return hopf, cont.branches, cont


def orbit_on(branch: Branch, build: Build, parameter: float, **options) -> Orbit:
    """The orbit of ``branch`` at exactly ``parameter``: shot at fixed parameter from the
    nearest branch point (half-period residual on a symmetric branch)."""
    if not branch.points:
        raise ValueError("the branch has no points")
    p, near = min(branch.points, key=lambda po: abs(po[0] - parameter))
    return solve(build(parameter), near.x0, near.period,
                 mode="half" if near.symmetric else "full", **options)
