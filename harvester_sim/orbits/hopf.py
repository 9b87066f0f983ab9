"""The Hopf point of a PolynomialSystem family and its normal form.

At the Hopf point U*_H the critical pair of A(U*) crosses the imaginary axis at
+- i omega_H. With A q = i omega q, A^T p = -i omega p, conj(p).q = 1 and x = q z + c.c.,
the normal form on the centre manifold is (Kuznetsov, Elements of Applied Bifurcation
Theory, Sec. 3.5; the springs are odd, so the quadratic form B vanishes)

    z' = lambda(U*) z + c1 z |z|^2,    c1 = conj(p) . C(q, q, conj q) / 2,

with C the third derivative of g s(p x) (only the cubic spring terms, 6 c3 (p.x)^3,
enter). The first Lyapunov coefficient is l1 = Re c1 / omega_H: l1 < 0 is a
supercritical (stable, soft) Hopf bifurcation. Its limit cycle has
|z|^2 = -sigma(U*) / Re c1, sigma = Re lambda, which is the amplitude-squared slope that
the shooting branch must reproduce near U*_H, and the starting guess of the shooting.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..linear import flutter_boundary
from ..model.system import PolynomialSystem

Build = Callable[[float], PolynomialSystem]


@dataclass(frozen=True)
class HopfPoint:
    """The Hopf point of ``build`` and its normal-form coefficients."""

    u_star: float
    omega: float              # Hopf frequency per unit tau
    q: np.ndarray             # right critical eigenvector (complex, n)
    p: np.ndarray             # left eigenvector, conj(p) . q = 1
    c1: complex               # cubic normal-form coefficient
    dlambda: complex          # d lambda / d U* at U*_H

    @property
    def lyapunov(self) -> float:
        """First Lyapunov coefficient l1 = Re c1 / omega_H."""
        return float(self.c1.real / self.omega)

    @property
    def type(self) -> str:
        """supercritical (first Lyapunov coefficient < 0) or subcritical."""
        return "supercritical" if self.lyapunov < 0.0 else "subcritical"

    def amplitude_squared(self, u_star: float) -> float:
        """Normal-form |z|^2 of the cycle at ``u_star`` (negative: no cycle on this side)."""
        return float(-self.dlambda.real * (u_star - self.u_star) / self.c1.real)

    def guess(self, u_star: float) -> tuple[np.ndarray, float]:
        """Starting orbit (x0, period) at ``u_star`` from the normal form.

        x0 = q z + c.c. with |z| from the normal form; the period from the Hopf frequency
        corrected to first order (linear drift and the amplitude shift Im c1 |z|^2).
        """
        r2 = self.amplitude_squared(u_star)
        if r2 <= 0.0:
            raise ValueError(f"U* = {u_star:g} is on the side of the Hopf point "
                             f"{self.u_star:.6f} where the normal form has no cycle")
        x0 = 2.0 * np.sqrt(r2) * self.q.real
        omega = self.omega + self.dlambda.imag * (u_star - self.u_star) + self.c1.imag * r2
        return x0, 2.0 * np.pi / omega

    def as_dict(self) -> dict:
        """The Hopf point as JSON."""
        return {"u_star": self.u_star, "omega": self.omega, "lyapunov": self.lyapunov,
                "type": self.type, "c1": [self.c1.real, self.c1.imag],
                "dlambda_du": [self.dlambda.real, self.dlambda.imag]}


def cubic_form(system: PolynomialSystem, x, y, z) -> np.ndarray:
    """C(x, y, z): third derivative of the springs' cubic terms (complex vectors allowed)."""
    if 3 not in system.powers:
        return np.zeros(system.n, dtype=complex)
    c3 = system.coeffs[:, system.powers.index(3)]
    p = system.p
    return system.g @ (6.0 * c3 * (p @ x) * (p @ y) * (p @ z))


def _critical(a: np.ndarray, near: complex | None = None):
    lam, vecs = np.linalg.eig(a)
    if near is None:
        upper = np.nonzero(lam.imag > 0)[0]
        i = upper[np.argmax(lam[upper].real)]
    else:
        i = int(np.argmin(np.abs(lam - near)))
    return lam[i], vecs[:, i]


def hopf_point(build: Build, u_min: float = 4.0, u_max: float = 10.0,
               step: float = 0.01) -> HopfPoint:
    """Hopf point of the family ``build(U*)``: the linear flutter boundary (lowest crossing
    of max Re eig A in [u_min, u_max], doc/model.md section 5) with its normal form."""
    point = flutter_boundary(lambda u: build(u).a, u_min, u_max, step)
    if point is None:
        raise ValueError(f"no Hopf point: A(U*) has no crossing in {u_min:g} <= U* <= {u_max:g}")
    u_h = point.u_star
    system = build(u_h)
    lam, q = _critical(system.a)
    q = q / q[np.argmax(np.abs(q))]
    mu, p = _critical(system.a.T, near=np.conj(lam))
    p = p / np.conj(np.conj(p) @ q)
    c1 = 0.5 * complex(np.conj(p) @ cubic_form(system, q, q, np.conj(q)))
    du = 1e-4
    lam_p, _ = _critical(build(u_h + du).a, near=lam)
    lam_m, _ = _critical(build(u_h - du).a, near=lam)
    return HopfPoint(u_star=u_h, omega=float(abs(lam.imag)), q=q, p=p, c1=c1,
                     dlambda=complex((lam_p - lam_m) / (2.0 * du)))
