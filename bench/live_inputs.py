"""Cost of the node's inputs in its march: ``LiveMarch.advance`` with a held command and
with generated Dryden turbulence, against the same march without inputs (the baseline,
measured in the same run, the variants alternated).

Pieces of 7 steps (what a 5 ms tick owes at real time, U* = 7, the defaults) and of 2000
steps (a piece as fast as possible), for the NFOM and for model both.

Run: ``.venv/bin/python bench/live_inputs.py`` (about 20 s).
"""
from __future__ import annotations

import os
import time

from harvester_sim.live.march import LiveMarch
from harvester_sim.live.parameters import defaults

SMOKE = os.environ.get("BENCH_SMOKE") == "1"   # make bench-smoke: tiny sizes, every figure
STEPS = 2000 if SMOKE else 20000
ROUNDS = 1 if SMOKE else 5
VARIANTS = {"no inputs": {}, "held command": {"command": (0.001, 0.01)},
            "dryden": {"gust_model": "dryden"}}


def rate(model: str, piece: int, variant: dict) -> float:
    """Steps per second of advance(piece) over STEPS steps."""
    config = {**defaults(), "model": model, **{k: v for k, v in variant.items() if k != "command"}}
    live = LiveMarch(config)
    if "command" in variant:
        live.set_command(variant["command"])
    live.advance(piece)
    start = time.perf_counter()
    for _ in range(STEPS // piece):
        live.advance(piece)
    return piece * (STEPS // piece) / (time.perf_counter() - start)


def main() -> int:
    print(f"bench/live_inputs.py  ({os.cpu_count()} CPUs, load average "
          f"{os.getloadavg()[0]:.1f}: wall times on a shared machine vary with the load)")
    for model in ("nfom", "both"):
        for piece in (7, 2000):
            best = {name: 0.0 for name in VARIANTS}
            for _ in range(ROUNDS):                      # alternated, best of ROUNDS
                for name, variant in VARIANTS.items():
                    best[name] = max(best[name], rate(model, piece, variant))
            base = best["no inputs"]
            print(f"\nmodel {model}, pieces of {piece} steps")
            for name, value in best.items():
                print(f"   {name:14} {value / 1e3:9.1f} k steps/s   ratio to no inputs "
                      f"{base / value:5.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
