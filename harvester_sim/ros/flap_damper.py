"""The ``flap_damper`` node: static feedback from one joint state to the flap hinge moment.

``ros2 run harvester_sim flap_damper`` starts node ``harvester_flap_damper``. On every
sample the harvester publishes on ``joint_states`` it publishes one command
u_delta = -``gain`` y on ``flap_moment`` (std_msgs/Float64), y the ``state`` of that
sample (:class:`~harvester_sim.control.flap_law.FlapLaw`), clamped to +-``max_flap_moment``;
so it commands at the harvester's sample rate, and the harvester holds each command from
its next step until the next one lands. The sample queue is one deep: a damper that fell
behind commands from the newest sample, never from a stale one. Topics, relative to this node's namespace:

* ``<target>/joint_states`` in, for a harvester that marches one model, or
  ``<target>/<model>/joint_states`` (``model`` nfom or nrom) for one that marches both;
* ``<target>/flap_moment`` out (one command drives every model the harvester marches);
* a ``harvester_flap_damper: feedback`` status on ``/diagnostics`` once a second.

The default law, u_delta = +0.2666 xi (plunge feedback), is the single-state gain that
raises the closed-loop stability boundary of the default harvester (plunge, chi = 0.2,
r = 1) most at 50 samples/s with a sample of latency: from U* = 6.3069 to 6.8947
(doc/controllers.md). ``enabled`` false releases the flap (one zero command) and
stops commanding.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from ..control.flap_law import FEEDBACK_STATES, MAX_FLAP_MOMENT, MAX_GAIN, FlapLaw
from ..live.parameters import Spec, refusal
from . import messages
from .descriptors import declare, integers_as_doubles
from .startup import quiet, resolve, run

DEFAULT_STATE, DEFAULT_GAIN = "xi", -0.2666
PARAMETERS = (
    Spec("state", DEFAULT_STATE, "fed-back state y of joint_states: positions xi, alpha, "
         "delta (plunge, pitch, flap) or their tau-rates xi_dot, alpha_dot, delta_dot",
         choices=tuple(FEEDBACK_STATES)),
    Spec("gain", DEFAULT_GAIN, "K of u_delta = -K y (y per unit tau for a rate); the default "
         "on xi raises the default harvester's closed-loop stability boundary most",
         -MAX_GAIN, MAX_GAIN),
    Spec("max_flap_moment", 0.1, "largest |u_delta| commanded (hinge moment / flap hinge "
         "stiffness); beyond it the command is clamped and counted", 0.0, MAX_FLAP_MOMENT),
    Spec("enabled", True, "command the flap; false releases it (one zero command) and stops "
         "commanding"),
    Spec("target", "", "namespace of the harvester's topics; a relative name resolves in this "
         "node's namespace", read_only=True, constraints="a namespace (/wing1), or empty"),
    Spec("model", "", "which model's joint_states to read when the harvester marches both: "
         "nfom or nrom (its nfom/ or nrom/ topics); empty when it marches one",
         choices=("", "nfom", "nrom"), read_only=True),
)
BY_NAME = {spec.name: spec for spec in PARAMETERS}
LAW_KEYS = ("state", "gain", "max_flap_moment")
DOUBLES = tuple(spec.name for spec in PARAMETERS if type(spec.default) is float)
DIAGNOSTICS_PERIOD = 1.0    # wall seconds
SILENT_AFTER = 2.0          # wall seconds without a sample before the status warns
QOS = QoSProfile(depth=10)  # reliable, as the harvester's command inputs
SAMPLE_QOS = QoSProfile(depth=1)    # reliable; a damper that fell behind takes the newest


class FlapDamperNode(Node):
    """Node ``harvester_flap_damper``: u_delta = -K y on every sample of joint_states."""

    def __init__(self, **kwargs):
        # every override becomes a parameter first, so that a key naming none of this
        # node's parameters is refused by name (parameters.declare)
        with quiet("harvester_flap_damper"):
            super().__init__("harvester_flap_damper",
                             automatically_declare_parameters_from_overrides=True, **kwargs)
        self.values = self._declare_parameters()
        self.law = _law(self.values)
        self.enabled = self.values["enabled"]
        target, model = self.values["target"], self.values["model"]
        base = target.rstrip("/") + ("/" if target else "")        # "/" stays the root
        topics = [base + "/".join(filter(None, parts))
                  for parts in ((model, "joint_states"), ("flap_moment",))]
        self.samples_topic, self.command_topic = (
            resolve(self, topic, f"target {target!r} gives no valid topic {topic!r}")
            for topic in topics)
        self.samples = self.commands = self.clamped = self.rejected = 0
        self.last_y = self.last_u = self.last_stamp = None
        self.last_wall = None
        self.problem: str | None = None
        self._warned = False

        self.command_pub = self.create_publisher(Float64, self.command_topic, QOS)
        self.samples_sub = self.create_subscription(JointState, self.samples_topic,
                                                    self._on_sample, SAMPLE_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.add_pre_set_parameters_callback(lambda params: integers_as_doubles(params, DOUBLES))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        self.get_logger().info(f"feedback {self.describe()}: samples from {self.samples_topic}, "
                               f"commands on {self.command_topic}"
                               f"{'' if self.enabled else ' (disabled)'}")

    def describe(self) -> str:
        """The law in words, for the log and the diagnostics."""
        law = self.law
        return (f"u_delta = -({law.gain:g}) {law.state}, |u_delta| <= "
                f"{law.max_flap_moment:g}")

    # -- set-up ------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        values = declare(self, PARAMETERS)
        _law(values)                                    # max_flap_moment 0 is refused here
        return values

    # -- the loop: a sample in, a command out ------------------------------------
    def _on_sample(self, msg: JointState) -> None:
        self.samples += 1
        self.last_wall = time.monotonic()
        law = self.law
        try:
            y = law.read(msg.name, msg.position, msg.velocity)
            u, clamped = law.command(y)
        except ValueError as exc:
            self.rejected += 1
            self.problem = f"sample refused: {exc}"
            if not self._warned:                        # once; the count is on /diagnostics
                self._warned = True
                self.get_logger().warn(f"{self.problem} (further ones are counted)")
            return
        self.problem = None
        self.last_y, self.last_u = y, u
        self.last_stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        if not self.enabled:
            return
        self.clamped += clamped
        self.commands += 1
        self.command_pub.publish(messages.float64(u))

    # -- parameters and diagnostics ----------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        reason = refusal(changes, BY_NAME)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        values = {**self.values, **changes}
        try:
            law = _law(values)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values, self.law = values, law
        if changes.get("enabled", self.enabled) != self.enabled:
            self.enabled = values["enabled"]
            if not self.enabled:
                self.command_pub.publish(messages.float64(0.0))     # release the flap
        if any(k in changes for k in LAW_KEYS):
            self.get_logger().info(f"feedback {self.describe()}")
        return SetParametersResult(successful=True)

    def status(self) -> tuple[str, str]:
        """(level, text) of the feedback status."""
        if self.problem:
            return "warn", self.problem
        silent = self.last_wall is None or time.monotonic() - self.last_wall > SILENT_AFTER
        if silent:
            return "warn", f"no samples on {self.samples_topic}"
        if not self.enabled:
            return "ok", "disabled"
        if not self.command_pub.get_subscription_count():
            return "warn", f"nobody subscribes to {self.command_topic}"
        return "ok", self.describe()

    def _publish_diagnostics(self) -> None:
        level, text = self.status()
        values = {"state": self.law.state, "gain": self.law.gain,
                  "max_flap_moment": self.law.max_flap_moment, "enabled": self.enabled,
                  "samples_topic": self.samples_topic, "command_topic": self.command_topic,
                  "samples": self.samples, "commands": self.commands, "clamped": self.clamped,
                  "rejected": self.rejected, "y": self.last_y, "u_delta": self.last_u,
                  "sample_time": self.last_stamp,
                  "sample_publishers": self.samples_sub.get_publisher_count(),
                  "command_subscribers": self.command_pub.get_subscription_count()}
        values = {k: v for k, v in values.items() if v is not None}
        now = self.get_clock().now().nanoseconds * 1e-9
        self.diag_pub.publish(messages.diagnostics([messages.status(
            "harvester_flap_damper: feedback", level, text, values,
            self.get_fully_qualified_name())], now))


def _law(values: dict) -> FlapLaw:
    return FlapLaw(values["state"], values["gain"], values["max_flap_moment"])


def main(args: list[str] | None = None) -> int:
    """Entry point of ``flap_damper`` (``ros2 run harvester_sim flap_damper``): exit status
    0 after SIGINT/SIGTERM, 2 on a bad configuration."""
    return run("flap_damper", FlapDamperNode, args)
