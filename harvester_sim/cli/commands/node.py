"""node: the live harvester, the same entry point as ``ros2 run harvester_sim sim``."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("node", help="run the live harvester node (ROS 2); pass --ros-args ...",
                       description="The live harvester node, as `ros2 run harvester_sim sim`. "
                                   "Everything after `node` goes to ROS, e.g. --ros-args "
                                   "--params-file config/harvester_sim.yaml -p u_star:=7.5")
    p.set_defaults(func=run, accepts_extra=True)


def run(args) -> int:
    from ...ros.node import main
    return main(["harvester-sim node", *args.extra])
