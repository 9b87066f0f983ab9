"""Studies: sweeps and tables built on the model, the march and the reduction."""
