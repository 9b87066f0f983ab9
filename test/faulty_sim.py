"""The ``sim`` node with faults injected on demand (for test_node_faults.py).

``python faulty_sim.py DOORS --ros-args ...`` runs ``harvester_sim.ros.node.main`` with
three trap doors in the live march, each opened by creating a file in the folder DOORS:

* ``advance``: the next ``LiveMarch.advance`` raises (once: the file is removed);
* ``reset``: the next ``LiveMarch.reset`` raises (once);
* ``lco``: every running limit-cycle estimate raises while the file exists.
"""
from __future__ import annotations

import sys
from pathlib import Path

from harvester_sim.live.march import LiveMarch
from harvester_sim.ros import node


def trap(doors: Path, door: str, method, once: bool):
    def patched(self, *args, **kwargs):
        path = doors / door
        if path.exists():
            if once:
                path.unlink()
            raise RuntimeError(f"injected fault in LiveMarch.{method.__name__}")
        return method(self, *args, **kwargs)
    return patched


if __name__ == "__main__":
    doors = Path(sys.argv.pop(1))
    LiveMarch.advance = trap(doors, "advance", LiveMarch.advance, once=True)
    LiveMarch.reset = trap(doors, "reset", LiveMarch.reset, once=True)
    LiveMarch.lco = trap(doors, "lco", LiveMarch.lco, once=False)
    sys.exit(node.main())
