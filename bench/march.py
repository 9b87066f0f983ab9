"""Speed of the Heun march: compiled kernel against a naive per-step numpy loop.

Prints, in one run, each figure beside the naive loop measured in the same run:

* one case, 1000 tau (20000 steps): wall time and steps per second;
* a batch of 104 cases (the power-map cells): case-steps per second;
* the full 104-cell power map at U* = 7 (in this process, and on local processes);
* the JIT compile time (cold, empty cache) and the cache-load time, separately.

The naive loop is ``integrate_reference`` (two residuals per step through numpy). Where
running it to the end would take minutes (the batch and the whole map), its rate is
measured on fewer steps and the time extrapolated linearly (it is marked so). Times are
wall times (best of several) with the process CPU time beside them: on a loaded machine
the CPU time is the steadier figure.

``BENCH_BASELINE=<tree>`` (a checkout of another commit, e.g. a worktree of 330fe8f): the
CPU time of the plunge map and the CPU rate of one case of that tree and of this one,
each in a fresh interpreter, alternated three times (best of each), with the ratio.

``BENCH_SMOKE=1``: tiny sizes (a short block, a 2 x 2 map), every figure still printed,
in a few seconds: a check that the benchmark runs, not a measurement.

Reusable: ``best_of``, ``time_march``, ``time_reference`` (imported by bench/nrom.py).
Run: ``.venv/bin/python bench/march.py``.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from harvester_sim.march import initial_state, integrate, integrate_batch, integrate_reference
from harvester_sim.model import Harvester, nfom

SMOKE = os.environ.get("BENCH_SMOKE") == "1"
BLOCK = 200 if SMOKE else 20000  # 1000 tau at dtau = 0.05 (10 tau in smoke mode)


def best_of(fn, repeat: int = 5, clock=time.perf_counter) -> float:
    """Best time of ``repeat`` calls of ``fn()`` (seconds) on ``clock`` (wall by default,
    ``time.process_time`` for the CPU time)."""
    best = float("inf")
    for _ in range(1 if SMOKE else repeat):
        start = clock()
        fn()
        best = min(best, clock() - start)
    return best


def time_march(system, n_steps: int = BLOCK, *, dt: float = 0.05, backend=None,
               repeat: int = 5, clock=time.perf_counter) -> float:
    """Best time (on ``clock``) of ``n_steps`` steps of the fast march of ``system`` from the
    paper's initial state (after one warm-up call, so JIT compile/cache load is excluded)."""
    x0 = initial_state(system)
    integrate(system, x0, 10, dt, backend=backend)
    return best_of(lambda: integrate(system, x0, n_steps, dt, record_every=n_steps,
                                     backend=backend), repeat, clock)


def time_reference(system, n_steps: int = BLOCK, *, dt: float = 0.05, repeat: int = 1) -> float:
    """Best wall time of ``n_steps`` steps of the naive reference loop (numpy, per step)."""
    x0 = initial_state(system)
    return best_of(lambda: integrate_reference(system, x0, n_steps, dt, record_every=n_steps),
                   repeat)


def jit_times() -> tuple[float | None, float]:
    """(cold compile, cache load) of the kernel of one shape: first call in fresh
    interpreters, the first with an empty numba cache directory, the second reusing it.
    In smoke mode the cold compile (seconds) is skipped (None) and the cache load is
    timed on the package's own cache."""
    code = ("import time; t = time.perf_counter()\n"
            "from harvester_sim.march import integrate, initial_state\n"
            "from harvester_sim.model import nfom\n"
            "s = nfom(7.0); x0 = initial_state(s)\n"
            "t0 = time.perf_counter(); integrate(s, x0, 1); t1 = time.perf_counter()\n"
            "integrate(s, x0, 1); t2 = time.perf_counter()\n"
            "print((t1 - t0) - (t2 - t1))\n")
    run = [sys.executable, "-c", code]

    def first_call(env=None) -> float:
        return float(subprocess.run(run, env=env, capture_output=True, text=True,
                                    check=True).stdout)

    if SMOKE:
        return None, first_call()
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        return first_call(env), first_call(env)


def map_grid() -> tuple[tuple, tuple]:
    """(chis, rs) of the map benchmarked: the CLI's default 8 x 13 (2 x 2 in smoke mode)."""
    from harvester_sim.studies.power_map import DEFAULT_CHIS, DEFAULT_RS
    return ((0.2, 1.0), (1.0, 10.0)) if SMOKE else (DEFAULT_CHIS, DEFAULT_RS)


def map_cells(mounting: str = "plunge"):
    chis, rs = map_grid()
    return [nfom(7.0, harvester=Harvester(mounting, chi, r)) for chi in chis for r in rs]


_AGAINST = """
import sys, time
from harvester_sim.march import initial_state, integrate
from harvester_sim.model import Harvester, nfom
from harvester_sim.studies.power_map import power_map
chis, rs, steps = eval(sys.argv[1])
case = nfom(7.0, harvester=Harvester("plunge", 0.2, 1.0))
x0 = initial_state(case)
integrate(case, x0, 10)
power_map(7.0, "plunge", chis, rs, block_steps=steps)
rate = 0.0
for _ in range(7):
    c = time.process_time(); integrate(case, x0, steps, record_every=steps)
    rate = max(rate, steps / (time.process_time() - c))
best = float("inf")
for _ in range(2):
    c = time.process_time(); power_map(7.0, "plunge", chis, rs, block_steps=steps)
    best = min(best, time.process_time() - c)
import harvester_sim
print(rate, best, harvester_sim.__file__)
"""


def against(tree: str, rounds: int = 3) -> None:
    """One case's CPU rate and the plunge map's CPU time here and in ``tree``, alternated."""
    here = str(Path(__file__).resolve().parents[1])
    chis, rs = map_grid()
    figures = {here: [], tree: []}
    for _ in range(1 if SMOKE else rounds):
        for root in (tree, here):
            env = dict(os.environ, PYTHONPATH=root)     # run in root: '' leads sys.path
            out = subprocess.run([sys.executable, "-c", _AGAINST, repr((chis, rs, BLOCK))],
                                 env=env, cwd=root, capture_output=True, text=True,
                                 check=True).stdout.split()
            if not Path(out[2]).resolve().is_relative_to(Path(root).resolve()):
                raise RuntimeError(f"{root}: imported harvester_sim from {out[2]}")
            figures[root].append([float(v) for v in out[:2]])
    (rate, cpu), (base_rate, base_cpu) = ([max(f[0] for f in figures[r]),
                                           min(f[1] for f in figures[r])] for r in (here, tree))
    print(f"\n4. against {tree} (CPU, fresh interpreters, alternated, best of each)")
    print(f"   one case  {rate / 1e6:7.2f} M steps/s  baseline {base_rate / 1e6:7.2f} M steps/s"
          f"  ratio {rate / base_rate:.2f}x")
    print(f"   map       {cpu:7.2f} s CPU       baseline {base_cpu:7.2f} s CPU"
          f"        ratio {base_cpu / cpu:.2f}x faster")


def main() -> int:
    from harvester_sim.march.kernel import HAVE_NUMBA
    from harvester_sim.studies.executors import executor_for
    from harvester_sim.studies.power_map import power_map

    print(f"bench/march.py  (numba {'yes' if HAVE_NUMBA else 'NO: numpy fallback'}, "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}: wall times on a "
          f"shared machine vary with the load, CPU times less)")
    if HAVE_NUMBA:
        cold, warm = jit_times()
        print("JIT: cold compile " + ("not timed (smoke mode)" if cold is None else
                                      f"{cold:.2f} s") + f", cache load {warm:.3f} s "
              "(excluded below)")

    case = nfom(7.0, harvester=Harvester("plunge", 0.2, 1.0))
    fast = time_march(case)
    fast_cpu = time_march(case, clock=time.process_time)
    naive = time_reference(case)
    print(f"\n1. one case, {BLOCK * 0.05:g} tau ({BLOCK} steps), plunge chi = 0.2 r = 1, U* = 7")
    print(f"   kernel {1e3 * fast:8.2f} ms  {BLOCK / fast / 1e6:7.2f} M steps/s  (CPU "
          f"{BLOCK / fast_cpu / 1e6:.2f} M steps/s)   (target <= 10 ms for 20000 steps)")
    print(f"   naive  {1e3 * naive:8.1f} ms  {BLOCK / naive / 1e6:7.3f} M steps/s   "
          f"ratio {naive / fast:.0f}x")

    cells = map_cells()
    x0 = np.array([initial_state(s) for s in cells])
    integrate_batch(cells, x0, 10)
    batch = best_of(lambda: integrate_batch(cells, x0, BLOCK, record_every=BLOCK), 3)
    batch_cpu = best_of(lambda: integrate_batch(cells, x0, BLOCK, record_every=BLOCK), 3,
                        time.process_time)
    numpy_steps = BLOCK // 10
    numpy_batch = best_of(lambda: integrate_batch(cells, x0, numpy_steps, record_every=numpy_steps,
                                                  backend="numpy"), 1)
    naive_steps = BLOCK // 100
    naive_batch = best_of(lambda: [integrate_reference(s, x, naive_steps, record_every=naive_steps)
                                   for s, x in zip(cells, x0)], 1)
    rate = len(cells) * BLOCK / batch
    naive_rate = len(cells) * naive_steps / naive_batch
    print(f"\n2. batch of {len(cells)} cases (the plunge map cells), one block each")
    print(f"   kernel        {rate / 1e6:8.2f} M case-steps/s  ({1e3 * batch:.0f} ms; CPU "
          f"{len(cells) * BLOCK / batch_cpu / 1e6:.2f} M case-steps/s)")
    print(f"   numpy batched {len(cells) * numpy_steps / numpy_batch / 1e6:8.3f} M case-steps/s "
          f" (fallback without numba; {numpy_steps} steps)")
    print(f"   naive         {naive_rate / 1e6:8.4f} M case-steps/s  ({naive_steps} steps each)"
          f"   ratio {rate / naive_rate:.0f}x")

    chis, rs = map_grid()
    options = {"chis": chis, "rs": rs, "block_steps": BLOCK}
    print(f"\n3. full {len(cells)}-cell power map at U* = 7 (target <= 3 s)")
    for mounting in ("plunge", "pitch"):
        start, cpu = time.perf_counter(), time.process_time()
        result = power_map(7.0, mounting, **options)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        # case-steps the map marched: every block, plus the re-marched last block of a cycle
        steps = BLOCK * sum(c["blocks"] + (c["status"] != "decayed") for c in result["cells"])
        with executor_for(workers=os.cpu_count() or 1) as executor:
            start = time.perf_counter()
            power_map(7.0, mounting, executor=executor, **options)
            pooled = time.perf_counter() - start
        best = result["optimum"]
        print(f"   {mounting:6}  in-process {wall:6.2f} s (CPU {cpu:.2f} s), {os.cpu_count()} processes "
              f"{pooled:6.2f} s; naive {steps / naive_rate:7.0f} s (extrapolated from the "
              f"measured naive rate, {steps / 1e6:.1f} M case-steps)  ratio "
              f"{steps / naive_rate / wall:.0f}x")
        print("           optimum " + ("none (no converged cell)" if best is None else
                                       f"{best['mean_power_ref']:.4e} at chi = {best['chi']:g}, "
                                       f"r = {best['r']:.4g}") + f"; {result['counts']}")
    if os.environ.get("BENCH_BASELINE"):
        against(os.environ["BENCH_BASELINE"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
