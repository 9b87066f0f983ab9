"""The live march, ROS-free: what the ``sim`` node runs between its ROS plumbing.

``march`` (:class:`~harvester_sim.live.march.LiveMarch`, the real-time march of one or
two systems), ``pacing`` (wall clock to owed simulated time), ``sampling`` (which steps
are published), ``commands`` (one command input: validation, clamping, timeout) and
``parameters`` (the parameter table and its checks) and ``units`` (the node's units rule:
u_star / flow_speed and r / load_resistance, the per-sample SI factors) need numpy only.
"""
