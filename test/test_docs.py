"""The documentation site (doc/, Sphinx) builds with warnings as errors, as ``make docs``
does: a broken reference, a docstring reST cannot read or a missing page fails here. The
build runs on a copy in a temporary folder, so the checkout stays as it is."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("index", "getting_started", "node", "controllers", "logs", "visualization", "plant",
         "model", "march", "orbits", "validation", "performance", "layout", "api")


@pytest.mark.slow
def test_the_docs_build_without_a_warning(tmp_path):
    pytest.importorskip("sphinx", reason="sphinx is not installed (requirements-dev.txt)")
    shutil.copytree(ROOT / "doc", tmp_path / "doc", ignore=shutil.ignore_patterns(
        "_build", "generated"))
    (tmp_path / "harvester_sim").symlink_to(ROOT / "harvester_sim")
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q",
                          "-b", "html", str(tmp_path / "doc"), str(tmp_path / "html")],
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-4000:]
    html = tmp_path / "html"
    assert [p for p in PAGES if not (html / f"{p}.html").is_file()] == []
    # the API reference is generated from the docstrings, numpydoc sections included
    api = (html / "generated" / "harvester_sim.march.block_march.html").read_text()
    assert "find_lcos" in api and "Parameters" in api
