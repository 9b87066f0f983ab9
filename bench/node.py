"""Speed of the ``sim`` node as fast as possible, against its bare march.

Prints, in one run, for the defaults of config/harvester_sim.yaml at real_time_factor 0:
steps, tau and samples per wall second and the wall time of a tick (median, p99, max),
with the log disabled, with the MCAP log, and at 1000 samples per simulated second; the
baseline is ``LiveMarch.advance`` alone in the same process (no publishing), so the ratio
is what publishing, logging and the bounded tick cost. The node runs in this process on
its own executor (DDS on loopback: set ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE).

Run: ``.venv/bin/python bench/node.py`` (about 20 s).
"""
from __future__ import annotations

import os
import tempfile
import time

import numpy as np

SECONDS = 5.0


def bare_march() -> float:
    """Steps per second of LiveMarch.advance in pieces of 2000 steps (no publishing)."""
    from harvester_sim.live.march import LiveMarch
    from harvester_sim.live.parameters import defaults
    live = LiveMarch(defaults())
    live.advance(0)
    start, steps = time.perf_counter(), 0
    while time.perf_counter() - start < SECONDS:
        steps += len(live.advance(2000))
    return steps / (time.perf_counter() - start)


def node_run(*ros_args: str) -> dict:
    """The node at real_time_factor 0 for SECONDS: rates and tick times."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from harvester_sim.ros.node import HarvesterNode
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO,
               args=["sim", "--ros-args", "-p", "real_time_factor:=0.0", *ros_args])
    node = HarvesterNode(context=ctx)
    ticks = []
    (timer,) = node.timers
    tick = timer.callback

    def timed():
        t0 = time.perf_counter()
        tick()
        ticks.append(time.perf_counter() - t0)
    timer.callback = timed
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    published = []
    count = node.pubs["nfom"]["voltage"].publish

    def counted(msg):
        published.append(1)
        count(msg)
    node.pubs["nfom"]["voltage"].publish = counted
    start = time.perf_counter()
    steps0, tau0 = node.march.steps, node.march.tau
    while time.perf_counter() - start < SECONDS:
        executor.spin_once(timeout_sec=0.1)
    wall = time.perf_counter() - start
    out = {"steps": (node.march.steps - steps0) / wall, "tau": (node.march.tau - tau0) / wall,
           "samples": len(published) / wall, "ticks_ms": 1e3 * np.array(ticks[5:])}
    node.close()
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=ctx)
    return out


def main() -> None:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"load average {os.getloadavg()[0]:.2f}")
    base = bare_march()
    print(f"baseline: LiveMarch.advance alone       {base:10.0f} steps/s")
    with tempfile.TemporaryDirectory() as tmp:
        cases = [("node, log disabled", ["-p", "log_path:=''"]),
                 ("node, MCAP log", ["-p", f"log_path:={tmp}/a.mcap"]),
                 ("node, MCAP log, 1000 samples/s", ["-p", f"log_path:={tmp}/b.mcap",
                                                     "-p", "sample_rate:=1000.0"])]
        for name, args in cases:
            r = node_run(*args)
            t = r["ticks_ms"]
            print(f"{name:38s} {r['steps']:10.0f} steps/s ({r['steps'] / base:.2f} of the "
                  f"baseline), {r['tau']:6.0f} tau/s, {r['samples']:7.0f} samples/s; tick "
                  f"median {np.median(t):.1f} ms, p99 {np.percentile(t, 99):.1f}, "
                  f"max {t.max():.1f}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
