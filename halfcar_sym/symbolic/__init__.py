"""Symbolic derivation (SymPy): generation time only."""
