"""The nonlinear reduced-order model (paper Section 3): biorthonormal modal basis,
matrix-free Fréchet operators, the two velocity treatments Eq. (aexp) and (areproj)."""
from .basis import MODE_SETS, Basis, modal_basis, parse_basis
from .frechet import SymmetricCubic, cubic_operator, quadratic_operator
from .nrom import Reduction, nrom, reduced_cubic, reduced_jacobian, reduction
from .treatments import TREATMENTS, eigenvalue_derivatives, expanded_operator, reprojected_operator

__all__ = ["Basis", "MODE_SETS", "Reduction", "SymmetricCubic", "TREATMENTS", "cubic_operator",
           "eigenvalue_derivatives", "expanded_operator", "modal_basis", "nrom", "parse_basis",
           "quadratic_operator", "reduced_cubic", "reduced_jacobian", "reduction",
           "reprojected_operator"]
