"""Method names -> policy factories (learned methods are imported lazily: they need torch)."""

from __future__ import annotations

import importlib

from benchmark.core.errors import InvalidInput, unknown_choice

METHODS = {
    "no-tension": ("baselines.no_tension", "NoTension"),
    "fixed": ("baselines.fixed", "Fixed"),
    "analytic": ("baselines.analytic", "Analytic"),
    "analytic-search": ("baselines.analytic", "AnalyticSearch"),
    "drl": ("baselines.drl", "DRL"),
    "mdrl": ("baselines.mdrl", "MDRL"),
}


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
