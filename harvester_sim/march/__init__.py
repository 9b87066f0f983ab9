"""Time marching and limit-cycle measurement (paper Section 4)."""
from __future__ import annotations

import numpy as np

from ..model.system import ALPHA, PolynomialSystem


def initial_state(system: PolynomialSystem, alpha0: float = 1e-3) -> np.ndarray:
    """The paper's initial condition, alpha = ``alpha0`` rad and every other state zero,
    in the system's own coordinates (projected onto the basis for a reduced model)."""
    x_full = np.zeros(system.full_dim)
    x_full[ALPHA] = alpha0
    return system.project(x_full)


from .heun import integrate, integrate_batch, integrate_reference  # noqa: E402
from .block_march import LcoResult, find_lco, find_lcos  # noqa: E402
from .measure import measure_cycle  # noqa: E402

__all__ = ["LcoResult", "find_lco", "find_lcos", "initial_state", "integrate",
           "integrate_batch", "integrate_reference", "measure_cycle"]
