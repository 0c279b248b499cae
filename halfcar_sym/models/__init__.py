"""Model definitions, one module per model, each with a ``build()`` function.

Adding a model means adding one module here and running ``make generate``;
the generator finds every module of this package that defines ``build``.
"""

from __future__ import annotations

import importlib
import pkgutil

from halfcar_sym.models.base import Model


def definitions() -> list[Model]:
    """Build every model definition in this package, sorted by module name."""
    found = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "build"):
            found.append(module.build())
    return found
