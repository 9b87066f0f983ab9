"""The limit-cycle branch of ``harvester-sim branch-lco --plot``: pitch amplitude against
the continuation parameter, each branch solid where stable and dashed where unstable,
its bifurcations marked, the Hopf point dotted."""
from __future__ import annotations

import numpy as np

from .style import figure


def fig_lco_branch(payload: dict):
    """``payload``: the ``branch-lco`` JSON ({"parameter", "hopf", "branches", "points",
    "bifurcations"})."""
    name = payload["parameter"]
    fig, (ax,) = figure(1, width=7.0, height=4.5)
    for b in payload["branches"]:
        pts = [p for p in payload["points"] if p["branch"] == b["index"]]
        x = np.array([p[name] for p in pts])
        y = np.array([p["alpha_deg"] for p in pts])
        stable = np.array([p["stable"] for p in pts])
        colour = f"C{b['index'] % 10}"
        for flag, style in ((True, "-"), (False, "--")):
            ax.plot(x, np.where(stable == flag, y, np.nan), style, color=colour,
                    label=f"branch {b['index']}" if flag else None)
    marks = {"fold": "s", "symmetry-breaking": "o", "period-doubling": "D", "torus": "^"}
    for bif in payload["bifurcations"]:
        pts = [p for p in payload["points"] if p["branch"] == bif["branch"]]
        near = min(pts, key=lambda p: abs(p[name] - bif[name]))
        ax.plot(bif[name], near["alpha_deg"], marks[bif["type"]], color="k", mfc="none")
        ax.annotate(bif["type"], (bif[name], near["alpha_deg"]), fontsize=7,
                    xytext=(4, -10), textcoords="offset points")
    if name == "u_star":
        ax.axvline(payload["hopf"]["u_star"], color="0.6", lw=0.8, ls=":")
    ax.set_xlabel({"u_star": "U*", "r": "r", "chi": "chi"}[name])
    ax.set_ylabel("pitch amplitude max|alpha| [deg]")
    ax.set_title("LCO branch: solid stable, dashed unstable")
    ax.legend(fontsize=8)
    return fig
