"""Property tests of what the node serialises once per message: the batched sample bytes
(:class:`harvester_sim.ros.samples.SampleEncoder`) and the patched marker frames
(:meth:`harvester_sim.ros.markers.SectionMarkers.serialized`), each against the message
built field by field (:mod:`harvester_sim.ros.messages`) and serialised by rclpy, and
against an independent CDR writer (rosbags)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("rclpy")

from harvester_sim.logs.cdr import serialize  # noqa: E402
from harvester_sim.model.system import V  # noqa: E402
from harvester_sim.ros import messages  # noqa: E402
from harvester_sim.ros.markers import SectionMarkers  # noqa: E402
from harvester_sim.ros.samples import TOPICS, SampleEncoder  # noqa: E402

FINITE = st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=True)
TIME = st.floats(0.0, 1e7, allow_nan=False)
SETTINGS = settings(max_examples=100, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


@SETTINGS
@given(rows=st.integers(1, 6), reduced=st.sampled_from([None, 4, 6]), data=st.data(),
       chi=st.floats(0.0, 5.0), r=st.floats(1e-3, 1e3))
def test_sample_bytes_are_the_messages_bytes(store, rows, reduced, data, chi, r):
    full = np.array(data.draw(st.lists(st.lists(FINITE, min_size=V + 1, max_size=V + 1),
                                       min_size=rows, max_size=rows)))
    z = None if reduced is None else np.array(data.draw(st.lists(
        st.lists(FINITE, min_size=reduced, max_size=reduced), min_size=rows, max_size=rows)))
    tau = np.array(data.draw(st.lists(TIME, min_size=rows, max_size=rows)))
    t = np.array(data.draw(st.lists(TIME, min_size=rows, max_size=rows)))
    encoded = SampleEncoder(reduced).encode(full, z, tau, t, chi, r)
    for i in range(rows):
        x, zi = full[i], None if z is None else z[i]
        expected = [messages.voltage(x), messages.power(x, chi, r),
                    messages.joint_states(x, float(t[i])),
                    messages.state(x, zi, float(tau[i]), float(t[i]))]
        for (topic, kind), got, msg in zip(TOPICS, encoded, expected):
            assert got[i] == serialize(msg), topic
            type_name = f"{kind.__module__.split('.')[0]}/msg/{kind.__name__}"
            again = store.serialize_cdr(store.deserialize_cdr(got[i], type_name), type_name)
            assert bytes(again) == got[i], topic


@SETTINGS
@given(mounting=st.sampled_from(["plunge", "pitch", "flap"]),
       states=st.lists(st.lists(st.floats(-0.5, 0.5), min_size=V + 1, max_size=V + 1),
                       min_size=1, max_size=8),
       big=st.integers(0, 7), u_star=st.floats(1.0, 20.0), dt=st.floats(1e-4, 0.5))
def test_marker_frames_are_the_markers_bytes(store, mounting, states, big, u_star, dt):
    """Patched frames equal the whole MarkerArray serialised, also where the layout changes
    (|v| >= 10 lengthens the label, a new case changes it)."""
    built, patched = SectionMarkers("nfom"), SectionMarkers("nfom")
    for k, x in enumerate(np.array(states)):
        if k == big % len(states):
            x[V] = 12.5
        case = {"u_star": u_star + (k > 3), "mounting": mounting, "chi": 0.2, "r": 1.0}
        expected = serialize(built.update(x, case, k * dt))
        got = patched.serialized(x, case, k * dt)
        assert got == expected
    name = "visualization_msgs/msg/MarkerArray"
    assert bytes(store.serialize_cdr(store.deserialize_cdr(got, name), name)) == got


class _Publisher:
    """An rclpy publisher as far as the node sends ready bytes: its handle's publish_raw,
    to one subscription."""

    def __init__(self, topic, sent):
        self.topic_name, self.sent = topic, sent
        self.handle = self

    def publish_raw(self, data):
        self.sent.append((self.topic_name, data))

    def get_subscription_count(self):
        return 1


class _Node:
    def __init__(self):
        self.sent = []

    def create_publisher(self, kind, topic, qos):
        return _Publisher(topic, self.sent)


@settings(max_examples=30, deadline=None)
@given(model=st.sampled_from(["nfom", "both"]), pieces=st.lists(st.integers(1, 90), min_size=1,
                                                                  max_size=12),
       ahead=st.sampled_from([0, 50, 280]), rate=st.sampled_from([50.0, 333.0, 2000.0]))
def test_samples_encoded_with_their_block_are_the_samples_encoded_when_due(model, pieces, ahead,
                                                                            rate):
    """The samples of steps marched ahead, encoded once per block when its first steps are
    handed out (:meth:`SamplePublisher.publish_due`, as the node publishes), are the same
    bytes in the same order as the samples encoded piece by piece as they fall due."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    from harvester_sim.live.sampling import Sampler
    from harvester_sim.ros.samples import SamplePublisher
    sent, encodings, blocks = {}, {}, {}
    for by_block in (False, True):
        march = LiveMarch({**defaults(), "model": model})
        node, sampler = _Node(), Sampler(rate, 0.0)
        samples = SamplePublisher(node, march.systems, None)
        encode, count, seen = samples._encode, [], []
        samples._encode = lambda *args: count.append(1) or encode(*args)
        for n in pieces:
            chunk = march.advance(n, ahead=ahead)
            if all(chunk.block is not b for b in seen):
                seen.append(chunk.block)
            if by_block:
                samples.publish_due(chunk, sampler, 0.2, 1.0)
            else:
                samples.publish(chunk, sampler.select(chunk.segment_start, chunk.step_seconds,
                                                      chunk.first, len(chunk)), 0.2, 1.0)
        sent[by_block], encodings[by_block], blocks[by_block] = node.sent, len(count), len(seen)
    assert sent[True] == sent[False] and len(sent[True]) > 0
    assert encodings[True] <= blocks[True]             # one encoding per block at most



class _Log:
    def __init__(self):
        self.written = []

    def write_serialized(self, topic, data, ns):
        self.written.append((topic, data, ns))


_TOPICS = ["voltage", "power", "joint_states", "state"]


@settings(max_examples=30, deadline=None)
@given(pieces=st.lists(st.tuples(st.integers(1, 90), st.sets(st.sampled_from(_TOPICS))),
                       min_size=1, max_size=12),
       ahead=st.sampled_from([0, 280]), logged=st.booleans())
def test_samples_go_out_where_a_subscription_listens_and_all_are_logged(pieces, ahead, logged):
    """With subscriptions coming and going between pieces, each piece's samples go out on
    the topics listened to at its publication, the same bytes as when every topic is
    listened to; the log has every sample; unheard and unlogged, nothing is encoded."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    from harvester_sim.live.sampling import Sampler
    from harvester_sim.ros.samples import SamplePublisher
    runs = {}
    for everyone in (True, False):
        march, node, sampler = LiveMarch(defaults()), _Node(), Sampler(333.0, 0.0)
        samples, log, encodings = SamplePublisher(node, march.systems, None), _Log(), []
        encode = samples._encode
        samples._encode = lambda *args: encodings.append(1) or encode(*args)
        samples.log, samples.heard_period = (log if logged else None), 0.0
        per_piece = []
        for n, heard in pieces:
            heard = set(_TOPICS) if everyone else heard
            samples.outlets["nfom"] = {
                topic: send._replace(listeners=lambda on=topic in heard: int(on))
                for topic, send in samples.outlets["nfom"].items()}
            before = len(node.sent)
            samples.publish_due(march.advance(n, ahead=ahead), sampler, 0.2, 1.0)
            per_piece.append(node.sent[before:])
        runs[everyone] = per_piece, log.written, len(encodings)
    (every, every_logged, _), (sent, logged_, encoded) = runs[True], runs[False]
    assert sum(map(len, every)) > 0
    for (_, heard), all_sent, got in zip(pieces, every, sent):
        assert got == [(topic, data) for topic, data in all_sent if topic in heard]
    assert logged_ == every_logged and (len(logged_) > 0) == logged
    if not logged and not any(heard for _, heard in pieces):
        assert encoded == 0


def test_subscriptions_are_asked_for_once_a_heard_period():
    """rcl is asked which topics are heard once per ``heard_period`` of wall time, not once
    a piece (with a period of 0, at every piece); what goes out is the same."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    from harvester_sim.live.sampling import Sampler
    from harvester_sim.ros.samples import SamplePublisher
    sent = []
    for period, asked in ((3600.0, 4), (0.0, 4 * 5)):
        march, node, sampler = LiveMarch(defaults()), _Node(), Sampler(50.0, 0.0)
        samples, questions = SamplePublisher(node, march.systems, None), []
        samples.heard_period = period
        samples.outlets["nfom"] = {
            topic: send._replace(listeners=lambda: questions.append(1) or 1)
            for topic, send in samples.outlets["nfom"].items()}
        for _ in range(5):
            samples.publish_due(march.advance(56), sampler, 0.2, 1.0)
        assert len(questions) == asked
        sent.append(node.sent)
    assert sent[0] == sent[1] and len(sent[0]) > 0
