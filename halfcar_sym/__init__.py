"""halfcar-sym: symbolic half-car models with delayed feedback, compiled to numba kernels.

Python API: ``load_model(name)`` gives a ``Model``; ``model.parameters(...)``
a validated parameter array; the analyses (``halfcar_sym.stability``,
``.response``, ``.timedomain``, ``.sweep``) take ``(model, p, ...)`` and
return numpy arrays and small dataclasses.
"""

from halfcar_sym.core.loader import DEFAULT_MODEL, Model, ModelError, load_model, model_names
from halfcar_sym.core.params import ParameterError

__version__ = "0.1.0"

__all__ = ["DEFAULT_MODEL", "Model", "ModelError", "ParameterError", "__version__", "load_model", "model_names"]
