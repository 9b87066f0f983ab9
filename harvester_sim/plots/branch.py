"""Fig. E: growth rate (left) and frequency (centre) of the flutter branch, ROM
against FOM (tab:linear), and the limit-cycle pitch amplitude, NROM against NFOM
(right, tab:romfom)."""
from __future__ import annotations

import numpy as np

from .style import NFOM_STYLE, TREATMENT_STYLE, figure


def fig_e(data: dict):
    """``data``: {"branch": {"u_star" (n,), "fom": complex (n,), treatment: complex (n,)},
    "lco": {"u_star" (m,), "nfom": (m,) deg, treatment: (m,) deg}}."""
    fig, axes = figure(3)
    b = data["branch"]
    u = np.asarray(b["u_star"], float)
    for ax, part, name in ((axes[0], np.real, "growth rate"), (axes[1], np.imag, "frequency")):
        ax.plot(u, part(np.asarray(b["fom"])), label="FOM", gid=f"fom {name}", **NFOM_STYLE)
        for treatment, style in TREATMENT_STYLE.items():
            if treatment in b:
                rom = {**style, "label": style["label"].replace("NROM", "ROM")}
                ax.plot(u, part(np.asarray(b[treatment])), linestyle="none",
                        gid=f"{treatment} {name}", **rom)
        ax.set_xlabel("reduced velocity U*")
        ax.set_ylabel(f"{name} of the flutter branch, per unit τ")
        ax.legend(fontsize=8)
    axes[0].axhline(0.0, color="grey", linewidth=0.5)
    lco = data.get("lco")
    if lco is not None:
        ul = np.asarray(lco["u_star"], float)
        axes[2].plot(ul, lco["nfom"], label="NFOM", gid="nfom lco alpha", **NFOM_STYLE)
        for treatment, style in TREATMENT_STYLE.items():
            if treatment in lco:
                axes[2].plot(ul, lco[treatment], linestyle="none", gid=f"{treatment} lco alpha", **style)
        axes[2].legend(fontsize=8)
    axes[2].set_xlabel("reduced velocity U*")
    axes[2].set_ylabel("limit-cycle pitch amplitude α [deg]")
    return fig
