"""The node's samples on ``voltage``, ``power``, ``joint_states`` and ``state``: serialised
once, published and logged as the same bytes.

The messages are those of :mod:`.messages` (the same content, byte for byte), built for
all the samples of a march piece at once by :class:`~harvester_sim.logs.cdr.Batch`: a
sample costs four publications of ready CDR bytes and four log appends, not four message
conversions and serialisations. A sample goes out on the topics with a subscription
matched (asked every HEARD_PERIOD wall seconds); the log has every sample.
"""
from __future__ import annotations

import copy
import time

import numpy as np

from ..logs.cdr import Batch
from ..model.system import DELTA, DELTA_DOT, XI, XI_DOT, V
from ..model.wing import SampleScales
from . import messages
from .outlet import outlet

HEARD_PERIOD = 0.1
"""Wall seconds between two questions to rcl of which sample topics have a subscription:
at real time on one tick in five (asked cold, the four cost about what publishing to
three topics nobody hears does)."""
TOPICS = (("voltage", messages.Float64), ("power", messages.Float64),
          ("joint_states", messages.JointState), ("state", messages.JointState))
"""The sample topics of a model, in the order a sample publishes them."""


class SampleEncoder:
    """CDR bytes of one model's sample messages (``reduced``: the model's own coordinates
    are appended to ``state``, as z1..zq, for a reduced model of ``reduced`` states)."""

    def __init__(self, reduced: int | None = None):
        x = np.zeros(V + 1)
        z = None if reduced is None else np.zeros(reduced)
        self.voltage = Batch(messages.voltage(x), {"data": (("data",), 1)})
        joints = messages.joint_states(x, 0.0)
        self.joint_states = Batch(joints, {
            "position": (("position",), len(joints.position)),
            "velocity": (("velocity",), len(joints.velocity))}, stamped=True)
        state = messages.state(x, z, 0.0, 0.0)
        self.state = Batch(state, {"position": (("position",), len(state.position)),
                                   "effort": (("effort",), 1)}, stamped=True)
        self.reduced = reduced

    def encode(self, full: np.ndarray, z: np.ndarray | None, tau: np.ndarray,
               sim_time: np.ndarray, chi: float, r: float,
               scales: SampleScales | None = None) -> list[list[bytes]]:
        """Per topic of :data:`TOPICS`, the bytes of samples ``full`` (k, 15) (and ``z``
        (k, q) of a reduced model) at ``tau`` and ``sim_time`` (k,). With ``scales`` (the
        node's units si) voltage, power and joint_states are in SI, column by column;
        ``state`` is the model's own in either case."""
        k = len(tau)
        ns = np.rint(1e9 * np.asarray(sim_time, dtype=float)).astype(np.int64)
        v = full[:, V]
        joints, rates = full[:, XI:DELTA + 1], full[:, XI_DOT:DELTA_DOT + 1]
        if scales is None:
            power = chi * (v * v) / r              # as messages.power, to the bit
        else:
            row = scales.row
            power = scales.power * (v * v)
            v = row[V] * v
            joints, rates = row[XI:DELTA + 1] * joints, row[XI_DOT:DELTA_DOT + 1] * rates
        position = full if z is None else np.concatenate([full, z], axis=1)
        return [self.voltage.encode(k, data=v),
                self.voltage.encode(k, data=power),
                self.joint_states.encode(k, ns, position=joints, velocity=rates),
                self.state.encode(k, ns, position=position, effort=tau)]


class SamplePublisher:
    """The sample publishers of every model, their encoders, and the log they write to.

    Parameters
    ----------
    node : the rclpy node that owns the publishers.
    systems : model name -> its system (``basis`` None for the NFOM).
    qos : the QoS profile of the sample topics.

    ``pubs`` and ``outlets`` (:mod:`.outlet`) are model -> topic -> publisher and its
    outlet. ``scales`` (None: the paper's units) are the SI factors of the current case
    (harvester_sim.live.units.scales), set by the node when a case is applied.
    ``heard_period``: wall seconds between two questions of :meth:`heard` to rcl.
    """

    def __init__(self, node, systems: dict, qos):
        several = len(systems) > 1
        self.pubs = {name: {topic: node.create_publisher(
            kind, f"{name}/{topic}" if several else topic, qos) for topic, kind in TOPICS}
            for name in systems}
        self.outlets = {name: {topic: outlet(pub) for topic, pub in pubs.items()}
                        for name, pubs in self.pubs.items()}
        self.encoders = {}
        self._made: dict[int | None, SampleEncoder] = {}    # by reduced size: a rebuild of
        self.log = None                                      # the model reuses its layout
        self.scales = None
        self._ready = (None, ([], []), {})   # (block, its samples encoded, {step: index})
        self._sends = (None, None, [])       # (heard, encoded, what publish sends of each)
        self.heard_period = HEARD_PERIOD
        self._heard, self._heard_at = set(), -float("inf")
        self.rebuild(systems)

    def rebuild(self, systems: dict) -> None:
        """Encoders for ``systems`` (a reduced model's state carries its q coordinates)."""
        for name, s in systems.items():
            q = None if s.basis is None else s.n
            if q not in self._made:
                self._made[q] = SampleEncoder(q)
            self.encoders[name] = self._made[q]

    def _encode(self, chunk, rows: list[int], chi: float, r: float) -> tuple[list, list]:
        """(stamps in ns, [(outlet, [bytes of each row])] in the order of publication:
        model by model, topic by topic)."""
        tau, t = chunk.tau[rows], chunk.sim_time[rows]
        encoded = []
        for name, encoder in self.encoders.items():
            z = chunk.reduced[name][rows] if encoder.reduced is not None else None
            data = encoder.encode(chunk.full[name][rows], z, tau, t, chi, r, self.scales)
            encoded += [(self.outlets[name][topic], rows_data)
                        for (topic, _), rows_data in zip(TOPICS, data)]
        return np.rint(1e9 * t).astype(np.int64).tolist(), encoded

    def heard(self) -> set[str]:
        """The sample topics with a subscription matched, as rcl last said (at most
        ``heard_period`` wall seconds ago)."""
        now = time.monotonic()
        if now >= self._heard_at + self.heard_period:
            heard = {o.topic for outlets in self.outlets.values()
                     for o in outlets.values() if o.listeners()}
            if heard != self._heard:         # the same set while nothing changes
                self._heard = heard
            self._heard_at = now
        return self._heard

    def prepare(self, block, rows: list[int], chi: float, r: float) -> None:
        """Encode now the samples ``rows`` of ``block`` (steps marched ahead, handed out
        later as chunks whose ``block`` it is): one encoding for a block's samples."""
        steps = [block.first + row for row in rows]
        self._ready = (block, self._encode(block, rows, chi, r) if steps else ([], []),
                       {step: i for i, step in enumerate(steps)})

    def publish_due(self, chunk, sampler, chi: float, r: float) -> None:
        """Publish the samples of ``chunk`` that ``sampler`` selects; the first chunk handed
        out of a block of steps marched ahead (more steps than it) has the block's samples
        encoded at once. Nothing is encoded while no topic is heard and nothing logged."""
        heard, block = self.heard(), chunk.block
        if (block is not None and block is not self._ready[0]
                and (heard or self.log is not None)
                and chunk.first + len(chunk) < block.first + len(block)):
            start = chunk.first - block.first
            rows = copy.copy(sampler).select(chunk.segment_start, chunk.step_seconds,
                                             chunk.first, len(block) - start)
            self.prepare(block, [row + start for row in rows], chi, r)
        self.publish(chunk, sampler.select(chunk.segment_start, chunk.step_seconds,
                                           chunk.first, len(chunk)), chi, r, heard)

    def publish(self, chunk, rows: list[int], chi: float, r: float,
                heard: set[str] | None = None) -> None:
        """Publish the samples ``rows`` of ``chunk`` on the topics ``heard`` (default
        :meth:`heard`) and log them, in time order, each sample model by model and topic
        by topic (the order of :data:`TOPICS`); those :meth:`prepare` encoded as they were
        encoded."""
        heard = self.heard() if heard is None else heard
        if not len(rows) or not (heard or self.log is not None):
            return
        block, (ns, encoded), index = self._ready
        which = None
        if chunk.block is not None and chunk.block is block:
            which = [index.get(chunk.first + row) for row in rows]
        if which is None or None in which:
            (ns, encoded), which = self._encode(chunk, rows, chi, r), range(len(rows))
        log, sends = self.log, self._sends
        if sends[0] is not heard or sends[1] is not encoded:
            sends = self._sends = (heard, encoded, [
                (send.publish if send.topic in heard else None, send.topic, data)
                for send, data in encoded])
        for i in which:
            for publish, topic, data in sends[2]:
                if publish is not None:
                    publish(data[i])
                if log is not None:
                    log.write_serialized(topic, data[i], ns[i])
