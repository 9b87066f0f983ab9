"""Figures A-E of the paper (matplotlib, Agg backend: no display needed).

Each ``fig_*`` function takes the data computed by :func:`harvester_sim.studies.paper.reproduce`
(``run.figures[name]``) and returns the matplotlib Figure; it computes nothing itself,
so what is plotted is exactly what was computed. :func:`save_figures` writes them as PNG.
"""
from __future__ import annotations

from pathlib import Path

from .branch import fig_e
from .flutter_boundary import fig_a
from .power_maps import fig_b
from .romfom import fig_c
from .style import save
from .time_histories import fig_d

FIGURES = {"A": fig_a, "B": fig_b, "C": fig_c, "D": fig_d, "E": fig_e}

__all__ = ["FIGURES", "fig_a", "fig_b", "fig_c", "fig_d", "fig_e", "save", "save_figures"]


def save_figures(figures: dict, out: Path) -> dict[str, Path]:
    """Render every figure present in ``figures`` (name -> data) to ``out/fig_<name>.png``."""
    paths = {}
    for name, data in figures.items():
        if name in FIGURES:
            paths[name] = save(FIGURES[name](data), Path(out) / f"fig_{name}.png")
    return paths
