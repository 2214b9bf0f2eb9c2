"""The backend protocol every gauze physics implements, and the sheet state it reports.

Geometry in and out of a backend is in the sheet frame (see
:mod:`benchmark.core.config`): sim units, rest-state coordinates of the reference
mesh, z up. A backend converts to its own units at this boundary and nowhere
else. Vertices are numbered row-major: index ``i * cols + j`` is row i, col j.
"""

from __future__ import annotations

import abc
import collections
import math
from dataclasses import dataclass

import numpy as np

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput


@dataclass(frozen=True)
class SheetState:
    """A snapshot of the sheet, owned by the caller (arrays are copies).

    Attributes:
        rows, cols: mesh resolution.
        rest: (N, 3) float64, rest positions, sim units.
        positions: (N, 3) float64, current positions, sim units.
        alive: (N,) bool, vertex still part of the sheet (False once removed).
        cut: (N,) bool, vertex was cut by the scissors.
        clipped: (N,) bool, vertex is held by a clip.
        pinched: (N,) bool, vertex is held by the tensioning arm.
        time: simulated seconds since reset.
        updates: number of updates since reset.
    """

    rows: int
    cols: int
    rest: np.ndarray
    positions: np.ndarray
    alive: np.ndarray
    cut: np.ndarray
    clipped: np.ndarray
    pinched: np.ndarray
    time: float
    updates: int

    @property
    def removed(self) -> np.ndarray:
        return ~self.alive

    def grid(self, values: np.ndarray) -> np.ndarray:
        """Reshape a per-vertex array of shape (N, ...) to (rows, cols, ...)."""
        return values.reshape(self.rows, self.cols, *values.shape[1:])


def rest_grid(config: SheetConfig) -> np.ndarray:
    """Rest positions, (rows * cols, 3) float64, sim units, row-major."""
    xs = config.origin + config.spacing_x * np.arange(config.cols)
    ys = config.origin + config.spacing_y * np.arange(config.rows)
    gx, gy = np.meshgrid(xs, ys)  # (rows, cols)
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)


def clip_mask(config: SheetConfig) -> np.ndarray:
    """(N,) bool of clipped vertices: first and last row ("edges"), or the four corners."""
    mask = np.zeros((config.rows, config.cols), dtype=bool)
    if config.clip == "edges":
        mask[0, :] = True
        mask[-1, :] = True
    else:
        mask[0, 0] = mask[0, -1] = mask[-1, 0] = mask[-1, -1] = True
    return mask.ravel()


def check_on_sheet(config: SheetConfig, x: float, y: float, what: str) -> None:
    """Raise InvalidInput unless (x, y) is finite and on the rest sheet."""
    lo, hi = config.sheet_min, config.sheet_max
    if not (np.isfinite(x) and np.isfinite(y) and lo <= x <= hi and lo <= y <= hi):
        raise InvalidInput(f"{what} ({x!r}, {y!r}) is outside the sheet; valid: x, y in [{lo:g}, {hi:g}]")


def check_move(dx: float, dy: float, dz: float) -> None:
    """Raise InvalidInput for a non-finite pinch move."""
    if not (math.isfinite(dx) and math.isfinite(dy) and math.isfinite(dz)):
        raise InvalidInput(f"non-finite pinch move ({dx!r}, {dy!r}, {dz!r}); valid: finite numbers")


class Backend(abc.ABC):
    """A gauze physics: mesh, clips, pinch (tensioning arm) and scissors.

    It knows nothing of contours, scores or policies. Typical episode::

        backend.reset(seed); backend.settle()
        backend.pinch(x, y)                  # optional
        backend.set_scissors(x, y); backend.update(); backend.move_pinch(1, 0, 0) ...
        state = backend.state()
    """

    name: str = "abstract"

    def __init__(self, config: SheetConfig | None = None):
        self.config = config or SheetConfig()

    @abc.abstractmethod
    def reset(self, seed: int | None = None) -> None:
        """Put the sheet at rest, uncut and unpinched; seed the process-noise stream."""

    SETTLED_CACHE_SIZE = 512  # settled sheets kept per backend class (seeded variation: one per episode seed)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls._settled_cache = collections.OrderedDict()  # settle key -> snapshot, least recently used first

    def settle(self) -> None:
        """Run ``config.settle_updates`` updates with the scissors lifted (a current pinch stays).

        A noise-free settle from rest is deterministic, so its result is computed once per
        :meth:`_settle_key` and restored afterwards. Subclasses provide ``updates``, ``pinched``,
        ``_scissors``, :meth:`_snapshot` and :meth:`_restore`.
        """
        key = self._settle_key()
        cacheable = self.config.noise_sigma == 0 and self.updates == 0 and not self.pinched.any()
        if cacheable and key in self._settled_cache:
            self._settled_cache.move_to_end(key)
            self._restore(self._settled_cache[key])
            return
        scissors, self._scissors = self._scissors, None
        for _ in range(self.config.settle_updates):
            self.update()
        self._scissors = scissors
        if cacheable and key is not None:
            self._settled_cache[key] = self._snapshot()
            while len(self._settled_cache) > self.SETTLED_CACHE_SIZE:
                self._settled_cache.popitem(last=False)

    def _settle_key(self):
        """What a settled sheet depends on (None: not cacheable, e.g. an unseeded variation)."""
        return self.config

    @abc.abstractmethod
    def _snapshot(self) -> dict:
        """A copy of everything ``update`` reads and writes."""

    @abc.abstractmethod
    def _restore(self, snapshot: dict) -> None:
        """Put a :meth:`_snapshot` back (copies, so the cache stays intact)."""

    @abc.abstractmethod
    def pinch(self, x: float, y: float) -> int:
        """Grab every alive, unclipped vertex whose current (x, y) lies strictly within the pinch radius.

        Returns the number of grabbed vertices. Raises InvalidInput when (x, y)
        is off the sheet or grabs nothing.
        """

    @abc.abstractmethod
    def release(self) -> None:
        """Let go of the pinched vertices (they move freely again)."""

    def move_pinch(self, dx: float, dy: float, dz: float, limited: bool = True) -> bool:
        """Command the pinched vertices to move rigidly by (dx, dy, dz) sim units.

        With ``config.pinned_velocity`` (2017) the command first stops the patch (its previous
        positions become its current ones) and then moves it, so the patch carries the move on
        as velocity, decaying by ``config.damping`` per update, until the next command; a zero
        command stops it. Without, the patch moves by exactly the command and stays.

        Refused (returns False, nothing moves) when nothing is pinched or, when ``limited``, when
        the move would take the total commanded displacement's norm beyond
        ``config.max_pinch_displacement`` (the drift does not count).
        """
        check_move(dx, dy, dz)
        if not self.pinched.any():
            return False
        move = np.array([dx, dy, dz], dtype=np.float64)
        total = self._displacement + move
        if limited and math.sqrt(total.dot(total)) > self.config.max_pinch_displacement:  # np.linalg.norm's sum
            return False
        self._translate_pinch(move)
        self._displacement = total
        return True

    @abc.abstractmethod
    def _translate_pinch(self, move: np.ndarray) -> None:
        """Carry out an accepted pinch move (3,) sim units."""

    def pinch_displacement(self) -> np.ndarray:
        """(3,) float64, total accepted pinch move since the pinch, sim units."""
        return self._displacement.copy()

    @abc.abstractmethod
    def set_scissors(self, x: float | None, y: float | None) -> None:
        """Place the scissors at (x, y) in the sheet frame; None lifts them (no cutting)."""

    @abc.abstractmethod
    def update(self) -> None:
        """Advance one update (dt = config.dt): forces, constraints, cutting, noise.

        Raises SimulationUnstable when the state becomes non-finite.
        """

    @abc.abstractmethod
    def state(self) -> SheetState:
        """A copy of the current sheet state."""

    def positions(self) -> np.ndarray:
        """(N, 3) float64, a copy of the current positions, sim units (cheaper than state())."""
        return self.state().positions

    @property
    def time(self) -> float:
        return self.state().time
