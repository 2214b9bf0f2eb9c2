"""Configuration of the gauze sheet, with defaults equal to the 2017 simulator.

All lengths are in sim units (the papers call one unit "1 mm"), times in
seconds. Geometry everywhere outside a backend is in the *sheet frame*: the
rest-state coordinates of the reference mesh, vertex (row i, col j) resting at
``(origin + j * spacing_x, origin + i * spacing_y, 0)``; at the default 25 x 25
mesh x, y span [50, 530].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .errors import InvalidInput, unknown_choice

CLIP_RULES = ("edges", "corners")
CUT_RULES = ("owned", "all")
VARIATIONS = ("seeded", "fixed")
REFERENCE_SPACING = 20.0  # spacing of the 2017 mesh; radii below are given at it
MIN_RESOLUTION, MAX_RESOLUTION = 3, 64  # above 64 x 64 the 2017 grid score can leak on a built-in (heart, 100 x 100)


@dataclass(frozen=True)
class SheetConfig:
    """Every constant of the 2017 gauze simulator, as a parameter.

    ``tear_length``, ``cut_radius`` and ``pinch_radius`` are given at the
    reference spacing of 20 units and scale with the mesh spacing when the
    resolution changes (a coarser mesh keeps the same proportions); the
    ``*_at`` properties give the values in force.
    """

    rows: int = 25
    cols: int = 25
    origin: float = 50.0  # sim units, rest position of vertex (0, 0)
    span: float = 480.0  # sim units, side of the sheet between first and last vertex
    relax_passes: int = 5
    elasticity: float = 1.0
    tear_length: float = 100.0  # sim units at reference spacing
    damping: float = 0.99  # Verlet velocity carry-over in x, y
    gravity: float = -2500.0  # sim units / s^2, along z
    dt: float = 0.016  # s per update
    wall_lo: tuple[float, float, float] = (1.0, 1.0, -800.0)
    wall_hi: tuple[float, float, float] = (600.0, 600.0, 800.0)
    cut_radius: float = 10.0  # sim units at reference spacing
    pinch_radius: float = math.sqrt(1000.0)  # sim units at reference spacing
    max_pinch_displacement: float = 50.0  # sim units, norm of the total move
    settle_updates: int = 200
    noise_sigma: float = 0.0  # sim units, std of per-update Gaussian process noise
    clip: str = "edges"  # "edges": first and last row (2017); "corners": four corners (seed paper)
    cut_rule: str = "owned"  # "owned": a cut vertex loses its own springs (2017); "all": every spring touching it
    pinned_velocity: bool = True  # held vertices keep their x, y Verlet velocity, so a pinch move drifts on (2017)
    cut_pinned: bool = True  # the scissors cut clipped and pinched vertices too (2017); False: they are uncuttable
    # "seeded": the episode seed draws the run-to-run variation of the 2017 runs (spring: the order the springs
    # are resolved in; mujoco: a jitter of the rest positions; docs/simulator.md); "fixed": one exact replay
    variation: str = "seeded"

    def __post_init__(self):
        for name in ("rows", "cols"):
            value = getattr(self, name)
            if not isinstance(value, int) or not MIN_RESOLUTION <= value <= MAX_RESOLUTION:
                raise InvalidInput(
                    f"invalid --{name} {value!r}; valid choices: integers {MIN_RESOLUTION}..{MAX_RESOLUTION}"
                )
        if self.clip not in CLIP_RULES:
            raise unknown_choice("clip rule", self.clip, CLIP_RULES)
        if self.cut_rule not in CUT_RULES:
            raise unknown_choice("cut rule", self.cut_rule, CUT_RULES)
        if self.variation not in VARIATIONS:
            raise unknown_choice("variation", self.variation, VARIATIONS)
        for name in ("noise_sigma", "dt", "span", "relax_passes", "settle_updates"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise InvalidInput(f"invalid {name} {value!r}; valid choices: finite values >= 0")
        for name in ("pinned_velocity", "cut_pinned"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidInput(f"invalid {name} {getattr(self, name)!r}; valid choices: True, False")
        if not math.isfinite(self.gravity):
            raise InvalidInput(f"invalid gravity {self.gravity!r}; valid choices: finite numbers")

    @property
    def n_vertices(self) -> int:
        return self.rows * self.cols

    @property
    def spacing_x(self) -> float:
        return self.span / (self.cols - 1)

    @property
    def spacing_y(self) -> float:
        return self.span / (self.rows - 1)

    @property
    def spacing_scale(self) -> float:
        """Mean mesh spacing relative to the 2017 mesh (1.0 at 25 x 25)."""
        return 0.5 * (self.spacing_x + self.spacing_y) / REFERENCE_SPACING

    @property
    def tear_length_at(self) -> float:
        return self.tear_length * self.spacing_scale

    @property
    def cut_radius_at(self) -> float:
        return self.cut_radius * self.spacing_scale

    @property
    def pinch_radius_at(self) -> float:
        return self.pinch_radius * self.spacing_scale

    @property
    def sheet_min(self) -> float:
        return self.origin

    @property
    def sheet_max(self) -> float:
        return self.origin + self.span

    def replace(self, **changes) -> SheetConfig:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
