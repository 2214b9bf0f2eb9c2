"""The `spring` backend: the 2017 gauze spring mesh (Eq. 2), as docs/simulator.md states it.

Positions are in sim units in the sheet frame (the 2017 code's own frame), so
no conversion happens at the boundary. The per-update work runs in the numba
kernel of :mod:`benchmark.physics.spring_kernel`; this class holds the arrays,
the pinch and the scissors, and a cache of settled sheets so that the 200
settle updates are computed once per configuration when noise is off.
"""

from __future__ import annotations

import math

import numpy as np

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput, NothingToPinch, SimulationUnstable

from . import spring_kernel
from .base import Backend, SheetState, check_on_sheet, clip_mask, rest_grid

_STATE_ARRAYS = ("pos", "prev", "alive", "cut", "own")
ORDER_STREAM = 0x5EED0  # entropy tag of the spring-order stream, apart from the noise stream of the same seed


class SpringBackend(Backend):
    """Reference reimplementation of the 2017 simulator, deterministic for a given seed."""

    name = "spring"

    def __init__(self, config: SheetConfig | None = None):
        super().__init__(config)
        cfg = self.config
        self.rows, self.cols = cfg.rows, cfg.cols
        self.rest = rest_grid(cfg)
        self.clipped = clip_mask(cfg)
        grid = np.arange(cfg.n_vertices).reshape(self.rows, self.cols)
        # column 0: spring to the upper neighbour (row - 1), column 1: to the left one (col - 1)
        self._has_spring = np.stack([(grid >= self.cols).ravel(), (grid % self.cols != 0).ravel()], axis=1)
        self._rest = np.tile([cfg.spacing_y, cfg.spacing_x], (cfg.n_vertices, 1))
        self._ints = np.array([cfg.rows, cfg.cols, cfg.relax_passes], dtype=np.int64)
        self._floats = np.array(
            [cfg.elasticity, cfg.tear_length_at, cfg.damping, 0.0, 0.0, 0.5 * cfg.gravity * cfg.dt**2,
             0.0, 0.0, cfg.cut_radius_at**2, *cfg.wall_lo, *cfg.wall_hi], dtype=np.float64,
        )  # fmt: skip
        self._no_noise = np.zeros((0, 3))
        self._spring_codes = np.flatnonzero(self._has_spring.ravel()).astype(np.int64)  # 2 v + s, reference order
        self.reset(0)

    # -- lifecycle -----------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        n = self.config.n_vertices
        self.pos = self.rest.copy()
        self.prev = self.rest.copy()
        self.alive = np.ones(n, dtype=bool)
        self.cut = np.zeros(n, dtype=bool)
        self.own = self._has_spring.copy()
        self._set_pinched(np.zeros(n, dtype=bool))
        self.updates = 0
        self._displacement = np.zeros(3)
        self._scissors: tuple[float, float] | None = None
        self._rng = np.random.default_rng(seed)
        self._seed = seed
        self.order = None  # the reference order (variation "fixed")
        self._ends = None
        if self.config.variation == "seeded":  # the 2017 set order: a permutation drawn from the episode seed
            order_rng = np.random.default_rng(None if seed is None else [ORDER_STREAM, seed])
            self.order = order_rng.permutation(self._spring_codes)
            self._ends = spring_kernel.spring_ends(self.order, self.cols)

    def _settle_key(self):
        if self.order is None:
            return self.config
        return None if self._seed is None else (self.config, self._seed)

    def _snapshot(self) -> dict:
        snap = {name: getattr(self, name).copy() for name in _STATE_ARRAYS}
        snap["updates"] = self.updates
        return snap

    def _restore(self, snap: dict) -> None:
        for name in _STATE_ARRAYS:
            setattr(self, name, snap[name].copy())
        self.updates = int(snap["updates"])

    # -- tensioning arm --------------------------------------------------------------
    def pinch(self, x: float, y: float) -> int:
        check_on_sheet(self.config, x, y, "pinch point")
        self.release()
        d2 = (self.pos[:, 0] - x) ** 2 + (self.pos[:, 1] - y) ** 2
        grabbed = (d2 < self.config.pinch_radius_at**2) & self.alive & ~self.clipped
        if not grabbed.any():
            raise NothingToPinch(f"pinch point ({x:g}, {y:g}) grabs no vertex of the sheet; valid: a point over the gauze")
        self._set_pinched(grabbed)
        self._displacement = np.zeros(3)
        return int(grabbed.sum())

    def release(self) -> None:
        if self.pinched.any():
            self.prev[self.pinched] = self.pos[self.pinched]  # let go at rest, no stored velocity
        self._set_pinched(np.zeros(self.config.n_vertices, dtype=bool))
        self._displacement = np.zeros(3)

    def _set_pinched(self, pinched: np.ndarray) -> None:
        self.pinched = pinched
        self._pinched_ids = np.flatnonzero(pinched)  # indexing by ids is several times cheaper than by the mask
        self.fixed = self.clipped | pinched
        self._free = (~self.fixed).astype(np.float64)

    def _translate_pinch(self, move: np.ndarray) -> None:
        ids = self._pinched_ids
        if self.config.pinned_velocity:  # 2017: stop the patch, then move it; the move carries on as velocity
            self.prev[ids] = self.pos[ids]
        else:
            self.prev[ids] += move
        self.pos[ids] += move

    def set_scissors(self, x: float | None, y: float | None) -> None:
        if x is None or y is None:
            self._scissors = None
            return
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidInput(f"non-finite scissors position ({x!r}, {y!r}); valid: finite numbers")
        self._scissors = (float(x), float(y))

    def update(self) -> None:
        cfg = self.config
        noise = self._rng.normal(0.0, cfg.noise_sigma, self.pos.shape) if cfg.noise_sigma > 0 else self._no_noise
        if self._scissors is not None:
            self._floats[6:8] = self._scissors
        status = spring_kernel.step(
            self.pos, self.prev, self.fixed, self._free, self.alive, self.cut, self.own, self._rest,
            self._ints, self._floats, self._scissors is not None, cfg.cut_rule == "all", noise,
            cfg.cut_pinned, cfg.pinned_velocity, self._ends,
        )  # fmt: skip
        self.updates += 1
        if status != spring_kernel.OK:
            raise SimulationUnstable(
                f"spring backend went unstable at update {self.updates} (non-finite positions); "
                f"check noise_sigma={cfg.noise_sigma} and gravity={cfg.gravity}"
            )

    def state(self) -> SheetState:
        return SheetState(
            rows=self.rows, cols=self.cols, rest=self.rest.copy(), positions=self.pos.copy(),
            alive=self.alive.copy(), cut=self.cut.copy(), clipped=self.clipped.copy(),
            pinched=self.pinched.copy(), time=self.updates * self.config.dt, updates=self.updates,
        )  # fmt: skip

    def positions(self) -> np.ndarray:
        return self.pos.copy()

    @property
    def time(self) -> float:
        return self.updates * self.config.dt
