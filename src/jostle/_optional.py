"""Lazy imports of optional dependencies; a missing one raises MissingDependencyError."""

from __future__ import annotations

import importlib
from types import ModuleType

from jostle.errors import MissingDependencyError

__all__ = ["require"]

_EXTRAS = {
    "matplotlib": "plot",
    "shapely": "geometry",
    "dask": "dask",
    "distributed": "dask",
    "gymnasium": "gym",
    "tomli_w": "io",
    "tqdm": "progress",
    "pymunk": "physics",
    "trimesh": "mesh",
    "numba": "jit",
}


def require(module: str) -> ModuleType:
    """Import and return ``module``, or raise naming the extra that provides it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.split(".")[0]
        extra = _EXTRAS.get(top, "all")
        raise MissingDependencyError(
            f"{module} is needed for this feature; install it with: pip install 'jostle[{extra}]'"
        ) from exc
