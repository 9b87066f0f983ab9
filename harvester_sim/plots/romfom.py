"""Fig. C: the four-state NROM against the NFOM over U*: pitch amplitude (left) and
the relative errors in pitch and voltage (centre, right), Eq. (aexp) circles and
Eq. (areproj) squares, the Hopf points dashed (tab:romfom)."""
from __future__ import annotations

import numpy as np

from .style import NFOM_STYLE, TREATMENT_STYLE, figure

HOPF_COLOURS = {"fom": "black", "expand": "tab:red", "reproject": "tab:blue"}


def fig_c(data: dict):
    """``data``: {"u_star" (n,), "nfom": {"alpha": (n,) deg}, "nrom": {treatment:
    {"alpha": (n,) deg}}, "errors": {treatment: {"alpha": (n,), "v": (n,)} in %},
    "hopf": {"fom" | treatment: U*}}; NaN where no limit cycle."""
    fig, axes = figure(3)
    u = np.asarray(data["u_star"], float)
    axes[0].plot(u, data["nfom"]["alpha"], label="NFOM", gid="nfom alpha", **NFOM_STYLE)
    for treatment, style in TREATMENT_STYLE.items():
        if treatment not in data["nrom"]:
            continue
        axes[0].plot(u, data["nrom"][treatment]["alpha"], linestyle="none",
                     gid=f"{treatment} alpha", **style)
        for ax, q in zip(axes[1:], ("alpha", "v")):
            ax.plot(u, data["errors"][treatment][q], linestyle="-", linewidth=0.8,
                    gid=f"{treatment} error {q}", **style)
    for ax in axes:
        for name, u_h in data.get("hopf", {}).items():
            if u_h is not None and np.isfinite(u_h):
                ax.axvline(u_h, linestyle="--", linewidth=0.8, color=HOPF_COLOURS.get(name, "grey"),
                           gid=f"hopf {name}")
        ax.set_xlabel("reduced velocity U*")
    axes[0].set_ylabel("limit-cycle pitch amplitude α [deg]")
    axes[1].set_ylabel("error in α [%]")
    axes[2].set_ylabel("error in v [%]")
    for ax in axes[1:]:
        ax.axhline(0.0, color="grey", linewidth=0.5)
    axes[0].legend(fontsize=8)
    return fig
