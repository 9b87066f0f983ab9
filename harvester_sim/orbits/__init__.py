"""Limit cycles computed directly: shooting with Floquet multipliers,
pseudo-arclength continuation of LCO branches from the Hopf point, detection and
location of folds, symmetry-breaking and period-doubling, and branch switching. One code
path for the NFOM and every NROM: everything takes a PolynomialSystem, and a branch a
callable ``build(parameter) -> PolynomialSystem``.
"""
from .case_orbit import crosscheck, find_orbit, lco_shooting
from .continuation import Bifurcation, Branch, Continuation, branch_from_hopf, orbit_on, point_dict
from .hopf import HopfPoint, hopf_point
from .shooting import Orbit, ShootingError, solve

__all__ = ["Bifurcation", "Branch", "Continuation", "HopfPoint", "Orbit", "ShootingError",
           "branch_from_hopf", "crosscheck", "find_orbit", "hopf_point", "lco_shooting", "orbit_on",
           "point_dict", "solve"]
