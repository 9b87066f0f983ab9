"""Harness of the view tests: the ``view`` process and a Foxglove WebSocket client (the
``websockets`` package, asyncio).

The client speaks the foxglove.websocket.v1 protocol (JSON control messages, binary
message data: opcode 1, subscription id uint32, log time uint64, payload). It offers the
protocol under both its names, foxglove.websocket.v1 and foxglove.sdk.v1, as the
Foxglove app does: foxglove-sdk servers accept only the newer name for the same protocol.
"""
from __future__ import annotations

import asyncio
import json
import re
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ros_harness import NodeProcess

SUBPROTOCOLS = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
MESSAGE_DATA = 0x01
UNKNOWN_CHANNEL = "Unknown channel ID: "     # foxglove-sdk's status for a subscription it refused


class ViewProcess(NodeProcess):
    """``harvester-sim view --port PORT ...`` in the background (port 0: a free one);
    ``url`` once it listens. Output and stop as for the node."""

    def __init__(self, env: dict, *args: str, cwd=None, port: int = 0):
        cmd = [str(Path(sys.prefix) / "bin" / "harvester-sim"), "view", "--port", str(port),
               *args]
        self.proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def wait_listening(self, timeout: float = 30.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = re.search(r"listening on (ws://\S+?)( |$)", self.output, re.M)
            if m:
                self.url = m.group(1)
                return self.url
            if self.proc.poll() is not None:
                raise AssertionError(f"view exited with {self.proc.returncode}:\n{self.output}")
            time.sleep(0.05)
        raise AssertionError(f"view did not listen within {timeout} s:\n{self.output}")


@pytest.fixture
def view(ros_env, tmp_path):
    """view(*args) -> a listening ``harvester-sim view``; stopped at teardown."""
    procs = []

    def start(*args):
        proc = ViewProcess(ros_env, *args, cwd=tmp_path)
        procs.append(proc)
        proc.wait_listening()
        return proc
    yield start
    for proc in procs:
        proc.stop()


class Client:
    """One connection: control messages kept by op, message data by subscription."""

    def __init__(self, ws):
        self.ws = ws
        self.server_info = None
        self.channels: dict[int, dict] = {}         # channel id -> advertisement
        self.control: list[dict] = []               # every JSON message, in order
        self.data: dict[int, list] = {}             # subscription id -> [(log_time, payload, wall)]
        self._subscriptions: dict[int, int] = {}    # subscription id -> channel id
        self._refused: list[int] = []               # channel ids the server did not know yet

    @classmethod
    async def connect(cls, url: str) -> "Client":
        import websockets
        ws = await websockets.connect(url, subprotocols=SUBPROTOCOLS, max_size=None,
                                      open_timeout=10)
        return cls(ws)

    def by_topic(self) -> dict[str, dict]:
        return {c["topic"]: c for c in self.channels.values()}

    def _take(self, msg) -> None:
        if isinstance(msg, str):
            m = json.loads(msg)
            self.control.append(m)
            if m["op"] == "serverInfo":
                self.server_info = m
            elif m["op"] == "advertise":
                self.channels.update({c["id"]: c for c in m["channels"]})
            elif m["op"] == "unadvertise":
                for cid in m["channelIds"]:
                    self.channels.pop(cid, None)
            elif m["op"] == "status" and m["message"].startswith(UNKNOWN_CHANNEL):
                self._refused.append(int(m["message"][len(UNKNOWN_CHANNEL):]))
        elif msg[0] == MESSAGE_DATA:
            sid, log_time = struct.unpack_from("<IQ", msg, 1)
            self.data.setdefault(sid, []).append((log_time, bytes(msg[13:]), time.time_ns()))

    async def _receive(self, timeout: float) -> None:
        """Take the next message; subscribe again to a channel the server refused as unknown.

        foxglove-sdk (0.30.3, and its main branch) sends a channel's advertisement before it
        records the channel for the client (``ConnectedClient::advertise_channels``), so a
        client that subscribes at once can be refused ("Unknown channel ID"); the channel is
        known a moment later.
        """
        self._take(await asyncio.wait_for(self.ws.recv(), timeout=timeout))
        while self._refused:
            cid = self._refused.pop(0)
            subs = [{"id": sid, "channelId": c} for sid, c in self._subscriptions.items()
                    if c == cid]
            if subs:
                await self.send({"op": "subscribe", "subscriptions": subs})

    async def receive_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                await self._receive(left)
            except asyncio.TimeoutError:
                return

    async def receive_until(self, predicate, timeout: float, what: str):
        end = time.monotonic() + timeout
        while not (value := predicate()):
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            try:
                await self._receive(left)
            except asyncio.TimeoutError:
                continue
        return value

    async def send(self, message: dict) -> None:
        await self.ws.send(json.dumps(message))

    async def subscribe(self, topics) -> dict[str, int]:
        """Subscribe to ``topics`` (advertised); topic -> subscription id."""
        channels = self.by_topic()
        subs = []
        out = {}
        for topic in topics:
            sid = len(self._subscriptions) + 1
            self._subscriptions[sid] = channels[topic]["id"]
            subs.append({"id": sid, "channelId": channels[topic]["id"]})
            out[topic] = sid
        await self.send({"op": "subscribe", "subscriptions": subs})
        return out

    async def request(self, message: dict, timeout: float = 10.0) -> dict:
        """Send a request with an ``id`` and wait for the parameterValues answering it."""
        start = len(self.control)
        await self.send(message)
        return await self.receive_until(
            lambda: next((m for m in self.control[start:] if m.get("op") == "parameterValues"
                          and m.get("id") == message["id"]), None), timeout, message["op"])

    def statuses(self) -> list[dict]:
        return [m for m in self.control if m["op"] == "status"]

    async def close(self) -> None:
        await self.ws.close()
