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
    """Every cell of tab:flutter computed, beside the paper's printed value."""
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
