"""Fig. D: pitch, flap and voltage at U* = 7, NFOM and four-state NROM, during growth
from rest (left) and on the settled limit cycle (right); :func:`draw_histories` draws the
same panels for the comparison of a run log (:mod:`harvester_sim.plots.compare`)."""
from __future__ import annotations

from .style import NFOM_STYLE, NROM_STYLE, figure

QUANTITIES = (("alpha_deg", "pitch α [deg]"), ("delta_deg", "flap δ [deg]"), ("v", "voltage v"))
PHASES = ("growth", "settled")


def draw_histories(axes, data: dict, titles: dict) -> None:
    """Each quantity (rows) of each phase (columns) on the six ``axes``, NFOM and NROM.

    ``data``: {"growth" | "settled": {"nfom" | "nrom": {"t", "alpha_deg", "delta_deg",
    "v"}}} (t in tau; a missing model or quantity is not drawn); ``titles``: phase -> the
    column's title, or None for a column with nothing to show.
    """
    for col, phase in enumerate(PHASES):
        for row, (key, label) in enumerate(QUANTITIES):
            ax = axes[2 * row + col]
            for model, style in (("nfom", NFOM_STYLE), ("nrom", NROM_STYLE)):
                series = data.get(phase, {}).get(model)
                if series is not None and key in series:
                    ax.plot(series["t"], series[key], label=model.upper(),
                            gid=f"{phase} {model} {key}", **style)
            ax.set_ylabel(label)
            if row == 0 and titles.get(phase):
                ax.set_title(titles[phase])
                ax.legend(fontsize=8)
            if row == len(QUANTITIES) - 1:
                ax.set_xlabel("τ")


def fig_d(data: dict):
    """``data``: {"u_star", "growth" | "settled": {"nfom" | "nrom": {"t", "alpha_deg",
    "delta_deg", "v"}}} (t in tau)."""
    fig, axes = figure(2, height=7.5, nrows=3)
    draw_histories(axes, data, {"growth": f"growth from rest, U* = {data['u_star']:g}",
                                "settled": f"settled limit cycle, U* = {data['u_star']:g}"})
    return fig
