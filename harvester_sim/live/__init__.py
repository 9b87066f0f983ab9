"""The live march, ROS-free: what the ``sim`` node runs between its ROS plumbing.

``march`` (:class:`~harvester_sim.live.march.LiveMarch`, the real-time march of one or
two systems), ``pacing`` (wall clock to owed simulated time), ``sampling`` (which steps
are published), ``commands`` (one command input: validation, clamping, timeout) and
``parameters`` (the parameter table and its checks) need numpy only.
"""
