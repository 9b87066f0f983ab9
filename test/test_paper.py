"""harvester-sim paper: the quick run, its files, its agreement count, the honesty of that
count (every cell counted once, inputs, definitions and repeats shown but not counted),
and the figure data (the curves drawn are the computed ones, checked on the Figure objects)."""
from __future__ import annotations

import csv
import json
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from harvester_sim.cli.main import main
from harvester_sim.paper_values import load
from harvester_sim.plots import FIGURES
from harvester_sim.studies import paper
from harvester_sim.studies.paper import Cell, PaperRun, reproduce, write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """One quick run for the whole module (the expensive part), and its report folder."""
    run = reproduce(quick=True)
    out = tmp_path_factory.mktemp("paper")
    write_report(run, out)
    return run, out


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE, f"{path.name} is not a PNG"
    assert head[12:16] == b"IHDR", f"{path.name} has no IHDR chunk first"
    return struct.unpack(">II", head[16:24])


def test_quick_figures_are_valid_pngs(quick):
    run, out = quick
    assert set(run.figures) == set("ABCDE")
    for name in "ABCDE":
        path = out / f"fig_{name}.png"
        width, height = _png_size(path)
        assert 600 <= width <= 4000 and 300 <= height <= 4000, (name, width, height)
        assert path.stat().st_size > 10_000


def test_quick_agreement_is_complete(quick):
    run, out = quick
    summary = run.summary()
    assert summary["not_computed"] == []
    # the quick set covers every table, and all of its counted formulation cells agree
    assert {"tab:modes", "tab:flutter", "tab:linear", "tab:romfom", "tab:basis",
            "tab:coupling", "power map", "text"} <= set(run.tables)
    assert summary["cells_total"] >= 170          # 175 distinct computed cells
    assert summary["mismatches"] == []
    assert summary["cells_agree"] == summary["cells_total"]
    # tab:coupling is normalisation-dependent: reported, counted apart from the above
    norm = summary["normalisation_dependent"]
    assert norm["cells_total"] >= 32
    assert all(c.kind == "normalisation-dependent" for c in run.tables["tab:coupling"].cells)
    report = (out / "REPORT.md").read_text()
    assert "normalisation-dependent" in report
    last = report[report.rindex("## Agreement"):]
    m = re.search(r"(\d+) of (\d+) cells agree with the paper to its printed digits", last)
    assert m and int(m.group(1)) == int(m.group(2)) == summary["cells_total"]
    # every cell shown but not counted is listed with its reason
    for c in run.cells:
        if not c.counted:
            assert f"{c.table} / {c.name}: " in last and c.why in last


def test_tables_written_as_markdown_and_csv(quick):
    run, out = quick
    flutter = run.tables["tab:flutter"]
    with (out / "tab_flutter.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(flutter.cells) == 40
    for row, cell in zip(rows, flutter.cells):
        assert row["paper"] == cell.paper
        assert float(row["computed"]) == cell.computed
        assert float(row["difference"]) == pytest.approx(cell.computed - float(cell.paper))
    assert (out / "tab_flutter.md").read_text().count("\n| plunge") + \
        (out / "tab_flutter.md").read_text().count("\n| pitch") == 40
    # every printed cell of tab:flutter is in the table, in the paper's order
    printed = [v for row in load()["tab:flutter"]["rows"] for v in row["u_star_flutter"]]
    assert [c.paper for c in flutter.cells] == printed


def _lines(fig):
    return {line.get_gid(): line for ax in fig.axes for line in ax.get_lines()}


def test_figures_plot_the_computed_data(quick):
    run, _ = quick
    f = run.figures
    # Fig. A: curves are the tab:flutter cells, the baseline is the computed one
    lines = _lines(FIGURES["A"](f["A"]))
    cells = {c.name: c.computed for c in run.tables["tab:flutter"].cells}
    for curve in f["A"]["curves"]:
        line = lines[f"{curve['mounting']} chi={curve['chi']:.2f}"]
        np.testing.assert_array_equal(line.get_xdata(), curve["r"])
        np.testing.assert_array_equal(line.get_ydata(), curve["u_star_flutter"])
        for r, u in zip(curve["r"], curve["u_star_flutter"]):
            assert cells[f"{curve['mounting']} chi={curve['chi']:.2f} r={r:g}"] == u
    assert set(lines["baseline"].get_ydata()) == {f["A"]["baseline"]}

    # Fig. B: the meshes carry the computed power, masked exactly where no cycle
    fig = FIGURES["B"](f["B"])
    meshes = {m.get_gid(): m for ax in fig.axes for m in ax.collections}
    for m in f["B"]["maps"]:
        arr = meshes[f"{m['mounting']} power"].get_array()
        np.testing.assert_array_equal(np.ma.getmaskarray(arr).ravel(), np.isnan(m["power_ref"]).ravel())
        np.testing.assert_array_equal(arr.compressed(), m["power_ref"][~np.isnan(m["power_ref"])])
        opt = _lines(fig)[f"{m['mounting']} optimum"]
        assert opt.get_xdata()[0] == m["optimum"]["r"]
    plunge = next(m for m in f["B"]["maps"] if m["mounting"] == "plunge")
    best = [c for c in run.tables["power map"].cells if c.name.startswith("power_map_plunge_max ")]
    assert np.nanmax(plunge["power_ref"]) == best[0].computed

    # Fig. C: amplitudes and errors are the tab:romfom cells; Hopf points from tab:linear
    lines = _lines(FIGURES["C"](f["C"]))
    romfom = {c.name: c.computed for c in run.tables["tab:romfom"].cells}
    for t, name in (("expand", "Eq. (aexp)"), ("reproject", "Eq. (areproj)")):
        y = lines[f"{t} error alpha"].get_ydata()
        np.testing.assert_array_equal(y, f["C"]["errors"][t]["alpha"])
        for u, e in zip(f["C"]["u_star"], y):
            assert romfom[f"U*={u:.2f} {name} alpha [%]"] == e
        assert lines[f"hopf {t}"].get_xdata()[0] == f["C"]["hopf"][t]
    np.testing.assert_array_equal(lines["nfom alpha"].get_ydata(), f["C"]["nfom"]["alpha"])

    # Fig. D: every trace is the computed history
    lines = _lines(FIGURES["D"](f["D"]))
    for phase in ("growth", "settled"):
        for model in ("nfom", "nrom"):
            for key in ("alpha_deg", "delta_deg", "v"):
                line = lines[f"{phase} {model} {key}"]
                np.testing.assert_array_equal(line.get_xdata(), f["D"][phase][model]["t"])
                np.testing.assert_array_equal(line.get_ydata(), f["D"][phase][model][key])

    # Fig. E: the branch (growth rate = the tab:linear cells at the table speeds)
    lines = _lines(FIGURES["E"](f["E"]))
    branch = f["E"]["branch"]
    linear = {c.name: c.computed for c in run.tables["tab:linear"].cells}
    for t, name in (("fom", "FOM"), ("expand", "ROM Eq. (aexp)"), ("reproject", "ROM Eq. (areproj)")):
        np.testing.assert_array_equal(lines[f"{t} growth rate"].get_ydata(), branch[t].real)
        np.testing.assert_array_equal(lines[f"{t} frequency"].get_ydata(), branch[t].imag)
        for u, g in zip(branch["u_star"], branch[t].real):
            assert linear[f"U*={u:.2f} {name}"] == pytest.approx(g, abs=1e-12)
    np.testing.assert_array_equal(lines["nfom lco alpha"].get_ydata(), f["C"]["nfom"]["alpha"])


def test_a_cell_not_computed_counts_against_the_agreement():
    run = PaperRun(quick=True)
    table = run.table("tab:x", "a table")
    table.add("computed", "1.00", 1.001)
    table.add("missing", "2.00", None)
    summary = run.summary()
    assert summary["cells_total"] == 2 and summary["cells_agree"] == 1
    assert [m["cell"] for m in summary["mismatches"]] == ["missing"]
    assert summary["not_computed"] == ["tab:x / missing"]


def test_cell_agreement_rules():
    assert Cell("t", "c", "6.3246", 6.324592).agrees
    assert not Cell("t", "c", "6.3246", 6.32466).agrees
    assert not Cell("t", "c", "6.3246", None).agrees
    assert Cell("t", "c", "1.8e-15", 1.2e-15, bound=True).agrees
    assert not Cell("t", "c", "1.8e-15", 2.0e-15, bound=True).agrees
    assert Cell("t", "c", "+46.39", 46.3938).difference == pytest.approx(0.0038)


def test_cli_json_contract(quick, tmp_path, monkeypatch, capsys):
    run, _ = quick
    monkeypatch.setattr(paper, "reproduce", lambda quick, **kw: run)
    assert main(["paper", "--out", str(tmp_path / "out"), "--quick", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"cells_total", "cells_agree", "mismatches", "wall_s", "quick",
            "normalisation_dependent", "not_computed", "cells"} <= set(payload)
    assert payload["cells_total"] == run.summary()["cells_total"]
    # every cell is listed; the counted formulation ones are what cells_total counts
    assert len(payload["cells"]) == len(run.cells) == payload["cells_shown"]
    for cell in payload["cells"]:
        assert {"table", "name", "printed", "computed", "agrees", "counted"} <= set(cell)
        assert ("why" in cell) == (not cell["counted"])
    form = [c for c in payload["cells"] if c["kind"] == "formulation" and c["counted"]]
    assert len(form) == payload["cells_total"] and sum(c["agrees"] for c in form) == payload["cells_agree"]
    assert sum(payload["uncounted"].values()) == sum(not c["counted"] for c in payload["cells"])
    assert (tmp_path / "out" / "REPORT.md").is_file()


def test_cli_bad_out_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["paper", "--out", str(blocker / "sub"), "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"harvester-sim paper: error: cannot write --out {blocker / 'sub'}")
    assert "is a file, not a folder" in err and "\n" not in err


# ---------------------------------------------------------------- the count is honest

def _node(value: float) -> bool:
    """A grid node (a speed, a coupling, a count): equal values there are different
    quantities, so the distinctness check skips them."""
    return abs(value * 100 - round(value * 100)) < 1e-9


def _check_counting(run):
    cells = run.cells
    for c in cells:
        assert c.counted == (c.why is None)
        if c.uncounted == "repeat":
            # a repeat is the quantity it names (up to the sign the paper prints it with)
            original = c.original
            assert original.counted and original is not c
            assert abs(c.computed) == pytest.approx(abs(original.computed), rel=1e-9), c.name
        elif not c.counted:
            assert c.why.startswith(("input: ", "definition: ")), c.why
    # no quantity is counted twice: every counted value that is not a grid node is distinct
    counted = [c for c in cells if c.counted and c.computed is not None and not _node(c.computed)]
    for i, a in enumerate(counted):
        for b in counted[i + 1:]:
            assert abs(a.computed) != pytest.approx(abs(b.computed), rel=1e-9), \
                f"{a.table} / {a.name} and {b.table} / {b.name} are one quantity: mark the repeat"
    summary = run.summary()
    form = [c for c in cells if c.counted and c.kind == "formulation"]
    assert summary["cells_total"] == len(form) and summary["cells_agree"] == sum(c.agrees for c in form)
    return summary


def test_quick_count_is_of_distinct_computed_cells(quick):
    run, _ = quick
    _check_counting(run)
    # what the issue named: read-back, input, definition and repeated cells are not counted
    text = run.tables["text"]
    for key, why in (("pitch_flutter_max_chi", "input"), ("pitch_flutter_shift_r100_r", "input"),
                     ("transducer_pole_uncoupled", "definition"), ("circuit_lambda", "definition"),
                     ("critical_pair_s_re", "repeat"), ("retained_eigenvalue_re_uref", "repeat")):
        cell = next(c for c in text.cells if c.name.startswith(key + " "))
        assert cell.uncounted == why, key
    at_r = next(c for c in text.cells if c.name.startswith("pitch_flutter_max at the paper's r"))
    assert at_r.uncounted == "input"
    # the growth rate at U*_ref is counted once, in tab:modes, though printed in six cells
    crit = run.tables["tab:modes"].cells[0]
    assert crit.counted and crit.name == "critical +0.02009 ± 0.07377i: Re"
    same = [c for c in run.cells if c.computed is not None
            and c.computed == pytest.approx(crit.computed, rel=1e-9)]
    assert len(same) == 6 and [c for c in same if c.counted] == [crit]


@pytest.fixture(scope="module")
def full():
    return reproduce(quick=False)


@pytest.mark.slow
def test_full_count_is_of_distinct_computed_cells_and_the_docs_say_so(full):
    summary = _check_counting(full)
    mismatched = {(m["table"], m["cell"].split(" (sec")[0]) for m in summary["mismatches"]}
    assert mismatched == {("text", "pitch_flutter_max"), ("text", "pitch_flutter_max_r"),
                          ("text", "cost_simulated_time_ratio_expand"),
                          ("text", "cost_simulated_time_ratio_reproject"),
                          ("power map", "power_map_pitch_cells_converged"),
                          ("power map", "power_map_pitch_cells_linearly_stable")}
    assert all(m["note"] for m in summary["mismatches"])        # each with its analysis
    power = {c.name.split(" (sec")[0]: c for c in full.tables["power map"].cells}
    assert power["power_map_pitch_cells"].uncounted == "input"
    assert power["power_map_pitch_cells_masked"].uncounted == "definition"
    page = (Path(__file__).resolve().parent.parent / "doc" / "validation.md").read_text()
    section = page[page.index("## How close to the paper"):]
    section = section[:section.index("\n## ", 3)]
    norm = summary["normalisation_dependent"]
    form = [c for c in full.cells if c.kind == "formulation"]
    for number in (f"{summary['cells_agree']} of {summary['cells_total']}",
                   f"{len(form)} cells", f"{norm['cells_agree']} of {norm['cells_total']}"):
        assert number in section, number
