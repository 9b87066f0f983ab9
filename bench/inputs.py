"""Cost of the plant's inputs: the Heun march with held inputs against the same march
without inputs (the baseline, measured in the same run), and the Dryden generator.

* one case, 1000 tau (20000 steps), NFOM and four-state NROM: no inputs; a gust held
  per step (record_every = 1, the turbulence march); one input row per 28 steps (the
  node's output step at its defaults, U* = 7 and 50 samples per simulated second);
* the same march fed chunk by chunk, 28 steps a call (as a node tick would feed it);
* the Dryden generator: gust values per second.

Run: ``.venv/bin/python bench/inputs.py``.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from march import best_of  # noqa: E402  (the march benchmark's timing helper)

from harvester_sim.march import initial_state, integrate  # noqa: E402
from harvester_sim.model import nfom  # noqa: E402
from harvester_sim.model.turbulence import Dryden  # noqa: E402
from harvester_sim.reduction import nrom  # noqa: E402

SMOKE = os.environ.get("BENCH_SMOKE") == "1"   # make bench-smoke: tiny sizes, every figure
BLOCK = 2016 if SMOKE else 20000
OUTPUT_STEP = 28  # Heun steps per sample at U* = 7, omega_alpha = 10, 50 samples/s


def main() -> int:
    print(f"bench/inputs.py  ({os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}: "
          f"wall times on a shared machine vary with the load)")
    gust = Dryden(0.01, 10.0).generator(0.05, seed=1).sample(BLOCK)
    per_step = np.column_stack([gust, np.zeros(BLOCK)])
    per_sample = per_step[::OUTPUT_STEP][:-(-BLOCK // OUTPUT_STEP)]
    for name, system in (("NFOM", nfom(7.0)), ("NROM", nrom(7.0))):
        x0 = initial_state(system)
        integrate(system, x0, 10, inputs=per_step[:10])
        base = best_of(lambda: integrate(system, x0, BLOCK, record_every=BLOCK), 7)
        held = best_of(lambda: integrate(system, x0, BLOCK, record_every=1, inputs=per_step))
        plain = best_of(lambda: integrate(system, x0, BLOCK, record_every=1))
        sampled = best_of(lambda: integrate(system, x0, BLOCK - BLOCK % OUTPUT_STEP,
                                            record_every=OUTPUT_STEP,
                                            inputs=per_sample[:BLOCK // OUTPUT_STEP]))

        def chunked():
            x = x0
            for r in range(BLOCK // OUTPUT_STEP):
                x, _ = integrate(system, x, OUTPUT_STEP, record_every=OUTPUT_STEP,
                                 inputs=per_sample[r:r + 1])
        tick = best_of(chunked, 3)
        print(f"\n{name}, 1000 tau (20000 steps), U* = 7")
        print(f"   no inputs, nothing recorded   {1e3 * base:8.2f} ms   (baseline)")
        print(f"   no inputs, every step kept    {1e3 * plain:8.2f} ms   ratio {plain / base:5.2f}")
        print(f"   gust held per step, all kept  {1e3 * held:8.2f} ms   ratio {held / base:5.2f}"
              f"   (vs the same recording without inputs {held / plain:5.2f})")
        print(f"   one input row per 28 steps    {1e3 * sampled:8.2f} ms   ratio {sampled / base:5.2f}")
        print(f"   fed 28 steps a call           {1e3 * tick:8.2f} ms   ratio {tick / base:5.2f}"
              f"   ({1e6 * tick / (BLOCK // OUTPUT_STEP):.1f} us per call)")
    gen = Dryden(0.01, 10.0).generator(0.05, seed=2)
    rate = 10 ** 6 / best_of(lambda: gen.sample(10 ** 6), 3)
    per_call = best_of(lambda: gen.sample(OUTPUT_STEP), 50)
    print(f"\nDryden generator: {rate / 1e6:.1f} M gust values/s in one call, "
          f"{1e6 * per_call:.1f} us per call of {OUTPUT_STEP}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
