"""The control laws of the controller nodes, ROS-free.

``flap_law`` (plunge-feedback flap damping, :class:`~harvester_sim.control.flap_law.FlapLaw`)
and ``perturb_observe`` (the perturb-and-observe load tracker,
:class:`~harvester_sim.control.perturb_observe.Tracker`) need numpy only; the nodes in
:mod:`harvester_sim.ros` wrap them.
"""
