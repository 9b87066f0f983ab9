"""A running harvester served to Foxglove: the ``harvester-sim view`` WebSocket server.

The server (``foxglove-sdk``, protocol ``foxglove.websocket.v1``) advertises every topic
the harvester node publishes, found in the ROS graph (``get_publisher_names_and_types_by_
node``) and kept up to date, as a ``cdr`` channel whose ``ros2msg`` schema is the text the
MCAP writer stores (:func:`harvester_sim.logs.ros2_profile.message_definition`). A topic
is subscribed over DDS only while a client subscribes to it, with a raw rclpy
subscription: the CDR bytes go to the WebSocket as they came, never decoded or
re-encoded. Log times are the wall-clock receive times.

With the parameters capability the node's parameters appear in Foxglove's Parameters
panel under their own names (u_star, r, chi, mounting, ...): a set is forwarded to the
node's ``set_parameters`` service, its refusals (with the node's reason) are shown to
the clients as error status messages, and the values sent back are the node's own after
the request; changes made elsewhere (``ros2 param set``) reach the panel through
``/parameter_events``.

Threads: rclpy's events executor (C++, far cheaper per message than the Python
executors) runs in the caller's thread (:meth:`ViewServer.spin`); the SDK calls the
listener from its own threads. Subscriptions are created and destroyed in the executor
thread (a timer picks up what the clients asked for); parameter requests wait for their
service response, which the executor thread completes.
"""
from __future__ import annotations

import collections
import os
import threading
import time

DEFAULT_NODE = "harvester_sim"
DISCOVERY_PERIOD = 0.5      # s between looks at the ROS graph
SYNC_PERIOD = 0.02          # s between looks at what the clients subscribe to
SERVICE_TIMEOUT = 3.0       # s for a parameter request to the node
SUBSCRIPTION_DEPTH = 100


def _python_value(value):
    """rcl_interfaces ParameterValue -> Python (None when not set)."""
    from rclpy.parameter import parameter_value_to_python
    try:
        return parameter_value_to_python(value)
    except RuntimeError:
        return None


class ViewServer:
    """The Foxglove WebSocket server of one harvester node (see the module docstring).

    Parameters
    ----------
    namespace, node : the harvester's namespace and node name (``/harvester_sim``).
    host, port : the address to listen on (only that one); port 0 picks a free port.
    args : ROS command-line arguments (``--ros-args ...``) for this process's node.
    log : called with each line worth telling the user (default: print).
    """

    def __init__(self, *, namespace: str = "/", node: str = DEFAULT_NODE,
                 host: str = "127.0.0.1", port: int = 8765, args=None, log=print):
        import foxglove
        import rclpy
        from foxglove.websocket import Capability
        from rclpy.experimental import EventsExecutor
        from rclpy.signals import SignalHandlerOptions

        from .startup import check_name, init

        self.namespace = check_name("--namespace", namespace, "namespace")
        check_name("--node", node, "node")
        self.node_name = node
        self.target = self.namespace.rstrip("/") + "/" + node
        self.log = log
        if not 0 <= int(port) <= 65535:
            raise ValueError(f"--port must lie in [0, 65535], got {port}")
        self.context = rclpy.Context()
        init(args, context=self.context,        # malformed --ros-args: ValueError, one line
             signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"harvester_sim_view_{os.getpid()}", context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

        self._lock = threading.Lock()
        self.channels: dict[str, object] = {}           # topic -> foxglove Channel
        self.types: dict[str, str] = {}                 # topic -> pkg/msg/Type
        self._by_id: dict[int, str] = {}                # channel id -> topic
        # channel id -> subscribed client ids: by id, because a client can subscribe to a
        # channel between its advertisement and the moment _discover records its topic
        self._clients: dict[int, set] = collections.defaultdict(set)
        self._subscriptions: dict[str, object] = {}     # topic -> rclpy subscription
        self.forwarded: collections.Counter = collections.Counter()
        self._changed = threading.Event()               # a client (un)subscribed
        self._parameters = None
        self._seen_node: bool | None = None             # None: not looked for yet

        self.fox = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=f"harvester_sim view of {self.target}", host=host, port=int(port),
                capabilities=[Capability.Parameters], server_listener=self,
                supported_encodings=["cdr"], context=self.fox)
        except Exception as exc:  # noqa: BLE001 -- the SDK's error, in one line
            self.close()
            raise ValueError(f"cannot listen on {host}:{port}: {exc}") from None
        self.host, self.port = host, self.server.port
        from rcl_interfaces.msg import ParameterEvent
        self.node.create_subscription(ParameterEvent, "/parameter_events",
                                      self._on_parameter_event, 100)
        self.node.create_timer(DISCOVERY_PERIOD, self._discover)
        self.node.create_timer(SYNC_PERIOD, self._sync_subscriptions)

    @property
    def url(self) -> str:
        """The WebSocket address Foxglove connects to."""
        return f"ws://{self.host}:{self.port}"

    # -- the ROS side -----------------------------------------------------------------
    def _discover(self) -> None:
        """Advertise every topic the harvester publishes that has no channel yet."""
        import foxglove
        from rclpy.node import NodeNameNonExistentError

        from ..logs.ros2_profile import message_definition

        try:
            topics = self.node.get_publisher_names_and_types_by_node(
                self.node_name, self.namespace)
        except NodeNameNonExistentError:
            if self._seen_node is not False:
                self.log(f"{self.target} is gone; waiting for it to come back" if self._seen_node
                         else f"waiting for {self.target} to appear")
                self._seen_node = False
            return
        if not self._seen_node:
            self._seen_node = True
            self.log(f"found {self.target}")
        for topic, types in topics:
            if topic in self.channels or not types:
                continue
            try:
                definition = message_definition(types[0])
            except ValueError as exc:
                self.log(f"not serving {topic}: {exc}")
                self.channels[topic] = None
                continue
            schema = foxglove.Schema(name=types[0], encoding="ros2msg",
                                     data=definition.encode())
            channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                       context=self.fox)
            with self._lock:
                self.channels[topic], self.types[topic] = channel, types[0]
                self._by_id[channel.id()] = topic
            self._changed.set()              # a subscription may already wait for it
            self.log(f"serving {topic} ({types[0]})")

    def _qos_for(self, topic: str):
        """Reliable and transient-local only when every publisher offers it."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        infos = self.node.get_publishers_info_by_topic(topic)
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = bool(infos) and all(
            i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        return QoSProfile(
            depth=SUBSCRIPTION_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)

    def _sync_subscriptions(self) -> None:
        """Create and destroy raw subscriptions to match what the clients want."""
        import importlib

        from ..logs.ros2_profile import split_type
        if not self._changed.is_set():
            return
        self._changed.clear()
        wanted = self._wanted_topics()
        for topic in list(self._subscriptions):
            if topic not in wanted:
                self.node.destroy_subscription(self._subscriptions.pop(topic))
        for topic in wanted - set(self._subscriptions):
            package, name = split_type(self.types[topic])
            kind = getattr(importlib.import_module(f"{package}.msg"), name)
            channel = self.channels[topic]

            def forward(data, channel=channel, topic=topic):
                channel.log(data, log_time=time.time_ns())
                self.forwarded[topic] += 1
            qos = self._qos_for(topic)
            self._subscriptions[topic] = self.node.create_subscription(
                kind, topic, forward, qos, raw=True)
            self.log(f"subscribed to {topic} ({qos.reliability.name.lower()}, "
                     f"{qos.durability.name.lower()})")

    def _wanted_topics(self) -> set[str]:
        """The topics of the channels some client subscribes to, once their topic is known."""
        with self._lock:
            return {self._by_id[cid] for cid, clients in self._clients.items()
                    if clients and cid in self._by_id}

    def _on_parameter_event(self, event) -> None:
        if event.node != self.target:
            return
        changed = [self._fox_parameter(p.name, _python_value(p.value))
                   for p in list(event.new_parameters) + list(event.changed_parameters)]
        if changed:
            self.server.publish_parameter_values(changed)

    # -- the WebSocket side (called from the SDK's threads) ---------------------------
    def on_subscribe(self, client, channel) -> None:
        """A client subscribed to ``channel``: subscribe to its ROS topic."""
        self._want(channel, client.id, True)

    def on_unsubscribe(self, client, channel) -> None:
        """A client left ``channel``: unsubscribe when it was the last."""
        self._want(channel, client.id, False)

    def _want(self, channel, client_id: int, subscribe: bool) -> None:
        with self._lock:
            clients = self._clients[channel.id]
            (clients.add if subscribe else clients.discard)(client_id)
        self._changed.set()

    def _client(self):
        from rclpy.parameter_client import AsyncParameterClient
        if self._parameters is None:
            self._parameters = AsyncParameterClient(self.node, self.target)
        return self._parameters

    def _call(self, future):
        """Wait (in an SDK thread) for a service response the executor completes."""
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        if not done.wait(SERVICE_TIMEOUT):
            future.cancel()
            raise TimeoutError(f"{self.target} did not answer within {SERVICE_TIMEOUT:g} s")
        return future.result()

    @staticmethod
    def _fox_parameter(name: str, value):
        from foxglove import Parameter, ParameterType
        if isinstance(value, float):
            return Parameter(name, value=value, type=ParameterType.Float64)
        return Parameter(name, value=value)

    def _current(self, names: list[str]) -> list:
        client = self._client()
        if not client.services_are_ready():
            return []
        if not names:
            names = list(self._call(client.list_parameters()).result.names)
        values = self._call(client.get_parameters(names)).values
        return [self._fox_parameter(n, _python_value(v)) for n, v in zip(names, values)]

    def on_get_parameters(self, client, param_names, request_id=None) -> list:
        """The target node's parameters ``param_names`` for the client."""
        try:
            return self._current(list(param_names))
        except Exception as exc:  # noqa: BLE001 -- tell the client, keep serving
            self._status(f"cannot read the parameters of {self.target}: {exc}", "error")
            return []

    def on_set_parameters(self, client, parameters, request_id=None) -> list:
        """Set ``parameters`` on the target node; the values in force after."""
        from rclpy.parameter import Parameter

        names = [p.name for p in parameters]
        try:
            request = [Parameter(p.name, value=p.get_value()) for p in parameters]
            results = self._call(self._client().set_parameters(request)).results
            for name, result in zip(names, results):
                if not result.successful:
                    self._status(f"{self.target} refused {name}: {result.reason}", "error",
                                 f"parameter {name}")
            return self._current(names)
        except Exception as exc:  # noqa: BLE001 -- tell the client, keep serving
            self._status(f"cannot set {', '.join(names)} on {self.target}: {exc}", "error")
            return []

    def _status(self, message: str, level: str = "info", status_id: str | None = None) -> None:
        from foxglove import StatusLevel
        self.log(message)
        self.server.publish_status(message, {"info": StatusLevel.Info, "warn": StatusLevel.Warning,
                                             "error": StatusLevel.Error}[level], status_id)

    # -- running ----------------------------------------------------------------------
    def spin(self, stop: threading.Event) -> None:
        """Serve until ``stop`` is set (or the ROS context shuts down)."""
        from rclpy.executors import ExternalShutdownException
        try:
            while not stop.is_set() and self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            pass

    def close(self) -> None:
        """Stop the server and the ROS side."""
        import rclpy
        server = getattr(self, "server", None)
        if server is not None:
            server.stop()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
