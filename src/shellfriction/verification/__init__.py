"""Independent verification solvers (not used by the package's own computations)."""
