"""The paper's initial condition of every march (Section 4)."""
from __future__ import annotations

import numpy as np

from ..model.system import ALPHA, PolynomialSystem


def initial_state(system: PolynomialSystem, alpha0: float = 1e-3) -> np.ndarray:
    """The paper's initial condition, alpha = ``alpha0`` rad and every other state zero,
    in the system's own coordinates (projected onto the basis for a reduced model)."""
    x_full = np.zeros(system.full_dim)
    x_full[ALPHA] = alpha0
    return system.project(x_full)
