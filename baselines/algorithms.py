"""The learning algorithms of the learned baselines, by name: each module has the same functions.

``load_hyperparams(task_name, path, overrides, action)``, ``check_hyperparams(params, ...)``,
``make_model(env, per_env, params, seed)``, ``train(task, backend, point, params, seed, action)`` and
``HYPERPARAMS`` (its settings file): :mod:`baselines.trpo` (the 2017 runs' algorithm, sb3-contrib)
and :mod:`baselines.ppo` (the reference beside it for the continuous rows, stable-baselines3).
"""

from __future__ import annotations

import importlib

from benchmark.core.errors import unknown_choice

ALGORITHMS = {"trpo": "baselines.trpo", "ppo": "baselines.ppo"}
DEFAULT = "trpo"


def get(name: str):
    """The module of algorithm ``name``; InvalidInput naming the valid choices otherwise."""
    if name not in ALGORITHMS:
        raise unknown_choice("algorithm", name, ALGORITHMS)
    return importlib.import_module(ALGORITHMS[name])
