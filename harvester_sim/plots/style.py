"""The shared figure setup: Agg backend, one size and resolution, PNG output."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a display

import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
from matplotlib.figure import Figure  # noqa: E402

from ..model.parameters import TREATMENT_EQUATIONS  # noqa: E402

DPI = 120
NFOM_STYLE = {"color": "black", "linewidth": 1.4}
NROM_STYLE = {"color": "tab:blue", "linewidth": 1.0, "linestyle": "--"}
TREATMENT_STYLE = {t: {**style, "label": f"NROM, {TREATMENT_EQUATIONS[t]}"} for t, style in (
    ("expand", {"color": "tab:red", "marker": "o"}),
    ("reproject", {"color": "tab:blue", "marker": "s"}))}


def figure(ncols: int, width: float = 11.0, height: float = 4.0, nrows: int = 1):
    """A new (figure, axes array) of the project's size; always a fresh Figure object."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), squeeze=False,
                             constrained_layout=True)
    return fig, axes.ravel()


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG to ``path`` (folders created) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, format="png")
    plt.close(fig)
    return path
