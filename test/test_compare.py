"""The offline comparison and the log summary: a `model: both` log through
U* = 6.8 -> 7.0 -> 7.5 (Eq. (areproj)) against tab:romfom, the two-log form, bad input."""
from __future__ import annotations

import json

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("mcap")

from _cli import in_process  # noqa: E402
from _runlog import paper_schedule, write_run_log  # noqa: E402
from harvester_sim.cli.main import main  # noqa: E402
from harvester_sim.paper_values import Printed, load  # noqa: E402

QUANTITIES = ("alpha", "xi", "delta", "v", "mean_power")


_cli = in_process


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory):
    """The library marched through the node's schedule and logged in the node's layout."""
    path = tmp_path_factory.mktemp("romfom") / "both.mcap"
    info = write_run_log(path, paper_schedule(), extra_topics=False)
    return path, info


def _rows():
    return {Printed(row["u_star"]).value: row for row in load()["tab:romfom"]["rows"]}


@pytest.fixture(scope="module")
def compared(paper_log, tmp_path_factory):
    """`harvester-sim compare both.mcap --json --plot compare.png`: the JSON and the PNG."""
    import io
    from contextlib import redirect_stdout
    png = tmp_path_factory.mktemp("plot") / "compare.png"
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["compare", str(paper_log[0]), "--json", "--plot", str(png)]) == 0
    return json.loads(buf.getvalue()) | {"png": png}


def test_both_log_reproduces_tab_romfom(compared):
    rows = _rows()
    segments = compared["segments"]
    assert [s["u_star"] for s in segments] == [6.8, 7.0, 7.5]
    for s in segments:
        assert s["status"] == "settled"
        assert (s["chi"], s["r"], s["mounting"]) == (0.2, 1.0, "plunge")
        row = rows[s["u_star"]]
        assert Printed(row["alpha_nfom_deg"]).agrees(s["nfom"]["alpha_deg"])
        for q in QUANTITIES:
            if (s["u_star"], q) == (7.5, "mean_power"):
                continue                       # see the xfail below
            assert Printed(row["reproject"][q]).agrees(s["errors"][q]), (s["u_star"], q)


@pytest.mark.xfail(strict=True, reason=(
    "the printed -28.32 is the paper's sample mean over block 3 of a march from rest, "
    "-28.3165, next to the rounding edge; the time average over the settled cycle, which "
    "the logs give whatever the window, is -28.314 (-28.31)"))
def test_power_error_at_7_50(compared):
    s = compared["segments"][2]
    assert Printed(_rows()[7.5]["reproject"]["mean_power"]).agrees(s["errors"]["mean_power"])


def test_json_contract_and_plot(compared):
    png = compared["png"]
    assert png.stat().st_size > 10_000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for s in compared["segments"]:
        assert {"u_star", "r", "chi", "mounting", "status", "nfom", "errors"} <= set(s)
        assert set(s["nfom"]) >= {"alpha_deg", "xi", "delta_deg", "v", "mean_power", "period"}
        assert set(s["errors"]) >= {"alpha", "xi", "delta", "v", "mean_power", "period"}


def _split(both, tmp_path):
    """The NFOM and the NROM halves of a `model: both` log as two single-model logs."""
    from harvester_sim.logs import McapLogger, read_log
    log = read_log(both)
    paths = {}
    for model in ("nfom", "nrom"):
        paths[model] = tmp_path / f"{model}.mcap"
        with McapLogger(paths[model], {**log.config, "model": model}) as out:
            for topic in log.topic_channels():
                if topic.startswith(f"/{model}/") or topic == "/parameter_events":
                    out.add_channel(topic.replace(f"/{model}", ""), log.type_of(topic))
            for cid, t, _, data in log.select():
                topic = log.channels[cid].topic
                if topic.startswith(f"/{model}/") or topic == "/parameter_events":
                    out.write_serialized(topic.replace(f"/{model}", ""), data, t)
    return paths


def test_two_logs_give_the_same_result(paper_log, compared, tmp_path, capsys):
    paths = _split(paper_log[0], tmp_path)
    code, out, _ = _cli(capsys, "compare", str(paths["nrom"]), str(paths["nfom"]), "--json")
    assert code == 0
    assert json.loads(out)["segments"] == compared["segments"]


@pytest.fixture(scope="module")
def short_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("short") / "short.mcap"
    info = write_run_log(path, [(6.2, 12000), (7.0, 3000)], record_every=10, omega_alpha=10.0)
    return path, info


def test_unsettled_and_decayed_segments_are_reported(short_log, capsys):
    code, out, _ = _cli(capsys, "compare", str(short_log[0]), "--json")
    assert code == 0
    decayed, short = json.loads(out)["segments"]
    assert decayed["u_star"] == 6.2 and decayed["status"] == "decayed"
    assert short["u_star"] == 7.0 and short["status"] == "unsettled"
    assert all(v is None for v in short["errors"].values())
    code, out, _ = _cli(capsys, "compare", str(short_log[0]))
    assert "unsettled" in out and "decayed" in out


def test_info_summary(short_log, capsys):
    path, info = short_log
    code, out, _ = _cli(capsys, "info", str(path), "--json")
    assert code == 0
    summary = json.loads(out)
    assert {t: s["count"] for t, s in summary["topics"].items()} == info["counts"]
    assert summary["complete"] and summary["config"]["model"] == "both"
    assert summary["duration_s"] == pytest.approx(
        (info["end_ns"] - summary["start_s"] * 1e9) * 1e-9, abs=1e-9)
    assert [e["changes"] for e in summary["parameter_timeline"]] == [{"u_star": 7.0}]
    code, out, _ = _cli(capsys, "info", str(path))
    assert code == 0 and "/nfom/state" in out and "u_star=7.0" in out


def test_bad_input_is_one_line_and_exit_2(short_log, tmp_path, capsys):
    from std_msgs.msg import Float64

    from harvester_sim.logs import McapLogger
    text = tmp_path / "notes.mcap"
    text.write_text("hello")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(short_log[0].read_bytes()[:30000])
    bare = tmp_path / "voltage_only.mcap"
    with McapLogger(bare, {"model": "both"}) as log:
        log.write("/voltage", Float64(data=1.0), 0)
    for path, message in ((text, "is not an MCAP file"), (cut, "is truncated"),
                          (bare, "no /state, /nfom/state or /nrom/state topic"),
                          (tmp_path / "missing.mcap", "cannot read")):
        code, out, err = _cli(capsys, "compare", str(path))
        assert code == 2 and out == ""
        assert err.count("\n") == 1 and message in err, err


@pytest.mark.ros
@pytest.mark.slow
def test_node_run_through_three_speeds_compares_like_tab_romfom(ros_env, tmp_path, capsys):
    """The sim node itself, `model: both`, U* = 6.8 -> 7.0 -> 7.5 set over ROS while it runs
    as fast as possible, its log compared offline."""
    from ros_harness import run_schedule

    path = tmp_path / "runs" / "both.mcap"
    # omega_alpha 1: 1 tau = 1/U* s, so sample_rate 70 Hz is about every 2 steps; each
    # segment runs at least tau_span from the first report of its U*
    run_schedule(ros_env, tmp_path, {"model": "both", "u_star": 6.8, "treatment": "reproject",
                                     "real_time_factor": 0.0, "sample_rate": 70.0,
                                     "omega_alpha": 1.0},
                 [(6.8, 3000.0), (7.0, 2500.0), (7.5, 2500.0)], path, timeout=300)
    code, out, _ = _cli(capsys, "compare", str(path), "--json")
    assert code == 0
    segments = json.loads(out)["segments"]
    rows = _rows()
    assert [s["u_star"] for s in segments] == [6.8, 7.0, 7.5]
    for s in segments:
        assert s["status"] == "settled", s
        assert Printed(rows[s["u_star"]]["alpha_nfom_deg"]).agrees(s["nfom"]["alpha_deg"])
        for q in QUANTITIES:
            if (s["u_star"], q) != (7.5, "mean_power"):      # see test_power_error_at_7_50
                assert Printed(rows[s["u_star"]]["reproject"][q]).agrees(s["errors"][q]), \
                    (s["u_star"], q, s["errors"][q])
