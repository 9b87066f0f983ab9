"""harvester_sim: a live piezoelectric energy harvester on a flutter-prone aerofoil.

The physics (``harvester_sim.model``, ``linear``, ``reduction``, ``march``, ``orbits``,
``studies``) needs numpy and scipy only; ROS, MCAP and plotting live in the interface
layers and are imported only there.
"""
__version__ = "0.1.0"
