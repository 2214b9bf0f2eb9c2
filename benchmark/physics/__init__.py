"""Gauze physics backends behind one string key.

``make_backend("spring" | "mujoco", config)`` builds one; :data:`BACKENDS`
lists the valid keys. Backends are imported lazily so that the spring
reference never needs MuJoCo.
"""

from __future__ import annotations

import importlib

from benchmark.core.config import SheetConfig
from benchmark.core.errors import unknown_choice

from .base import Backend, SheetState

BACKENDS = {
    "spring": ("benchmark.physics.spring", "SpringBackend"),
    "mujoco": ("benchmark.physics.mujoco_backend", "MujocoBackend"),
}


def check_backend(name: str) -> str:
    if name not in BACKENDS:
        raise unknown_choice("backend", name, BACKENDS)
    return name


def make_backend(name: str, config: SheetConfig | None = None) -> Backend:
    """Instantiate the backend registered under ``name``."""
    module_name, class_name = BACKENDS[check_backend(name)]
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls(config or SheetConfig())


__all__ = ["BACKENDS", "Backend", "SheetState", "check_backend", "make_backend"]
