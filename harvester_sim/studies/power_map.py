"""Mean harvested power over the coupling / load-resistance plane (paper Section 5.3).

Every cell (chi, r) is an NFOM limit cycle at one U* and mounting, found by the batched
block march of :func:`harvester_sim.march.find_lcos`; the power is referred to the common
mechanical reference (Eq. (power) times omega^2, r_alpha^2 or r_delta^2 omega_delta^2).
Cells without a converged simple limit cycle (decayed, unconverged, period-two) are
masked: their power is None, never a low number. Cells are split into chunks for an
optional ``concurrent.futures``-style executor (see :mod:`.executors`).
"""
from __future__ import annotations

from concurrent.futures import as_completed

import numpy as np

from ..model import Aerodynamics, Harvester, Section, check_u_star, nfom
from ..model.parameters import check_real

DEFAULT_RS = tuple(float(10.0 ** (k / 4)) for k in range(-4, 9))
"""The paper's load grid r = 10^(k/4), k = -4..8."""
DEFAULT_CHIS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.75, 1.0)
"""Eight couplings from 0.05 to 1.00 with 0.2 and 1.0 (the paper does not state its grid)."""

DEFAULT_CHUNKS = 8
"""Batches a sweep is split into for an executor when the caller does not say."""
CELL_KEYS = ("chi", "r", "status", "mean_power", "mean_power_ref", "alpha_deg",
             "growth_rate", "blocks")


def _grid(name, values, positive):
    values = [check_real(name, v, positive=positive, nonnegative=not positive) for v in values]
    if not values:
        raise ValueError(f"the {name} grid is empty")
    return values


def solve_cells(u_star: float, mounting: str, cells, section: Section = Section(),
                aero: Aerodynamics = Aerodynamics(), options: dict | None = None,
                progress=None) -> list[dict]:
    """The cells (chi, r) at one U* and mounting, in one batched march; cell dicts."""
    from ..march import find_lcos
    systems = [nfom(u_star, section, aero, Harvester(mounting, chi, r)) for chi, r in cells]
    results = find_lcos(systems, progress=progress, **(options or {}))
    out = []
    for (chi, r), res in zip(cells, results):
        masked = res.status != "converged"
        out.append({"chi": chi, "r": r, "status": res.status,
                    "mean_power": None if masked else res.mean_power,
                    "mean_power_ref": None if masked else res.mean_power_ref,
                    "alpha_deg": res.alpha_deg, "growth_rate": res.growth_rate,
                    "blocks": res.blocks})
    return out


def power_map(u_star: float = 7.0, mounting: str = "plunge", chis=DEFAULT_CHIS, rs=DEFAULT_RS,
              *, section: Section = Section(), aero: Aerodynamics = Aerodynamics(),
              executor=None, chunks: int | None = None, progress=None, **lco_options) -> dict:
    """Mean power on the grid ``chis`` x ``rs`` (cells in row order: chi outer, r inner).

    ``executor``: None marches every cell in this process in one batch; otherwise the
    cells go to ``executor.submit`` in ``chunks`` interleaved batches (default
    :data:`DEFAULT_CHUNKS`; the CLI gives 4 per local worker). ``lco_options`` go to find_lcos
    (dt, block_steps, tol, max_blocks, floor, backend). ``progress(done, total)`` is
    called as cells finish.

    Parameters
    ----------
    u_star : float
        The flow speed of the map.
    mounting : {"plunge", "pitch", "flap"}
        Where the transducer sits.
    chis, rs : sequence of float
        The grid (the paper's by default).
    section, aero : Section, Aerodynamics
        As for :func:`~harvester_sim.model.nfom.nfom`.
    executor : concurrent.futures.Executor, optional
        Where the cells are marched (None: here, in one batch).
    chunks : int, optional
        Batches sent to ``executor``.
    progress : callable, optional
        ``progress(done, total)``.
    **lco_options
        Options of :func:`~harvester_sim.march.find_lcos`.

    Returns
    -------
    dict
        {"u_star", "mounting", "chis", "rs", "cells": [...], "optimum": {chi, r,
        mean_power_ref} or None, "counts": {status: number}}.

    Examples
    --------
    >>> from harvester_sim.studies.power_map import power_map
    >>> result = power_map(7.0, "plunge", chis=[0.2], rs=[1.0])
    >>> result["counts"], f"{result['optimum']['mean_power_ref']:.4e}"
    ({'converged': 1}, '1.7990e-05')
    """
    u_star = check_u_star(u_star)
    Harvester(mounting=mounting)  # validates the mounting
    if mounting == "none":
        raise ValueError("a power map needs a harvester: mounting plunge, pitch or flap")
    chis = _grid("chi", chis, positive=False)
    rs = _grid("r", rs, positive=True)
    cells = [(chi, r) for chi in chis for r in rs]
    if executor is None:
        rows = solve_cells(u_star, mounting, cells, section, aero, lco_options, progress)
    else:
        if chunks is None:
            chunks = DEFAULT_CHUNKS
        if isinstance(chunks, bool) or not isinstance(chunks, int) or chunks < 1:
            raise ValueError(f"chunks must be an integer >= 1, got {chunks!r}")
        # interleaved chunks spread the slow (marginal) cells over the workers
        parts = [list(range(i, len(cells), chunks)) for i in range(min(chunks, len(cells)))]
        futures = {executor.submit(solve_cells, u_star, mounting, [cells[j] for j in part],
                                   section, aero, lco_options): part for part in parts}
        rows = [None] * len(cells)
        done = 0
        for future in as_completed(futures):
            for j, row in zip(futures[future], future.result()):
                rows[j] = row
            done += len(futures[future])
            if progress is not None:
                progress(done, len(cells))
    live = [row for row in rows if row["mean_power_ref"] is not None]
    best = max(live, key=lambda row: row["mean_power_ref"]) if live else None
    counts = {}
    for row in rows:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    return {"u_star": u_star, "mounting": mounting, "chis": chis, "rs": rs, "cells": rows,
            "optimum": None if best is None else
            {key: best[key] for key in ("chi", "r", "mean_power_ref")},
            "counts": counts}


def power_grid(result: dict, key: str = "mean_power_ref") -> np.ndarray:
    """The cells' ``key`` as a (len(chis), len(rs)) float array, NaN where masked."""
    values = [np.nan if row[key] is None else row[key] for row in result["cells"]]
    return np.array(values, dtype=float).reshape(len(result["chis"]), len(result["rs"]))


def write_csv(result: dict, path) -> None:
    """One row per cell (CELL_KEYS); masked cells keep their status and leave the power empty."""
    import csv
    try:
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(CELL_KEYS)
            for row in result["cells"]:
                writer.writerow(["" if row[key] is None else row[key] for key in CELL_KEYS])
    except OSError as exc:
        raise ValueError(f"cannot write {path}: {exc.strerror or exc}") from None


def figure_map(result: dict) -> dict:
    """One map of :func:`harvester_sim.plots.fig_b` (Fig. B) from a :func:`power_map` result."""
    return {"mounting": result["mounting"], "chi": np.array(result["chis"], dtype=float),
            "r": np.array(result["rs"], dtype=float), "power_ref": power_grid(result),
            "optimum": result["optimum"]}
