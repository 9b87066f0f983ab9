"""Property tests of what runs on every logged message and every log read: the CDR
layout (length and zero padding) against an independent serializer over random
contents, and the reader on files cut at any byte."""
from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harvester_sim.logs import McapLogger, read_log
from harvester_sim.logs.cdr import serialize

TEXT = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\0"),
               max_size=12)
FLOATS = st.lists(st.floats(allow_nan=False), max_size=9)
FLOAT = st.floats(allow_nan=False, width=32)


@pytest.fixture(scope="module")
def store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _same_as_rosbags(store, msg, type_name):
    data = serialize(msg)
    assert bytes(store.serialize_cdr(store.deserialize_cdr(data, type_name), type_name)) == data


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=st.lists(TEXT, max_size=6), position=FLOATS, velocity=FLOATS, effort=FLOATS,
       frame=TEXT, sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 2**32 - 1))
def test_joint_state_bytes(store, names, position, velocity, effort, frame, sec, nanosec):
    from sensor_msgs.msg import JointState
    msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame, sec, nanosec
    _same_as_rosbags(store, msg, "sensor_msgs/msg/JointState")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(node=TEXT, params=st.lists(st.tuples(TEXT, st.integers(0, 9), st.booleans(),
                                            st.integers(-2**63, 2**63 - 1), st.floats(),
                                            TEXT, st.binary(max_size=5),
                                            st.lists(st.booleans(), max_size=3),
                                            st.lists(TEXT, max_size=3)), max_size=4))
def test_parameter_event_bytes(store, node, params):
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    values = [Parameter(name=n, value=ParameterValue(
        type=t, bool_value=b, integer_value=i, double_value=d, string_value=s,
        byte_array_value=[bytes([c]) for c in raw], bool_array_value=bools,
        string_array_value=strings)) for n, t, b, i, d, s, raw, bools, strings in params]
    msg = ParameterEvent(node=node, new_parameters=values, changed_parameters=values[:1])
    _same_as_rosbags(store, msg, "rcl_interfaces/msg/ParameterEvent")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(statuses=st.lists(st.tuples(st.integers(0, 255), TEXT, TEXT, TEXT,
                                   st.lists(st.tuples(TEXT, TEXT), max_size=6)), max_size=4),
       frame=TEXT, sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 2**32 - 1))
def test_diagnostics_written_directly_are_the_cleaned_rclpy_bytes(store, statuses, frame, sec,
                                                                  nanosec):
    """The reports (/diagnostics, lco) are written without rclpy: the same bytes as rclpy's
    cut and zero-padded, and as an independent serializer's."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    from harvester_sim.logs.cdr import _cleaned, _writer
    msg = DiagnosticArray(status=[DiagnosticStatus(
        level=bytes([level]), name=name, message=text, hardware_id=hardware,
        values=[KeyValue(key=k, value=v) for k, v in pairs])
        for level, name, text, hardware, pairs in statuses])
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame, sec, nanosec
    assert _writer(DiagnosticArray) is not None and _writer(DiagnosticStatus) is not None
    assert serialize(msg) == _cleaned(msg)
    _same_as_rosbags(store, msg, "diagnostic_msgs/msg/DiagnosticArray")
    for status in msg.status:
        assert serialize(status) == _cleaned(status)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(markers=st.lists(st.tuples(TEXT, TEXT, st.lists(st.tuples(FLOAT, FLOAT, FLOAT), max_size=5),
                                  st.lists(st.tuples(FLOAT, FLOAT, FLOAT, FLOAT), max_size=3)),
                        max_size=3))
def test_marker_array_bytes(store, markers):
    """Sequences of packed messages (Point, ColorRGBA) after strings of any length."""
    from geometry_msgs.msg import Point
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray
    msg = MarkerArray(markers=[Marker(ns=ns, text=text, points=[Point(x=x, y=y, z=z)
                                                                for x, y, z in points],
                                      colors=[ColorRGBA(r=r, g=g, b=b, a=a)
                                              for r, g, b, a in colors])
                               for ns, text, points, colors in markers])
    _same_as_rosbags(store, msg, "visualization_msgs/msg/MarkerArray")


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(statuses=st.lists(st.tuples(st.integers(0, 3), TEXT, TEXT, TEXT,
                                   st.lists(st.tuples(TEXT, TEXT), max_size=4)), max_size=4))
def test_diagnostic_array_bytes(store, statuses):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    msg = DiagnosticArray(status=[DiagnosticStatus(
        level=bytes([level]), name=name, message=text, hardware_id=hw,
        values=[KeyValue(key=k, value=v) for k, v in kv])
        for level, name, text, hw, kv in statuses])
    _same_as_rosbags(store, msg, "diagnostic_msgs/msg/DiagnosticArray")


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    from std_msgs.msg import Float64
    path = tmp_path_factory.mktemp("cut") / "whole.mcap"
    with McapLogger(path, {"model": "nfom"}) as log:
        for i in range(600):
            log.write("/voltage", Float64(data=float(i)), i * 1000)
            if i % 150 == 149:
                log.flush()                     # four chunks
    return path.read_bytes()


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 1.0))
def test_a_file_cut_anywhere_reads_a_prefix_and_says_where(whole, tmp_path_factory, fraction):
    """Cut at any byte: never an exception other than the one-line ValueError of a file
    that is not (yet) readable MCAP; otherwise a prefix of the messages, whole chunks
    only, complete only for the whole file, truncated saying at which byte it ended."""
    cut = int(round(fraction * len(whole)))
    path = tmp_path_factory.mktemp("c") / "cut.mcap"
    path.write_bytes(whole[:cut])
    try:
        log = read_log(path)
    except ValueError as exc:
        assert "MCAP" in str(exc) and "\n" not in str(exc)
        return
    values = [m.data for _, m in log.decode("/voltage")] if log.channels else []
    assert values == [float(i) for i in range(len(values))]
    assert len(values) % 150 == 0
    assert log.complete == (cut == len(whole))
    if cut < len(whole):
        assert f"of {cut} " in log.truncated


@settings(max_examples=60, deadline=None)
@given(writes=st.lists(st.tuples(st.sampled_from(["/voltage", "/power"]),
                                 st.integers(0, 10**12), st.booleans()), min_size=1,
                       max_size=60))
def test_counts_and_span_of_messages_in_any_time_order(writes, tmp_path_factory):
    """The bag metadata's counts, starting time and duration are those of the messages
    written, whatever the order of their log times (a reset goes back in time), flushed
    at any points; every message reads back with its time and per-channel sequence."""
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    log = McapLogger(path, {}, flush_interval=3600.0)
    for topic in ("/voltage", "/power"):
        log.add_channel(topic, "std_msgs/msg/Float64")
    for topic, t, flush in writes:
        log.write_serialized(topic, bytes(12), t)
        if flush:
            log.flush()
    log.close()
    times = [t for _, t, _ in writes]
    meta = log.metadata()
    assert meta["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert meta["duration"]["nanoseconds"] == max(times) - min(times)
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts == {topic: sum(w[0] == topic for w in writes)
                      for topic in ("/voltage", "/power")}
    got = read_log(path)
    names = {cid: ch.topic for cid, ch in got.channels.items()}
    assert [(names[cid], t) for cid, t, _, _ in got.messages] == [(w[0], w[1]) for w in writes]
    for topic in ("/voltage", "/power"):
        assert [seq for cid, _, seq, _ in got.messages if names[cid] == topic] == list(
            range(sum(w[0] == topic for w in writes)))
