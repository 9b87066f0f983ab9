"""The rclpy nodes: ``sim`` (:mod:`harvester_sim.ros.node`), ``mppt`` and ``flap_damper``,
with their messages, markers and startup.

The ROS-free parts they run live in :mod:`harvester_sim.live` (the live march, pacing,
sampling, commands, the parameter table) and :mod:`harvester_sim.control` (the control laws).
"""
