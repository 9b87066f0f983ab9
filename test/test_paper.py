"""harvester-sim paper (issue 7): the quick run, its files, its agreement count, and the
figure data (the curves drawn are the computed ones, checked on the Figure objects)."""
from __future__ import annotations

import csv
import json
import re
import struct

import numpy as np
import pytest

from harvester_sim.cli.main import main
from harvester_sim.paper_values import load
from harvester_sim.plots import FIGURES
from harvester_sim.studies import paper
from harvester_sim.studies.cells import Cell
from harvester_sim.studies.paper import PaperRun, reproduce
from harvester_sim.studies.paper_report import write_report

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
    assert run.not_computed == []
    # the quick set covers every table, and all of its formulation cells agree
    assert {"tab:modes", "tab:flutter", "tab:linear", "tab:romfom", "tab:basis",
            "tab:coupling", "power map", "text"} <= set(run.tables)
    assert summary["cells_total"] >= 200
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
    cells = {c.cell: c.computed for c in run.tables["tab:flutter"].cells}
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
    best = [c for c in run.tables["power map"].cells if c.cell.startswith("power_map_plunge_max ")]
    assert np.nanmax(plunge["power_ref"]) == best[0].computed

    # Fig. C: amplitudes and errors are the tab:romfom cells; Hopf points from tab:linear
    lines = _lines(FIGURES["C"](f["C"]))
    romfom = {c.cell: c.computed for c in run.tables["tab:romfom"].cells}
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
    linear = {c.cell: c.computed for c in run.tables["tab:linear"].cells}
    for t, name in (("fom", "FOM"), ("expand", "ROM Eq. (aexp)"), ("reproject", "ROM Eq. (areproj)")):
        np.testing.assert_array_equal(lines[f"{t} growth rate"].get_ydata(), branch[t].real)
        np.testing.assert_array_equal(lines[f"{t} frequency"].get_ydata(), branch[t].imag)
        for u, g in zip(branch["u_star"], branch[t].real):
            assert linear[f"U*={u:.2f} {name}"] == pytest.approx(g, abs=1e-12)
    np.testing.assert_array_equal(lines["nfom lco alpha"].get_ydata(), f["C"]["nfom"]["alpha"])


def test_missing_study_is_reported_not_faked(monkeypatch):
    monkeypatch.setattr(paper, "_module", lambda name: None)
    run = PaperRun(quick=True)
    paper.romfom_part(run, {})
    cells = run.tables["tab:romfom"].cells
    assert cells and all(c.computed is None and not c.agrees for c in cells)
    assert run.tables["tab:romfom"].missing == [f"not computed: {paper.ROMFOM_WHAT}"]
    summary = run.summary()
    assert summary["cells_agree"] == 0 and len(summary["mismatches"]) == summary["cells_total"]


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
    assert {"cells_total", "cells_agree", "mismatches", "wall_s"} <= set(payload)
    assert payload["cells_total"] == run.summary()["cells_total"]
    assert (tmp_path / "out" / "REPORT.md").is_file()


def test_cli_bad_out_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["paper", "--out", str(blocker / "sub"), "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("harvester-sim paper: error: cannot write the report") and "\n" not in err
