"""The figure of ``harvester-sim compare --plot``: a run log's NROM over its NFOM in the
panels of Fig. D (growth at the start of the first segment, the settled cycle of the last
settled segment), and the NROM errors of every segment beneath."""
from __future__ import annotations

import numpy as np

from .style import figure
from .time_histories import PHASES, draw_histories


def fig_compare(data: dict):
    """``data`` (:func:`harvester_sim.logs.compare.figure_data`): {"growth" | "settled":
    {"nfom" | "nrom": series}, "u_star": {phase: U* or None}, "segments": [U*],
    "errors": {quantity: [per cent, NaN where none]}}."""
    fig, axes = figure(2, height=9.0, nrows=4)
    draw_histories(axes, data, {phase: None if data["u_star"][phase] is None
                                else f"{phase}, U* = {data['u_star'][phase]:g}"
                                for phase in PHASES})
    ax = axes[6]
    errors = data["errors"]
    n = len(data["segments"])
    width = 0.8 / len(errors)
    for j, (key, values) in enumerate(errors.items()):
        ax.bar(np.arange(n) + (j - len(errors) / 2 + 0.5) * width, values, width, label=key,
               gid=f"error {key}")
    ax.set_xticks(np.arange(n), [f"{u:g}" for u in data["segments"]])
    ax.set_xlabel("segment U*")
    ax.set_ylabel("NROM error [%]")
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.legend(fontsize=7, ncol=3)
    axes[7].axis("off")
    return fig
