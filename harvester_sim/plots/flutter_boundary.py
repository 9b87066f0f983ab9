"""Fig. A: linear flutter boundary against load resistance, plunge (left) and pitch
(right) mounting, one curve per coupling chi, the baseline dashed (tab:flutter)."""
from __future__ import annotations

import numpy as np

from .style import figure


def fig_a(data: dict):
    """``data``: {"baseline": U*_F, "curves": [{"mounting", "chi", "r", "u_star_flutter"}],
    "table": [(mounting, chi, r, U*_F)] (the tab:flutter cells, drawn as markers)}."""
    fig, axes = figure(2)
    for ax, mounting in zip(axes, ("plunge", "pitch")):
        for curve in (c for c in data["curves"] if c["mounting"] == mounting):
            line, = ax.plot(curve["r"], curve["u_star_flutter"], label=f"χ = {curve['chi']:.2f}",
                            gid=f"{mounting} chi={curve['chi']:.2f}")
            pts = [(r, u) for m, chi, r, u in data.get("table", [])
                   if m == mounting and chi == curve["chi"]]
            if pts:
                ax.plot(*np.array(pts).T, linestyle="none", marker="o", markersize=3,
                        color=line.get_color(), gid=f"{mounting} chi={curve['chi']:.2f} table")
        ax.axhline(data["baseline"], color="black", linestyle="--", linewidth=1.0,
                   label=f"baseline {data['baseline']:.4f}", gid="baseline")
        ax.set_xscale("log")
        ax.set_xlabel("load resistance r")
        ax.set_ylabel("flutter boundary U*_F")
        ax.set_title(f"{mounting} mounting")
        ax.legend(fontsize=8)
    return fig
