"""One error vocabulary for the whole package.

Every error a user can cause or meet derives from ``HalfcarError`` and
carries its exit status: ``2`` for input that cannot be used (parameters,
model definitions, arguments, sizes beyond the limits), ``3`` for numbers
that cannot be had (no convergence, divergence, no feasible point,
methods that disagree).  The library's messages name its arguments; only
the command-line layer turns them into flags.
"""

from __future__ import annotations


class HalfcarError(Exception):
    """Base of every error the package raises on purpose; ``exit_code`` is the CLI's status."""

    exit_code = 2


class InputError(HalfcarError, ValueError):
    """An argument that cannot be used as given (exit 2)."""


class ParameterError(InputError):
    """Bad parameter input: unknown name, not a number, not finite, breaks a constraint."""


class ModelError(InputError):
    """An unknown model, or a model definition the generator cannot handle."""


class SizeLimitError(InputError):
    """A requested size (points, grid, samples, window) beyond what memory or time allow."""


class OutputError(InputError):
    """An output folder that may not be written (it holds files this package did not write)."""


class ComputationError(HalfcarError, ArithmeticError):
    """The numbers asked for cannot be had (exit 3)."""

    exit_code = 3


class ConvergenceError(ComputationError):
    """An iterative method did not converge (roots, Newton refinement)."""


class DisagreementError(ComputationError):
    """Two independent methods disagree, and escalation did not reconcile them."""


class InfeasibleError(ComputationError):
    """No point meets the constraints asked for."""


class DivergenceError(ComputationError):
    """A simulation grew past its bound."""
