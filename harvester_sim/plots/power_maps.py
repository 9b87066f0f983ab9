"""Fig. B: mean harvested power over the (chi, r) plane at U* = 7, plunge (left) and
pitch (right), on the common reference P/(m b^2 omega_alpha^3); cells without a
converged limit cycle are masked grey. ``power-map --plot`` draws its one map with it."""
from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.ticker import NullFormatter

from .style import figure


def _edges(x: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges half-way between the grid values (in log for r); a single value gets a
    cell of half a decade each side (r), or of half its value (chi; 0.5 at chi = 0)."""
    x = np.log10(x) if log else np.asarray(x, dtype=float)
    if x.size == 1:
        half = 0.5 if log or x[0] == 0.0 else 0.5 * abs(x[0])
        mid = np.array([x[0] - half, x[0] + half])
    else:
        inner = 0.5 * (x[1:] + x[:-1])
        mid = np.concatenate([[2 * x[0] - inner[0]], inner, [2 * x[-1] - inner[-1]]])
    return 10.0 ** mid if log else mid


def fig_b(data: dict):
    """``data``: {"u_star", "maps": [{"mounting", "chi" (nc,), "r" (nr,), "power_ref"
    (nc, nr), NaN where masked, "optimum": {"chi", "r", "power_ref"} or None}]}."""
    fig, axes = figure(len(data["maps"]), width=5.5 * len(data["maps"]), height=4.2)
    cmap = colormaps["viridis"].with_extremes(bad="lightgrey")
    for ax, m in zip(axes, data["maps"]):
        chi, r = np.asarray(m["chi"], float), np.asarray(m["r"], float)
        power = np.ma.masked_invalid(np.asarray(m["power_ref"], float))
        mesh = ax.pcolormesh(_edges(r, True), _edges(chi, False), power, cmap=cmap,
                             shading="flat", gid=f"{m['mounting']} power")
        fig.colorbar(mesh, ax=ax, label="⟨p⟩ on the common reference")
        opt = m.get("optimum")
        if opt:
            ax.plot([opt["r"]], [opt["chi"]], marker="*", color="white", markersize=12,
                    markeredgecolor="black", linestyle="none", gid=f"{m['mounting']} optimum")
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("load resistance r")
        ax.set_ylabel("coupling χ")
        ax.set_title(f"{m['mounting']} mounting, U* = {data['u_star']:g}")
    return fig
