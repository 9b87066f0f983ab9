"""The biorthonormal modal basis of the NROM (paper Section 3, doc/model.md section 4).

Right and left eigenvectors of A(U*_ref) with Psi^H Phi = I give the real pair

    V = [2 Re Phi, -2 Im Phi],   W = [Re Psi, -Im Psi],   W^T V = I

for a complex pair (one conjugate retained) and V = phi, W = psi (psi^T phi = 1) for
a real mode. Modes are chosen by mechanism, not by index: the labels come from
:func:`harvester_sim.linear.labelled_spectrum`.

Normalisation (it matters only for tab:coupling, never for a trajectory): each right
eigenvector is LAPACK's (unit 2-norm, largest component real), the left one is then
fixed by Psi^H Phi = I.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..linear import labelled_spectrum

MODE_SETS = ("critical", "second", "flap", "electrical", "full")
"""Names accepted in a basis specification such as ``"critical,second"``."""


def parse_basis(spec) -> tuple[str, ...]:
    """Canonical tuple of mode-set names from ``"critical,second"`` or a sequence.

    The order is canonical (critical, second, flap, electrical) whatever order is given,
    so equal sets share one cache entry; ``full`` absorbs everything else.
    """
    names = spec.split(",") if isinstance(spec, str) else list(spec)
    names = [str(n).strip() for n in names]
    if not names or any(n not in MODE_SETS for n in names):
        raise ValueError(f"basis must be a comma list of {', '.join(MODE_SETS)}, got {spec!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"basis lists a mode set twice: {spec!r}")
    if "full" in names:
        return ("full",)
    return tuple(n for n in MODE_SETS if n in names)


@dataclass(frozen=True, eq=False)
class RetainedMode:
    """One retained eigenvalue (a pair counts once, Im > 0) and its reduced coordinates."""

    eigenvalue: complex
    type: str
    columns: slice          # its columns of V (two for a pair, one for a real mode)

    @property
    def is_pair(self) -> bool:
        """True for a complex-conjugate pair (two real columns)."""
        return self.columns.stop - self.columns.start == 2


@dataclass(frozen=True, eq=False)
class Basis:
    """V (N, q), W (N, q) with W^T V = I, and the retained modes in column order."""

    names: tuple[str, ...]
    u_ref: float
    V: np.ndarray
    W: np.ndarray
    modes: tuple[RetainedMode, ...]

    @property
    def q(self) -> int:
        """Order q of the reduced model."""
        return self.V.shape[1]

    @property
    def spec(self) -> str:
        """The basis as its comma list of mode sets."""
        return ",".join(self.names)


def _select(a: np.ndarray, names: tuple[str, ...], electrical_pole: float | None, aero):
    """(eigenvalue, type) of each retained mode, Im >= 0 for pairs, in basis order."""
    modes = labelled_spectrum(a, aero)
    if names == ("full",):
        return [(m.eigenvalue, m.type) for m in modes if m.eigenvalue.imag >= 0.0]
    chosen = []
    for name in names:
        if name == "electrical":
            if electrical_pole is None:
                raise ValueError("the electrical modes need a harvester (mounting is 'none')")
            real = sorted((m for m in modes if m.eigenvalue.imag == 0.0),
                          key=lambda m: abs(m.eigenvalue.real - electrical_pole))
            chosen += [(m.eigenvalue, m.type) for m in sorted(real[:2], key=lambda m: -m.eigenvalue.real)]
            continue
        pair = [m for m in modes if m.type == name and m.eigenvalue.imag > 0.0]
        if len(pair) != 1:
            raise ValueError(f"no unique {name} pair in the spectrum at U*_ref")
        chosen.append((pair[0].eigenvalue, name))
    return chosen


def modal_basis(a: np.ndarray, names, *, u_ref: float, electrical_pole: float | None = None,
                aero=None) -> Basis:
    """The real biorthonormal basis of A = A(U*_ref) for the mode sets ``names``.

    ``electrical_pole`` is -1/(U*_ref r): the electrical modes are the two real
    eigenvalues nearest to it (the transducer and the Küssner eps3 poles).
    """
    names = parse_basis(names)
    lam, left, right = scipy.linalg.eig(a, left=True, right=True)
    chosen = _select(a, names, electrical_pole, aero)
    # match each chosen eigenvalue to LAPACK's; repeated eigenvalues (full spectrum) take
    # distinct columns in turn
    free = list(range(lam.size))
    idx = []
    for value, _ in chosen:
        j = min(free, key=lambda i: abs(lam[i] - value))
        free.remove(j)
        idx.append(j)
    phi, psi = right[:, idx], left[:, idx]
    # Psi^H Phi = I; the Gram matrix is block diagonal over distinct eigenvalues, so this
    # also separates the eigenvectors inside a repeated (semisimple) eigenvalue
    gram = psi.conj().T @ phi
    psi = psi @ np.linalg.inv(gram).conj().T
    v_cols, w_cols, retained = [], [], []
    for k, (j, (_, kind)) in enumerate(zip(idx, chosen)):
        start = len(v_cols)
        if lam[j].imag > 0.0:
            v_cols += [2.0 * phi[:, k].real, -2.0 * phi[:, k].imag]
            w_cols += [psi[:, k].real, -psi[:, k].imag]
            retained.append(RetainedMode(complex(lam[j]), kind, slice(start, start + 2)))
        else:
            v_cols.append(phi[:, k].real)
            w_cols.append(psi[:, k].real)
            retained.append(RetainedMode(complex(lam[j].real, 0.0), kind, slice(start, start + 1)))
    V, W = np.column_stack(v_cols), np.column_stack(w_cols)
    for arr in (V, W):
        arr.setflags(write=False)
    return Basis(names=names, u_ref=float(u_ref), V=V, W=W, modes=tuple(retained))
