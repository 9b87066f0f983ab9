"""Flutter boundary (tab:flutter) and flutter branch (tab:linear, FOM column)."""
from functools import partial

import pytest

from harvester_sim.linear import critical_eigenvalue, flutter_boundary, follow_branch, nfom_flutter
from harvester_sim.model import BASELINE, Harvester, jacobian
from harvester_sim.paper_values import Printed, load
from harvester_sim.studies.flutter_table import flutter_table

TEXT = load()["text"]


def u_flutter(mounting="none", chi=0.0, r=1.0):
    h = BASELINE if mounting == "none" else Harvester(mounting, chi, r)
    return nfom_flutter(h).u_star


def test_baseline_flutter_boundary():
    assert Printed(TEXT["baseline_flutter"]["value"]).agrees(u_flutter())


def test_tab_flutter_all_forty_entries():
    table = flutter_table()
    assert len(table["rows"]) == 40
    bad = [row for row in table["rows"] if not Printed(row["paper"]).agrees(row["u_star_flutter"])]
    assert bad == []


def test_pitch_optimum_and_shifts():
    base = u_flutter()
    pitch = u_flutter("pitch", 0.5, float(TEXT["pitch_flutter_max_r"]["value"]))
    assert Printed(TEXT["pitch_flutter_max"]["value"]).agrees(pitch)
    assert Printed(TEXT["pitch_flutter_max_shift_pct"]["value"]).agrees(100 * (pitch / base - 1))
    plunge = u_flutter("plunge", 0.5, 100.0)
    assert Printed(TEXT["plunge_flutter_min"]["value"]).agrees(plunge)
    assert Printed(TEXT["plunge_flutter_min_shift_pct"]["value"]).agrees(100 * (plunge / base - 1))
    assert Printed(TEXT["pitch_flutter_shift_r100_pct"]["value"]).agrees(
        100 * (u_flutter("pitch", 0.5, 100.0) / base - 1))


@pytest.mark.parametrize("mounting", ["plunge", "pitch", "flap"])
def test_short_circuit_recovers_the_baseline(mounting):
    # the shift vanishes linearly with r: a transducer held at zero voltage exerts no force
    base = u_flutter()
    assert abs(u_flutter(mounting, 0.5, 1e-7) - base) < 1e-6
    assert abs(u_flutter(mounting, 0.5, 1e-3) - base) > abs(u_flutter(mounting, 0.5, 1e-5) - base)


def test_tab_linear_fom_column():
    rows = load()["tab:linear"]["rows"]
    jac = partial(jacobian, harvester=Harvester("plunge", 0.2, 1.0))
    lam = follow_branch(jac, 7.0, critical_eigenvalue(jac(7.0)), [float(r["u_star"]) for r in rows])
    for row, l in zip(rows, lam):
        assert Printed(row["fom"]).agrees(l.real), row["u_star"]


def test_no_crossing_in_range_is_reported_as_none():
    assert flutter_boundary(partial(jacobian, harvester=BASELINE), 4.0, 6.0) is None
