"""Test harness for the node: the node as a subprocess, a probe rclpy node in this one.

The node runs as the installed ``sim`` console script with env=ros_env (own domain,
loopback only). The probe uses its own rclpy Context on the same domain, so several
tests (and other test files) never share ROS state.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest


class NodeProcess:
    """``sim --ros-args -p k:=v ...`` in the background; stderr kept for diagnosis.

    ``executable``: the program (default the installed ``sim``), or a list that starts the
    command line (e.g. an interpreter and a wrapper script)."""

    def __init__(self, env: dict, params: dict, cwd: Path, executable=None, extra=()):
        if isinstance(executable, (list, tuple)):
            args = [str(part) for part in executable] + ["--ros-args"]
        else:
            args = [str(executable or Path(sys.prefix) / "bin" / "sim"), "--ros-args"]
        for key, value in params.items():
            args += ["-p", f"{key}:={_ros_value(value)}"]
        args += list(extra)
        self.proc = subprocess.Popen(args, env=env, cwd=cwd, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait_for(self, text: str, timeout: float = 30.0) -> None:
        """Until a line of the output contains ``text`` (or the process exits)."""
        deadline = time.monotonic() + timeout
        while not any(text in line for line in self.lines):
            if self.proc.poll() is not None:
                raise AssertionError(f"exited with {self.proc.returncode}:\n{self.output}")
            if time.monotonic() > deadline:
                raise AssertionError(f"no {text!r} after {timeout} s:\n{self.output}")
            time.sleep(0.05)

    def wait_started(self, timeout: float = 30.0) -> None:
        """Until the node says it is marching (or fails)."""
        self.wait_for("marching", timeout)

    def stop(self, sig=signal.SIGINT, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(2.0)
        return self.proc.returncode


def _ros_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if value == "":
        return "''"
    return str(value)


class Probe:
    """An rclpy node on the test's domain: subscriptions, parameter client, services."""

    def __init__(self, env: dict, name: str = "probe"):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
            os.environ[key] = env[key]
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]),
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.nodes = [self.node]
        self.subscriptions: list = []       # (topic, rclpy Subscription) of record()
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def extra_node(self, name: str):
        import rclpy
        node = rclpy.create_node(name, context=self.context)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def record(self, msg_type, topic: str, node=None, depth: int = 1000) -> list:
        """Append every message on ``topic`` (with its wall receipt time) to a list."""
        got: list = []
        self.subscriptions.append((topic, (node or self.node).create_subscription(
            msg_type, topic, lambda m: got.append((time.monotonic(), m)), depth)))
        return got

    def matched(self, *topics: str, count: int = 1):
        """A predicate for spin_until: every recording subscription of ``topics`` is
        matched to exactly ``count`` publishers (0: the publishers are gone)."""
        subs = [sub for topic, sub in self.subscriptions if topic in topics]
        assert len(subs) >= len(topics), f"not all of {topics} are recorded"
        return lambda: all(sub.get_publisher_count() == count for sub in subs)

    def spin_until(self, predicate, timeout: float, what: str = "condition"):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)
            value = predicate()
            if value:
                return value
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def wait_future(self, future, timeout: float = 10.0):
        self.spin_until(future.done, timeout, "a service response")
        return future.result()

    def parameters(self, target: str = "/harvester_sim"):
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(self.node, target)
        assert client.wait_for_services(10.0), "parameter services of the node not found"
        self.round_trip(client.list_parameters)
        return client

    def round_trip(self, ask, timeout: float = 10.0, patience: float = 1.0):
        """The response to ``ask()`` (a call of an idempotent request), asked again every
        ``patience`` seconds until one comes: a service found may not have matched the
        client's response reader yet, and the response it sends before that is lost."""
        deadline = time.monotonic() + timeout
        while True:
            future = ask()
            try:
                return self.wait_future(future, min(patience, deadline - time.monotonic()))
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise

    def set(self, client, **values) -> list:
        """Set parameters (one request); the SetParametersResult of each."""
        from rclpy.parameter import Parameter
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        return list(self.wait_future(future).results)

    def call(self, srv_type, name: str, request):
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(10.0), f"service {name} not found"
        return self.wait_future(client.call_async(request))

    def close(self):
        import rclpy
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


def check_descriptors(probe, client, specs) -> list:
    """The node's descriptors of ``specs`` (a Spec table) carry their descriptions,
    read-only flags and ranges; returns them."""
    described = probe.wait_future(client.describe_parameters([s.name for s in specs])).descriptors
    for spec, desc in zip(specs, described):
        assert desc.description == spec.description and desc.read_only == spec.read_only
        if spec.low is not None:
            (span,) = desc.floating_point_range
            assert (span.from_value, span.to_value) == (spec.low, spec.high)
    return described


def values(status) -> dict:
    """KeyValues of a DiagnosticStatus as a dict of str."""
    return {kv.key: kv.value for kv in status.values}


def latest_status(diagnostics: list, name: str):
    """The newest DiagnosticStatus called ``name`` in recorded /diagnostics messages."""
    for _, array in reversed(diagnostics):
        for status in array.status:
            if status.name == name:
                return status
    return None


def lco_reached(lco: list, u_star: float, tau: float):
    """A predicate for Probe.spin_until: the newest recorded lco estimate is of U* =
    ``u_star`` at tau >= ``tau`` (its KeyValues, else None)."""
    def check():
        if lco:
            v = values(lco[-1][1])
            if float(v["u_star"]) == u_star and float(v["tau"]) >= tau:
                return v
        return None
    return check


def run_schedule(env: dict, cwd: Path, params: dict, schedule, log_path: Path,
                 timeout: float = 240.0) -> None:
    """Start the node with ``params`` logging to ``log_path``, follow ``schedule``
    [(u_star, tau_span)]: each U* after the first set over ROS once the one before ran
    tau_span (from its first lco estimate), then stop the node (exit status 0)."""
    from diagnostic_msgs.msg import DiagnosticStatus

    node = NodeProcess(env, {**params, "log_path": str(log_path)}, cwd)
    probe = None
    try:
        node.wait_started()
        probe = Probe(env)
        topic = "/nfom/lco" if params.get("model") == "both" else "/lco"
        lco = probe.record(DiagnosticStatus, topic)
        client = probe.parameters()
        for k, (u_star, tau_span) in enumerate(schedule):
            if k:
                assert probe.set(client, u_star=u_star)[0].successful
            start = float(probe.spin_until(lco_reached(lco, u_star, 0.0), timeout,
                                           f"U* = {u_star}")["tau"])
            probe.spin_until(lco_reached(lco, u_star, start + tau_span), timeout,
                             f"{tau_span} tau at U* = {u_star}")
    finally:
        if probe is not None:
            probe.close()
        assert node.stop() == 0, node.output


@pytest.fixture
def start(ros_env, tmp_path):
    """start(params, **NodeProcess options) -> running NodeProcess; every node is stopped
    at teardown."""
    procs = []

    def _start(params, **kw):
        proc = NodeProcess(ros_env, params, tmp_path, **kw)
        procs.append(proc)
        proc.wait_started()
        return proc
    yield _start
    for proc in procs:
        proc.stop(timeout=10.0)


@pytest.fixture
def nodes(ros_env, tmp_path):
    """nodes(params, executable=None, ready="marching", extra=()) -> NodeProcess, once its
    output shows ``ready``; every process is stopped (SIGINT) at teardown, and must exit
    with 0."""
    procs = []

    def _start(params, executable=None, ready="marching", extra=()):
        proc = NodeProcess(ros_env, params, tmp_path, executable=executable, extra=extra)
        procs.append(proc)
        proc.wait_for(ready)
        return proc
    yield _start
    codes = [(p.stop(), p.output) for p in reversed(procs)]
    assert all(code == 0 for code, _ in codes), codes


@pytest.fixture
def probe(ros_env):
    """A Probe on the test's domain, closed at teardown."""
    p = Probe(ros_env)
    yield p
    p.close()


def round_trips(probe, send, count: int, timeout: float = 10.0) -> list[float]:
    """Wall seconds of ``count`` request/response round trips, one after another;
    ``send(i)`` sends request i and returns its future."""
    seconds = []
    for i in range(count):
        t0 = time.perf_counter()
        future = send(i)
        probe.spin_until(future.done, timeout, f"response {i}")
        seconds.append(time.perf_counter() - t0)
    return seconds


def burst(probe, send, count: int, timeout: float = 30.0) -> int:
    """Send ``count`` requests at once, then wait for them: how many were answered."""
    futures = [send(i) for i in range(count)]
    try:
        probe.spin_until(lambda: all(f.done() for f in futures), timeout, "a burst answered")
    except AssertionError:
        pass
    return sum(f.done() and f.result() is not None for f in futures)


def percentile(values, q: float) -> float:
    """The q-th percentile (0..100), nearest rank."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q / 100 * len(ordered)) - 1))]


REFERENCE = [sys.executable, "-c", """
import rclpy
from rclpy.executors import ExternalShutdownException
from std_srvs.srv import SetBool, Trigger

def answer(request, response):
    response.success = True
    return response

rclpy.init()
node = rclpy.create_node("reference")
node.declare_parameter("u_star", 7.0)
node.create_service(SetBool, "~/pause", answer)
node.create_service(Trigger, "~/reset", answer)
print("serving", flush=True)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""]
"""An idle rclpy node ``/reference`` with the services of Services (an executable for
NodeProcess): the round trip this machine gives at this moment, nothing marching."""


class Services:
    """Clients of the node's set_parameters, ~/pause and ~/reset, deep enough for a burst;
    ``send[name](i)`` sends the i-th request of that kind (valid changes, pause/resume
    alternating, reset)."""

    DEPTH = 1000

    def __init__(self, probe, node: str = "/harvester_sim"):
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import QoSProfile
        from std_srvs.srv import SetBool, Trigger

        qos = QoSProfile(depth=self.DEPTH)
        params = AsyncParameterClient(probe.node, node, qos_profile=qos)
        pause = probe.node.create_client(SetBool, f"{node}/pause", qos_profile=qos)
        reset = probe.node.create_client(Trigger, f"{node}/reset", qos_profile=qos)
        assert params.wait_for_services(10.0), "parameter services of the node not found"
        assert pause.wait_for_service(10.0) and reset.wait_for_service(10.0)
        self.send = {
            "set_parameters": lambda i: params.set_parameters(
                [Parameter("u_star", value=7.0 + 0.01 * (i % 2))]),
            "pause": lambda i: pause.call_async(SetBool.Request(data=i % 2 == 0)),
            "reset": lambda i: reset.call_async(Trigger.Request()),
        }
