"""The live node's budgets, each printed beside a baseline measured in the same run.

1. **CPU at real time** (budget: 5 % of a core). ``sim`` at the exact defaults
   (config/harvester_sim.yaml: markers at 30 Hz, the MCAP log on) with one subscriber to
   ``voltage`` in another process, over WINDOW seconds, beside a probe: a bare rclpy
   process on the same executor with one timer at the sample period (20 ms) publishing one
   Float64 to its own subscriber, and the floor: a bare rclpy process that publishes and
   logs, as ready bytes, what sim sends in the same time (the samples, /clock, the marker
   frames, the reports), woken as sim is (its spin loop calls the tick when due), all
   measured in the same window. Also the node's resident memory,
   and what importing it costs.
2. **As fast as possible** (budget: 150 000 steps/s, 3x the 44 000 of the node before;
   0.7 of the ceiling). ``sim`` at real_time_factor 0 with the log (nfom, U* = 7), its
   steps per second from its /diagnostics, beside the ceiling: a bare rclpy process that
   sends the same four messages per sample as sim does (ready CDR bytes of sim's states,
   published where a subscription listens: none here; every one logged by the same
   logger, which keeps up: a sample still queued at the end does not count) as fast as it
   can. Then with ``log_path: ''`` beside ``LiveMarch.advance`` alone and beside the same
   bare process without the log.
3. **A fleet** (budget: 0 missed deadlines, every due sample). FLEET harvesters at the
   defaults, each namespaced (``-r __ns:=/wingN``), for FLEET_SECONDS at real time; another
   process receives every wing's ``joint_states``; the total CPU and memory.

``bench/node.py realtime`` (or ``fast``, ``fleet``) measures only those items.
Needs DDS on loopback with an own domain (``make bench`` sets ROS_DOMAIN_ID,
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). ``BENCH_SMOKE=1``: tiny sizes (a few seconds
each, two harvesters), every figure still printed. The machine's load is printed beside
the figures: CPU shares and rates move with it, ratios less.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ITEMS = ("realtime", "fast", "fleet")
"""What ``bench/node.py [item ...]`` measures (all three by default)."""
SMOKE = os.environ.get("BENCH_SMOKE") == "1"
WINDOW = 2.0 if SMOKE else 60.0          # seconds of a CPU or rate measurement
WARM_UP = 0.5 if SMOKE else 10.0         # seconds after the first report before measuring
FLEET = 2 if SMOKE else 10
FLEET_SECONDS = 6.0 if SMOKE else 300.0
ROOT = Path(__file__).resolve().parent.parent
DEFAULTS = ROOT / "config" / "harvester_sim.yaml"
SIM = [sys.executable, "-c", "import sys; from harvester_sim.ros.node import main; "
       "sys.exit(main())"]

SUBSCRIBER = textwrap.dedent("""
    import signal, sys, rclpy
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    from sensor_msgs.msg import JointState
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_subscriber")
    kind, topics = sys.argv[1], sys.argv[2:]
    stamps = {t: [] for t in topics}
    for t in topics:
        if kind == "Float64":
            node.create_subscription(Float64, t, lambda m, t=t: stamps[t].append(0), QoSProfile(depth=100))
        else:
            node.create_subscription(JointState, t, lambda m, t=t: stamps[t].append(
                m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec), QoSProfile(depth=100))
    stop = []
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    executor = EventsExecutor()
    executor.add_node(node)
    print("ready", flush=True)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    for t in topics:
        print(t, " ".join(map(str, stamps[t])), flush=True)
""")

SPIN = textwrap.dedent("""
    stop = []
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    executor = EventsExecutor()
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
""")
"""The end of a bench process: it serves its node until SIGINT."""

PROBE = textwrap.dedent("""
    import signal, rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_probe")
    pub = node.create_publisher(Float64, "probe_voltage", QoSProfile(depth=100))
    node.create_timer(0.02, lambda: pub.publish(Float64(data=1.0)),
                      clock=Clock(clock_type=ClockType.STEADY_TIME))
""") + SPIN

FLOOR = textwrap.dedent("""
    import signal, tempfile, time
    import numpy as np, rclpy
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.qos import QoSProfile
    from visualization_msgs.msg import MarkerArray
    from harvester_sim.live.parameters import defaults
    from harvester_sim.logs.cdr import serialize
    from harvester_sim.march.block_march import LCO_KEYS
    from harvester_sim.logs.writer import McapLogger, type_name
    from harvester_sim.live.pacing import next_on_grid
    from harvester_sim.ros import messages
    from harvester_sim.ros.markers import SectionMarkers
    from harvester_sim.ros.node import CLOCK_PERIOD
    from harvester_sim.ros.outlet import outlet
    from harvester_sim.ros.samples import HEARD_PERIOD, TOPICS, SampleEncoder
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_floor")
    qos = QoSProfile(depth=100)
    pubs = [node.create_publisher(kind, "floor/" + topic, qos) for topic, kind in TOPICS]
    others = {name: node.create_publisher(kind, "floor/" + name, qos) for name, kind in (
        ("markers", MarkerArray), ("clock", messages.Clock), ("lco", messages.DiagnosticStatus),
        ("diagnostics", messages.DiagnosticArray))}
    log = McapLogger(tempfile.mkdtemp() + "/floor.mcap", {})
    for pub, (_, kind) in zip(pubs, TOPICS):
        log.add_channel(pub.topic_name, type_name(kind), qos)
    for pub in others.values():
        log.add_channel(pub.topic_name, type_name(pub.msg_type), qos)
    # ready bytes of the node's messages at the defaults: samples of a cycle, frames, reports
    rng, case = np.random.default_rng(0), {k: defaults()[k] for k in ("u_star", "mounting",
                                                                        "chi", "r")}
    full, times = 0.1 * rng.normal(size=(500, 15)), 0.02 * np.arange(500)
    samples = SampleEncoder().encode(full, None, 70.0 * times, times, 0.2, 1.0)
    markers = SectionMarkers("nfom")
    frames = [markers.serialized(x, case, t) for x, t in zip(full[:60], times)]
    estimate = {k: 1.0 for k in LCO_KEYS} | {"settled": True, "status": "settled"}
    lco = serialize(messages.lco(estimate, {"model": "nfom", **case, "tau": 1.0}))
    status = messages.status("harvester_sim: march", "ok", "running",
                             {f"key{i}": 1.0 for i in range(30)})
    diagnostics = serialize(messages.diagnostics([status] * 4, 1.0))
    clock = serialize(messages.clock(1.0))
    tick, next_frame, next_clock = [0], [0.0], [0.0]
    outlets = {pub: outlet(pub) for pub in [*pubs, *others.values()]}
    def send(pub, data, ns, on=True):   # as sim: the publisher's handle, the topic name
        publish, topic, _ = outlets[pub]  # read once, samples where a subscription listens
        if on:
            publish(data)
        log.write_serialized(topic, data, ns)
    heard = [0.0, []]    # when last asked, and the answer
    def on_tick():   # what a sample tick of sim sends at the defaults
        i = tick[0] = tick[0] + 1
        ns = 20_000_000 * i
        now = time.monotonic()
        if now >= heard[0] + HEARD_PERIOD:
            heard[:] = now, [outlets[pub].listeners() for pub in pubs]
        for pub, data, on in zip(pubs, samples, heard[1]):
            send(pub, data[i % 500], ns, on)
        if now >= next_clock[0]:
            next_clock[0] = next_on_grid(next_clock[0], now, CLOCK_PERIOD)
            send(others["clock"], clock, ns)
        if now >= next_frame[0]:
            next_frame[0] = next_on_grid(next_frame[0], now, 1 / 30)
            send(others["markers"], frames[i % 60], ns)
        if i % 25 == 0:
            send(others["lco"], lco, ns)
        if i % 50 == 0:
            send(others["diagnostics"], diagnostics, ns)
    stop = []
    signal.signal(signal.SIGINT, lambda *a: stop.append(1))
    executor = EventsExecutor()
    executor.add_node(node)
    due = time.monotonic() + 0.02
    while not stop:      # sim's spin loop: the executor's events until the tick is due
        wait = due - time.monotonic()
        if wait > 0.0:
            executor.spin_once(timeout_sec=wait)
        else:
            on_tick()
            due += 0.02
    log.close()
""")
"""The middleware's floor at the defaults: a bare rclpy process that publishes and logs,
as ready bytes, what sim sends in a second (50 samples of four messages, /clock at 20 Hz,
30 marker frames, 2 lco estimates, 1 diagnostics report), woken as sim is: its spin loop
calls the tick every 20 ms."""

CEILING = textwrap.dedent("""
    import sys, tempfile, time
    import numpy as np, rclpy
    from rclpy.qos import QoSProfile
    from harvester_sim.logs.writer import McapLogger, type_name
    from harvester_sim.ros.outlet import outlet
    from harvester_sim.ros.samples import HEARD_PERIOD, TOPICS, SampleEncoder
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    seconds, batch, logged = float(sys.argv[1]), 100, sys.argv[2] == "log"
    BACKLOG = 100_000               # messages queued for the log at most
    STEPS, ORBIT = 28, 20_000       # steps a sample at the defaults; samples sent over again
    rclpy.init()
    node = rclpy.create_node("bench_ceiling")
    qos = QoSProfile(depth=100)
    pubs = [outlet(node.create_publisher(kind, "ceiling/" + topic, qos))
            for topic, kind in TOPICS]
    with tempfile.TemporaryDirectory() as tmp:
        log = McapLogger(tmp + "/ceiling.mcap", {})
        for pub, (_, kind) in zip(pubs, TOPICS):
            log.add_channel(pub.topic, type_name(kind), qos)
        # sim's states (nfom, U* = 7), so that the log compresses as sim's does
        live = LiveMarch(defaults())
        states = live.advance(STEPS * ORBIT).full["nfom"][STEPS - 1::STEPS]
        encoder = SampleEncoder()
        samples, start, cpu, t = 0, time.perf_counter(), time.process_time(), 0.0
        asked = -float("inf")
        while time.perf_counter() - start < seconds:
            row = samples % ORBIT
            full = states[row:row + batch]
            times = t + 0.02 * np.arange(batch)
            t += 0.02 * batch
            encoded = encoder.encode(full, None, 7.0 * 10.0 * times, times, 0.2, 1.0)
            if time.perf_counter() >= asked + HEARD_PERIOD:     # as sim
                heard, asked = [listeners() for _, _, listeners in pubs], time.perf_counter()
            for i, ns in enumerate(np.rint(1e9 * times).astype(np.int64).tolist()):
                for (publish, topic, _), data, on in zip(pubs, encoded, heard):
                    if on:
                        publish(data[i])
                    if logged:
                        log.write_serialized(topic, data[i], ns)
            samples += batch
            while log.backlog > BACKLOG:   # as in sim, the log keeps up with what is sent
                time.sleep(0.001)
        # what is still queued is not logged yet: only the samples written count
        done = samples - log.backlog / len(TOPICS)
        rate = done / (time.perf_counter() - start)
        cpu = (time.process_time() - cpu) / done
        log.close()
    print(rate, cpu)
""")


def load() -> str:
    return f"load average {os.getloadavg()[0]:.2f}"


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def start(args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(args, stdin=subprocess.DEVNULL, text=True, **kwargs)


def stop(*procs: subprocess.Popen) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def subscriber(kind: str, topics) -> subprocess.Popen:
    proc = start([sys.executable, "-c", SUBSCRIBER, kind, *topics], stdout=subprocess.PIPE)
    assert proc.stdout.readline().strip() == "ready"
    return proc


def received(proc: subprocess.Popen) -> dict[str, list[int]]:
    """{topic: [stamps]} printed by a subscriber when it stops (read while it writes: its
    output is larger than a pipe holds)."""
    proc.send_signal(signal.SIGINT)
    text, _ = proc.communicate(timeout=120)
    out = {}
    for line in text.splitlines():
        topic, *stamps = line.split(" ")
        out[topic] = [int(s) for s in stamps if s]
    return out


def sim(tmp: str, name: str, *ros_args: str) -> subprocess.Popen:
    return start([*SIM, "--ros-args", "--params-file", str(DEFAULTS),
                  "-p", f"log_path:={tmp}/{name}", *ros_args],
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class Diagnostics:
    """The march status of every sim on the domain, as last received (by node name)."""

    def __init__(self):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.experimental.events_executor import EventsExecutor
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("bench_diagnostics", context=self.context)
        self.latest: dict[str, tuple[float, dict]] = {}
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 100)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on(self, msg) -> None:
        for status in msg.status:
            if status.name == "harvester_sim: march":
                self.latest[status.hardware_id] = (time.monotonic(),
                                                   {kv.key: kv.value for kv in status.values})

    def spin(self, seconds: float, until=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def real_time_cpu(tmp: str, diagnostics: Diagnostics) -> dict:
    """Item 1: the node's, the probe's and the floor's CPU in one window, the node's
    memory."""
    node_sub = subscriber("Float64", ["voltage"])
    probe_sub = subscriber("Float64", ["probe_voltage"])
    floor_sub = subscriber("Float64", ["floor/voltage"])
    node = sim(tmp, "defaults")
    probe = start([sys.executable, "-c", PROBE])
    floor = start([sys.executable, "-c", FLOOR])
    diagnostics.spin(120.0, until=lambda: "/harvester_sim" in diagnostics.latest)
    diagnostics.spin(WARM_UP)
    pids = {"node": node.pid, "probe": probe.pid, "floor": floor.pid}
    before, t0 = {k: cpu_seconds(pid) for k, pid in pids.items()}, time.monotonic()
    diagnostics.spin(WINDOW)
    wall = time.monotonic() - t0
    out = {k: 100 * (cpu_seconds(pid) - before[k]) / wall for k, pid in pids.items()}
    out["rss"] = rss_mb(node.pid)
    stop(node, probe, floor)
    out["received"] = len(received(node_sub).get("voltage", []))
    received(probe_sub)
    received(floor_sub)
    return out


def fast(tmp: str, diagnostics: Diagnostics, name: str, *ros_args: str) -> tuple[float, float]:
    """(steps per second, CPU seconds per step) of sim at real_time_factor 0 over WINDOW,
    from its /diagnostics."""
    node = sim(tmp, name, "-r", f"__node:={name}", "-p", "real_time_factor:=0.0",
               "-p", "marker_rate:=0.0", *ros_args)
    key = f"/{name}"
    try:
        diagnostics.spin(60.0, until=lambda: key in diagnostics.latest)
        diagnostics.spin(WARM_UP / 2)
        t0, first = diagnostics.latest[key]
        c0 = cpu_seconds(node.pid)
        diagnostics.spin(WINDOW)
        c1 = cpu_seconds(node.pid)
        t1, last = diagnostics.latest[key]
        steps = float(last["steps"]) - float(first["steps"])
        # the CPU window is the spin's, the steps' the reports': close enough at WINDOW
        return steps / (t1 - t0), (c1 - c0) / steps
    finally:
        stop(node)


def bare_march() -> float:
    """Steps per second of LiveMarch.advance in pieces of 2000 steps (no publishing)."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    live = LiveMarch(defaults())
    live.warm_up()
    begin, steps = time.perf_counter(), 0
    while time.perf_counter() - begin < min(WINDOW, 10.0):
        steps += len(live.advance(2000))
    return steps / (time.perf_counter() - begin)


def fleet(tmp: str, diagnostics: Diagnostics) -> dict:
    """Item 3: FLEET namespaced harvesters at the defaults, every wing's samples counted."""
    wings = [f"/wing{k}" for k in range(FLEET)]
    listener = subscriber("JointState", [f"{w}/joint_states" for w in wings])
    nodes = [sim(tmp, w.strip("/"), "-r", f"__ns:={w}") for w in wings]
    keys = [f"{w}/harvester_sim" for w in wings]
    diagnostics.spin(120.0, until=lambda: all(k in diagnostics.latest for k in keys))
    diagnostics.spin(WARM_UP)
    c0, t0 = sum(cpu_seconds(n.pid) for n in nodes), time.monotonic()
    diagnostics.spin(FLEET_SECONDS)
    wall = time.monotonic() - t0
    cpu = 100 * (sum(cpu_seconds(n.pid) for n in nodes) - c0) / wall
    rss = sum(rss_mb(n.pid) for n in nodes)
    missed = sum(int(diagnostics.latest[k][1]["missed_deadlines"]) for k in keys)
    stop(*nodes)
    stamps = received(listener)
    due = got = 0
    for w in wings:
        s = sorted(set(stamps.get(f"{w}/joint_states", [])))
        if s:   # every instant k / 50 s between the first and the last sample received
            due += round((s[-1] - s[0]) * 50 / 1e9) + 1
            got += len(s)
    return {"cpu": cpu, "rss": rss, "missed": missed, "due": due, "received": got}


def import_costs() -> list[tuple[str, float]]:
    """Resident memory after importing each layer in a fresh interpreter."""
    steps = [("python", "pass"), ("numpy, scipy", "import numpy, scipy.linalg"),
             ("rclpy and the messages", "import rclpy, sensor_msgs.msg, visualization_msgs.msg"),
             ("harvester_sim.ros.node", "import harvester_sim.ros.node")]
    out, code = [], ""
    for name, line in steps:
        code += line + "\n"
        probe = code + ("import re\nprint(re.search(r'VmRSS:\\s+(\\d+)', "
                        "open('/proc/self/status').read()).group(1))")
        kb = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            check=True).stdout
        out.append((name, int(kb) / 1024))
    return out


def main(items=ITEMS) -> int:
    unknown = set(items) - set(ITEMS)
    if unknown:
        print(f"bench/node.py: unknown item {', '.join(sorted(unknown))}; the items are "
              f"{', '.join(ITEMS)}", file=sys.stderr)
        return 2
    print(f"bench/node.py: {os.cpu_count()} CPUs, {load()}{' (smoke sizes)' if SMOKE else ''}")
    with tempfile.TemporaryDirectory() as tmp:
        diagnostics = Diagnostics()
        try:
            if "realtime" in items:
                report_real_time(real_time_cpu(tmp, diagnostics))
            if "fast" in items:
                report_fast(tmp, diagnostics)
            if "fleet" in items:
                report_fleet(fleet(tmp, diagnostics))
        finally:
            diagnostics.close()
    return 0


def report_real_time(r: dict) -> None:
    print(f"\n1. real time, the exact defaults (markers 30 Hz, log on, a subscriber to "
          f"voltage), {WINDOW:g} s")
    print(f"   node  {r['node']:6.2f} % of a core (budget 5 %), {r['rss']:.0f} MB resident, "
          f"{r['received']} voltage samples received")
    print(f"   probe {r['probe']:6.2f} % of a core (one 20 ms timer publishing one Float64)"
          f"   node / probe {r['node'] / r['probe']:.2f}")
    print(f"   floor {r['floor']:6.2f} % of a core (bare rclpy publishing and logging what "
          f"sim sends, as ready bytes)   node / floor {r['node'] / r['floor']:.2f}")
    for name, mb in import_costs():
        print(f"   resident after importing {name:24} {mb:6.0f} MB")
    print(f"   {load()}")


def report_fast(tmp: str, diagnostics: Diagnostics) -> None:
    def ceiling_of(log: str) -> tuple[float, float]:
        proc = start([sys.executable, "-c", CEILING, str(WINDOW), log], stdout=subprocess.PIPE)
        rate, cpu = map(float, proc.communicate()[0].split())
        return rate, cpu

    ceiling, ceiling_cpu = ceiling_of("log")
    logged, logged_cpu = fast(tmp, diagnostics, "fast_logged")
    bare = bare_march()
    unlogged, _ = fast(tmp, diagnostics, "fast_unlogged", "-p", "log_path:=''")
    publishing, _ = ceiling_of("nolog")
    per_sample = 7.0 * 10.0 / 50.0 / 0.05      # steps per sample at the defaults
    print(f"\n2. as fast as possible (nfom, U* = 7, markers off), {WINDOW:g} s")
    print(f"   node, MCAP log     {logged:9.0f} steps/s = {logged / per_sample:7.0f} "
          f"samples/s (budget 150 000 steps/s), {1e6 * logged_cpu * per_sample:.0f} us "
          f"of CPU a sample")
    print(f"   ceiling            {ceiling * per_sample:9.0f} steps/s = {ceiling:7.0f} "
          f"samples/s: bare rclpy sending and logging the same messages"
          f", {1e6 * ceiling_cpu:.0f} us of CPU a sample")
    print(f"   node / ceiling {logged / per_sample / ceiling:.2f} in rate, "
          f"{ceiling_cpu / (logged_cpu * per_sample):.2f} in CPU a sample (budget 0.7)")
    print(f"   node, log disabled {unlogged:9.0f} steps/s   bare LiveMarch.advance "
          f"{bare:9.0f} steps/s   node / bare {unlogged / bare:.2f}")
    print(f"   ceiling, no log    {publishing * per_sample:9.0f} steps/s: the same bare process "
          f"without the log   node, log disabled / it "
          f"{unlogged / per_sample / publishing:.2f}")
    print(f"   {load()}")


def report_fleet(f: dict) -> None:
    print(f"\n3. {FLEET} harvesters at the defaults, namespaced, {FLEET_SECONDS:g} s")
    print(f"   {f['missed']} missed deadlines (budget 0), {f['received']} of {f['due']} "
          f"due samples received in another process")
    print(f"   total CPU {f['cpu']:.1f} % of a core ({f['cpu'] / FLEET:.2f} % a harvester),"
          f" {f['rss']:.0f} MB resident in all")
    print(f"   {load()}")


if __name__ == "__main__":
    sys.exit(main(tuple(sys.argv[1:]) or ITEMS))
