"""Time marching and limit-cycle measurement (paper Section 4)."""
from .heun import integrate

__all__ = ["integrate"]
