"""``harvester-sim view`` against a running node, with a real WebSocket client.

The node and the view run as subprocesses on the test's own DDS domain; the WebSocket
client (``websockets``, see view_harness.py) and an rclpy probe run in this process.
What the client receives is checked against the node's own MCAP log: byte for byte (the
node logs the bytes it publishes), and in the soak message for message.
"""
from __future__ import annotations

import asyncio
import json
import os
import socket
import time

import pytest

from ros_harness import latest_status, probe, start, values  # noqa: F401 (fixtures)
from view_harness import Client, ViewProcess, view  # noqa: F401 (fixture)

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from rclpy.serialization import deserialize_message  # noqa: E402

from harvester_sim.logs.ros2_profile import message_definition  # noqa: E402
from harvester_sim.ros.node import CLOCK_PERIOD  # noqa: E402

PER_MODEL = ("voltage", "power", "joint_states", "state", "lco", "markers")
GLOBAL = ("/clock", "/diagnostics", "/parameter_events", "/rosout")
SOAK_SECONDS = float(os.environ.get("HARVESTER_SIM_SOAK_SECONDS", "10"))


def expected_topics(model: str) -> set[str]:
    prefixes = ["/nfom", "/nrom"] if model == "both" else [""]
    return {f"{p}/{t}" for p in prefixes for t in PER_MODEL} | set(GLOBAL)


def message_class(type_name: str):
    import importlib
    package, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


async def advertised(url: str, topics: set[str], timeout: float = 30.0) -> Client:
    client = await Client.connect(url)
    await client.receive_until(lambda: topics <= set(client.by_topic()), timeout,
                               f"advertisements of {sorted(topics - set(client.by_topic()))}")
    return client


def test_every_topic_is_advertised_with_the_log_schemas(start, view):
    start({"model": "both", "log_path": ""})
    v = view()

    async def run():
        client = await advertised(v.url, expected_topics("both"))
        await client.close()
        return client
    client = asyncio.run(run())
    assert client.ws.subprotocol in ("foxglove.websocket.v1", "foxglove.sdk.v1")
    info = client.server_info
    assert "parameters" in info["capabilities"] and info["supportedEncodings"] == ["cdr"]
    for topic, channel in client.by_topic().items():
        assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg", topic
        # the schema text the MCAP writer stores for that type
        assert channel["schema"] == message_definition(channel["schemaName"]), topic
    types = {t: c["schemaName"] for t, c in client.by_topic().items()}
    assert types["/nfom/markers"] == "visualization_msgs/msg/MarkerArray"
    assert types["/nrom/voltage"] == "std_msgs/msg/Float64"
    assert types["/nfom/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"


def test_namespace_picks_one_of_several_harvesters(ros_env, tmp_path, view):
    from ros_harness import NodeProcess
    nodes = [NodeProcess(ros_env, {"log_path": ""}, tmp_path, extra=("-r", "__ns:=/wing1")),
             NodeProcess(ros_env, {"log_path": "", "model": "nrom"}, tmp_path)]
    try:
        for node in nodes:
            node.wait_started()
        v = view("--namespace", "wing1")

        async def run():
            client = await advertised(v.url, {f"/wing1/{t}" for t in PER_MODEL})
            await client.receive_for(2.0)          # a few more looks at the graph
            await client.close()
            return client
        topics = set(asyncio.run(run()).by_topic())
    finally:
        for node in nodes:
            node.stop()
    assert {f"/wing1/{t}" for t in PER_MODEL} | {"/clock", "/diagnostics"} <= topics
    assert not {f"/{t}" for t in PER_MODEL} & topics        # the other harvester's own
    assert "for /wing1/harvester_sim" in v.output


def test_a_subscription_before_its_topic_is_recorded_is_served():
    """A client may subscribe to a channel between its advertisement and the moment the
    view records the channel's topic (a busy machine, a fast client): the subscription
    waits for the topic instead of being dropped."""
    import collections
    import threading
    from types import SimpleNamespace

    from harvester_sim.ros.view import ViewServer

    server = ViewServer.__new__(ViewServer)           # the bookkeeping alone, no server
    server._lock, server._changed = threading.Lock(), threading.Event()
    server._clients, server._by_id = collections.defaultdict(set), {}
    client, channel = SimpleNamespace(id=1), SimpleNamespace(id=7)
    server.on_subscribe(client, channel)
    assert server._wanted_topics() == set() and server._changed.is_set()
    server._by_id[7] = "/voltage"                     # what _discover records
    assert server._wanted_topics() == {"/voltage"}
    server.on_unsubscribe(client, channel)
    assert server._wanted_topics() == set()


def test_a_subscription_refused_as_unknown_is_sent_again():
    """The test client's answer to foxglove-sdk's advertise-then-record race: a subscription
    refused with "Unknown channel ID" is sent again (view_harness.Client._receive)."""
    sent = []

    class Socket:
        def __init__(self, messages):
            self.messages = messages

        async def recv(self):
            return self.messages.pop(0)

        async def send(self, text):
            sent.append(json.loads(text))

    async def run():
        client = Client(Socket([
            json.dumps({"op": "advertise", "channels": [{"id": 11, "topic": "/voltage"}]}),
            json.dumps({"op": "status", "level": 2, "message": "Unknown channel ID: 11"})]))
        await client._receive(1.0)
        subs = await client.subscribe(["/voltage"])
        await client._receive(1.0)
        return subs
    subs = asyncio.run(run())
    again = {"op": "subscribe", "subscriptions": [{"id": subs["/voltage"], "channelId": 11}]}
    assert sent == [again, again]


def test_the_websocket_carries_the_nodes_cdr_bytes(start, view, tmp_path):
    """The client's payloads are the bytes the node published, which its log holds (the
    node publishes and logs the same bytes): even the alignment padding is as the node's
    serializer left it, so nothing was decoded and re-encoded; message for message, in
    order, over the client's interval; and they deserialise (rclpy) to whole messages."""
    from harvester_sim.logs.reader import read_log

    path = tmp_path / "bytes.mcap"
    node = start({"model": "nfom", "log_path": str(path)})
    v = view()
    topics = {"/voltage": "std_msgs/msg/Float64", "/joint_states": "sensor_msgs/msg/JointState",
              "/markers": "visualization_msgs/msg/MarkerArray", "/clock": "rosgraph_msgs/msg/Clock"}
    need = {topic: 20 if topic == "/markers" else 50 for topic in topics}

    async def run():
        client = await advertised(v.url, set(topics))
        subs = await client.subscribe(topics)
        # the view matches its new DDS subscriptions to the node's publishers, which can
        # take seconds on a busy machine: received until every topic has enough
        try:
            await client.receive_until(
                lambda: all(len(client.data.get(subs[t], [])) > need[t] for t in topics), 60.0,
                "messages on every topic")
        except AssertionError as exc:
            v.stop()
            counts = {t: len(client.data.get(subs[t], [])) for t in topics}
            raise AssertionError(f"{exc}: received {counts}; the view said:\n{v.output}") from None
        await client.close()
        return client, subs
    client, subs = asyncio.run(run())
    now = time.time_ns()
    v.stop()
    assert node.stop() == 0, node.output
    log = read_log(path)
    for topic, kind in topics.items():
        got = [payload for _, payload, _ in client.data[subs[topic]]]
        logged = [m[3] for m in log.select([topic])]
        where = {payload: i for i, payload in enumerate(logged)}
        # on the wire the middleware pads a payload to a multiple of 4 bytes
        index = [next((where[p[:len(p) - k]] for k in range(4) if p[:len(p) - k] in where),
                      None) for p in got]
        assert None not in index, f"{topic}: bytes the node did not publish"
        assert index == list(range(index[0], index[0] + len(got))), \
            f"{topic}: not message for message"
        cls = message_class(kind)
        for payload in got:                 # every payload is a whole message of its type
            assert isinstance(deserialize_message(payload, cls), cls)
        for log_time, _, _ in client.data[subs[topic]]:
            assert abs(log_time - now) < 90e9            # wall-clock receive times
    voltages = [deserialize_message(p, message_class(topics["/voltage"])).data
                for _, p, _ in client.data[subs["/voltage"]]]
    assert max(abs(v) for v in voltages) > 0 and len(set(voltages)) == len(voltages)


def test_parameters_are_read_and_set_through_the_websocket(start, view, probe):
    start({"model": "nfom", "log_path": ""})
    v = view()

    async def run():
        client = await advertised(v.url, {"/voltage"})
        got = await client.request({"op": "getParameters", "parameterNames": [], "id": "all"})
        await client.send({"op": "subscribeParameterUpdates",
                           "parameterNames": ["u_star", "r", "mounting", "chi"]})
        set1 = await client.request({"op": "setParameters", "id": "set1", "parameters": [
            {"name": "u_star", "value": 7.5, "type": "float64"},
            {"name": "mounting", "value": "pitch"}]})
        refused = await client.request({"op": "setParameters", "id": "bad", "parameters": [
            {"name": "u_star", "value": 50.0, "type": "float64"}]})
        wrong = await client.request({"op": "setParameters", "id": "wrong", "parameters": [
            {"name": "mounting", "value": "wing"}]})
        integer = await client.request({"op": "setParameters", "id": "int", "parameters": [
            {"name": "r", "value": 8}]})
        # a change made elsewhere reaches the client
        probe.set(probe.parameters(), chi=0.5)
        await client.receive_until(lambda: any(
            m["op"] == "parameterValues" and "id" not in m and
            any(p["name"] == "chi" and p["value"] == 0.5 for p in m["parameters"])
            for m in client.control), 10.0, "the chi update")
        await client.close()
        return client, got, set1, refused, wrong, integer
    client, got, set1, refused, wrong, integer = asyncio.run(run())
    params = {p["name"]: p for p in got["parameters"]}
    assert params["u_star"]["value"] == 7.0 and params["u_star"].get("type") == "float64"
    assert params["mounting"]["value"] == "plunge" and params["model"]["value"] == "nfom"
    assert {p["name"]: p["value"] for p in set1["parameters"]} == {"u_star": 7.5,
                                                                  "mounting": "pitch"}
    assert refused["parameters"] == [{"name": "u_star", "type": "float64", "value": 7.5}]
    assert wrong["parameters"] == [{"name": "mounting", "value": "pitch"}]
    assert integer["parameters"] == [{"name": "r", "type": "float64", "value": 8.0}]
    errors = [s for s in client.statuses() if s["level"] == 2]
    assert any("u_star" in s["message"] and "20" in s["message"] for s in errors), errors
    assert any("mounting" in s["message"] and "plunge, pitch, flap" in s["message"]
               for s in errors), errors
    # the node itself has the values
    values_now = probe.wait_future(probe.parameters().get_parameters(
        ["u_star", "mounting", "r", "chi"])).values
    assert [p.double_value or p.string_value for p in values_now] == [7.5, "pitch", 8.0, 0.5]


def test_the_server_binds_only_the_address_given(view, ros_env, tmp_path):
    v = view("--host", "127.0.0.1")
    port = int(v.url.rsplit(":", 1)[1])
    listening = []
    with open("/proc/net/tcp") as f:
        for line in f.readlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A" and int(local.split(":")[1], 16) == port:
                listening.append(local.split(":")[0])
    assert listening == ["0100007F"]                 # 127.0.0.1 only
    with open("/proc/net/tcp6") as f:
        assert not [line for line in f.readlines()[1:] if line.split()[3] == "0A"
                    and int(line.split()[1].split(":")[1], 16) == port]
    with pytest.raises(OSError):                     # another loopback address: refused
        socket.create_connection(("127.0.0.2", port), timeout=2).close()
    socket.create_connection(("127.0.0.1", port), timeout=2).close()
    # the port taken, an address not of this machine, a stray argument: one line, exit 2
    for args, port_, word in ((("--host", "127.0.0.1"), port, "cannot listen"),
                              (("--host", "192.0.2.1"), 0, "cannot listen"),
                              (("--hots", "x"), 0, "unrecognized"),
                              (("--namespace", "1bad"), 0, "namespace")):
        other = ViewProcess(ros_env, *args, cwd=tmp_path, port=port_)
        assert other.proc.wait(30) == 2, other.output
        other._reader.join(2)
        lines = [line for line in other.output.splitlines() if "error" in line]
        assert len(lines) == 1 and word in lines[0], other.output


def test_it_survives_an_abrupt_disconnect_and_garbage(start, view):
    start({"model": "nfom", "log_path": ""})
    v = view()
    host, port = v.url[len("ws://"):].rsplit(":", 1)

    async def run():
        # a client that subscribes and vanishes without a close handshake
        a = await advertised(v.url, {"/voltage", "/markers"})
        await a.subscribe(["/voltage", "/markers"])
        await a.receive_for(0.5)
        a.ws.transport.abort()
        # a client that sends garbage of every kind
        b = await advertised(v.url, {"/voltage"})
        for junk in ("not json", "{}", '{"op": "nonsense"}', '{"op": "subscribe"}',
                     '{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99999}]}',
                     '{"op": "unsubscribe", "subscriptionIds": [42]}',
                     '{"op": "setParameters", "parameters": [{"name": "u_star"}]}',
                     '{"op": "getParameters", "parameterNames": ["no_such"], "id": "x"}'):
            await b.ws.send(junk)
        await b.ws.send(b"\x01\xff\x00garbage")
        await b.ws.send(os.urandom(5000))
        await b.receive_for(1.0)
        b.ws.transport.abort()
        # raw TCP: not a WebSocket at all, and a handshake cut in the middle
        for junk in (b"GARBAGE\r\n\r\n", b"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\n",
                     os.urandom(2000)):
            reader, writer = await asyncio.open_connection(host, int(port))
            writer.write(junk)
            await writer.drain()
            writer.transport.abort()
        # and the next client is served as if nothing happened
        c = await advertised(v.url, {"/voltage"})
        subs = await c.subscribe(["/voltage"])
        await c.receive_until(lambda: len(c.data.get(subs["/voltage"], [])) >= 20, 15.0,
                              "voltage after the garbage")
        await c.close()
    asyncio.run(run())
    assert v.proc.poll() is None, v.output
    assert v.stop() == 0 and "stopped after forwarding" in v.output, v.output


def _decoded(payloads, cls) -> list[str]:
    """Each payload's message, as the text of all its fields (CDR bytes are no key: the
    serializer leaves alignment padding uninitialised, so equal messages can differ)."""
    return [repr(deserialize_message(p, cls)) for p in payloads]


def soak(start, view, tmp_path, seconds: float) -> dict:
    """A real-time ``both`` run with the client subscribed to everything for ``seconds``:
    per topic, messages the node logged over the client's interval and what it received."""
    from harvester_sim.logs.reader import read_log

    path = tmp_path / "soak.mcap"
    node = start({"model": "both", "log_path": str(path)})
    v = view()

    async def run():
        client = await advertised(v.url, expected_topics("both"))
        subs = await client.subscribe(sorted(expected_topics("both")))
        # the window opens once the view's new DDS subscriptions deliver every stream
        streams = [subs[f"/{m}/{t}"] for m in ("nfom", "nrom") for t in PER_MODEL
                   if t != "lco"] + [subs["/clock"]]
        await client.receive_until(lambda: all(client.data.get(s) for s in streams), 60.0,
                                   "every stream")
        await client.receive_for(seconds)
        await client.close()
        return client, subs
    client, subs = asyncio.run(run())
    v.stop()
    assert node.stop() == 0, node.output
    log = read_log(path)
    result = {}
    for topic, sid in subs.items():
        got = [p for _, p, _ in client.data.get(sid, [])]
        if topic not in log.topic_channels():
            result[topic] = {"received": len(got)}
            continue
        cls = message_class(log.type_of(topic))
        logged = _decoded([m[3] for m in log.select([topic])], cls)
        received = _decoded(got, cls)
        index = {data: i for i, data in enumerate(logged)}
        where = [index.get(data) for data in received]
        assert None not in where, f"{topic}: a message the node did not log"
        assert where == sorted(where), f"{topic}: out of order"
        result[topic] = {"received": len(received),
                         "published": where[-1] - where[0] + 1 if where else 0}
        latency = [(wall - t) * 1e-9 for t, _, wall in client.data.get(sid, [])]
        result[topic]["latency_s"] = max(latency) if latency else None
    march = latest_status(
        [(0, m) for _, m in log.decode("/diagnostics")], "harvester_sim: march")
    result["march"] = values(march)
    return result


@pytest.mark.slow
@pytest.mark.serial
def test_soak_the_stream_keeps_up_and_the_node_keeps_its_deadlines(start, view, tmp_path):
    """The acceptance run (HARVESTER_SIM_SOAK_SECONDS=60 for the full minute)."""
    result = soak(start, view, tmp_path, SOAK_SECONDS)
    march = result.pop("march")
    load = os.getloadavg()
    print(f"soak {SOAK_SECONDS:g} s, load {load[0]:.2f}: missed_deadlines "
          f"{march['missed_deadlines']}, max_lag_steps {march['max_lag_steps']}")
    for topic, r in sorted(result.items()):
        print(f"  {topic:22} {r}")
    assert int(march["missed_deadlines"]) == 0, march
    assert march.get("internal_errors", "0") == "0", march      # a failing callback, if counted
    for topic, r in result.items():
        if r.get("published", 0) >= 5:
            assert r["received"] >= 0.99 * r["published"], (topic, r)
    # not a vacuous comparison: the streams ran (their rates depend on the machine's load)
    for topic, nominal in (("/nfom/markers", 30.0), ("/nrom/voltage", 50.0),
                           ("/clock", 1.0 / CLOCK_PERIOD)):
        assert result[topic]["received"] >= 0.5 * nominal * (SOAK_SECONDS - 2), (topic, result)
