"""NROM cost (paper Section 5.5): the four-state march beside the fifteen-state one over
1000 tau, in the same run, with the cost of building the reduced model and of the
cubic term in its three forms (structured springs, symmetric C_r, dense (2m)^4)."""
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from march import best_of  # noqa: E402  (the march benchmark's timing helper)

from harvester_sim.march import initial_state, integrate
from harvester_sim.model import Harvester, nfom
from harvester_sim.reduction import nrom, reduced_cubic
from harvester_sim.reduction.nrom import _reduction

CASE = Harvester("plunge", 0.2, 1.0)
SMOKE = os.environ.get("BENCH_SMOKE") == "1"   # make bench-smoke: tiny sizes, every figure
STEPS = 2000 if SMOKE else 20000   # 1000 tau at dtau = 0.05
CALLS = 50 if SMOKE else 1000


def march_time(system):
    x0 = initial_state(system)
    integrate(system, x0, 100, record_every=100)            # compile / warm up
    return best_of(lambda: integrate(system, x0, STEPS, record_every=STEPS))


def main():
    print(f"march over {STEPS // 20} tau ({STEPS} Heun steps), U* = 7.5, best of 5")
    t_full = march_time(nfom(7.5, harvester=CASE))
    print(f"  {'NFOM (15 states)':26} {1e3 * t_full:8.2f} ms   baseline")
    for treatment in ("reproject", "expand"):
        t = march_time(nrom(7.5, CASE, treatment=treatment))
        label = f"NROM {treatment} (4 states)"
        print(f"  {label:26} {1e3 * t:8.2f} ms   NFOM/NROM = {t_full / t:5.2f}")

    print("building the reduced model")
    def cold():
        _reduction.cache_clear()
        nrom(7.5, CASE)
    t_cold = best_of(cold)
    nrom(7.5, CASE)
    t_warm = best_of(lambda: nrom(7.6, CASE), repeat=20)
    print(f"  first build (basis, eigenvalue derivatives)  {1e3 * t_cold:8.3f} ms")
    print(f"  rebuild at a new U* (cached basis)           {1e3 * t_warm:8.3f} ms   "
          f"cold/warm = {t_cold / t_warm:5.1f}")

    print(f"cubic term, {CALLS} evaluations of a batch of 64 states")
    rng = np.random.default_rng(0)
    for spec in ("critical,second", "critical,second,flap,electrical", "full"):
        system = nrom(7.5, CASE, basis=spec)
        t_build = best_of(lambda: reduced_cubic(system), repeat=3)
        cubic = reduced_cubic(system)
        q = system.n
        dense = cubic.dense().reshape(q, q ** 3) / 6.0
        z = rng.normal(size=(64, q)) * 0.1

        def dense_term():  # the (2m)^4 contraction: C_r (q, q^3) times z (x) z (x) z
            mono = (z[:, :, None, None] * z[:, None, :, None] * z[:, None, None, :]).reshape(64, -1)
            return mono @ dense.T
        assert np.allclose(dense_term(), system.nonlinear(z), rtol=1e-10, atol=1e-14)
        t_struct = best_of(lambda: [system.nonlinear(z) for _ in range(CALLS)], repeat=3)
        t_sym = best_of(lambda: [cubic(z) for _ in range(CALLS)], repeat=3)
        t_dense = best_of(lambda: [dense_term() for _ in range(CALLS)], repeat=3)
        print(f"  q = {system.n:2d}: matrix-free C_r build {1e3 * t_build:7.2f} ms; "
              f"dense {1e3 * t_dense:7.1f} ms, symmetric {1e3 * t_sym:6.1f} ms "
              f"(dense/symmetric {t_dense / t_sym:5.1f}), structured {1e3 * t_struct:6.1f} ms "
              f"(dense/structured {t_dense / t_struct:5.1f})")


if __name__ == "__main__":
    main()
