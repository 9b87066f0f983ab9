"""Fig. D: pitch, flap and voltage at U* = 7, NFOM and four-state NROM, during growth
from rest (left) and on the settled limit cycle (right)."""
from __future__ import annotations

from .style import NFOM_STYLE, NROM_STYLE, figure

QUANTITIES = (("alpha_deg", "pitch α [deg]"), ("delta_deg", "flap δ [deg]"), ("v", "voltage v"))


def fig_d(data: dict):
    """``data``: {"u_star", "growth" | "settled": {"nfom" | "nrom": {"t", "alpha_deg",
    "delta_deg", "v"}}} (t in tau)."""
    fig, axes = figure(2, height=7.5, nrows=3)
    for col, phase in enumerate(("growth", "settled")):
        for row, (key, label) in enumerate(QUANTITIES):
            ax = axes[2 * row + col]
            for model, style in (("nfom", NFOM_STYLE), ("nrom", NROM_STYLE)):
                series = data[phase].get(model)
                if series is not None:
                    ax.plot(series["t"], series[key], label=model.upper(),
                            gid=f"{phase} {model} {key}", **style)
            ax.set_ylabel(label)
            if row == 0:
                ax.set_title(f"{'growth from rest' if phase == 'growth' else 'settled limit cycle'}, "
                             f"U* = {data['u_star']:g}")
                ax.legend(fontsize=8)
            if row == len(QUANTITIES) - 1:
                ax.set_xlabel("τ")
    return fig
