"""Stability: Routh-Hurwitz, characteristic roots, crossing curves, exact charts, margins."""
