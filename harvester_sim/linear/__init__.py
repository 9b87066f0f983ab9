"""Linear analyses of A(U*): labelled spectrum, flutter boundary, flutter branch; the linear
plant x' = A x + B u (``linear.response``: exact sampled march, frequency response,
stationary response to turbulence) and flap feedback (``linear.closed_loop``)."""
from .flutter import (
                      FlutterPoint,
                      critical_eigenvalue,
                      flutter_boundary,
                      follow_branch,
                      growth_rate,
                      nfom_flutter,
                      stability_boundary,
)
from .spectrum import Mode, labelled_spectrum

__all__ = ["FlutterPoint", "Mode", "critical_eigenvalue", "flutter_boundary", "follow_branch",
           "growth_rate", "labelled_spectrum", "nfom_flutter", "stability_boundary"]
