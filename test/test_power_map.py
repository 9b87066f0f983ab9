"""Power maps at U* = 7 against Section 5.3 of the paper, the executors (local processes,
a local Dask cluster) and the `harvester-sim power-map` contract."""
from __future__ import annotations

import csv
import json

import pytest

from harvester_sim.cli.main import main
from harvester_sim.paper_values import printed
from harvester_sim.studies.executors import executor_for
from harvester_sim.studies.power_map import DEFAULT_CHIS, DEFAULT_RS, power_map


@pytest.fixture(scope="module")
def maps():
    return {m: power_map(7.0, m) for m in ("plunge", "pitch")}


def test_default_grid():
    assert len(DEFAULT_RS) == 13 and len(DEFAULT_CHIS) == 8
    assert DEFAULT_RS[0] == pytest.approx(0.1) and DEFAULT_RS[-1] == pytest.approx(100.0)
    assert min(DEFAULT_CHIS) == 0.05 and max(DEFAULT_CHIS) == 1.0 and 0.2 in DEFAULT_CHIS
    # an input, not a result: the paper states its r grid and 104 cells, so the chi grid
    # (not stated) has eight couplings
    assert printed("text", "power_map_pitch_cells").value == len(DEFAULT_RS) * len(DEFAULT_CHIS)


def test_optima_and_ratio(maps):
    for mounting in ("plunge", "pitch"):
        best = maps[mounting]["optimum"]
        assert printed("text", f"power_map_{mounting}_max").agrees(best["mean_power_ref"])
        assert printed("text", f"power_map_{mounting}_max_chi").agrees(best["chi"])
        assert printed("text", f"power_map_{mounting}_max_r").agrees(best["r"])
    ratio = maps["plunge"]["optimum"]["mean_power_ref"] / maps["pitch"]["optimum"]["mean_power_ref"]
    assert printed("text", "power_map_plunge_pitch_ratio").agrees(ratio)


def test_unconverged_pitch_cell_and_masking(maps):
    cells = maps["pitch"]["cells"]
    chi = printed("text", "power_map_unconverged_cell_chi")
    r = printed("text", "power_map_unconverged_cell_r")
    cell = next(c for c in cells if chi.agrees(c["chi"]) and r.agrees(c["r"]))
    assert cell["status"] == "unconverged" and cell["blocks"] == 40
    assert printed("text", "power_map_unconverged_cell_growth_rate").agrees(cell["growth_rate"])
    assert maps["pitch"]["counts"]["unconverged"] == printed("text",
                                                             "power_map_pitch_cells_unconverged").value
    for c in cells:
        # masked: no power, never a low number; decayed cells are exactly the stable ones
        assert (c["mean_power_ref"] is None) == (c["status"] != "converged")
        assert (c["status"] == "decayed") == (c["growth_rate"] < 0)
    assert all(c["status"] == "converged" for c in maps["plunge"]["cells"])


SMALL = {"chis": [0.2, 1.0], "rs": [0.5623413251903491, 10.0]}


def _small(executor=None, **kw):
    return power_map(7.0, "pitch", executor=executor, **SMALL, **kw)


def test_process_pool_gives_the_same_cells():
    reference = _small()
    with executor_for(workers=2) as executor:
        assert executor is not None
        assert _small(executor, chunks=3)["cells"] == reference["cells"]
    assert [c["status"] for c in reference["cells"]] == ["converged", "decayed"] * 2


def test_dask_cluster_gives_the_same_cells():
    distributed = pytest.importorskip("distributed")
    reference = _small()
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        with executor_for(dask=cluster.scheduler_address) as executor:
            done = []
            result = _small(executor, chunks=2, progress=lambda d, n: done.append((d, n)))
    assert result["cells"] == reference["cells"]
    assert done[-1] == (4, 4)


def test_cli_power_map(tmp_path, capsys):
    out_csv, out_png = tmp_path / "map.csv", tmp_path / "map.png"
    code = main(["power-map", "--mounting", "pitch", "--u-star", "7", "--chi", "0.2", "1.0",
                 "--r", "0.5623413251903491", "10", "--workers", "1", "--out", str(out_csv),
                 "--plot", str(out_png), "--json"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload) >= {"cells", "optimum"}
    assert len(payload["cells"]) == 4
    for cell in payload["cells"]:
        assert set(cell) >= {"chi", "r", "status", "mean_power_ref"}
    assert payload["optimum"]["chi"] == 1.0 and set(payload["optimum"]) >= {"chi", "r", "mean_power_ref"}
    rows = list(csv.DictReader(out_csv.open()))
    assert [r["status"] for r in rows] == ["converged", "decayed"] * 2
    assert rows[1]["mean_power_ref"] == "" and float(rows[0]["mean_power_ref"]) > 0
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # text mode prints the optimum
    assert main(["power-map", "--mounting", "pitch", "--chi", "1.0", "--r", "0.5623413251903491",
                 "--workers", "1"]) == 0
    assert "optimum: 2.0907e-05 at chi = 1" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--r", "-1"], "--r must be"), (["--mounting", "none"], "needs a harvester"),
    (["--dask", "nonsense"], "tcp://host:port"), (["--workers", "0"], "workers"),
    (["--out", "/nonexistent/dir/map.csv", "--chi", "1", "--r", "1"], "cannot write"),
])
def test_cli_power_map_bad_input(capsys, argv, message):
    code = main(["power-map", "--workers", "1", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert message in err and len(err.strip().splitlines()) == 1
