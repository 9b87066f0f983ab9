"""config/foxglove_layout.json: the layout format Foxglove exports and imports, checked
against the node's topics and message fields.

The format (LayoutData: configById, globalVariables, userNodes, playbackConfig and a
react-mosaic tree of panel ids "Type!id") and the panel configurations follow the open
source of the Foxglove Studio lineage (Lichtblick: panels/index.ts, Plot/utils/config.ts,
ThreeDeeRender/IRenderer.ts, camera.ts, DiagnosticSummary/types.ts).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from harvester_sim.ros.messages import JOINTS  # noqa: E402
from harvester_sim.ros.node import TOPICS  # noqa: E402

LAYOUT = Path(__file__).resolve().parent.parent / "config" / "foxglove_layout.json"
PANEL_TYPES = {"3D", "Plot", "Parameters", "RawMessages", "DiagnosticSummary", "Tab"}
NODE_TOPICS = {name: kind for name, kind in TOPICS} | {"markers": None}


@pytest.fixture(scope="module")
def layout():
    return json.loads(LAYOUT.read_text())


def leaves(node, panels):
    if node is None:
        return []
    if isinstance(node, str):
        out = [node]
        for tab in panels.get(node, {}).get("tabs", []):
            out += leaves(tab.get("layout"), panels)
        return out
    assert node["direction"] in ("row", "column")
    return leaves(node["first"], panels) + leaves(node["second"], panels)


def topic_kind(topic: str):
    """(message class or None for markers, per-model) of a node topic, else KeyError."""
    from visualization_msgs.msg import MarkerArray
    m = re.fullmatch(r"/(?:(nfom|nrom)/)?(\w+)", topic)
    kind = NODE_TOPICS[m.group(2)]
    return kind or MarkerArray


def test_the_layout_is_a_foxglove_layout(layout):
    assert set(layout) == {"configById", "globalVariables", "userNodes", "playbackConfig",
                           "layout"}
    panels = layout["configById"]
    used = leaves(layout["layout"], panels)
    assert sorted(used) == sorted(panels), "every panel placed exactly once"
    assert {p.split("!")[0] for p in panels} == PANEL_TYPES


def test_the_3d_panel_shows_the_markers_side_on(layout):
    (panel,) = [c for p, c in layout["configById"].items() if p.startswith("3D!")]
    assert set(panel["topics"]) == {"/markers", "/nfom/markers", "/nrom/markers"}
    assert all(t["visible"] for t in panel["topics"].values())   # marker topics default off
    assert panel["followTf"] == "harvester"
    cam = panel["cameraState"]
    # Foxglove's orbit camera: position from (distance, phi, -thetaOffset) as three.js
    # spherical coordinates, turned +90 deg about X; it looks at targetOffset
    phi, theta, d = math.radians(cam["phi"]), -math.radians(cam["thetaOffset"]), cam["distance"]
    sx, sy, sz = d * math.sin(phi) * math.sin(theta), d * math.cos(phi), d * math.sin(phi) * math.cos(theta)
    position = (sx, -sz, sy)
    assert position[1] == pytest.approx(-d) and abs(position[0]) < 1e-9 and abs(position[2]) < 1e-9
    # both sections (NFOM at x = 0, NROM at x = 3) in view
    assert 0.0 < cam["targetOffset"][0] < 3.0 and cam["perspective"]
    grid = panel["layers"]["grid"]
    assert grid["layerId"] == "foxglove.Grid" and grid["rotation"] == [90, 0, 0]


def test_plots_read_real_fields_of_the_nodes_topics(layout):
    plots = {p: c for p, c in layout["configById"].items() if p.startswith("Plot!")}
    assert set(plots) == {"Plot!voltage", "Plot!power", "Plot!pitch"}
    for pid, config in plots.items():
        assert config["xAxisVal"] == "timestamp" and config["paths"]
        prefixes = set()
        for path in config["paths"]:
            assert path["enabled"] and path["timestampMethod"] in ("receiveTime", "headerStamp")
            topic, field = path["value"].split(".", 1)
            kind = topic_kind(topic)
            m = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", field)
            assert m.group(1) in kind.get_fields_and_field_types(), path
            if m.group(2) is not None:
                assert JOINTS[int(m.group(2))] == "pitch", path
            prefixes.add(topic.rsplit("/", 1)[0])
        assert prefixes == {"/nfom", "/nrom", ""}, pid    # NFOM and NROM together, or one


def test_the_other_panels(layout):
    panels = layout["configById"]
    summary = panels["DiagnosticSummary!harvester"]
    assert summary["topicToRender"] == "/diagnostics" and summary["minLevel"] == 0
    raw = {c["topicPath"] for p, c in panels.items() if p.startswith("RawMessages!")}
    assert raw == {"/lco", "/nfom/lco", "/nrom/lco"}
    for topic in raw:
        assert topic_kind(topic).__name__ == "DiagnosticStatus"
    assert any(p.startswith("Parameters!") for p in panels)
