"""tab:flutter: the flutter boundary against load resistance for both mountings."""
from __future__ import annotations

import math

from ..linear import nfom_flutter
from ..model import BASELINE, Harvester
from ..paper_values import Printed, load


def flutter_speed(harvester: Harvester) -> float:
    """U*_F of ``harvester`` (:func:`~harvester_sim.linear.nfom_flutter`) as a number: NaN
    when none is found (for tables, figures and optimisers)."""
    point = nfom_flutter(harvester)
    return math.nan if point is None else point.u_star


def flutter_table() -> dict:
    """Every cell of tab:flutter computed, beside the paper's printed value.

    Returns
    -------
    dict
        ``rows``: one {mounting, chi, r, u_star_flutter, paper, agrees} per cell (each
        :func:`flutter_speed` of its harvester); ``baseline``: U*_F without a harvester;
        ``paper_baseline``: the printed one.

    Examples
    --------
    The table's first cell, plunge mounting at chi = 0.05, r = 0.01:

    >>> from harvester_sim.model import Harvester
    >>> from harvester_sim.studies.flutter_table import flutter_speed
    >>> round(flutter_speed(Harvester("plunge", 0.05, 0.01)), 4)    # printed: 6.3246
    6.3246
    """
    paper = load()["tab:flutter"]
    rs = [float(r) for r in paper["r"]]
    rows = []
    for prow in paper["rows"]:
        for r, printed in zip(rs, prow["u_star_flutter"]):
            h = Harvester(prow["mounting"], float(prow["chi"]), r)
            u_f = flutter_speed(h)
            rows.append({"mounting": h.mounting, "chi": h.chi, "r": r, "u_star_flutter": u_f,
                         "paper": printed, "agrees": Printed(printed).agrees(u_f)})
    baseline = flutter_speed(BASELINE)
    return {"rows": rows, "baseline": baseline,
            "paper_baseline": load()["text"]["baseline_flutter"]["value"]}
