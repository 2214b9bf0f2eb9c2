"""Cutting trajectories: resampling, x-extrema segments, notch points, segment orders.

Rules of the 2017 simulator (docs/episode.md):
the contour's n points are linearly resampled to 10 n points, halved until at
most 150 remain, and split at the local minima and maxima of x into segments
that a right-hand arm cuts towards +x. All geometry is in the sheet frame, sim
units; every array is float64 of shape (k, 2) holding (x, y) rows.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import InvalidInput

if TYPE_CHECKING:
    from .contours import Contour

PER_POINT = 10  # dense samples per contour point
MAX_POINTS = 150  # bound on the scissors path after halving
DIRECTIONS = ("-x", "+x")  # cutting direction of every segment: towards an x-minimum (2017) or an x-maximum


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _as_points(points, what: str = "points") -> np.ndarray:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 2 or len(array) < 2:
        raise InvalidInput(f"invalid {what} of shape {array.shape}; valid: (n, 2) with n >= 2")
    return array


def interpolate(points, per_point: int = PER_POINT) -> np.ndarray:
    """The 2017 resampling: (n, 2) points -> (per_point * n, 2) samples.

    The points are parametrised by ``t = linspace(0, n, n)`` and sampled at
    ``linspace(0, n, per_point * n)`` by linear interpolation, so the first and
    last samples are the first and last points.
    """
    pts = _as_points(points)
    if not isinstance(per_point, (int, np.integer)) or per_point < 1:
        raise InvalidInput(f"invalid per_point {per_point!r}; valid choices: integers >= 1")
    n = len(pts)
    t = np.linspace(0.0, n, n)
    s = np.linspace(0.0, n, per_point * n)
    return np.stack([np.interp(s, t, pts[:, 0]), np.interp(s, t, pts[:, 1])], axis=1)


def halve(points, max_points: int = MAX_POINTS) -> np.ndarray:
    """Keep every other point until at most ``max_points`` remain.

    Each pass is the 2017 ``[::2]`` (ceil(m / 2) points are kept), except that
    when the stride skips the last point, the last kept point is replaced by
    it: the path keeps the 2017 length but still ends where the contour ends
    (a loop stays closed). Returns a new (m, 2) array, m <= max_points.
    """
    pts = _as_points(points).copy()
    if not isinstance(max_points, (int, np.integer)) or max_points < 2:
        raise InvalidInput(f"invalid max_points {max_points!r}; valid choices: integers >= 2")
    while len(pts) > max_points:
        kept = pts[::2].copy()
        kept[-1] = pts[-1]
        pts = kept
    return pts


@dataclass(frozen=True, eq=False)
class Segment:
    """One piece of a contour between two x-extrema, cut towards +x.

    Attributes:
        index: position of the segment in the contour's own order (0 holds the
            contour's start point).
        points: (k, 2) float64, sim units, in cutting order (x non-decreasing
            overall); ``points[0]`` is the notch point.
        reversed: True when the piece runs towards -x in the contour's order,
            so ``points`` is that piece backwards.
        start, stop: source indices of the piece's first and last points in the
            contour's own order (not the cutting order). ``start > stop`` only
            for the loop segment that wraps past the start point.
        indices: (k,) int, the source index of each row of ``points``.
    """

    index: int
    points: np.ndarray
    reversed: bool
    start: int
    stop: int
    indices: np.ndarray

    @property
    def notch(self) -> np.ndarray:
        """(2,) the point where the scissors enter the sheet for this segment."""
        return self.points[0]


def _x_splits(x: np.ndarray) -> list[int]:
    """Interior indices of the local x-extrema of a path.

    Steps of zero x change carry no direction, so a run of equal x between a
    rise and a fall is one extremum; it is split at the middle point of the run.
    """
    steps = np.sign(np.diff(x))
    moving = np.flatnonzero(steps)
    if len(moving) < 2:
        return []
    before, after = moving[:-1], moving[1:]
    turns = steps[before] != steps[after]
    return [int(i) for i in (before[turns] + 1 + after[turns]) // 2]


def _end_directions(x: np.ndarray) -> tuple[float, float]:
    """Sign of the first and of the last non-zero x step (0.0 when x never changes)."""
    steps = np.sign(np.diff(x))
    moving = steps[steps != 0]
    return (float(moving[0]), float(moving[-1])) if len(moving) else (0.0, 0.0)


def _make_segment(index: int, pts: np.ndarray, indices: np.ndarray, towards: str) -> Segment:
    backwards = bool(pts[-1, 0] > pts[0, 0]) if towards == "-x" else bool(pts[-1, 0] < pts[0, 0])
    if backwards:
        pts, indices = pts[::-1], indices[::-1]
    return Segment(
        index=index,
        points=_frozen(np.ascontiguousarray(pts, dtype=np.float64)),
        reversed=backwards,
        start=int(indices[-1] if backwards else indices[0]),
        stop=int(indices[0] if backwards else indices[-1]),
        indices=_frozen(np.ascontiguousarray(indices, dtype=np.int64)),
    )


def split_segments(points, closed: bool, towards: str = "-x") -> list[Segment]:
    """Split a path at its local x-extrema into segments oriented ``towards`` "-x" (2017) or "+x".

    Each split point belongs to both segments it separates. For a loop
    (``closed``) whose start point lies inside a monotone run of x, the piece
    before the end and the piece after the start are one segment (index 0,
    wrapping past the start; when the last point repeats the first exactly,
    the repeat is dropped from it). A loop that starts at an x-extremum keeps
    its start point as a split. ``points`` is (m, 2), sim units.
    """
    pts = _as_points(points)
    m = len(pts)
    x = pts[:, 0]
    bounds = [0, *_x_splits(x), m - 1]
    pieces = [np.arange(a, b + 1) for a, b in itertools.pairwise(bounds)]
    first, last = _end_directions(x)
    if closed and len(pieces) > 1 and first == last:
        tail = pieces.pop()
        if np.array_equal(pts[-1], pts[0]):
            tail = tail[:-1]
        pieces[0] = np.concatenate([tail, pieces[0]])
    if towards not in DIRECTIONS:
        raise InvalidInput(f"unknown cut direction {towards!r}; valid choices: {', '.join(DIRECTIONS)}")
    return [_make_segment(i, pts[idx], idx, towards) for i, idx in enumerate(pieces)]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """What the scissors follow for one contour.

    Attributes:
        dense: (10 n, 2) the interpolated contour (the score's shape cells).
        points: (m, 2) the halved path the scissors follow, m <= max_points.
        closed: the contour is a loop.
        segments: the x-extrema segments of ``points``, in the contour's order.
    """

    dense: np.ndarray
    points: np.ndarray
    closed: bool
    segments: tuple[Segment, ...]

    @property
    def n_segments(self) -> int:
        return len(self.segments)

    @property
    def notches(self) -> np.ndarray:
        """(n_segments, 2) the notch point of each segment, in the contour's order."""
        return np.array([segment.notch for segment in self.segments])


def build_trajectory(contour: Contour, max_points: int | None = MAX_POINTS, per_point: int = PER_POINT,
                     towards: str = "-x") -> Trajectory:
    """Resample, halve (unless ``max_points`` is None) and segment a contour (see the module docstring)."""
    dense = interpolate(contour.points, per_point)
    path = dense.copy() if max_points is None else halve(dense, max_points)
    return Trajectory(
        dense=_frozen(dense),
        points=_frozen(path),
        closed=bool(contour.closed),
        segments=tuple(split_segments(path, contour.closed, towards)),
    )


def segment_orders(n_segments: int) -> Iterator[tuple[int, ...]]:
    """Every cutting order of ``n_segments`` segments; the identity (the contour's own order) first."""
    if not isinstance(n_segments, (int, np.integer)) or n_segments < 1:
        raise InvalidInput(f"invalid number of segments {n_segments!r}; valid choices: integers >= 1")
    return itertools.permutations(range(int(n_segments)))


def _check_order(order, n: int) -> tuple[int, ...]:
    order = tuple(int(i) for i in order)
    if sorted(order) != list(range(n)):
        raise InvalidInput(f"invalid segment order {order}; valid: a permutation of 0..{n - 1}")
    return order


def scissors_path(trajectory: Trajectory, order) -> list[np.ndarray]:
    """The segments' point arrays ((k, 2) each, towards +x) in cutting ``order``."""
    return [trajectory.segments[i].points for i in _check_order(order, trajectory.n_segments)]


def reassemble_cut_path(per_segment_paths: dict[int, np.ndarray], trajectory: Trajectory) -> np.ndarray:
    """One (K, 2) polyline of the cut, in the contour's own order and direction.

    ``per_segment_paths[i]`` is the path actually cut along segment i, in
    cutting direction (towards +x); an empty (0, 2) array stands for a segment
    that was not cut. Reversed segments are turned back, pieces are joined in
    segment index order, and a piece's first point is dropped when it repeats
    the previous piece's last point (the shared split point).
    """
    expected = set(range(trajectory.n_segments))
    if set(per_segment_paths) != expected:
        raise InvalidInput(
            f"cut paths for segments {sorted(per_segment_paths)}; valid: exactly 0..{trajectory.n_segments - 1}"
        )
    pieces: list[np.ndarray] = []
    for segment in trajectory.segments:
        path = np.asarray(per_segment_paths[segment.index], dtype=np.float64).reshape(-1, 2)
        if segment.reversed:
            path = path[::-1]
        if pieces and len(path) and np.array_equal(path[0], pieces[-1][-1]):
            path = path[1:]
        if len(path):
            pieces.append(path)
    return np.concatenate(pieces) if pieces else np.zeros((0, 2))
