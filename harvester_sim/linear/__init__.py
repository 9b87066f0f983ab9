"""Linear analyses of A(U*): labelled spectrum, flutter boundary, flutter branch."""
from .flutter import FlutterPoint, critical_eigenvalue, flutter_boundary, follow_branch, growth_rate
from .spectrum import Mode, labelled_spectrum

__all__ = ["FlutterPoint", "Mode", "critical_eigenvalue", "flutter_boundary", "follow_branch",
           "growth_rate", "labelled_spectrum"]
