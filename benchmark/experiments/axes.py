"""The axes of the robustness studies (the seed paper's Sec. 4.2) and the sheet at each axis value.

Pure: importing this module pulls in no runner, renderer or progress bar.
"""

from __future__ import annotations

import math

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput

AXES = {
    "noise": ("process noise sigma (sim units)", [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]),
    "gravity": ("gravity magnitude (sim units/s²)", [0.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3800.0]),
    "resolution": ("mesh rows = cols", [5, 10, 15, 20, 25, 30, 40, 50]),
}


def sheet_for(axis: str, value: float, nominal: SheetConfig) -> SheetConfig:
    if axis == "noise":
        return nominal.replace(noise_sigma=float(value))
    if axis == "gravity":
        return nominal.replace(gravity=-abs(float(value)))
    return nominal.replace(rows=int(value), cols=int(value))


def parse_values(axis: str, text: str | None) -> list[float]:
    if not text:
        return list(AXES[axis][1])
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InvalidInput(f"invalid --values {text!r}; valid: comma-separated numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise InvalidInput(f"invalid --values {text!r}; valid: comma-separated finite numbers")
    if axis == "resolution":
        values = [int(v) for v in values]
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        raise InvalidInput(f"value {repeated[0]:g} is given twice in --values {text!r}; valid: each value once")
    return values
