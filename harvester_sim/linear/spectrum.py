"""The spectrum of A(U*) with each eigenvalue labelled by its mechanism (tab:modes).

Labels come from the right eigenvectors, not from the ordering of the eigenvalues:
real modes by the state group that dominates them (the circuit, the Wagner lags),
complex pairs by their flap participation (the flap pair) and, among the pitch-plunge
pairs, by stability (the critical flutter pair first). The Küssner modes are the only
ones with a w7/w8 component at all: nothing but the gust input drives those lags, so
every other eigenvector vanishes there, whereas a Küssner eigenvector also carries the
structural response its lag loads (large near the transducer pole, which lies next to
-eps3), so it is recognised by that component, not by dominance.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.system import ALPHA, DELTA, XI, V

MECHANISMS = {
    "critical": "critical flutter mode, pitch-plunge",
    "second": "second aeroelastic mode, pitch-plunge",
    "flap": "flap mode",
    "aeroelastic": "further aeroelastic pair",
    "transducer": "transducer pole (electrical state)",
    "kussner": "Küssner gust lag",
    "wagner": "Wagner lag",
    "structural": "real structural mode",
}


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of A with its right eigenvector and mechanism label."""

    eigenvalue: complex
    vector: np.ndarray
    type: str
    detail: str = ""

    @property
    def mechanism(self) -> str:
        """The mode's mechanism in words, with its detail."""
        return MECHANISMS[self.type] + (f", {self.detail}" if self.detail else "")


KUSSNER_SHARE = 1e-8
"""A w7/w8 component above this fraction of the largest marks a Küssner eigenvector
(the others have exact zeros there, so rounding stays ~1e-16)."""


def _real_label(lam: float, vec: np.ndarray, aero) -> tuple[str, str]:
    mag = np.abs(vec)
    n = vec.size
    if n > 13 and mag[12:14].max() > KUSSNER_SHARE * mag.max():
        return "kussner", "eps3" if mag[12] >= mag[13] else "eps4"
    groups = {"wagner": mag[6:12].max(), "structural": mag[0:6].max()}
    if n > V:
        groups["transducer"] = mag[V]
    kind = max(groups, key=groups.get)
    if kind == "wagner":
        rates = {"eps1": aero.eps1, "eps2": aero.eps2}
        branch = min(rates, key=lambda k: abs(lam + rates[k]))
        displaced = abs(lam + rates[branch]) > 1e-9 * max(1.0, rates[branch])
        return kind, f"{branch} branch" + (", displaced" if displaced else "")
    return kind, ""


def labelled_spectrum(a: np.ndarray, aero=None) -> list[Mode]:
    """Eigenvalues of ``a`` (14 or 15 states of the NFOM layout), labelled, sorted by
    descending real part (then descending imaginary part)."""
    from ..model.parameters import Aerodynamics

    aero = aero or Aerodynamics()
    lam, vecs = np.linalg.eig(a)
    modes: list[Mode] = []
    pairs = []
    for i, l in enumerate(lam):
        vec = vecs[:, i]
        if abs(l.imag) > 1e-12:
            if l.imag > 0:
                pairs.append((l, vec))
            continue
        kind, detail = _real_label(l.real, vec, aero)
        modes.append(Mode(complex(l.real, 0.0), vec, kind, detail))
    # flap pair: the largest flap share of the displacement part of the eigenvector
    def flap_share(vec):
        q = np.abs(vec[[XI, ALPHA, DELTA]])
        return q[2] / q.sum()
    order = sorted(pairs, key=lambda pv: -flap_share(pv[1]))
    labelled = []
    if order and flap_share(order[0][1]) > 0.5:
        labelled.append((order.pop(0), "flap"))
    names = iter(["critical", "second"])
    for pv in sorted(order, key=lambda pv: -pv[0].real):
        labelled.append((pv, next(names, "aeroelastic")))
    for (l, vec), kind in labelled:
        modes.append(Mode(complex(l), vec, kind))
        modes.append(Mode(complex(l).conjugate(), vec.conj(), kind))
    modes.sort(key=lambda m: (-m.eigenvalue.real, -m.eigenvalue.imag))
    return modes
