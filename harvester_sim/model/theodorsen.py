"""Theodorsen's flap constants T1..T13 (doc/model.md section 1, Theodorsen 1935)."""
from __future__ import annotations

import math
from typing import NamedTuple


class TheodorsenConstants(NamedTuple):
    """The Theodorsen constants this formulation uses, for one hinge and elastic axis."""

    T1: float
    T3: float
    T4: float
    T5: float
    T7: float
    T8: float
    T9: float
    T10: float
    T11: float
    T12: float
    T13: float


def theodorsen_constants(c: float, a: float) -> TheodorsenConstants:
    """Constants for the hinge at ``c`` and the elastic axis at ``a`` (x/b from mid-chord).

    T2, T6 and T14 do not enter this formulation.
    """
    s = math.sqrt(1.0 - c * c)
    th = math.acos(c)
    T1 = -s * (2.0 + c * c) / 3.0 + c * th
    T3 = (-(0.125 + c * c) * th * th + 0.25 * c * s * th * (7.0 + 2.0 * c * c)
          - 0.125 * (1.0 - c * c) * (5.0 * c * c + 4.0))
    T4 = -th + c * s
    T5 = -(1.0 - c * c) - th * th + 2.0 * c * s * th
    T7 = -(0.125 + c * c) * th + 0.125 * c * s * (7.0 + 2.0 * c * c)
    T8 = -s * (2.0 * c * c + 1.0) / 3.0 + c * th
    T9 = 0.5 * (s ** 3 / 3.0 + a * T4)
    T10 = s + th
    T11 = th * (1.0 - 2.0 * c) + s * (2.0 - c)
    T12 = s * (2.0 + c) - th * (2.0 * c + 1.0)
    T13 = 0.5 * (-T7 - (c - a) * T1)
    return TheodorsenConstants(T1, T3, T4, T5, T7, T8, T9, T10, T11, T12, T13)
