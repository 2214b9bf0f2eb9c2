"""Method names -> policy factories (learned methods are imported lazily: they need torch)."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

from benchmark.core.errors import InvalidInput, unknown_choice

METHODS = {
    "no-tension": ("baselines.no_tension", "NoTension"),
    "fixed": ("baselines.fixed", "Fixed"),
    "analytic": ("baselines.analytic", "Analytic"),
    "analytic-search": ("baselines.analytic", "AnalyticSearch"),
    "drl": ("baselines.drl", "DRL"),
    "mdrl": ("baselines.mdrl", "MDRL"),
    "drl-continuous": ("baselines.continuous", "DRLContinuous"),
    "mdrl-continuous": ("baselines.continuous", "MDRLContinuous"),
    "drl-continuous-ppo": ("baselines.continuous", "DRLContinuousPPO"),
    "mdrl-continuous-ppo": ("baselines.continuous", "MDRLContinuousPPO"),
}


# The source files each method's numbers depend on, beside base.py and registry.py (unit keys hash them).
METHOD_SOURCES = {
    "no-tension": ("no_tension.py",),
    "fixed": ("fixed.py",),
    "analytic": ("analytic.py", "fixed.py"),
    "analytic-search": ("analytic.py", "fixed.py"),
    "drl": ("drl.py", "trpo.py", "training.py", "algorithms.py", "checkpoints.py", "hyperparams/trpo.yml"),
    "mdrl": ("mdrl.py", "drl.py", "trpo.py", "training.py", "algorithms.py", "checkpoints.py", "hyperparams/trpo.yml"),
    "drl-continuous": ("continuous.py", "drl.py", "mdrl.py", "trpo.py", "training.py", "algorithms.py",
                       "checkpoints.py", "hyperparams/trpo.yml"),
    "mdrl-continuous": ("continuous.py", "mdrl.py", "drl.py", "trpo.py", "training.py", "algorithms.py",
                        "checkpoints.py", "hyperparams/trpo.yml"),
    "drl-continuous-ppo": ("continuous.py", "drl.py", "mdrl.py", "ppo.py", "training.py", "algorithms.py",
                           "checkpoints.py", "hyperparams/ppo.yml"),
    "mdrl-continuous-ppo": ("continuous.py", "mdrl.py", "drl.py", "ppo.py", "training.py", "algorithms.py",
                            "checkpoints.py", "hyperparams/ppo.yml"),
}
# trained on the suite's MDP (their policies set ``learned = True``)
LEARNED_METHODS = ("drl", "mdrl", "drl-continuous", "mdrl-continuous", "drl-continuous-ppo",
                   "mdrl-continuous-ppo")
# the algorithm each learned method trains with (``--hyperparams`` replaces the TRPO settings file only)
METHOD_ALGORITHMS = {"drl": "trpo", "mdrl": "trpo", "drl-continuous": "trpo", "mdrl-continuous": "trpo",
                     "drl-continuous-ppo": "ppo", "mdrl-continuous-ppo": "ppo"}
LEARNED_PACKAGES = ("torch", "stable_baselines3", "sb3_contrib")


def method_sources(name: str) -> list[Path]:
    """The files of the ``baselines`` package that the method ``name`` runs (its registry entry aside)."""
    if name not in METHODS:
        raise unknown_choice("method", name, METHODS)
    here = Path(__file__).resolve().parent
    return [here / f for f in ("base.py", *METHOD_SOURCES[name])]


def method_entry(name: str) -> str:
    """What the registry says of method ``name``, as text: its class, files, whether it learns, its algorithm.

    A unit's key hashes this rather than the whole of this file, so that adding a method recomputes no
    other method's units.
    """
    if name not in METHODS:
        raise unknown_choice("method", name, METHODS)
    return json.dumps([METHODS[name], METHOD_SOURCES[name], name in LEARNED_METHODS, METHOD_ALGORITHMS.get(name)])


def parse_methods(spec: str) -> list[str]:
    names = [m.strip() for m in spec.split(",") if m.strip()]
    if not names:
        raise unknown_choice("method", spec, METHODS)
    for name in names:
        if name not in METHODS:
            raise unknown_choice("method", name, METHODS)
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise InvalidInput(f"method {repeated[0]!r} is given twice in {spec!r}; valid: each method once")
    return names


def make_policy(name: str, **kwargs):
    if name not in METHODS:
        raise unknown_choice("method", name, METHODS)
    module_name, class_name = METHODS[name]
    cls = getattr(importlib.import_module(module_name), class_name)
    return cls(**kwargs)
