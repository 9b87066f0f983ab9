"""Figures of the plant with a gust: the gust response below flutter, and the harvested
power of the limit cycle in turbulence."""
from __future__ import annotations

from .style import NFOM_STYLE, NROM_STYLE, figure

LAST_TAU = 1000.0  # of the voltage history shown: some 13 cycles at U* = 7
ROWS = (("w_g", "gust w_g"), ("alpha_deg", "pitch α [deg]"), ("xi", "plunge ξ"),
        ("v", "voltage v"), ("power", "power χv²/r"))


def fig_gust_response(result: dict, title: str):
    """Time histories of :func:`harvester_sim.studies.gust_response.gust_response`."""
    history = result["history"]
    rows = [(key, label) for key, label in ROWS if key in history]
    fig, axes = figure(1, width=9.0, height=1.7 * len(rows), nrows=len(rows))
    for ax, (key, label) in zip(axes, rows):
        ax.plot(history["tau"], history[key], gid=key, **NFOM_STYLE)
        ax.set_ylabel(label)
    axes[0].set_title(title)
    axes[-1].set_xlabel("τ")
    return fig


def fig_turbulent_lco(result: dict, title: str):
    """Power histogram (turbulent and calm) and the voltage history of
    :func:`harvester_sim.studies.turbulence.turbulent_lco`."""
    fig, axes = figure(2, width=11.0, height=4.0)
    for key, style in (("turbulent", NFOM_STYLE), ("calm", NROM_STYLE)):
        hist = result[key]["histogram"]
        edges = hist["edges"]
        axes[0].stairs(hist["counts"] / hist["counts"].sum(), edges, gid=f"histogram {key}",
                       label=f"{key}: mean {result[key]['mean_power']:.3g}", **style)
    axes[0].set_xlabel("instantaneous power χv²/r")
    axes[0].set_ylabel("fraction of samples")
    axes[0].legend(fontsize=8)
    history = result["history"]
    last = history["tau"] >= history["tau"][-1] - LAST_TAU
    axes[1].plot(history["tau"][last], history["v"][last], gid="v turbulent", label="turbulent",
                 **NFOM_STYLE)
    axes[1].plot(history["tau"][last], history["calm_v"][last], gid="v calm", label="calm",
                 **NROM_STYLE)
    axes[1].set_xlabel(f"τ (the last {LAST_TAU:g})")
    axes[1].set_ylabel("voltage v")
    axes[1].legend(fontsize=8)
    fig.suptitle(title)
    return fig
