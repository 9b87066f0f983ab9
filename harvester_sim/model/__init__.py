"""Model layer: parameters, the NFOM matrices and the shared system type (numpy only)."""
from .nfom import Matrices, input_matrix, jacobian, matrices, nfom, power_reference_factor
from .parameters import BASELINE, MOUNTINGS, Aerodynamics, Harvester, Section, check_u_star
from .system import FULL_STATE_NAMES, INPUT_NAMES, PolynomialSystem

__all__ = ["Aerodynamics", "BASELINE", "FULL_STATE_NAMES", "Harvester", "INPUT_NAMES",
           "MOUNTINGS", "Matrices", "PolynomialSystem", "Section", "check_u_star",
           "input_matrix", "jacobian", "matrices", "nfom", "power_reference_factor"]
