"""Frequency response, objectives and stability-constrained optimisation."""
