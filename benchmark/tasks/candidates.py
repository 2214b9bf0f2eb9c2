"""Candidate pinch points: where the tensioning arm may grab without touching the line to cut."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from benchmark.core.config import SheetConfig


def band_width(config: SheetConfig) -> float:
    """Clearance between a pinch point and the contour, sim units: the pinch's reach plus two cut radii."""
    return config.pinch_radius_at + 2.0 * config.cut_radius_at


def sample_candidates(config: SheetConfig, trajectory_points: np.ndarray, n: int, rng: np.random.Generator,
                      near: np.ndarray | None = None, max_distance: float | None = None) -> np.ndarray:
    """Sample ``n`` pinch points uniformly over the sheet, outside the band around the contour.

    The sheet is sampled whole (the 2017 code's candidates fell in one quadrant),
    one pinch radius away from the clipped rows and the free edges so that a
    pinch always grabs material. With ``near`` (M, 2) and ``max_distance``, only
    points within that distance of ``near`` qualify (the seed paper's Eq. 4).

    Returns (k, 2) float64 sim units, k <= n (fewer if the sheet has no room).
    """
    margin = config.pinch_radius_at
    lo, hi = config.sheet_min + margin, config.sheet_max - margin
    tree = cKDTree(trajectory_points)
    near_tree = cKDTree(near) if near is not None else None
    picked: list[np.ndarray] = []
    for _ in range(200):
        batch = rng.uniform(lo, hi, size=(4 * n, 2))
        ok = tree.query(batch)[0] > band_width(config)
        if near_tree is not None:
            ok &= near_tree.query(batch)[0] <= max_distance
        picked.extend(batch[ok])
        if len(picked) >= n:
            break
    return np.asarray(picked[:n], dtype=np.float64).reshape(-1, 2)
