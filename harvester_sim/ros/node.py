"""The ``sim`` node: the live harvester marched in real time, published and logged.

``ros2 run harvester_sim sim`` and ``harvester-sim node`` both run :func:`main`. One
callback, the tick, does the work: it asks the pacer how many whole Heun steps the wall
clock owes, marches them (``LiveMarch``) in pieces, publishing the samples that fell due
(``Sampler``) as it goes, then the clock, the markers and the periodic reports when they
are due, and sets its own next wake-up (:attr:`HarvesterNode.next_tick`): the wall time at
which the next sample falls due (at least MIN_TICK and at most MAX_TICK away; back to back
when unpaced). So the node wakes once per sample at the defaults (50 a second), not at a
fixed rate, and a sample is published as soon as it is due. :func:`main` calls the tick
from its spin loop, which waits for the executor's events until then (a timer would wake
the executor's timer thread as well: half as much CPU again per wake-up); a node added to
another executor ticks on a timer instead (``tick_timer=True``). Parameter callbacks
validate and build a change (``LiveMarch.candidate``) and stage it; the tick applies
staged changes before it steps.
Everything runs in one executor thread (rclpy's EventsExecutor), so a service or a change
is always handled between two steps, at most one tick late.
The inputs ``gust`` and ``flap_moment`` (std_msgs/Float64, relative to the namespace; one
command drives every model marched) are validated, limited and timed out (``Command``)
and held by the march from its next step on; what the march applies is published on
``inputs`` wherever it changes (``LiveMarch.records``), so that a log repeats exactly.
Every callback is guarded: an unexpected exception stops the march as a fault, is logged
once with its traceback and reported on /diagnostics; the node stays up, ~/reset recovers.
"""
from __future__ import annotations

import gc
import math
import signal
import sys
import threading
import time
import traceback

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from .. import __version__
from ..live import units
from ..live.commands import Command
from ..live.march import LiveMarch
from ..live.pacing import Pacer, PieceCost, next_on_grid
from ..live.parameters import BY_NAME, PARAMETERS, check, defaults, doubles
from ..live.report import Report, lco_line, si_keys
from ..live.sampling import TOLERANCE, Sampler
from ..logs.cdr import Template, serialize
from ..logs.writer import McapLogger, type_name
from ..model.system import INPUT_NAMES
from . import messages
from .descriptors import check_overrides, descriptor, integers_as_doubles
from .markers import SectionMarkers, model_offsets
from .outlet import outlet
from .samples import TOPICS as SAMPLE_TOPICS
from .samples import SamplePublisher
from .startup import STARTUP_ERRORS, init, one_line, quiet

MIN_TICK = 0.005            # wall seconds: the shortest wait between two paced ticks
MAX_TICK = 0.02             # ... and the longest: staged changes and timeouts wait at most this
TICK_BUDGET = 0.005         # wall seconds of marching per unpaced tick: a request waits
                            # about one tick; a paced tick's pieces are sized to it
SWITCH_INTERVAL = 0.0005    # seconds a thread may hold the GIL while another waits (5 ms default)
FLAT_OUT_EVENTS = 4         # events served between two ticks marching as fast as possible
                            # (an empty spin_once(0) costs ~40 us of a 5 ms tick)
TICK_WALL_LIMIT = 0.02      # wall seconds after which a paced tick stops catching up
PIECE = TICK_BUDGET         # seconds per piece when unpaced (one a tick: a piece's own cost
                            # is ~0.1 ms); the budget is overrun by at most one
LOOKAHEAD = 0.2             # wall seconds of steps a paced tick marches ahead (handed out by
                            # the next ticks: one march per LOOKAHEAD, not per sample)
DIAGNOSTICS_PERIOD = 1.0    # wall seconds
LCO_PERIOD = 0.5            # wall seconds
LCO_TAU = 2000.0            # ... and at most this much tau apart: faster than real time a
                            # tracker (mppt) reads the new case within LCO_TAU of its change
CLOCK_PERIOD = 0.05         # wall seconds between two /clock messages, at most (20 Hz)
STATUS_PERIOD = 10.0        # wall seconds between status lines on the terminal
SAMPLE_QOS = QoSProfile(depth=100)   # bursts of samples when running faster than real time
MARKER_QOS = QoSProfile(depth=10)    # a display stream: only the newest frames matter
COMMAND_QOS = QoSProfile(depth=10)   # reliable, as ros2 topic pub and most controllers offer
INPUT_LIMITS = {"gust": "max_gust", "flap_moment": "max_flap_moment"}
"""The parameter that limits each command input."""
SERVICE_QOS = QoSProfile(depth=1000)  # a burst of requests is queued, not dropped (as rclpy's
                                      # parameter services)
TOPICS = (*SAMPLE_TOPICS, ("lco", messages.DiagnosticStatus))
"""Per-model topics, relative to the namespace (under nfom/ and nrom/ for model both)."""


class HarvesterNode(Node):
    """Node ``harvester_sim``: topics relative to its namespace, services private."""

    def __init__(self, *, tick_timer: bool = True, **kwargs):
        # overrides become parameters first, so that each can be checked by name and type;
        # rclpy's TimeSource would log, then ignore, a use_sim_time that is not a bool:
        # _declare_parameters refuses it, in one line
        with quiet("harvester_sim"):
            super().__init__("harvester_sim",
                             automatically_declare_parameters_from_overrides=True, **kwargs)
        self.values = self._declare_parameters()
        self.march = LiveMarch(self.values)
        self.rtf, self.sample_rate = self.values["real_time_factor"], self.values["sample_rate"]
        self.paused = self.values["start_paused"]
        self._pending: list[tuple[dict, dict, dict | None]] = []
        self._ahead: dict = {}          # the values once the pending changes are applied
        self._checked = None            # the request the pre-set callback found valid
        self._outlets: dict = {}        # logged publisher -> its Outlet
        self.accepted = self.applied = 0
        self.internal_errors = 0
        self._errors_logged: set = set()
        self.commands = {name: Command(name, self.values[INPUT_LIMITS[name]],
                                       self.values["command_timeout"]) for name in INPUT_NAMES}
        self._commands_live = False     # a command is held (Command.held): it may time out
        self._create_interfaces(tick_timer)
        self.log = self._open_log(self.values["log_path"])
        self._publish_records()

        self.march.warm_up()            # the compiled kernels load before the clock starts
        now = time.monotonic()
        self.pacer = Pacer(self.rtf, now, self.march.sim_time)
        self.cost = PieceCost()                     # of a march piece, published, in CPU time
        self.missed = 0
        self.ticks = 0                  # wake-ups of the tick (once per sample at the defaults)
        self.lag_steps = self.max_lag_steps = 0.0
        self.last_missed = -math.inf
        self._first_tick = True
        self.reported_fault = None
        self._last_lco = self._last_diag = self._last_status = now
        self._last_lco_tau = self.march.tau
        self._next_markers = self._next_clock = now
        self.report = Report(now, self.march.sim_time, self.march.steps)
        self.sampler = Sampler(self.sample_rate, self.march.sim_time)
        self._publish_samples(self.march.current())       # instant 0: the initial state
        self.get_logger().info(
            f"marching {'+'.join(self.march.systems)} at U* = {self.values['u_star']:g} "
            f"({self.values['mounting']}, chi = {self.values['chi']:g}, r = {self.values['r']:g}), "
            f"{self._si_case()}real_time_factor {self.rtf:g}"
            f"{', paused' if self.paused else ''}; "
            f"log {self.values['log_path'] or 'disabled'}")

    # -- set-up ------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        """Declare the table's parameters with their descriptors; an override addressed to
        this node (``-p``, ``--params-file``) sets the value, an integer for a double is the
        double it means, and a key that names no parameter of the node is refused."""
        check_overrides(self, PARAMETERS)
        values, given = defaults(), set()
        for spec in PARAMETERS:
            if self.has_parameter(spec.name):        # overridden: declared by its value's type
                (override,) = integers_as_doubles([self.get_parameter(spec.name)], doubles())
                self.undeclare_parameter(spec.name)
                values[spec.name] = override.value
                given.add(spec.name)
            reason = check(spec.name, values[spec.name])
            if reason:
                raise ValueError(reason)
        values = units.startup(values, given)      # the pairs U*/U and r/R agree
        ranges = units.ranges(values)
        for spec in PARAMETERS:
            try:
                self.declare_parameter(spec.name, values[spec.name],
                                       descriptor(spec, ranges.get(spec.name)),
                                       ignore_override=True)
            except InvalidParameterValueException as exc:
                raise ValueError(f"parameter {spec.name}: {exc}") from None
        return values

    def _create_interfaces(self, tick_timer: bool) -> None:
        """Every publisher, service and parameter callback of the node, and the tick's
        timer with ``tick_timer``."""
        several = len(self.march.systems) > 1
        self.samples = SamplePublisher(self, self.march.systems, SAMPLE_QOS)
        self.samples.scales = units.scales(self.values)
        self.lco_pubs = {name: self.create_publisher(
            messages.DiagnosticStatus, f"{name}/lco" if several else "lco", SAMPLE_QOS)
            for name in self.march.systems}
        self.inputs_pub = self.create_publisher(messages.JointState, "inputs", SAMPLE_QOS)
        self.command_subs = {name: self.create_subscription(
            messages.Float64, name, self._guarded(
                f"the {name} subscription", lambda msg, name=name: self._on_command(name, msg)),
            COMMAND_QOS) for name in INPUT_NAMES}
        self.clock_pub = self.create_publisher(messages.Clock, "/clock", 10)
        self._clock_frame = Template(messages.clock(0.0))      # once per tick: patched, not built
        self.diag_pub = self.create_publisher(messages.DiagnosticArray, "/diagnostics", 10)
        self.markers = self._create_markers()
        self.create_service(Trigger, "~/reset", self._guarded("~/reset", self._on_reset,
                                                              _failed_response),
                            qos_profile=SERVICE_QOS)
        self.create_service(SetBool, "~/pause", self._guarded("~/pause", self._on_pause,
                                                              _failed_response),
                            qos_profile=SERVICE_QOS)
        self.add_pre_set_parameters_callback(self._guarded(
            "the parameter callback", self._pre_set_parameters, lambda params, message: params))
        self.add_on_set_parameters_callback(self._guarded(
            "the parameter callback", self._on_set_parameters,
            lambda params, message: SetParametersResult(successful=False, reason=message)))
        self.add_post_set_parameters_callback(self._guarded(
            "the parameter callback", self._post_set_parameters))
        # steady time: with use_sim_time the node's clock would wait for the /clock it publishes
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.tick = self._guarded("the tick", self._tick)
        self.next_tick = time.monotonic() + MIN_TICK
        self.timer = (self.create_timer(MIN_TICK, self.tick, clock=steady) if tick_timer
                      else None)

    def _open_log(self, path: str):
        if not path:
            return None
        config = {**self.values, "package_version": __version__,
                  "node": self.get_fully_qualified_name()}
        log = McapLogger(path, config)

        def add(pub, kind, qos=None):
            self._outlets[pub] = outlet(pub)
            log.add_channel(self._outlets[pub].topic, type_name(kind), qos)

        for name, outlets in self.samples.outlets.items():
            for topic, kind in SAMPLE_TOPICS:
                log.add_channel(outlets[topic].topic, type_name(kind), SAMPLE_QOS)
            add(self.lco_pubs[name], messages.DiagnosticStatus, SAMPLE_QOS)
        for pub, _ in self.markers.values():
            add(pub, MarkerArray, MARKER_QOS)
        add(self.inputs_pub, messages.JointState, SAMPLE_QOS)
        for sub in self.command_subs.values():
            log.add_channel(sub.topic_name, type_name(messages.Float64), COMMAND_QOS)
        add(self.clock_pub, messages.Clock)
        add(self.diag_pub, messages.DiagnosticArray)
        log.add_channel("/parameter_events", "rcl_interfaces/msg/ParameterEvent")
        log.write("/parameter_events", messages.parameter_event(
            self.get_fully_qualified_name(), self.values, 0.0, new=True), 0)
        self.samples.log = log
        return log

    def _publish(self, pub, msg, sim_time_s: float) -> None:
        """Publish ``msg`` (a message, or its CDR bytes) and log it at ``sim_time_s``;
        serialized once when logged."""
        if self.log is None:
            pub.publish(msg)
            return
        data = msg if isinstance(msg, bytes) else serialize(msg)
        send = self._outlets[pub]
        send.publish(data)
        self.log.write_serialized(send.topic, data, messages.sim_ns(sim_time_s))

    # -- the last line of defence -------------------------------------------------
    def _guarded(self, where: str, callback, answer=None):
        """``callback``, with any exception caught at the boundary: the march stops as for
        a divergence fault and ``answer(*args, message)`` (if given) is returned."""
        def run(*args):
            try:
                return callback(*args)
            except Exception:  # noqa: BLE001 - the node outlives a failing callback
                message = self._internal_error(where)
                return answer(*args, message) if answer is not None else None
        return run

    def _internal_error(self, where: str) -> str:
        """Stop the march on the exception being handled; log each distinct one once, with
        its traceback; report it on /diagnostics. Returns the fault message."""
        exc = sys.exc_info()[1]
        self.internal_errors += 1
        fault = (f"internal error in {where}: {type(exc).__name__}: {exc}; "
                 "the march is stopped, ~/reset restarts it")
        key = (where, type(exc).__name__, str(exc))
        if key not in self._errors_logged:
            self._errors_logged.add(key)
            self.get_logger().error(f"{fault}\n{traceback.format_exc().rstrip()}")
        if not self.march.fault:
            self.march.fault = self.reported_fault = fault
            try:
                self._publish_diagnostics()
            except Exception:  # noqa: BLE001 - the report itself failed; the log has it
                pass
        return fault

    # -- inputs ------------------------------------------------------------------
    def _on_command(self, name: str, msg) -> None:
        """A command on ``gust`` or ``flap_moment``: logged as received, held by the march
        from its next step when valid (clamped to the limit), refused when not finite."""
        command = self.commands[name]
        if self.log is not None:
            self.log.write(self.command_subs[name].topic_name, msg,
                           messages.sim_ns(self.march.sim_time))
        came_back = command.timed_out
        refused, clamped = command.refused, command.clamped
        if command.receive(msg.data, time.monotonic()):
            self._commands_live = True
            self._hold_commands()
        if refused == 0 and command.refused:         # the first of each kind, on the terminal
            self.get_logger().warn(f"{name}: refused a command that is not finite ({msg.data}); "
                                   "further ones are counted on /diagnostics")
        if clamped == 0 and command.clamped:
            self.get_logger().warn(f"{name}: clamped a command beyond {INPUT_LIMITS[name]} = "
                                   f"{command.limit:g}; further ones are counted on /diagnostics")
        if came_back and not command.timed_out:
            self._publish_diagnostics()

    def _hold_commands(self) -> None:
        """The march holds the current value of every input from its next step on."""
        self.march.set_command([self.commands[name].value for name in INPUT_NAMES])

    def _expire_commands(self, now: float) -> None:
        """Silent inputs return to 0 (WARN on /diagnostics at once)."""
        expired = [name for name, command in self.commands.items() if command.expire(now)]
        self._commands_live = any(command.held for command in self.commands.values())
        if expired:
            self._hold_commands()
            for name in expired:
                self.get_logger().warn(f"{name}: no command for {self.commands[name].timeout:g} "
                                       "s (command_timeout): returned to 0")
            self._publish_diagnostics()

    def _publish_records(self) -> None:
        """What the march applies from each of its new records on, on ``inputs``."""
        records, self.march.records = self.march.records, []
        for record in records:
            self._publish(self.inputs_pub, messages.inputs(record, INPUT_NAMES), record.sim_time)

    # -- parameters and services -------------------------------------------------
    def _staged(self) -> dict:
        """The parameter values once the changes waiting for the tick are applied."""
        return self._ahead if self._pending else self.values

    def _pre_set_parameters(self, params) -> list:
        """An integer for a double is the double; the followers of the ``units`` rule
        (live/units.py) that a request moves join it, so that they are shown. A request the
        rule refuses passes unchanged: :meth:`_on_set_parameters` says why."""
        params = integers_as_doubles(params, doubles())
        self._checked = None
        staged = self._staged()
        requested = {p.name: p.value for p in params}
        try:
            full = units.changes(staged, requested)
        except (ValueError, TypeError):
            return params
        if "omega_alpha" in full:
            # rclpy checks the followers against the descriptors before the node does:
            # they admit the ranges of both wings until the change is done
            new = units.ranges({**staged, **full})
            self._describe_si_ranges(staged, {
                name: (min(low, new[name][0]), max(high, new[name][1]))
                for name, (low, high) in units.ranges(staged).items()})
        names = {p.name for p in params}
        followers = [Parameter(name, Parameter.Type.DOUBLE, float(value))
                     for name, value in full.items() if name not in names]
        self._checked = requested
        return params + followers

    def _post_set_parameters(self, params) -> None:
        """A new omega_alpha moves the ranges of flow_speed and load_resistance."""
        if any(p.name == "omega_alpha" for p in params):
            self._describe_si_ranges(self._staged())

    def _describe_si_ranges(self, values: dict, ranges: dict | None = None) -> None:
        """The descriptors of flow_speed and load_resistance with the ranges of the wing of
        ``values`` (or ``ranges``)."""
        ranges = units.ranges(values) if ranges is None else ranges
        for name, span in ranges.items():
            current = self.describe_parameter(name).floating_point_range[0]
            if (current.from_value, current.to_value) != span:
                self.set_descriptor(name, descriptor(BY_NAME[name], span))

    def _on_set_parameters(self, params) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        for name, value in changes.items():
            reason = check(name, value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        checked, self._checked = self._checked, None
        if checked is None:             # the pre-set callback found the request refused
            try:
                units.changes(self._staged(), changes)
            except (ValueError, TypeError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        base = self._pending[-1][1] if self._pending else None
        try:
            config, systems = self.march.candidate(changes, base)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if not self._pending:
            self._ahead = dict(self.values)
        self._ahead.update(changes)
        self._pending.append((changes, config, systems))
        self.accepted += 1
        return SetParametersResult(successful=True)

    def _apply_pending(self) -> None:
        while self._pending:
            changes, config, systems = self._pending.pop(0)   # a failing change is dropped
            self.march.apply(config, systems)
            if systems is not None:
                self.samples.rebuild(self.march.systems)
            self._publish_records()       # before the change, which applies from its step
            self.values.update(changes)
            if any(key in changes for key in units.CASE_KEYS):
                self.samples.scales = units.scales(self.values)
            if any(key in changes for key in ("command_timeout", *INPUT_LIMITS.values())):
                for name, command in self.commands.items():
                    command.set_limits(self.values[INPUT_LIMITS[name]],
                                       self.values["command_timeout"])
                self._hold_commands()
            if "real_time_factor" in changes:
                self.rtf = changes["real_time_factor"]
                self._rebase(self.rtf)
            if "sample_rate" in changes:
                self.sample_rate = changes["sample_rate"]
                self.sampler.restart(self.sample_rate, self.march.sim_time)
                self._publish_samples(self.march.current())
            if self.log is not None:
                self.log.write("/parameter_events", messages.parameter_event(
                    self.get_fully_qualified_name(), changes, self.march.sim_time),
                    messages.sim_ns(self.march.sim_time))
            self.applied += 1

    def _rebase(self, rate: float | None = None) -> None:
        """The pacer and the achieved rates start again from now (optionally at a new rate)."""
        now = time.monotonic()
        self.pacer.rebase(now, self.march.sim_time, rate)
        self.report.rebase(now, self.march.sim_time, self.march.steps)

    def _schedule(self) -> None:
        """The next tick: when the next sample falls due, or MAX_TICK from now, whichever
        comes first (at least MIN_TICK from now). A marker frame rides on the sample tick
        that follows it within a frame period (a tick of its own otherwise), so that at the
        defaults the node wakes once per sample. Marching as fast as possible the spin loop
        calls the tick back to back (:attr:`flat_out`) and the timer waits MAX_TICK: a
        shorter period than a tick's work would queue a timer event per period."""
        now = time.monotonic()
        running = not (self.paused or self.march.fault)
        if running and self.pacer.unpaced:
            delay = MAX_TICK
        else:
            wake = now + MAX_TICK
            if running:
                wake = min(wake, self._sample_due())
            if self.markers:
                slack = 1.0 / self.values["marker_rate"] if running else 0.0
                if self._next_markers + slack < wake:
                    wake = self._next_markers
            delay = max(MIN_TICK, wake - now)
        self.next_tick = now + delay
        if self.timer is not None:
            self.timer.timer_period_ns = round(delay * 1e9)
            self.timer.reset()

    @property
    def flat_out(self) -> bool:
        """Marching as fast as possible: the spin loop may call :attr:`tick` at once."""
        return self.pacer.unpaced and not (self.paused or self.march.fault)

    def _sample_due(self) -> float:
        """Wall time at which the pacer owes the step of the next sample instant."""
        march, h = self.march, self.march.step_seconds
        instant = self.sampler.instant(self.sampler.taken)
        j = max(math.ceil((instant - march.segment_start) / h - TOLERANCE),
                march.segment_steps + 1)
        return self.pacer.wall_time(march.segment_start + j * h)

    def _on_reset(self, request, response):
        self._apply_pending()
        self.march.reset()
        self._publish_records()
        self.reported_fault = None
        self._rebase()
        self._schedule()
        response.success = True
        response.message = f"reset to the initial condition at t = {self.march.sim_time:.6f} s"
        self._publish_diagnostics()
        return response

    def _on_pause(self, request, response):
        resumed = self.paused and not request.data
        self.paused = bool(request.data)
        if resumed:
            self._rebase()
            self._schedule()
        response.success = True
        response.message = "paused" if self.paused else "running"
        return response

    # -- the tick ----------------------------------------------------------------
    def _tick(self) -> None:
        """Staged changes, the periodic reports, the march, the markers; the next tick."""
        self.ticks += 1
        if self._first_tick:            # the wall clock starts now: set-up time is not owed
            self._first_tick = False
            self._rebase()
        now = time.monotonic()
        self._apply_pending()
        if self._commands_live:
            self._expire_commands(now)
        if now - self._last_lco >= LCO_PERIOD or self._lco_tau_due():
            self._last_lco, self._last_lco_tau = now, self.march.tau
            self._publish_lco()
        if now - self._last_diag >= DIAGNOSTICS_PERIOD:
            self._last_diag = now
            self._publish_diagnostics()
        if not (self.paused or self.march.fault):
            self._march()
        if self.markers and now >= self._next_markers:
            # a display rate in wall time, apart from the march and its samples
            self._next_markers = next_on_grid(self._next_markers, now,
                                              1.0 / self.values["marker_rate"])
            self._publish_markers()
        if self.march.fault and self.reported_fault != self.march.fault:
            self.reported_fault = self.march.fault
            self.get_logger().error(self.march.fault)
            self._publish_diagnostics()
        self._schedule()

    def _march(self) -> None:
        """March the steps owed now in pieces, publishing each piece's samples: unpaced, as
        many as fit in TICK_BUDGET wall seconds; paced, all that is owed, unless that takes
        TICK_WALL_LIMIT wall seconds (a tick after a stall catches up at once, however many
        pieces it needs). A paced tick that ends still owing steps is a missed deadline."""
        now = time.monotonic()
        step, unpaced = self.march.step_seconds, self.pacer.unpaced
        owed = math.inf if unpaced else self.pacer.owed_steps(now, self.march.sim_time, step)
        # paced, what a tick owes fits one piece unless the tick is far behind; unpaced,
        # smaller pieces let the wall clock be checked a few times per tick
        piece = self.cost.steps_within(PIECE if unpaced else TICK_BUDGET)
        ahead = 0 if unpaced else min(round(LOOKAHEAD * self.rtf / step), piece)
        # a piece's cost: paced, the thread's CPU (a preempted piece is no dearer);
        # unpaced, wall time, which the log's writer thread takes its GIL share of
        clock = time.monotonic if unpaced else time.thread_time
        marched = 0
        while owed > 0 and not self.march.fault:
            n = int(min(owed, piece))
            start = clock()
            chunk = self.march.advance(n, ahead=ahead)
            self._publish_records()
            self._publish_samples(chunk)
            self.cost.update(n, clock() - start)
            owed -= n
            marched += len(chunk)
            wall = time.monotonic() - now
            if wall >= (TICK_BUDGET if unpaced else TICK_WALL_LIMIT):
                break
            if self._lco_tau_due():
                break        # the next tick reports: LCO_TAU apart, give or take a piece
        if marched:
            if now >= self._next_clock:
                self._next_clock = next_on_grid(self._next_clock, now, CLOCK_PERIOD)
                t = self.march.sim_time
                self._clock_frame.pack(("clock", "sec"), "iI", *messages.stamp_fields(t))
                self._publish(self.clock_pub, self._clock_frame.bytes(), t)
            self.report.marched(time.monotonic(), self.march.sim_time, self.march.steps)
        if not unpaced and not self.march.fault:
            if owed > 0:
                self.missed += 1
                self.last_missed = now
            self.lag_steps = (self.pacer.target(now) - self.march.sim_time) / step
            self.max_lag_steps = max(self.max_lag_steps, self.lag_steps)

    def _publish_samples(self, chunk) -> None:
        """Publish the first step at or after each sample instant (``Sampler``), once."""
        self.samples.publish_due(chunk, self.sampler, self.march.config["chi"],
                                 self.march.config["r"])

    def _lco_tau_due(self) -> bool:
        """LCO_TAU marched since the last lco report (either way: a reset takes tau back)."""
        return abs(self.march.tau - self._last_lco_tau) >= LCO_TAU

    def _publish_lco(self) -> None:
        t = self.march.sim_time
        case = {k: self.march.config[k] for k in ("u_star", "chi", "r", "mounting")}
        case["tau"] = self.march.tau
        case["units"] = self.values["units"]
        report = time.monotonic() - self._last_status >= STATUS_PERIOD
        lines = []
        for name, pub in self.lco_pubs.items():
            estimate = self.march.lco(name)
            msg = messages.lco(estimate, {"model": name, **case,
                                          **si_keys(self.values, case, estimate)},
                               self.get_fully_qualified_name())
            self._publish(pub, msg, t)
            if report and estimate is not None:
                lines.append(lco_line(name, estimate))
        if report:
            # a terminal user sees the harvester working without a subscriber
            self._last_status = time.monotonic()
            self.get_logger().info(f"tau {self.march.tau:.0f}, U* {case['u_star']:g}: "
                                   + ("; ".join(lines) or "no whole cycle yet"))

    def _si_case(self) -> str:
        """The flow and the load in SI for the start-up line, with units si."""
        if self.values["units"] != "si":
            return ""
        return (f"units si: U = {self.values['flow_speed']:.4g} m/s, "
                f"R = {self.values['load_resistance']:.4g} ohm; ")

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
            self._publish(pub, markers.serialized(x, case, t), t)

    def _publish_diagnostics(self) -> None:
        t = self.march.sim_time
        self._publish(self.diag_pub, messages.diagnostics(self.diagnostic_statuses(), t), t)

    def diagnostic_statuses(self) -> list:
        """march (timing, case), one per model (flutter margin), inputs, log
        (harvester_sim.live.report)."""
        fqn = self.get_fully_qualified_name()
        return [messages.status(*status, fqn) for status in self.report.statuses(self)]

    def close(self) -> None:
        """Finish the log (summary and index)."""
        if self.log is not None:
            self.log.close()
            self.log = None


def _failed_response(request, response, message: str):
    response.success = False
    response.message = message
    return response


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
    previous = {signum: signal.signal(signum, lambda *_: stop.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    node = executor = None
    try:
        node = HarvesterNode(tick_timer=False)
        executor = EventsExecutor()
        executor.add_node(node)
        # what start-up built (modules, numba, the message classes) lives as long as the
        # process: out of the collector's sight, a full collection no longer walks it
        # (tens of ms that a tick or a service request would wait for)
        gc.freeze()
        # the log's writer thread holds the GIL for a few ms at a time; each DDS publish
        # releases it, and getting it back waits for the holder's switch interval
        sys.setswitchinterval(SWITCH_INTERVAL)
        # spin_once raises ExternalShutdownException once the context is shut down
        while not stop.is_set():
            if node.flat_out:
                # as fast as possible: serve what waits, then march on without waiting
                # for the timer (a wake-up per tick costs a time slice on a loaded machine)
                for _ in range(FLAT_OUT_EVENTS):
                    executor.spin_once(timeout_sec=0.0)
            else:
                wait = node.next_tick - time.monotonic()
                if wait > 0.0:
                    executor.spin_once(timeout_sec=wait)   # an event, or the tick's time
                    if time.monotonic() < node.next_tick:
                        continue                           # an event came first
            node.tick()
    except STARTUP_ERRORS as exc:     # a bad configuration, the log path included
        print(f"sim: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if executor is not None:
            executor.shutdown()      # before the node goes: no callback runs on a destroyed node
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        for signum, handler in previous.items():     # a caller's own handlers (pytest's)
            signal.signal(signum, handler)
    return 0
