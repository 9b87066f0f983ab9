"""What the section markers cost the node: its own /diagnostics timing and CPU time with
markers at 30 Hz against marker_rate 0 (the baseline), in the same run.

Two settings, model both (two sections per frame): real time (the tick keeps its
deadlines: missed_deadlines, max_lag_steps, the node's CPU seconds per wall second) and as
fast as possible (steps_per_second: the markers' share of the one executor thread). Needs
DDS: run with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and an own ROS_DOMAIN_ID (make bench).
The machine's load is printed beside the figures; they move with it.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

SMOKE = os.environ.get("BENCH_SMOKE") == "1"   # make bench-smoke: tiny sizes, every figure
SECONDS = 2.0 if SMOKE else float(os.environ.get("BENCH_MARKERS_SECONDS", "15"))
FRAME_ROUNDS = 100 if SMOKE else 2000
NAMESPACE = "/bench_markers"    # its own topics and reports beside another benchmark's sim
NODE = f"{NAMESPACE}/harvester_sim"


def run_node(params: dict, seconds: float) -> dict:
    """Start sim with ``params``, read its last /diagnostics march status after
    ``seconds``; also its CPU time per wall second."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    args = [str(Path(sys.prefix) / "bin" / "sim"), "--ros-args", "-r", f"__ns:={NAMESPACE}"]
    for k, v in {"log_path": "''", **params}.items():
        args += ["-p", f"{k}:={v}"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_markers", context=context)
    latest = {}

    def on_diag(msg):
        for status in msg.status:
            if status.name == "harvester_sim: march" and status.hardware_id == NODE:
                latest.update({kv.key: kv.value for kv in status.values})
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 30
        while not latest and time.monotonic() < deadline:      # the node is up
            executor.spin_once(timeout_sec=0.1)
        cpu0, t0 = _cpu_seconds(proc.pid), time.monotonic()
        while time.monotonic() < t0 + seconds:
            executor.spin_once(timeout_sec=0.1)
        cpu = (_cpu_seconds(proc.pid) - cpu0) / (time.monotonic() - t0)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(15)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return {"cpu": cpu, "missed": int(latest["missed_deadlines"]),
            "lag": float(latest["max_lag_steps"]), "steps_per_s": float(latest["steps_per_second"])}


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def frame_cost() -> tuple[float, float]:
    """Seconds per frame of one section's markers: as the node makes them (the frame's
    bytes patched into the last frame's, published and logged as they are), and the
    baseline, the MarkerArray built and serialised whole."""
    import numpy as np

    from harvester_sim.logs.cdr import serialize
    from harvester_sim.ros.markers import SectionMarkers
    case = {"u_star": 7.0, "mounting": "plunge", "chi": 0.2, "r": 1.0}
    costs = []
    for frame in (lambda b, x, t: b.serialized(x, case, t),
                  lambda b, x, t: serialize(b.update(x, case, t))):
        builder, x = SectionMarkers("nfom"), np.zeros(15)
        start = time.process_time()
        for k in range(FRAME_ROUNDS):
            x[:3] = 0.1 * np.sin(0.01 * k), 0.05 * np.cos(0.01 * k), 0.01
            frame(builder, x, 0.01 * k)
        costs.append((time.process_time() - start) / FRAME_ROUNDS)
    return costs[0], costs[1]


def main():
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores shared); model both, "
          f"{SECONDS:g} s per setting")
    per_frame, whole = frame_cost()
    print(f"  one section's markers: {1e3 * per_frame:.3f} ms of CPU a frame (patched bytes, "
          f"serialised once) -> {100 * 2 * 30 * per_frame:.2f} % of one core at 30 Hz for two "
          f"sections; built and serialised whole {1e3 * whole:.3f} ms (ratio "
          f"{whole / per_frame:.1f}x)")
    for label, rtf in (("real time", 1.0), ("as fast as possible", 0.0)):
        base = run_node({"model": "both", "real_time_factor": rtf, "marker_rate": 0.0}, SECONDS)
        with_markers = run_node({"model": "both", "real_time_factor": rtf, "marker_rate": 30.0},
                                SECONDS)
        print(f"  {label}:")
        for name, r in (("marker_rate 0 (baseline)", base), ("marker_rate 30", with_markers)):
            print(f"    {name:26} missed_deadlines {r['missed']:3d}  max_lag_steps "
                  f"{r['lag']:6.2f}  steps/s {r['steps_per_s']:9.0f}  node CPU {r['cpu']:5.2f} s/s")
        ratio = with_markers["steps_per_s"] / base["steps_per_s"]
        print(f"    steps/s with markers / without = {ratio:.3f}; CPU + "
              f"{with_markers['cpu'] - base['cpu']:+.3f} s/s")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
