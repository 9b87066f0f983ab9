"""Sphinx configuration of the harvester_sim documentation (rosdoc2 builds this folder).

``make docs`` (sphinx-build -W --keep-going -b html doc doc/_build/html) builds it with
warnings as errors; test/test_docs.py builds it in a temporary folder in ``make test``.
"""
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

from harvester_sim import __version__  # noqa: E402

project = "harvester_sim"
author = "the harvester_sim authors"
copyright = "the harvester_sim authors"
version = release = __version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]

myst_heading_anchors = 3          # [text](page.md#a-heading) links, as GitHub renders them
myst_enable_extensions = ["dollarmath"]
suppress_warnings = ["myst.header"]   # pages imported from Markdown start at level 2 in places

autosummary_generate = True
autodoc_default_options = {"members": True, "ignore-module-all": True}  # a package's
# re-exports (harvester_sim.model.nfom, the function) are documented where they are defined
autodoc_member_order = "bysource"
autodoc_typehints = "none"            # numpydoc writes the types into Parameters/Returns
# ROS is optional for the documentation: the node modules import rclpy and its messages
# at the top, so without ROS their API pages are built from mocked imports.
autodoc_mock_imports = ["rclpy", "rcl_interfaces", "std_msgs", "std_srvs", "sensor_msgs",
                        "visualization_msgs", "diagnostic_msgs", "builtin_interfaces",
                        "rosgraph_msgs", "foxglove"]
numpydoc_show_class_members = False
numpydoc_validation_checks = set()

html_theme = "pydata_sphinx_theme"
html_title = f"harvester_sim {version}"
html_theme_options = {"navigation_depth": 3, "show_toc_level": 2}


_LITERAL = re.compile(r"(``.*?``)")


def _plain_text(app, what, name, obj, options, lines):
    """Read the docstrings as they are written, plain text in the paper's notation: |x| is
    a magnitude (not a reST substitution), and an indented block after a line ending in a
    colon is a display (a literal block)."""
    for i, line in enumerate(lines):
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if p.startswith("``") else p.replace("|", "\\|") for p in parts)
    for i in range(len(lines) - 2):
        head, blank, body = lines[i], lines[i + 1], lines[i + 2]
        indent = len(head) - len(head.lstrip())
        if (head.rstrip().endswith(":") and not head.rstrip().endswith("::")
                and not blank.strip() and body.strip()
                and len(body) - len(body.lstrip()) > indent):
            lines[i] = head.rstrip() + ":"


def setup(app):
    """Register the docstring reading."""
    app.connect("autodoc-process-docstring", _plain_text, priority=100)  # before numpydoc
