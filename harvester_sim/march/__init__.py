"""Time marching and limit-cycle measurement (paper Section 4)."""
from .block_march import LcoResult, find_lco, find_lcos
from .heun import integrate, integrate_batch, integrate_reference
from .initial import initial_state
from .measure import measure_cycle

__all__ = ["LcoResult", "find_lco", "find_lcos", "initial_state", "integrate",
           "integrate_batch", "integrate_reference", "measure_cycle"]
