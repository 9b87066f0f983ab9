"""animate and snapshot: frames read back, the drawn trailing edge against the geometry.

The log is written here with known states (McapLogger and the node's message builders),
so the state at every frame time is known exactly; a frame is read back from the GIF
(Pillow) and the flap's trailing edge is found in its pixels: the pixel of the flap (fill
or outline colour) farthest from the hinge. It must sit where the geometry function puts the trailing edge of the logged
state at that instant, mapped through the figure's fixed layout.
"""
from __future__ import annotations

import json
import math
import sys

import numpy as np
import pytest
from PIL import Image

pytest.importorskip("rclpy")

from harvester_sim.cli.main import main  # noqa: E402
from harvester_sim.logs.run_data import load_run  # noqa: E402
from harvester_sim.model.geometry import FLAP_COLOUR, FLAP_EDGE_COLOUR, section_geometry  # noqa: E402
from harvester_sim.plots.animation import SIZE, RunFigure, frame_times  # noqa: E402

DT = 0.02           # s between logged states
SPAN = 10.0         # s of log
CHANGE_AT = 5.0     # mounting plunge -> pitch, U* 7 -> 7.5


def states_at(t, model):
    """Known, distinct motions of the two models (not a physical solution)."""
    sign = 1.0 if model == "nfom" else -1.0
    x = np.zeros((len(t), 15))
    x[:, 0] = 0.15 * sign * np.sin(2 * np.pi * t / 2.0)
    x[:, 1] = 0.20 * np.sin(2 * np.pi * t / 3.0)
    x[:, 2] = 0.35 * sign * np.cos(2 * np.pi * t / 1.7)
    x[:, 14] = 0.1 * np.sin(2 * np.pi * t)
    return x


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    from harvester_sim.logs.writer import McapLogger
    from harvester_sim.ros import messages

    path = tmp_path_factory.mktemp("animation") / "run.mcap"
    config = {"model": "both", "u_star": 7.0, "mounting": "plunge", "chi": 0.2, "r": 1.0,
              "omega_alpha": 10.0, "dt": 0.05}
    log = McapLogger(path, config)
    t = DT * np.arange(1, int(SPAN / DT) + 1)
    x = {m: states_at(t, m) for m in ("nfom", "nrom")}
    for k, tk in enumerate(t):
        if abs(tk - CHANGE_AT) < DT / 2:
            log.write("/parameter_events", messages.parameter_event(
                "/harvester_sim", {"mounting": "pitch", "u_star": 7.5}, tk), messages.sim_ns(tk))
        for m in ("nfom", "nrom"):
            log.write(f"/{m}/state", messages.state(x[m][k], None, 70.0 * tk, tk),
                      messages.sim_ns(tk))
    log.close()
    assert log.error is None
    return path


def section_box(figure, model):
    """(column0, row0, column1, row1) of ``model``'s section axes in the image."""
    box = figure.sections[model].ax.get_window_extent()
    height = figure.fig.canvas.get_width_height()[1]
    return int(box.x0), int(height - box.y1), int(box.x1), int(height - box.y0)


def flap_tip_pixel(frame: np.ndarray, hinge_px, box) -> np.ndarray:
    """The pixel of the drawn flap farthest from the hinge, inside the section axes
    ``box``: the connected region of fill- and outline-coloured pixels that holds the
    flap's fill (other artists can blend into similar colours elsewhere)."""
    from scipy import ndimage

    c0, r0, c1, r1 = box
    rgb = frame[r0:r1, c0:c1, :3].astype(float)
    fill = np.linalg.norm(rgb - np.array(FLAP_COLOUR[:3]) * 255, axis=2) < 30
    edge = np.linalg.norm(rgb - np.array(FLAP_EDGE_COLOUR[:3]) * 255, axis=2) < 60
    assert np.count_nonzero(fill) > 50, "no flap drawn"
    labels, _ = ndimage.label(fill | edge, structure=np.ones((3, 3)))
    flap = np.bincount(labels[fill]).argmax()
    rows, cols = np.nonzero(labels == flap)
    pts = np.column_stack([cols + c0, rows + r0]).astype(float)
    return pts[np.argmax(np.linalg.norm(pts - hinge_px, axis=1))]


def read_frames(path):
    with Image.open(path) as im:
        size, frames = im.size, []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")))
    return size, frames


def test_animation_frames_and_the_drawn_trailing_edge(run_log, tmp_path):
    out = tmp_path / "run.gif"
    assert main(["animate", str(run_log), "--out", str(out), "--from", "2", "--to", "6",
                 "--fps", "10", "--json"]) == 0
    size, frames = read_frames(out)
    times = frame_times(2.0, 6.0, 10.0, 1.0)
    assert len(frames) == len(times) == 41 and size == SIZE
    with Image.open(out) as im:
        assert im.info["duration"] == 100 and im.info["loop"] == 0

    run = load_run(run_log)
    figure = RunFigure(run, (2.0, 6.0))        # the same fixed layout as every frame
    checked = deflected = 0
    for k, t in enumerate(times):
        for model in ("nfom", "nrom"):
            x = run.models[model]["x"][run.index_at(model, t)]
            np.testing.assert_allclose(x[:3], states_at(np.array([round(t / DT) * DT]), model)[0, :3],
                                       atol=1e-12)
            g = section_geometry(x, "plunge")
            hinge, te = figure.pixel(model, [g.hinge, g.trailing_edge])
            found = flap_tip_pixel(frames[k], hinge, section_box(figure, model))
            assert np.linalg.norm(found - te) < 3.0, (k, model, found, te)
            # the check discriminates: where the flap is well deflected, the trailing edge
            # the state would have without its flap angle is far off
            if abs(x[2]) > 0.15:
                flat = section_geometry(np.r_[x[:2], 0.0, x[3:]], "plunge").trailing_edge
                assert np.linalg.norm(found - figure.pixel(model, flat)) > 8.0
                deflected += 1
            checked += 1
    figure.close()
    assert checked == 2 * len(times) and deflected > 30


def test_snapshot_after_a_change_of_mounting(run_log, tmp_path):
    out = tmp_path / "frame.png"
    assert main(["snapshot", str(run_log), "--at", "7.5", "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size == SIZE
        frame = np.asarray(im.convert("RGB"))
    run = load_run(run_log)
    assert run.case_at(7.5)["mounting"] == "pitch" and run.case_at(4.0)["mounting"] == "plunge"
    assert run.case_at(7.5)["u_star"] == 7.5
    figure = RunFigure(run, (7.5, 7.5))
    figure.draw(7.5)
    x = run.models["nfom"]["x"][run.index_at("nfom", 7.5)]
    g = section_geometry(x, "pitch")
    # the transducer is drawn on its new degree of freedom
    drawn = np.column_stack(figure.sections["nfom"].transducer.get_data())
    np.testing.assert_allclose(drawn, g.transducer, atol=1e-12)
    hinge, te = figure.pixel("nfom", [g.hinge, g.trailing_edge])
    found = flap_tip_pixel(frame, hinge, section_box(figure, "nfom"))
    assert np.linalg.norm(found - te) < 3.0
    figure.close()


def test_speed_and_frame_count(run_log, tmp_path):
    out = tmp_path / "fast.gif"
    assert main(["animate", str(run_log), "--out", str(out), "--from", "1", "--to", "9",
                 "--fps", "5", "--speed", "4"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 11 == len(frame_times(1, 9, 5, 4))


def test_mp4_without_ffmpeg_names_gif(run_log, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    assert main(["animate", str(run_log), "--out", str(tmp_path / "run.mp4")]) == 2
    err = capsys.readouterr().err.strip()
    assert "ffmpeg" in err and "run.gif" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "run.mp4").exists()


def test_mp4_frames_go_to_ffmpeg(run_log, tmp_path, monkeypatch):
    """A stand-in ffmpeg records what it is given: raw RGB frames of the right size."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    fake = bin_dir / "ffmpeg"
    fake.write_text(f"#!{sys.executable}\nimport json, sys\ndata = sys.stdin.buffer.read()\n"
                    "open(sys.argv[-1], 'w').write(json.dumps({'bytes': len(data), "
                    "'args': sys.argv[1:]}))\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(bin_dir))
    out = tmp_path / "run.mp4"
    assert main(["animate", str(run_log), "--out", str(out), "--from", "3", "--to", "4",
                 "--fps", "20"]) == 0
    record = json.loads(out.read_text())
    frames = len(frame_times(3, 4, 20, 1))
    assert record["bytes"] == frames * SIZE[0] * SIZE[1] * 3
    args = record["args"]
    assert args[args.index("-s") + 1] == f"{SIZE[0]}x{SIZE[1]}" and args[args.index("-r") + 1] == "20"
    assert "rgb24" in args and "yuv420p" in args


@pytest.mark.parametrize("extra, word", [
    (["--from", "20"], "holds states from"), (["--from", "5", "--to", "4"], "must be after"),
    (["--fps", "0"], "--fps"), (["--speed", "-1"], "--speed"), (["--window", "0"], "--window"),
    (["--from", "nan"], "--from")])
def test_bad_animation_input_is_one_line(run_log, tmp_path, capsys, extra, word):
    assert main(["animate", str(run_log), "--out", str(tmp_path / "a.gif"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert word in err and len(err.splitlines()) == 1, err


def test_bad_paths_are_one_line(run_log, tmp_path, capsys):
    assert main(["animate", str(run_log), "--out", str(tmp_path / "a.avi")]) == 2
    assert ".gif or .mp4" in capsys.readouterr().err
    assert main(["snapshot", str(run_log), "--at", "1", "--out", str(tmp_path / "a.jpg")]) == 2
    assert ".png" in capsys.readouterr().err
    assert main(["snapshot", str(tmp_path / "missing.mcap"), "--at", "1",
                 "--out", str(tmp_path / "a.png")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_frame_times_are_exact_multiples():
    t = frame_times(0.0, 1.0, 25.0, 1.0)
    assert len(t) == 26 and t[-1] == pytest.approx(1.0) and math.isclose(t[1], 0.04)
    assert len(frame_times(0.0, 0.999, 25.0, 1.0)) == 25
