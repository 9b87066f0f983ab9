"""The section markers: messages against the geometry, and the node publishing them.

The pose of a marker is applied here with the general quaternion rotation (not the
module's own formula), so a wrong axis or sign in the markers shows as a wrong outline.
"""
from __future__ import annotations

import numpy as np
import pytest

from ros_harness import probe, start  # noqa: F401 (fixtures)

rclpy = pytest.importorskip("rclpy")

from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from harvester_sim.model.geometry import outline, section_geometry  # noqa: E402
from harvester_sim.ros import markers as mk  # noqa: E402

CASE = {"u_star": 7.0, "mounting": "plunge", "chi": 0.2, "r": 1.0}


def rotation(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def placed(marker: Marker) -> np.ndarray:
    """The marker's points in its header frame, (n, 3)."""
    p = np.array([[pt.x, pt.y, pt.z] for pt in marker.points])
    o = marker.pose.position
    return p @ rotation(marker.pose.orientation).T + np.array([o.x, o.y, o.z])


def plane(xz) -> np.ndarray:
    """Drawing-plane points (n, 2) as (x, 0, z)."""
    xz = np.atleast_2d(xz)
    return np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]])


def state(xi, alpha, delta, v=0.0):
    x = np.zeros(15)
    x[:3], x[14] = (xi, alpha, delta), v
    return x


@pytest.mark.parametrize("mounting", ["plunge", "pitch", "flap"])
@pytest.mark.parametrize("xi, alpha, delta", [(0.13, 0.052, 0.0065), (-0.3, -0.4, 0.35),
                                              (0.0, 0.0, 0.0)])
def test_markers_draw_the_geometry(mounting, xi, alpha, delta):
    offset = (3.0, 0.0)
    builder = mk.SectionMarkers("nrom", frame_id="wing", offset=offset)
    x = state(xi, alpha, delta, v=0.04)
    array = builder.update(x, {**CASE, "mounting": mounting}, 12.345678901)
    g = section_geometry(x, mounting, offset=offset)
    m = {marker.id: marker for marker in array.markers}
    # the rigid parts: constant body shapes placed by the pose
    np.testing.assert_allclose(placed(m[mk.MAIN_EDGE])[:-1], plane(g.main_outline), atol=1e-12)
    np.testing.assert_allclose(placed(m[mk.FLAP_EDGE])[:-1], plane(g.flap_outline), atol=1e-12)
    fill = placed(m[mk.FLAP_FILL])
    tip = outline().flap_tip
    assert np.min(np.linalg.norm(fill - plane(g.trailing_edge), axis=1)) < 1e-12
    assert np.min(np.linalg.norm(placed(m[mk.MAIN_FILL]) - plane(g.leading_edge), axis=1)) < 1e-12
    assert len(fill) % 3 == 0 and placed(m[mk.FLAP_EDGE])[tip] == pytest.approx(plane(g.trailing_edge)[0])
    for mid, point in ((mk.ELASTIC_AXIS, g.elastic_axis), (mk.HINGE, g.hinge)):
        o = m[mid].pose.position
        np.testing.assert_allclose([o.x, o.y, o.z], plane(point)[0], atol=1e-12)
    np.testing.assert_allclose(placed(m[mk.TRANSDUCER]), plane(g.transducer), atol=1e-12)
    np.testing.assert_allclose(placed(m[mk.PLUNGE]), plane([g.rest_elastic_axis, g.elastic_axis]),
                               atol=1e-12)
    # a positive plunge is drawn below the rest chord (Z up)
    assert np.sign(m[mk.ELASTIC_AXIS].pose.position.z) == -np.sign(xi)
    for marker in array.markers:
        assert marker.header.frame_id == "wing" and marker.ns == "nrom"
        assert (marker.header.stamp.sec, marker.header.stamp.nanosec) == (12, 345678901)
    for word in ("NROM", "U* = 7.000", mounting, "chi = 0.2", "r = 1", "v = +0.0400"):
        assert word in m[mk.LABEL].text


def test_ids_are_stable_between_messages_and_unique():
    builder = mk.SectionMarkers("nfom")
    keys = []
    for k, mounting in enumerate(["plunge", "pitch", "flap", "plunge"]):
        array = builder.update(state(0.01 * k, 0.02 * k, 0.0), {**CASE, "mounting": mounting},
                               0.1 * k)
        ids = [(marker.ns, marker.id) for marker in array.markers]
        assert len(set(ids)) == len(ids)
        assert all(marker.action == Marker.ADD for marker in array.markers)
        keys.append(ids)
    assert all(k == keys[0] for k in keys)


def test_the_transducer_is_coloured_by_its_voltage():
    builder = mk.SectionMarkers("nfom")
    colours = []
    for k, v in enumerate([0.05, -0.05, 0.0]):
        array = builder.update(state(0.0, 0.0, 0.0, v), CASE, 0.01 * k)
        c = {marker.id: marker for marker in array.markers}[mk.TRANSDUCER].color
        colours.append((c.r, c.g, c.b))
    positive, negative, zero = colours
    assert positive[0] > 0.8 > positive[2] and negative[2] > 0.8 > negative[0]
    assert zero == pytest.approx((0.62, 0.62, 0.62), abs=1e-6)


def test_models_are_set_side_by_side():
    offsets = mk.model_offsets(["nfom", "nrom"])
    assert offsets["nfom"] == (0.0, 0.0) and offsets["nrom"][0] >= 2.5
    edges = []
    for name in ("nfom", "nrom"):
        array = mk.SectionMarkers(name, offset=offsets[name]).update(state(0, 0, 0), CASE, 0.0)
        edges.append(np.concatenate([placed(m)[:, 0] for m in array.markers
                                     if m.id in (mk.MAIN_EDGE, mk.FLAP_EDGE)]))
    assert edges[0].max() < edges[1].min()


# -- the node ------------------------------------------------------------------------------
@pytest.mark.ros
@pytest.mark.serial
def test_markers_show_the_initial_state_and_come_at_the_wall_clock_rate(start, probe, tmp_path):
    """Paused at the initial condition (alpha = 1e-3 rad, all else 0; for the NROM its
    reconstruction V W^T x0): the markers draw exactly that state; they arrive at
    marker_rate per wall second."""
    from harvester_sim.live.march import build_systems
    from harvester_sim.live.parameters import defaults
    from harvester_sim.march import initial_state
    systems = build_systems({**defaults(), "model": "both"})
    start_states = {name: s.reconstruct(initial_state(s)) for name, s in systems.items()}

    log = tmp_path / "markers.mcap"
    start({"model": "both", "start_paused": True, "marker_rate": 20.0, "frame_id": "wing",
          "log_path": str(log)})
    got = {t: probe.record(MarkerArray, t) for t in ("/nfom/markers", "/nrom/markers")}
    probe.spin_until(lambda: all(len(v) >= 3 for v in got.values()), 15.0, "markers")
    before = {t: len(v) for t, v in got.items()}
    probe.spin_for(3.0)
    for topic, messages in got.items():
        rate = (len(messages) - before[topic]) / 3.0
        assert 10.0 <= rate <= 25.0, (topic, rate)      # 20 Hz (less on a loaded machine)
        model = topic.split("/")[1]
        offset = mk.model_offsets(["nfom", "nrom"])[model]
        g = section_geometry(start_states[model], "plunge", offset=offset)
        array = messages[-1][1]
        m = {marker.id: marker for marker in array.markers}
        np.testing.assert_allclose(placed(m[mk.MAIN_EDGE])[:-1], plane(g.main_outline),
                                   atol=1e-12)
        np.testing.assert_allclose(placed(m[mk.FLAP_EDGE])[:-1], plane(g.flap_outline),
                                   atol=1e-12)
        assert all(marker.ns == model and marker.header.frame_id == "wing"
                   for marker in array.markers)


@pytest.mark.ros
@pytest.mark.serial
def test_marker_rate_is_wall_time_whatever_the_real_time_factor(start, probe):
    start({"model": "nfom", "real_time_factor": 0.0, "sample_rate": 5.0, "log_path": "",
          "marker_rate": 10.0})
    got = probe.record(MarkerArray, "/markers")
    probe.spin_until(lambda: len(got) >= 2, 15.0, "markers")
    first = len(got)
    probe.spin_for(3.0)
    rate = (len(got) - first) / 3.0
    assert 5.0 <= rate <= 13.0, rate        # 10 Hz of wall time, not of the fast simulated time
    stamps = [m.markers[0].header.stamp.sec + 1e-9 * m.markers[0].header.stamp.nanosec
              for _, m in got]
    # simulated time runs much faster than the markers: each frame is a later state
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert (stamps[-1] - stamps[first]) / 3.0 > 5.0


@pytest.mark.ros
def test_marker_rate_zero_publishes_no_markers(start, probe):
    start({"model": "nfom", "marker_rate": 0.0, "log_path": ""})
    # the node creates every publisher before it starts: once /voltage is discovered,
    # a markers topic would be too
    probe.spin_until(lambda: "/voltage" in dict(probe.node.get_topic_names_and_types()),
                     20.0, "/voltage discovered")
    probe.spin_for(1.0)
    assert "/markers" not in dict(probe.node.get_topic_names_and_types())


@pytest.mark.ros
def test_the_log_holds_the_markers(start, probe, tmp_path):
    from harvester_sim.logs.reader import read_log
    path = tmp_path / "run.mcap"
    got = [probe.record(MarkerArray, t) for t in ("/nfom/markers", "/nrom/markers")]
    proc = start({"model": "both", "marker_rate": 30.0, "log_path": str(path)})
    # the node logs what it publishes: once 30 of each arrived here, 30 are in the log
    probe.spin_until(lambda: all(len(g) >= 30 for g in got), 30.0, "30 markers of each model")
    assert proc.stop() == 0
    log = read_log(path)
    topics = log.topics()
    for topic in ("/nfom/markers", "/nrom/markers"):
        assert topics[topic]["type"] == "visualization_msgs/msg/MarkerArray"
        assert topics[topic]["count"] >= 30
        _, first = log.decode(topic)[0]
        assert {m.id for m in first.markers} == set(range(10))
