"""Code generation: SymPy expressions to numba kernel modules in ``generated/``."""
