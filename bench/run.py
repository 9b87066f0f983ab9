"""Run every benchmark under bench/ in turn; each prints its figures beside its baseline.

``--smoke``: tiny sizes (``BENCH_SMOKE=1``), so that every benchmark runs and prints its
figures in about a minute (``make bench-smoke``, and test/test_bench_smoke.py in
``make test``): node.py, the longest, runs beside the others (their figures are not
measurements at these sizes; each benchmark's sims have their own names and topics), and
each script's output is printed whole when it ends. The exit status is 0 only when every
benchmark exited 0.
"""
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

here = Path(__file__).resolve().parent
smoke = "--smoke" in sys.argv[1:]
env = dict(os.environ, BENCH_SMOKE="1") if smoke else dict(os.environ)
scripts = [p for p in sorted(here.glob("*.py")) if p.name != "run.py" and not p.name.startswith("_")]
failed = []
printing = threading.Lock()


def run(script: Path) -> None:
    """Run ``script``: its output as it comes, or whole when it ends (smoke)."""
    start = time.monotonic()
    if smoke:
        done = subprocess.run([sys.executable, str(script)], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        status, output = done.returncode, done.stdout
    else:
        print(f"== {script.name}", flush=True)
        status, output = subprocess.call([sys.executable, str(script)], env=env), None
    with printing:
        if output is not None:
            print(f"== {script.name}\n{output}", end="" if output.endswith("\n") else "\n")
        print(f"== {script.name}: exit {status}, {time.monotonic() - start:.1f} s", flush=True)
        if status:
            failed.append(script.name)


def run_all(batch) -> None:
    for script in batch:
        run(script)


if smoke:
    longest = [p for p in scripts if p.name == "node.py"]
    beside = threading.Thread(target=run_all, args=(longest,))
    beside.start()
    run_all([p for p in scripts if p not in longest])
    beside.join()
else:
    run_all(scripts)
if failed:
    print(f"failed: {', '.join(sorted(failed))}", flush=True)
sys.exit(1 if failed else 0)
