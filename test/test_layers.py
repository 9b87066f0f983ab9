"""The package's layer order, read from every module's imports (ast, nothing imported).

model < linear, march < reduction, orbits, logs, live, control < studies, ros, plots < cli:
a module may import its own layer and those below, never one above. The ROS-free
packages (the physics core, the live march and the control laws) never import a ROS
module nor the nodes of ``ros/``, and import with every ROS module missing; ``plots/``
imports no ROS module either (it reads logs through ``logs/``).
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "harvester_sim"
PACKAGE = ROOT.name
LAYERS = (
    {"model", "paper_values", "data"},
    {"linear", "march"},
    {"reduction", "orbits", "logs", "live", "control"},
    {"studies", "ros", "plots"},
    {"cli"},
)
LAYER = {part: i for i, parts in enumerate(LAYERS) for part in parts}
ROS_FREE = {"model", "paper_values", "data", "linear", "march", "reduction", "orbits", "live",
            "control", "studies"}
NO_ROS_IMPORT = ROS_FREE | {"plots"}
ROS_MODULES = {"rclpy", "rcl_interfaces", "rosbag2_py", "rosidl_runtime_py", "builtin_interfaces",
               "std_msgs", "std_srvs", "sensor_msgs", "visualization_msgs", "diagnostic_msgs",
               "geometry_msgs", "foxglove_msgs"}


def module_name(path: Path) -> str:
    parts = (PACKAGE, *path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def imports(name: str, source: str | None = None) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in the module ``name`` (its file, or
    ``source``), also inside functions; ``from package import name`` counts as the
    submodule when there is one."""
    path = MODULES.get(name, ROOT / "_.py")
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text() if source is None else source, str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pieces = package.split(".")
                base = pieces[:len(pieces) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.append((node.lineno, sub if sub in MODULES else target))
    return found


def part(module: str) -> str | None:
    """The first component below the package (the layer's unit), None outside it."""
    pieces = module.split(".")
    if pieces[0] != PACKAGE:
        return None
    return pieces[1] if len(pieces) > 1 else ""


def test_every_package_part_has_a_layer():
    unplaced = {part(m) for m in MODULES} - set(LAYER) - {""}
    assert not unplaced, f"give {sorted(unplaced)} a layer in test_layers.LAYERS"


def upward(name: str, source: str | None = None) -> list[str]:
    """The imports of the module ``name`` that run up the layers, one line each."""
    own = part(name)
    found = []
    for line, target in imports(name, source) if own else ():
        other = part(target)
        if other and LAYER[other] > LAYER[own]:
            found.append(f"{name}:{line} imports {target} "
                         f"(layer {LAYER[other]} above {own}'s {LAYER[own]})")
    return found


def test_no_import_runs_up_the_layers():
    assert [line for name in MODULES for line in upward(name)] == []


def test_the_ros_free_packages_import_nothing_of_ros():
    found = []
    for name in MODULES:
        own = part(name)
        for line, target in imports(name) if own in NO_ROS_IMPORT else ():
            if target.split(".")[0] in ROS_MODULES or (own in ROS_FREE and part(target) == "ros"):
                found.append(f"{name}:{line} imports {target}")
    assert found == []


def test_the_ros_free_packages_import_without_rclpy():
    names = sorted(n for n in MODULES if part(n) in ROS_FREE)
    blocked = "; ".join(f"sys.modules[{m!r}] = None" for m in sorted(ROS_MODULES))
    code = (f"import importlib, sys; {blocked}\n"
            f"for name in {names!r}: importlib.import_module(name)\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            f"{sorted(ROS_MODULES)!r} and sys.modules[m] is not None))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, env={"MPLBACKEND": "Agg", "PATH": ""})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("source, expected", [
    ("from ..ros import node\n", "harvester_sim.ros.node"),
    ("from ..cli.common import emit\n", "harvester_sim.cli.common"),
    ("import harvester_sim.plots.style\n", "harvester_sim.plots.style"),
    ("def f():\n    from ..studies import romfom\n", "harvester_sim.studies.romfom"),
    ("from .. import live\n", "harvester_sim.live"),
])
def test_an_upward_import_is_found(source, expected):
    """The reading itself: an import planted in a module of model/ (relative, absolute,
    inside a function, a package by name) is reported as running up."""
    found = upward("harvester_sim.model.planted", source)
    assert len(found) == 1 and expected in found[0]
    assert upward("harvester_sim.cli.planted", source) == []
