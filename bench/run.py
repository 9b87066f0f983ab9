"""Run every benchmark under bench/ in turn; each prints its figures beside its baseline.

``--smoke``: tiny sizes (``BENCH_SMOKE=1``), so that every benchmark runs and prints its
figures in well under a minute (``make bench-smoke``, and test/test_bench_smoke.py in
``make test``). The exit status is 0 only when every benchmark exited 0.
"""
import os
import subprocess
import sys
import time
from pathlib import Path

here = Path(__file__).resolve().parent
env = dict(os.environ, BENCH_SMOKE="1") if "--smoke" in sys.argv[1:] else dict(os.environ)
failed = []
for script in sorted(here.glob("*.py")):
    if script.name == "run.py" or script.name.startswith("_"):
        continue
    print(f"== {script.name}", flush=True)
    start = time.monotonic()
    status = subprocess.call([sys.executable, str(script)], env=env)
    print(f"== {script.name}: exit {status}, {time.monotonic() - start:.1f} s", flush=True)
    if status:
        failed.append(script.name)
if failed:
    print(f"failed: {', '.join(failed)}", flush=True)
sys.exit(1 if failed else 0)
