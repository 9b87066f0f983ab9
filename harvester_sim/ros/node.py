"""The ``sim`` node: the live harvester marched in real time (issue 5), logged (issue 6).

``ros2 run harvester_sim sim`` and ``harvester-sim node`` both run :func:`main`. One
timer tick asks the pacer how many whole Heun steps the wall clock owes, marches them
(``LiveMarch``), publishes the samples that fell due, the clock and the log records.
Parameter callbacks validate and build a change (``LiveMarch.candidate``) and stage it;
the tick applies staged changes before it steps. Everything runs in one executor
thread, so a service or a change is always handled between two steps.
"""
from __future__ import annotations

import math
import signal
import sys
import threading
import time

import numpy as np
import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from .. import __version__
from . import messages
from .live import LiveMarch
from .markers import SectionMarkers, model_offsets
from .pacing import Pacer
from .parameters import PARAMETERS, check, defaults, descriptor
from .startup import STARTUP_ERRORS, init, one_line

TICK = 0.01                 # wall seconds between marches
FAST_BUDGET = 0.01          # wall seconds of stepping per tick when unpaced (more starves services)
MAX_TICK_COMPUTE = 0.5      # a paced tick owing more than this much work is a missed deadline
DIAGNOSTICS_PERIOD = 1.0    # wall seconds
LCO_PERIOD = 0.5            # wall seconds
STATUS_PERIOD = 10.0        # wall seconds between status lines on the terminal
SAMPLE_QOS = QoSProfile(depth=100)  # bursts of samples when running faster than real time
MARKER_QOS = QoSProfile(depth=10)   # a display stream: only the newest frames matter
TOPICS = (("voltage", messages.Float64), ("power", messages.Float64),
          ("joint_states", messages.JointState), ("state", messages.JointState),
          ("lco", messages.DiagnosticStatus))
"""Per-model topics, relative to the namespace (under nfom/ and nrom/ for model both)."""


class HarvesterNode(Node):
    """Node ``harvester_sim``: topics relative to its namespace, services private."""

    def __init__(self, **kwargs):
        super().__init__("harvester_sim", **kwargs)
        self.values = self._declare_parameters()
        self.march = LiveMarch(self.values)
        self.rtf, self.sample_rate = self.values["real_time_factor"], self.values["sample_rate"]
        self.paused = self.values["start_paused"]

        several = len(self.march.systems) > 1
        self.pubs = {name: {topic: self.create_publisher(
            kind, f"{name}/{topic}" if several else topic, SAMPLE_QOS)
            for topic, kind in TOPICS} for name in self.march.systems}
        self.clock_pub = self.create_publisher(messages.Clock, "/clock", 10)
        self.diag_pub = self.create_publisher(messages.DiagnosticArray, "/diagnostics", 10)
        self.markers = self._create_markers()
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)

        self.log = self._open_log(self.values["log_path"])
        self._pending: list[tuple[dict, dict, dict | None]] = []
        self.accepted = self.applied = 0
        self.add_pre_set_parameters_callback(_integers_as_doubles)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        now = time.monotonic()
        self.pacer = Pacer(self.rtf, now, self.march.sim_time)
        self.capacity = 20000.0                     # steps per wall second, measured
        self.sample_anchor, self.next_sample = self.march.sim_time, 1
        self.missed = 0
        self.max_lag_steps = 0.0
        self.reported_fault = None
        self._last_lco = self._last_diag = self._last_status = now
        self._diag_mark = (now, self.march.sim_time, self.march.steps)
        self.achieved = (0.0, 0.0)                  # real-time factor, steps per second
        self.create_timer(TICK, self._tick)
        if self.markers:    # display rate in wall time, apart from the march and its samples
            self.create_timer(1.0 / self.values["marker_rate"], self._publish_markers,
                              clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"marching {'+'.join(self.march.systems)} at U* = {self.values['u_star']:g} "
            f"({self.values['mounting']}, chi = {self.values['chi']:g}, r = {self.values['r']:g}), "
            f"real_time_factor {self.rtf:g}{', paused' if self.paused else ''}; "
            f"log {self.values['log_path'] or 'disabled'}")

    # -- set-up ------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        values = defaults()
        for spec in PARAMETERS:
            try:
                self.declare_parameter(spec.name, values[spec.name], descriptor(spec))
            except InvalidParameterTypeException as exc:
                raise ValueError(f"parameter {spec.name}: {exc} (write doubles as 7.0)") from None
            except InvalidParameterValueException as exc:
                raise ValueError(f"parameter {spec.name}: {exc}") from None
            values[spec.name] = self.get_parameter(spec.name).value
            reason = check(spec.name, values[spec.name])
            if reason:
                raise ValueError(reason)
        return values

    def _open_log(self, path: str):
        if not path:
            return None
        from ..logs.writer import McapLogger, type_name
        config = {**self.values, "package_version": __version__,
                  "node": self.get_fully_qualified_name()}
        log = McapLogger(path, config)
        for pubs in self.pubs.values():
            for topic, kind in TOPICS:
                log.add_channel(pubs[topic].topic_name, type_name(kind), SAMPLE_QOS)
        for pub, _ in self.markers.values():
            log.add_channel(pub.topic_name, type_name(MarkerArray), MARKER_QOS)
        log.add_channel("/clock", "rosgraph_msgs/msg/Clock")
        log.add_channel("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
        log.add_channel("/parameter_events", "rcl_interfaces/msg/ParameterEvent")
        log.write("/parameter_events", messages.parameter_event(
            self.get_fully_qualified_name(), self.values, 0.0, new=True), 0)
        return log

    def _publish(self, pub, msg, sim_time_s: float) -> None:
        pub.publish(msg)
        if self.log is not None:
            self.log.write(pub.topic_name, msg, messages.sim_ns(sim_time_s))

    # -- parameters and services -------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        for name, value in changes.items():
            reason = check(name, value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        base = self._pending[-1][1] if self._pending else None
        try:
            config, systems = self.march.candidate(changes, base)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending.append((changes, config, systems))
        self.accepted += 1
        return SetParametersResult(successful=True)

    def _apply_pending(self) -> None:
        for changes, config, systems in self._pending:
            self.march.apply(config, systems)
            self.values.update(changes)
            if "real_time_factor" in changes:
                self.rtf = changes["real_time_factor"]
                self.pacer.rebase(time.monotonic(), self.march.sim_time, self.rtf)
            if "sample_rate" in changes:
                self.sample_rate = changes["sample_rate"]
                self.sample_anchor, self.next_sample = self.march.sim_time, 1
            if self.log is not None:
                self.log.write("/parameter_events", messages.parameter_event(
                    self.get_fully_qualified_name(), changes, self.march.sim_time),
                    messages.sim_ns(self.march.sim_time))
            self.applied += 1
        self._pending.clear()

    def _on_reset(self, request, response):
        self._apply_pending()
        self.march.reset()
        self.reported_fault = None
        self.pacer.rebase(time.monotonic(), self.march.sim_time)
        response.success = True
        response.message = f"reset to the initial condition at t = {self.march.sim_time:.6f} s"
        self._publish_diagnostics()
        return response

    def _on_pause(self, request, response):
        if self.paused and not request.data:
            self.pacer.rebase(time.monotonic(), self.march.sim_time)
        self.paused = bool(request.data)
        response.success = True
        response.message = "paused" if self.paused else "running"
        return response

    # -- the tick ----------------------------------------------------------------
    def _tick(self) -> None:
        self._apply_pending()
        now = time.monotonic()
        if not (self.paused or self.march.fault):
            self._march(now)
        if self.march.fault and self.reported_fault != self.march.fault:
            self.reported_fault = self.march.fault
            self.get_logger().error(self.march.fault)
            self._publish_diagnostics()
        if now - self._last_lco >= LCO_PERIOD:
            self._last_lco = now
            self._publish_lco()
        if now - self._last_diag >= DIAGNOSTICS_PERIOD:
            self._last_diag = now
            self._publish_diagnostics()

    def _march(self, now: float) -> None:
        step = self.march.step_seconds
        if self.pacer.unpaced:
            n = max(1, int(self.capacity * FAST_BUDGET))
        else:
            n = self.pacer.owed_steps(now, self.march.sim_time, step)
            cap = max(100, int(self.capacity * MAX_TICK_COMPUTE))
            if n > cap:
                n, self.missed = cap, self.missed + 1
        if n == 0:
            return
        start = time.perf_counter()
        chunk = self.march.advance(n)
        elapsed = time.perf_counter() - start
        if n >= 50 and elapsed > 0:
            self.capacity = 0.8 * self.capacity + 0.2 * n / elapsed
        if len(chunk):
            self._publish_samples(chunk)
            self._publish(self.clock_pub, messages.clock(self.march.sim_time), self.march.sim_time)
        if not self.pacer.unpaced and not self.march.fault:
            lag = (self.pacer.target(now) - self.march.sim_time) / step
            self.max_lag_steps = max(self.max_lag_steps, lag)

    def _publish_samples(self, chunk) -> None:
        """Publish the first step at or after each sample instant k / sample_rate."""
        period = 1.0 / self.sample_rate
        last = math.floor((chunk.sim_time[-1] - self.sample_anchor) / period + 1e-9)
        if last < self.next_sample:
            return
        instants = self.sample_anchor + period * np.arange(self.next_sample, last + 1)
        self.next_sample = last + 1
        chi, r = self.march.config["chi"], self.march.config["r"]
        for i in np.unique(np.searchsorted(chunk.sim_time, instants - 1e-12)):
            t, tau = float(chunk.sim_time[i]), float(chunk.tau[i])
            for name, pubs in self.pubs.items():
                x = chunk.full[name][i]
                z = chunk.reduced[name][i] if self.march.systems[name].basis is not None else None
                self._publish(pubs["voltage"], messages.voltage(x), t)
                self._publish(pubs["power"], messages.power(x, chi, r), t)
                self._publish(pubs["joint_states"], messages.joint_states(x, t), t)
                self._publish(pubs["state"], messages.state(x, z, tau, t), t)

    def _publish_lco(self) -> None:
        t = self.march.sim_time
        case = {k: self.march.config[k] for k in ("u_star", "chi", "r", "mounting")}
        case["tau"] = self.march.tau
        report = time.monotonic() - self._last_status >= STATUS_PERIOD
        lines = []
        for name, pubs in self.pubs.items():
            estimate = self.march.lco(name)
            msg = messages.lco(estimate, {"model": name, **case}, self.get_fully_qualified_name())
            self._publish(pubs["lco"], msg, t)
            if report and estimate is not None:
                lines.append(f"{name} alpha {estimate['alpha_deg']:.3f} deg, v {estimate['v']:.4f}, "
                             f"<p> {estimate['mean_power']:.3e}"
                             f"{' (settled)' if estimate['settled'] else ''}")
        if report:
            # a terminal user sees the harvester working without a subscriber
            self._last_status = time.monotonic()
            self.get_logger().info(f"tau {self.march.tau:.0f}, U* {case['u_star']:g}: "
                                   + ("; ".join(lines) or "no whole cycle yet"))

    def _create_markers(self) -> dict:
        """model -> (publisher of ``markers``, its SectionMarkers); none at marker_rate 0."""
        if self.values["marker_rate"] <= 0:
            return {}
        several = len(self.march.systems) > 1
        offsets = model_offsets(self.march.systems)
        return {name: (self.create_publisher(
            MarkerArray, f"{name}/markers" if several else "markers", MARKER_QOS),
            SectionMarkers(name, frame_id=self.values["frame_id"], offset=offsets[name]))
            for name in self.march.systems}

    def _publish_markers(self) -> None:
        """The sections at the current state, stamped with simulated time."""
        t = self.march.sim_time
        case = {k: self.march.config[k] for k in ("u_star", "mounting", "chi", "r")}
        for name, (pub, markers) in self.markers.items():
            x = self.march.systems[name].reconstruct(self.march.states[name])
            self._publish(pub, markers.update(x, case, t), t)

    def _publish_diagnostics(self) -> None:
        t = self.march.sim_time
        self._publish(self.diag_pub, messages.diagnostics(self.diagnostic_statuses(), t), t)

    def diagnostic_statuses(self) -> list:
        """march (timing, case), one per model (flutter margin), log."""
        now, t, steps = time.monotonic(), self.march.sim_time, self.march.steps
        wall0, t0, steps0 = self._diag_mark
        if now - wall0 > 0.2:
            self.achieved = ((t - t0) / (now - wall0), (steps - steps0) / (now - wall0))
            self._diag_mark = (now, t, steps)
        fqn = self.get_fully_qualified_name()
        behind = not self.pacer.unpaced and self.missed > 0
        if self.march.fault:
            level, text = "error", self.march.fault
        elif self.paused:
            level, text = "ok", "paused"
        elif behind:
            level, text = "warn", f"cannot keep up: {self.missed} missed deadlines"
        else:
            level, text = "ok", "running"
        config = self.march.config
        statuses = [messages.status("harvester_sim: march", level, text, {
            "sim_time": t, "tau": self.march.tau, "steps": steps,
            "real_time_factor": self.rtf, "achieved_real_time_factor": self.achieved[0],
            "steps_per_second": self.achieved[1], "step_seconds": self.march.step_seconds,
            "max_lag_steps": self.max_lag_steps, "missed_deadlines": self.missed,
            "paused": self.paused, "parameter_changes_accepted": self.accepted,
            "parameter_changes_applied": self.applied, **config}, fqn)]
        for name, system in self.march.systems.items():
            statuses.append(messages.status(
                f"harvester_sim: {name}", "error" if self.march.fault else "ok",
                self.march.fault or "marching", {
                    "flutter_margin": self.march.flutter_margin(name), "states": system.n,
                    "substeps": self.march.substeps[name],
                    "u_star": system.info.get("u_star"), "mounting": system.info.get("mounting"),
                    "chi": system.info.get("chi"), "r": system.info.get("r")}, fqn))
        if self.log is None:
            statuses.append(messages.status("harvester_sim: log", "ok", "disabled", {}, fqn))
        else:
            statuses.append(messages.status(
                "harvester_sim: log", "error" if self.log.error else "ok",
                self.log.error or "logging", {"path": str(self.log.path)}, fqn))
        return statuses

    def close(self) -> None:
        """Finish the log (summary and index)."""
        if self.log is not None:
            self.log.close()
            self.log = None


def _integers_as_doubles(params: list[Parameter]) -> list[Parameter]:
    """``ros2 param set /harvester_sim u_star 7`` sends an integer: take it as the double
    it means (rclpy would refuse the type before the node could say why)."""
    doubles = {spec.name for spec in PARAMETERS if type(spec.default) is float}
    return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            if p.name in doubles and p.type_ == Parameter.Type.INTEGER else p for p in params]


def main(args: list[str] | None = None) -> int:
    """Entry point of ``sim`` (``ros2 run harvester_sim sim``) and ``harvester-sim node``.

    Exit status 0 after SIGINT/SIGTERM (log finished), 2 on a bad configuration.
    """
    # Our own SIGINT/SIGTERM handlers only ask the spin loop to stop: rclpy's handler
    # invalidates the context at once, which can land in the middle of a tick's publishing.
    stop = threading.Event()
    try:
        init(args, signal_handler_options=SignalHandlerOptions.NO)
    except ValueError as exc:          # malformed --ros-args: rcl's reason, in one line
        print(f"sim: error: {exc}", file=sys.stderr)
        return 2
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    node = None
    try:
        node = HarvesterNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)     # the 10 ms timer wakes it far sooner
    except STARTUP_ERRORS as exc:     # a bad configuration, the log path included
        print(f"sim: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
