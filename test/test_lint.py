"""ruff (ruff.toml: pyflakes, pycodestyle, import order, numpy docstrings on the public
API) finds nothing in the package, the tests, the benchmarks and the docs' conf.py."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def ruff() -> str:
    try:
        from ruff.__main__ import find_ruff_bin
    except ImportError:
        pytest.skip("ruff is not installed (requirements-dev.txt; make dev installs it)")
    return str(find_ruff_bin())


def test_ruff_finds_nothing():
    out = subprocess.run([ruff(), "check", "--no-cache", "--output-format", "concise",
                          "harvester_sim", "test", "bench", "doc"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
