"""The paper, reproduced: every printed number beside the value this formulation computes.

:func:`reproduce` runs the studies of the project (the linear analyses, the batched
march, the power map, the NROM comparisons) and returns a :class:`PaperRun`: one table
of cells per paper table (and one for the numbers of Sections 3-5), each cell holding
the paper's printed string (from ``paper_values``) and the computed value, plus the
data of the five figures. :func:`write_report` writes it to a folder.

The modules, in the order data flows:

* :mod:`.cells`: one cell, its agreement, and whether it counts (inputs, definitions
  and repeats are shown for reading but not counted);
* :mod:`.linear_cells`, :mod:`.cycle_cells`: the cells of each table, computed by the
  studies (linear analyses; limit cycles and the power map);
* :mod:`.figures`: the data of Figures A-E;
* :mod:`.run`: the run that collects them and counts; :mod:`.discrepancies`: the
  analysis of every cell that differs, and the printed numbers not compared;
* :mod:`.report`: REPORT.md, the tables as Markdown and CSV, the figures as PNG.

Cells are of two kinds. "formulation" cells test the model and its procedures.
tab:coupling depends on an eigenvector normalisation the paper does not state
(doc/model.md); its cells are "normalisation-dependent" and counted separately.

The quick set (``quick=True``, for CI, a few seconds) is a subset of the same cells,
with the same batched march: tab:romfom is swept at three speeds (so the sweep's
extremes and costs of Sections 5.4-5.5 are left out), the power map covers only the
cells around both optima (so the cell counts are left out), Fig. A draws the table's
cells instead of a finer grid, and the known discrepancies are left out (the full run
reports them with their analysis).
"""
from __future__ import annotations

import time
from typing import Callable

from . import cycle_cells, figures, linear_cells
from .cells import Cell, Table
from .report import write_report
from .run import PaperRun

__all__ = ["Cell", "PARTS", "PaperRun", "Table", "reproduce", "write_report"]

Progress = Callable[[int, int], None]

#: (name, part): the table parts first, in the paper's order, then the figures, which read
#: the studies' results the table parts leave in ``ctx`` ("flutter", "linear", "romfom",
#: "nfom_cycles", "maps"; "critical_re" is the tab:modes cell later cells repeat)
PARTS: list[tuple[str, Callable]] = [
    ("tab:modes", linear_cells.modes_part),
    ("verification (chi = 0)", linear_cells.chi0_part),
    ("tab:flutter", linear_cells.flutter_part),
    ("tab:linear", linear_cells.linear_part),
    ("tab:romfom", cycle_cells.romfom_part),
    ("tab:basis", cycle_cells.basis_part),
    ("tab:coupling", linear_cells.coupling_part),
    ("Section 5.4 projection", cycle_cells.projection_part),
    ("NFOM cycle", cycle_cells.nfom_cycle_part),
    ("power map", cycle_cells.power_map_part),
    ("Fig. A", figures.fig_a),
    ("Fig. B", figures.fig_b),
    ("Figs. C, E", figures.fig_c_e),
    ("Fig. D", figures.fig_d),
]


def reproduce(quick: bool = False, *, executor=None, progress: Progress | None = None) -> PaperRun:
    """Compute every cell of the paper's tables (the quick set with ``quick``) and the
    data of its five figures.

    ``executor`` (concurrent.futures style, e.g. a Dask client) is handed to the power
    map; ``progress(done, total)`` is called as the parts complete.
    """
    run = PaperRun(quick=bool(quick))
    ctx: dict = {"executor": executor}
    start = time.perf_counter()
    scale = 100
    total = len(PARTS) * scale
    for i, (name, part) in enumerate(PARTS):
        t0 = time.perf_counter()

        def sub(done, n, _i=i):
            if progress:
                progress(_i * scale + int(scale * done / max(n, 1)), total)
        part(run, ctx, progress=sub)
        sub(1, 1)
        run.part_s[name] = time.perf_counter() - t0
    run.finish()
    run.wall_s = time.perf_counter() - start
    return run
