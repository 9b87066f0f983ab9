"""The live harvester: the ``sim`` rclpy node (issue 5) and its ROS-free parts.

``live`` (the real-time march of one or two systems), ``pacing`` (wall clock to owed
simulated time) and ``parameters`` (the parameter table and its validation) need numpy
only; ``messages`` and ``node`` import rclpy.
"""
