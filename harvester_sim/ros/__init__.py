"""The live harvester: the ``sim`` rclpy node and its ROS-free parts.

``live`` (the real-time march of one or two systems), ``pacing`` (wall clock to owed
simulated time), ``sampling`` (which steps are published) and ``parameters`` (the
parameter table and its validation) need numpy only; ``messages`` and ``node`` import
rclpy.
"""
