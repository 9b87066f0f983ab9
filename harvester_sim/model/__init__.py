"""Model layer: parameters, the NFOM matrices and the shared system type (numpy only)."""
from .nfom import Matrices, input_matrix, jacobian, matrices, nfom, power_reference_factor
from .parameters import (
                         BASELINE,
                         MOUNTINGS,
                         TREATMENTS,
                         Aerodynamics,
                         Harvester,
                         Section,
                         check_u_star,
)
from .system import FULL_STATE_NAMES, INPUT_NAMES, Case, PolynomialSystem

__all__ = ["Aerodynamics", "BASELINE", "Case", "FULL_STATE_NAMES", "Harvester", "INPUT_NAMES",
           "MOUNTINGS", "Matrices", "PolynomialSystem", "Section", "TREATMENTS", "check_u_star",
           "input_matrix", "jacobian", "matrices", "nfom", "power_reference_factor"]
