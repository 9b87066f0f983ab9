"""Soak of the ``sim`` node, run the way users run it.

The node starts as a subprocess with config/harvester_sim.yaml exactly (logging to
runs/ under a temporary working directory, as ``make run`` does); this process
subscribes from outside, like a user's ``ros2 topic echo``. Three phases:

1. ``defaults``: the configuration as it is, at real time;
2. ``changes``: a schedule of valid changes of U*, r, chi and the mounting every few
   seconds, at real time;
3. ``fast``: as fast as possible (real_time_factor 0) at 1000 samples per simulated second.

It reports, per phase, the samples due and received (due: every instant k / sample_rate
between the first and the last sample received, from the stamps), the largest gap
between two samples at the subscriber, the node's missed deadlines and faults,
non-finite values, the node's resident memory, and whether the run's MCAP log reads back
with the independent ``rosbags`` reader (every message decoded, every due sample in it).

    python test/soak.py              # the long soak (make soak): 10 + 5 + 1 minutes
    python test/soak.py --short      # the one inside make test (test_soak.py)

Exit status 0 when every criterion of :func:`failures` holds, 1 otherwise.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CONFIG = ROOT / "config" / "harvester_sim.yaml"
LONG = {"defaults": 600.0, "changes": 300.0, "fast": 60.0}
SHORT = {"defaults": 125.0, "changes": 45.0, "fast": 15.0}
CHANGE_PERIOD = 3.0          # wall seconds between two scheduled changes
FAST_RATE = 1000.0           # samples per simulated second in the fast phase
MAX_GAP = 0.5                # wall seconds
MAX_RSS_GROWTH = 0.05        # after the first minute
RSS_PERIOD = 5.0             # wall seconds between two readings


def change_schedule(seed: int = 17):
    """Valid changes, one kind after another: U*, r, chi, mounting, ..."""
    rng = np.random.default_rng(seed)
    mountings = ["pitch", "flap", "plunge"]
    k = 0
    while True:
        kind = ("u_star", "r", "chi", "mounting")[k % 4]
        value = {"u_star": lambda: float(np.round(rng.uniform(6.6, 8.0), 3)),
                 "r": lambda: float(np.round(10 ** rng.uniform(-0.5, 1.0), 3)),
                 "chi": lambda: float(np.round(rng.uniform(0.05, 1.0), 3)),
                 "mounting": lambda: mountings[(k // 4) % 3]}[kind]()
        yield {kind: value}
        k += 1


@dataclass
class Stream:
    """What the subscriber keeps of one topic: receipt times, stamps, non-finite count."""

    received: list = field(default_factory=list)   # wall receipt times
    stamps: list = field(default_factory=list)     # simulated seconds (stamped topics)
    nonfinite: int = 0


def rss_kib(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def run(env: dict, durations: dict, workdir: Path, progress=print) -> dict:
    """Run the three phases; returns the report (see :func:`failures`)."""
    sys.path.insert(0, str(HERE))
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from ros_harness import NodeProcess, Probe, latest_status, values

    node = NodeProcess(env, {}, workdir, extra=["--params-file", str(CONFIG)])
    probe = Probe(env, "soak_listener")
    state, voltage = Stream(), Stream()

    def on_state(msg):
        state.received.append(time.monotonic())
        state.stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
        if not all(math.isfinite(v) for v in msg.position):
            state.nonfinite += 1

    def on_voltage(msg):
        voltage.received.append(time.monotonic())
        if not math.isfinite(msg.data):
            voltage.nonfinite += 1

    probe.node.create_subscription(JointState, "/state", on_state, 1000)
    probe.node.create_subscription(Float64, "/voltage", on_voltage, 1000)
    diag = probe.record(DiagnosticArray, "/diagnostics", depth=100)
    report = {"durations": durations, "phases": {}, "changes": [], "rss_kib": []}
    try:
        node.wait_started()
        pid = node.proc.pid
        client = probe.parameters()
        probe.spin_until(lambda: state.stamps, 30, "the first sample")
        t0 = time.monotonic()
        schedule = change_schedule()
        next_rss = t0

        def spin_phase(name, seconds, changes=False):
            nonlocal next_rss
            start = time.monotonic()
            marks = (len(state.stamps), len(voltage.received))
            loads = [os.getloadavg()[0]]
            next_change = start + CHANGE_PERIOD
            last_report = start
            while time.monotonic() < start + seconds:
                probe.executor.spin_once(timeout_sec=0.01)
                now = time.monotonic()
                if now >= next_rss:
                    report["rss_kib"].append((round(now - t0, 1), rss_kib(pid)))
                    loads.append(os.getloadavg()[0])
                    next_rss += RSS_PERIOD
                if changes and now >= next_change:
                    change = next(schedule)
                    future = client.set_parameters(
                        [Parameter(k, value=v) for k, v in change.items()])
                    result = probe.wait_future(future).results[0]
                    report["changes"].append({**change, "accepted": result.successful,
                                              "reason": result.reason})
                    next_change += CHANGE_PERIOD
                if now - last_report >= 60.0:
                    last_report = now
                    progress(f"  {name}: {now - start:.0f} / {seconds:.0f} s, "
                             f"{len(state.stamps) - marks[0]} samples received")
                if node.proc.poll() is not None:
                    break
            status = latest_status(diag, "harvester_sim: march")
            report["phases"][name] = {
                "wall_seconds": round(time.monotonic() - start, 1),
                "load_average_1min": (round(min(loads), 2), round(max(loads), 2)),
                "state": (marks[0], len(state.stamps)),
                "voltage": (marks[1], len(voltage.received)),
                "alive": node.proc.poll() is None,
                "march": values(status) if status is not None else {},
                "level": int.from_bytes(status.level, "little") if status is not None else None,
                "message": status.message if status is not None else None}

        progress(f"phase defaults: {durations['defaults']:.0f} s of {CONFIG.name} at real time")
        spin_phase("defaults", durations["defaults"])
        progress(f"phase changes: {durations['changes']:.0f} s, a change every {CHANGE_PERIOD:g} s")
        spin_phase("changes", durations["changes"], changes=True)
        progress(f"phase fast: {durations['fast']:.0f} s as fast as possible, "
                 f"{FAST_RATE:g} samples/s")
        for result in probe.set(client, real_time_factor=0.0, sample_rate=FAST_RATE):
            assert result.successful, result.reason
        spin_phase("fast", durations["fast"])
        probe.set(client, real_time_factor=1.0, sample_rate=50.0)
        probe.spin_for(1.0)
        report["exit_status"] = node.stop()
    finally:
        node.stop()
        probe.close()
    report["node_output_tail"] = node.output[-3000:]
    report["log"] = check_log(workdir)
    summarise(report, state, voltage)
    return report


def summarise(report: dict, state: Stream, voltage: Stream) -> None:
    """Samples due and received, gaps, non-finite values, memory; in place."""
    stamps = np.array(state.stamps)
    received = np.array(state.received)
    fast_anchor = next((t for t, rate in report["log"].get("sample_rate_anchors", [])
                        if rate == FAST_RATE), None)
    for name, phase in report["phases"].items():
        lo, hi = phase["state"]
        rate, anchor = (FAST_RATE, fast_anchor) if name == "fast" else (50.0, 0.0)
        s, r = stamps[lo:hi], received[lo:hi]
        if name == "fast" and anchor is not None:
            keep = s >= anchor - 1e-9
            s, r = s[keep], r[keep]
        phase.update(samples_received=int(s.size), samples_due=0, samples_missing=0,
                     samples_duplicated=0, largest_gap_s=None)
        if s.size >= 2 and anchor is not None:
            k = np.floor((s - anchor) * rate + 1e-6).astype(np.int64)
            due = int(k[-1] - k[0] + 1)
            phase.update(samples_due=due, samples_missing=due - int(np.unique(k).size),
                         samples_duplicated=int(k.size - np.unique(k).size),
                         largest_gap_s=round(float(np.max(np.diff(r))), 4),
                         largest_stamp_gap_s=round(float(np.max(np.diff(s))), 6))
        vlo, vhi = phase["voltage"]
        phase["voltage_received"] = vhi - vlo
    report["nonfinite"] = {"state": state.nonfinite, "voltage": voltage.nonfinite}
    rss = [(t, v) for t, v in report["rss_kib"] if v is not None]
    end_changes = sum(report["durations"][p] for p in ("defaults", "changes"))
    steady = [v for t, v in rss if 60.0 <= t <= end_changes]
    report["rss"] = {
        "start_kib": rss[0][1] if rss else None,
        "first_minute_kib": steady[0] if steady else None,
        "max_after_first_minute_kib": max(steady) if steady else None,
        "end_of_changes_kib": steady[-1] if steady else None,
        "end_kib": rss[-1][1] if rss else None,
        "growth_after_first_minute": (max(steady) / steady[0] - 1.0) if steady else None}


def check_log(workdir: Path) -> dict:
    """The run's log (the node's default: one rosbag2 folder in runs/, its metadata.yaml
    and MCAP file) through rosbags: every message decoded, counts, and every instant of
    the 50 samples/s segments present in /state."""
    logs = sorted(p for p in (workdir / "runs").glob("*") if p.is_dir())
    if len(logs) != 1:
        return {"readable": False, "error": f"expected one bag folder in runs/, found {len(logs)}"}
    from rosbags.highlevel import AnyReader
    counts: dict = {}
    stamps, anchors = [], []
    try:
        with AnyReader([logs[0]]) as reader:
            for connection, timestamp, raw in reader.messages():
                msg = reader.deserialize(raw, connection.msgtype)
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
                if connection.topic == "/state":
                    stamps.append(timestamp)
                elif connection.topic == "/parameter_events":
                    anchors += [(timestamp * 1e-9, p.value.double_value)
                                for p in msg.changed_parameters if p.name == "sample_rate"]
    except Exception as exc:  # noqa: BLE001 - the verdict is the report
        return {"readable": False, "error": f"{type(exc).__name__}: {exc}", "path": str(logs[0])}
    s = np.array(stamps) * 1e-9
    first_50 = s[s < anchors[0][0] - 1e-9] if anchors else s
    k = np.floor(first_50 * 50.0 + 1e-6).astype(np.int64)
    complete = bool(k.size and k[0] == 0 and np.all(np.diff(k) == 1))
    return {"readable": True, "path": str(logs[0]),
            "bytes": sum(f.stat().st_size for f in logs[0].glob("*.mcap")),
            "counts": counts, "sample_rate_anchors": anchors,
            "every_due_sample_at_50_per_second": complete,
            "samples_at_50_per_second": int(k.size)}


def failures(report: dict) -> list[str]:
    """The soak's criteria, for the real-time phases (defaults and changes): the node
    never dies, misses no deadline and reports no fault, every due sample arrives, no gap
    over MAX_GAP, no non-finite value, resident memory grows by less than MAX_RSS_GROWTH
    after the first minute, the log reads back complete. The fast phase is reported."""
    out = []
    if report.get("exit_status") != 0:
        out.append(f"node exit status {report.get('exit_status')} (0 expected after SIGINT)")
    for name in ("defaults", "changes"):
        p = report["phases"].get(name)
        if p is None:
            out.append(f"phase {name} did not run")
            continue
        if not p["alive"]:
            out.append(f"{name}: the node died")
        if p["march"].get("missed_deadlines") != "0":
            out.append(f"{name}: missed_deadlines = {p['march'].get('missed_deadlines')}")
        if p["march"].get("internal_errors") != "0" or p["level"] == 2:
            out.append(f"{name}: fault: {p['message']}")
        if p["samples_missing"] or p["samples_duplicated"] or p["samples_due"] < 2:
            out.append(f"{name}: {p['samples_received']} samples received of {p['samples_due']} "
                       f"due ({p['samples_missing']} missing, {p['samples_duplicated']} twice)")
        if p["largest_gap_s"] is None or p["largest_gap_s"] > MAX_GAP:
            out.append(f"{name}: largest gap {p['largest_gap_s']} s > {MAX_GAP} s")
    if any(not c["accepted"] for c in report["changes"]):
        out.append("a scheduled change was refused: "
                   + str([c for c in report["changes"] if not c["accepted"]][0]))
    if any(report["nonfinite"].values()):
        out.append(f"non-finite values received: {report['nonfinite']}")
    growth = report["rss"]["growth_after_first_minute"]
    if growth is None or growth >= MAX_RSS_GROWTH:
        out.append(f"resident memory grew by {growth} after the first minute")
    log = report["log"]
    if not log.get("readable"):
        out.append(f"log does not read back: {log.get('error')}")
    elif not log["every_due_sample_at_50_per_second"]:
        out.append("the log misses samples at 50 samples/s")
    return out


def text(report: dict) -> str:
    """The report as a few readable lines."""
    lines = []
    for name, p in report["phases"].items():
        m = p["march"]
        lines.append(
            f"{name:9s} {p['wall_seconds']:6.0f} s: {p['samples_received']} of "
            f"{p['samples_due']} due samples received ({p['samples_missing']} missing), "
            f"largest gap {p['largest_gap_s']} s; missed deadlines {m.get('missed_deadlines')}, "
            f"achieved real-time factor {float(m.get('achieved_real_time_factor', 'nan')):.3g}, "
            f"max lag {float(m.get('max_lag_steps', 'nan')):.2f} steps, "
            f"status '{p['message']}'; machine load {p['load_average_1min'][0]:.1f}"
            f"-{p['load_average_1min'][1]:.1f}")
    rss = report["rss"]
    lines.append(f"resident memory: start {rss['start_kib']} KiB, after 1 min "
                 f"{rss['first_minute_kib']} KiB, max after {rss['max_after_first_minute_kib']} KiB "
                 f"(growth {100 * (rss['growth_after_first_minute'] or 0):.2f} %), end of "
                 f"changes {rss['end_of_changes_kib']} KiB, end {rss['end_kib']} KiB")
    lines.append(f"non-finite values: {report['nonfinite']}; scheduled changes: "
                 f"{len(report['changes'])}, refused "
                 f"{sum(not c['accepted'] for c in report['changes'])}")
    log = report["log"]
    if log.get("readable"):
        lines.append(f"log {Path(log['path']).name} ({log['bytes'] / 1e6:.1f} MB) reads back with "
                     f"rosbags: {sum(log['counts'].values())} messages decoded, /state "
                     f"{log['counts'].get('/state')}, every due sample at 50/s: "
                     f"{log['every_due_sample_at_50_per_second']}")
    else:
        lines.append(f"log does NOT read back: {log.get('error')}")
    lines.append(f"node exit status {report.get('exit_status')}")
    return "\n".join(lines)


def ros_env(domain: int, logdir: Path) -> dict:
    env = dict(os.environ)
    prefix = str(Path(sys.prefix))
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(logdir), PYTHONUNBUFFERED="1",
               AMENT_PREFIX_PATH=prefix + (":" + env["AMENT_PREFIX_PATH"]
                                           if env.get("AMENT_PREFIX_PATH") else ""))
    return env


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", action="store_true", help="the make-test durations")
    parser.add_argument("--json", type=Path, help="write the full report here")
    args = parser.parse_args(argv)
    durations = SHORT if args.short else LONG
    domain = int(os.environ.get("ROS_DOMAIN_ID", 0)) or (os.getpid() % 50 + 176)
    with tempfile.TemporaryDirectory(prefix="harvester_soak_") as tmp:
        workdir = Path(tmp)
        env = ros_env(domain, workdir / "roslog")
        start = time.strftime("%Y-%m-%d %H:%M:%S")
        load0 = os.getloadavg()
        report = run(env, durations, workdir)
        report["load_average"] = {"start": load0, "end": os.getloadavg()}
        report["started"] = start
    problems = failures(report)
    report["failures"] = problems
    print(text(report))
    print(f"load average (1, 5, 15 min): start {report['load_average']['start']}, "
          f"end {report['load_average']['end']}")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=str))
    print("PASS" if not problems else "FAIL:\n  " + "\n  ".join(problems))
    return 0 if not problems else 1


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    sys.exit(main())
