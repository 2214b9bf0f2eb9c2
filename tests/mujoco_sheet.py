"""Helpers shared by the MuJoCo backend tests: a settled sheet, a straight cut across it, a pull, the gap."""

from __future__ import annotations

import numpy as np

from benchmark.core.config import SheetConfig
from benchmark.physics.mujoco_backend import MujocoBackend

MID = 290.0  # sheet centre of the default mesh (x and y)
CUT_ROW = 12  # the row at y = 290
OLD = {"pinned_velocity": False, "cut_pinned": False}  # the rules before the 2017 correction


def settled(**changes) -> MujocoBackend:
    backend = MujocoBackend(SheetConfig(**changes))
    backend.reset(0)
    backend.settle()
    return backend


def cut_across(backend: MujocoBackend, updates: int = 100) -> None:
    """Scissors along y = 290 from x = 50 to x = 530, one point per update, then lifted."""
    for x in np.linspace(50.0, 530.0, updates):
        backend.set_scissors(x, MID)
        backend.update()
    backend.set_scissors(None, None)


def pull(backend: MujocoBackend, dy: float, moves: int = 40, hold: int = 20) -> None:
    for k in range(moves + hold):
        if k < moves:
            assert backend.move_pinch(0.0, dy, 0.0)
        backend.update()


def gap(backend: MujocoBackend) -> float:
    """Median distance across the cut row between rows 11 and 13 (40 units apart at rest)."""
    grid = backend.state().positions.reshape(25, 25, 3)
    return float(np.median(np.linalg.norm(grid[CUT_ROW + 1] - grid[CUT_ROW - 1], axis=1)))


def no_warnings(backend: MujocoBackend) -> bool:
    return all(w.number == 0 for w in backend.data.warning)
