"""Speed of the orbit analysis beside the marched equivalents, in one run.

* A 50-point LCO branch of the NFOM (plunge, chi = 0.2, r = 1) from the Hopf point to
  U* = 8.5 by shooting and pseudo-arclength continuation, Floquet multipliers at every
  point, against the paper's block march of the same 50 U* (batched, one march).
* The same for the four-state Eq. (aexp) NROM (with bifurcation location and switching).
* One cold-started point (U* = 7.0: short march, then shooting; no Hopf point) against
  the block march of that point.

Each line gives both wall times, the ratio, and the largest amplitude difference between
the two where the orbit is stable and the march converged. That difference is the
march's 0.1 % stopping test near the Hopf point, where the approach is slow; elsewhere
it is the march's own O(dtau^2) error, about 5e-6. Shooting's value is
exactness, stability and bifurcations more than speed. Run: ``.venv/bin/python bench/orbits.py``.
"""
from __future__ import annotations

import os
import time

from harvester_sim.march import find_lco, find_lcos
from harvester_sim.model import Harvester, nfom
from harvester_sim.orbits import branch_from_hopf, lco_shooting

PLUNGE = Harvester("plunge", 0.2, 1.0)
SMOKE = os.environ.get("BENCH_SMOKE") == "1"   # make bench-smoke: tiny sizes, every figure
END = (6.45, 6.4) if SMOKE else (8.5, 8.05)     # branch ends: NFOM, NROM


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def branch_line(label, build, u_end, max_dp, **options):
    (hopf, branches, _), t_branch = timed(
        lambda: branch_from_hopf(build, u_end, max_dp=max_dp, **options))
    points = [(u, o) for u, o in branches[0].points]
    us = [u for u, _ in points]
    marched, t_march = timed(lambda: find_lcos([build(u) for u in us]))
    diffs = [abs(m.alpha_deg - o.measure()["alpha_deg"]) / o.measure()["alpha_deg"]
             for (u, o), m in zip(points, marched) if m.status == "converged" and o.stable]
    n_points = sum(len(b.points) for b in branches)
    n_bif = sum(len(b.bifurcations) for b in branches)
    print(f"{label}: {n_points} points on {len(branches)} branch(es), {n_bif} bifurcations, "
          f"multipliers at every point: {t_branch:6.2f} s | block march of the "
          f"{len(us)} main-branch U*: {t_march:6.2f} s | ratio shooting/march "
          f"{t_branch / t_march:5.2f} | max rel. alpha difference (stable orbits, converged marches) "
          f"{max(diffs):.1e}")


def main() -> None:
    build = lambda u: nfom(u, harvester=PLUNGE)
    # warm-up: JIT cache load of both kernels, outside the timings
    branch_from_hopf(build, 6.32, switch=False)
    find_lco(build(7.0), max_blocks=2)

    branch_line(f"NFOM branch 6.31 -> {END[0]:.2f}", build, END[0], max_dp=0.045)
    from harvester_sim.reduction import nrom
    aexp = lambda u: nrom(u, PLUNGE, treatment="expand")
    branch_line(f"NROM Eq. (aexp) branch -> {END[1]:.2f} (switching at SB and PD)", aexp, END[1],
                max_dp=0.04, max_depth=2)

    cold, t_cold = timed(lambda: lco_shooting(build(7.0)))
    march, t_m = timed(lambda: find_lco(build(7.0)))
    print(f"cold-started point U* = 7.0 (short march + shooting): {t_cold:6.2f} s | block "
          f"march: {t_m:6.2f} s ({march.blocks} blocks) | ratio {t_cold / t_m:5.2f} | "
          f"alpha {cold['alpha_deg']:.6f} vs {march.alpha_deg:.6f} deg")


if __name__ == "__main__":
    main()
