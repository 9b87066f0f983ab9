"""The flap-feedback gain study: the gain on one state that raises the closed-loop
flutter speed most, within a flap-moment bound set on the open-loop limit cycle."""
from __future__ import annotations

from dataclasses import dataclass

from ..linear.closed_loop import (
    BestGain,
    Build,
    ClosedLoopFlutter,
    FlapFeedback,
    best_gain,
    closed_loop_flutter,
    gain_bound,
)
from ..march import find_lco
from ..model.system import FULL_STATE_NAMES, PolynomialSystem


@dataclass(frozen=True)
class FlapGainStudy:
    """The open-loop boundary, the best gain, and the bound that set its range.

    ``amplitude`` (the largest |state| on the open-loop limit cycle) and ``bound`` (the
    largest |K| it allows) are None when the gain range was given directly.
    """

    open_loop: ClosedLoopFlutter
    best: BestGain
    gain_range: tuple[float, float]
    amplitude: float | None
    bound: float | None


def lco_amplitude(system: PolynomialSystem, state: str) -> float:
    """Largest |state| over the settled open-loop limit cycle of ``system`` (paper march)."""
    result = find_lco(system, keep_history=True)
    if result.history is None:
        raise ValueError(f"no limit cycle at U* = {system.case.u_star:g} ({result.status}); "
                         f"choose an --lco-u-star above flutter")
    return float(abs(result.history["x"][:, FULL_STATE_NAMES.index(state)]).max())


def flap_gain_study(build: Build, law: FlapFeedback, state: str, u_min: float, u_max: float, *,
                    n_scan: int = 41, k_min: float | None = None, k_max: float | None = None,
                    max_flap_moment: float | None = None,
                    lco_u_star: float = 7.0) -> FlapGainStudy:
    """Scan and refine the gain on ``state`` (:func:`~harvester_sim.linear.closed_loop.best_gain`).

    The gain range defaults to +-``max_flap_moment`` / the amplitude of ``state`` on the
    open-loop limit cycle at ``lco_u_star``; ``k_min`` and ``k_max`` override either end.
    """
    amplitude = bound = None
    if max_flap_moment is not None:
        amplitude = lco_amplitude(build(lco_u_star), state)
        bound = gain_bound(max_flap_moment, amplitude)
    k_min = k_min if k_min is not None else (-bound if bound else None)
    k_max = k_max if k_max is not None else (bound if bound else None)
    if k_min is None or k_max is None:
        raise ValueError("the gain range needs max_flap_moment, or both k_min and k_max")
    open_loop = closed_loop_flutter(build, law, u_min, u_max)
    best = best_gain(build, law, state, k_min, k_max, n_scan, u_min, u_max)
    return FlapGainStudy(open_loop, best, (k_min, k_max), amplitude, bound)
