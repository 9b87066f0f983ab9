"""The ``mppt`` node: a maximum-power-point tracker that drives the harvester's load r.

``ros2 run harvester_sim mppt`` starts node ``harvester_mppt``. It talks to a running
``sim`` node (parameter ``target``) through its public interface only:

1. the standard parameter services of the target give the current ``r``, its declared
   range (the parameter descriptor) and ``model``;
2. the target's running limit-cycle estimate, ``lco`` in the target's namespace
   (``nfom/lco`` for ``model: both``), feeds the ROS-free
   :class:`~harvester_sim.control.perturb_observe.Tracker`;
3. each r the tracker asks for is sent to the target's ``set_parameters`` service.

It publishes ``mppt/r`` (each r it set; the last one latched), ``mppt/mean_power`` (each
settled mean power it accepted) and a ``harvester_mppt: tracker`` status on
``/diagnostics`` once a second. All the logic lives in the tracker; this module is the
plumbing.
"""
from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import Float64

from ..control.perturb_observe import Estimate, Tracker
from ..live.parameters import Spec, refusal
from . import messages
from .descriptors import declare, integers_as_doubles
from .startup import check_name, quiet, resolve, run

PARAMETERS = (
    Spec("target", "harvester_sim", "node name of the harvester whose r is tracked; a "
         "relative name resolves in this node's namespace", read_only=True,
         constraints="a node name, optionally with its namespace (/wing1/harvester_sim)"),
    Spec("step", 0.3, "first step of a search, in ln r (0.3: r times or divided by 1.35)",
         0.01, 2.0),
    Spec("min_step", 0.02, "smallest step in ln r: with none left the tracker holds the best "
         "r (the optimum then lies within about two such steps)", 1e-3, 1.0),
    Spec("shrink", 0.5, "factor on the step at each reversal once the optimum is bracketed",
         0.1, 0.9),
    Spec("settle_cycles", 15.0, "cycles (of the estimate's own period) after a change of r "
         "before a settled estimate of it is compared", 1.0, 1000.0),
    Spec("retrack_tol", 0.005, "relative change of the held mean power that starts a new "
         "search (a change of U*, chi or mounting always does)", 1e-4, 0.5),
)
BY_NAME = {spec.name: spec for spec in PARAMETERS}
SETTINGS = tuple(spec.name for spec in PARAMETERS if type(spec.default) is float)
"""The tracker's settings (every parameter but target, all doubles)."""
CONNECT_PERIOD = 0.5        # wall seconds between looks for the target's services
DIAGNOSTICS_PERIOD = 1.0    # wall seconds
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class MpptNode(Node):
    """Node ``harvester_mppt``: perturb-and-observe on the target's r."""

    def __init__(self, **kwargs):
        # every override becomes a parameter first, so that a key naming none of this
        # node's parameters is refused by name (parameters.declare)
        with quiet("harvester_mppt"):
            super().__init__("harvester_mppt",
                             automatically_declare_parameters_from_overrides=True, **kwargs)
        self.values = self._declare_parameters()
        target = self.values["target"]
        namespace, _, name = target.rpartition("/")
        check_name("target", name, "node")        # rclpy's own reasons, in one line
        if namespace:
            check_name("target", namespace, "namespace")
        self.target = resolve(self, target, f"target {target!r} is not a valid node name")
        self.client = AsyncParameterClient(self, self.target)
        self.tracker: Tracker | None = None
        self.estimate_topic = ""
        self.level, self.problem = "warn", f"waiting for the parameter services of {self.target}"
        self.sets = self.refusals = 0
        self._taken = 0
        self._asked = False

        self.r_pub = self.create_publisher(Float64, "mppt/r", LATCHED)
        self.power_pub = self.create_publisher(Float64, "mppt/mean_power", 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.add_pre_set_parameters_callback(lambda params: integers_as_doubles(params, SETTINGS))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._connect_timer = self.create_timer(CONNECT_PERIOD, self._connect)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        self.get_logger().info(f"tracking the load r of {self.target}: {self.problem}")

    # -- set-up ------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        values = declare(self, PARAMETERS)
        reason = _inconsistent(values)
        if reason:
            raise ValueError(reason)
        return values

    def _connect(self) -> None:
        """Once the target's parameter services answer: its r, range and model."""
        if self._asked or not self.client.services_are_ready():
            return
        self._asked = True
        futures = (self.client.describe_parameters(["r", "model"]),
                   self.client.get_parameters(["r", "model"]))
        for future in futures:
            future.add_done_callback(lambda _: self._attach(*futures))

    def _attach(self, described, current) -> None:
        if self.tracker is not None or not (described.done() and current.done()):
            return
        try:
            (r_desc, _), (r, model) = described.result().descriptors, current.result().values
            if r.type != ParameterType.PARAMETER_DOUBLE:
                raise ValueError("r is not a double")
            ranges = r_desc.floating_point_range
            low, high = (ranges[0].from_value, ranges[0].to_value) if ranges else (0.0, math.inf)
            r, model = r.double_value, model.string_value
            self.tracker = Tracker(r, low, high, **{k: self.values[k] for k in SETTINGS})
        except (ValueError, TypeError, AttributeError) as exc:
            self._no_target(f"cannot use its parameters r and model ({exc})")
            return
        namespace = self.target.rsplit("/", 1)[0]
        self.estimate_topic = f"{namespace}/{'nfom/' if model == 'both' else ''}lco"
        self.create_subscription(DiagnosticStatus, self.estimate_topic, self._on_estimate, 10)
        self._connect_timer.cancel()
        self.level, self.problem = "ok", None
        self.get_logger().info(f"attached to {self.target} ({model}): r = {r:g} in "
                               f"[{low:g}, {high:g}], estimates on {self.estimate_topic}")

    def _no_target(self, why: str) -> None:
        self.level, self.problem = "error", f"{self.target} is not a harvester: {why}"
        self.get_logger().error(self.problem)

    # -- the loop: estimate in, r out --------------------------------------------
    def _on_estimate(self, msg: DiagnosticStatus) -> None:
        try:
            estimate = Estimate.from_values({kv.key: kv.value for kv in msg.values})
        except ValueError as exc:
            self.level, self.problem = "warn", f"{self.estimate_topic}: {exc}"
            return
        if self.level == "warn":
            self.level, self.problem = "ok", None
        state = self.tracker.state
        r = self.tracker.update(estimate)
        if self.tracker.taken != self._taken:           # a settled power of our r
            self._taken = self.tracker.taken
            self.power_pub.publish(messages.float64(self.tracker.power))
        if self.tracker.state == "holding" and state != "holding":
            self.get_logger().info(f"holding r = {self.tracker.commanded:.6g}: mean power "
                                   f"{self.tracker.power:.6e}")
        if r is not None:
            self.get_logger().info(f"r {self.tracker.previous:.6g} -> {r:.6g} (settled mean "
                                   f"power {self.tracker.power:.6e}, step "
                                   f"{self.tracker.search.step:.3g})")
            self._set_r(r)

    def _set_r(self, r: float) -> None:
        future = self.client.set_parameters([Parameter("r", value=float(r))])
        future.add_done_callback(lambda f: self._on_set(f, r))

    def _on_set(self, future, r: float) -> None:
        try:
            (result,) = future.result().results
            ok, reason = result.successful, result.reason
        except (ValueError, TypeError, AttributeError) as exc:
            ok, reason = False, repr(exc)
        if ok:
            self.sets += 1
            self.level, self.problem = "ok", None
            self.r_pub.publish(messages.float64(r))
            return
        self.refusals += 1
        self.level, self.problem = "error", f"{self.target} refused r = {r:g}: {reason}"
        self.get_logger().warn(self.problem)
        following = self.tracker.refused()
        if following is not None:
            self._set_r(following)

    # -- parameters and diagnostics ----------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        reason = refusal(changes, BY_NAME) or _inconsistent({**self.values, **changes})
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        self.values.update(changes)
        if self.tracker is not None:
            self.tracker.configure(**{k: v for k, v in changes.items() if k in SETTINGS})
        return SetParametersResult(successful=True)

    def _publish_diagnostics(self) -> None:
        t = self.tracker
        text = self.problem or t.state
        values = {"target": self.target, "estimate_topic": self.estimate_topic,
                  "sets": self.sets, "refusals": self.refusals}
        if t is not None:
            s = t.search
            values.update(
                state=t.state, r=t.commanded, best_r=s.best_r, best_mean_power=s.best_power,
                mean_power=t.power, step=s.step, evaluations=s.evaluations,
                searches=t.searches, tau=t.tau, r_low=s.low, r_high=s.high,
                **dict(zip(("u_star", "chi", "mounting"), t.case or ())))
        values = {k: v for k, v in values.items() if v is not None}
        now = self.get_clock().now().nanoseconds * 1e-9
        self.diag_pub.publish(messages.diagnostics([messages.status(
            "harvester_mppt: tracker", self.level, text, values, self.get_fully_qualified_name())],
            now))


def _inconsistent(values: dict) -> str | None:
    if values["min_step"] > values["step"]:
        return f"min_step ({values['min_step']:g}) must not exceed step ({values['step']:g})"
    return None


def main(args: list[str] | None = None) -> int:
    """Entry point of ``mppt`` (``ros2 run harvester_sim mppt``): exit status 0 after
    SIGINT/SIGTERM, 2 on a bad configuration."""
    return run("mppt", MpptNode, args)
