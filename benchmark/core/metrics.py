"""Scores of a finished cut: pure functions of a final sheet state and a trajectory.

Two metrics:

* :func:`grid_score` -- the 2017 study's "symmetric difference", counted on the
  rows x cols index grid (cell [i, j] = vertex of row i, col j), exactly as
  docs/metrics.md states. Reported as ``-score``: 0 is a
  perfect cut, lower is worse. It depends on the mesh resolution.
* :func:`symdiff_area` -- the area (sim units^2) of the geometric symmetric
  difference between the region the contour cuts out of the rest sheet and the
  region the actual cut line cuts out; independent of the mesh resolution.

Nothing here touches a backend. All geometry is in the sheet frame, sim units.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Polygon, box
from shapely.ops import split

from .errors import InvalidInput, unknown_choice

SHAPE_RULES = ("points", "polyline")
OUTSIDE_SEED = (4, 0)  # the 2017 fill of the outside after the cut (vertex [0, 0] is removed on the 2017 mesh)
LEAK_SCORE = -600.0  # a leaky cut scores this (the 2017 code later clamped positive scores to -600)
_FOUR = ndimage.generate_binary_structure(2, 1)  # 4-neighbour connectivity


# --------------------------------------------------------------------------- grid score


def _xy_array(arr, name: str, min_rows: int = 0) -> np.ndarray:
    """(K, 2) float64 view of an (K, 2) or (K, 3) array; raise InvalidInput otherwise."""
    a = np.asarray(arr, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] not in (2, 3) or a.shape[0] < min_rows:
        raise InvalidInput(f"invalid {name} shape {a.shape}; valid: (K, 2) or (K, 3) with K >= {min_rows}")
    if not np.isfinite(a[:, :2]).all():
        raise InvalidInput(f"non-finite values in {name}; valid: finite sim-unit coordinates")
    return a[:, :2]


def near_vertices(rest, dense_trajectory, radius: float = 10.0, rule: str = "points") -> np.ndarray:
    """(N,) bool: rest vertices strictly closer than ``radius`` to the trajectory.

    ``rule="points"`` (2017 default) measures the distance to the nearest
    sampled trajectory point, so a sparse trajectory leaves gaps;
    ``rule="polyline"`` measures it to the polyline through the points.
    ``rest`` is (N, 2) or (N, 3), ``dense_trajectory`` (M, 2), sim units.
    """
    if rule not in SHAPE_RULES:
        raise unknown_choice("shape rule", rule, SHAPE_RULES)
    r = _xy_array(rest, "rest")
    traj = _xy_array(dense_trajectory, "trajectory", min_rows=1)
    if not (np.isfinite(radius) and radius > 0):
        raise InvalidInput(f"invalid radius {radius!r}; valid choices: finite values > 0")
    if rule == "polyline" and len(traj) >= 2:
        dist = shapely.distance(shapely.points(r), LineString(traj))
    else:
        dist, _ = cKDTree(traj).query(r, k=1)
    return dist < radius


def dilate2x2(mask: np.ndarray) -> np.ndarray:
    """The 2017 "widened by 2 x 2": a set cell [i, j] also sets [i+1, j], [i, j+1], [i+1, j+1].

    ``mask`` is (rows, cols) bool; cells past the last row/col are dropped.
    Returns a new (rows, cols) bool array.
    """
    m = np.asarray(mask, dtype=bool)
    out = m.copy()
    out[1:, :] |= m[:-1, :]
    out[:, 1:] |= m[:, :-1]
    out[1:, 1:] |= m[:-1, :-1]
    return out


def flood_fill(free: np.ndarray, seed: tuple[int, int]) -> np.ndarray:
    """4-neighbour flood fill of the (rows, cols) bool ``free`` from ``seed`` = (i, j).

    Returns the (rows, cols) bool component containing the seed; all False
    when the seed cell is not free or lies off the grid.
    """
    free = np.asarray(free, dtype=bool)
    i, j = seed
    if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]) or not free[i, j]:
        return np.zeros_like(free)
    labels, _ = ndimage.label(free, structure=_FOUR)
    return labels == labels[i, j]


def shape_cells(rest, rows: int, cols: int, dense_trajectory, radius: float = 10.0, rule: str = "points") -> np.ndarray:
    """(rows, cols) bool shape cells: :func:`near_vertices` widened by :func:`dilate2x2`."""
    near = near_vertices(rest, dense_trajectory, radius, rule)
    if near.size != rows * cols:
        raise InvalidInput(f"invalid rest size {near.size}; valid: rows * cols = {rows * cols}")
    return dilate2x2(near.reshape(rows, cols))


@dataclass(frozen=True)
class GridScoreParts:
    """Cell counts of the 2017 grid score (plain ints; a term of ``score`` can be negative)."""

    shape: int  # shape cells (after widening)
    outside: int  # fill from (0, 0) over non-shape cells
    inside: int  # all - outside - shape
    cut: int  # cut cells (removed vertices, widened)
    extra: int  # cells cut XOR shape
    newout: int  # fill from (4, 0) over cells neither cut nor shape
    newin: int  # fill from the centre cell over the same
    score: int  # (inside - newin) + (outside - newout) + extra
    leak: bool = False  # the two fills are one region: the cut (and the shape band) let them meet

    @property
    def raw(self) -> float:
        """-score as the 2017 formula gives it, leak or not."""
        return float(-self.score)

    @property
    def reported(self) -> float:
        """The value the study reports: -score (0 is perfect, lower is worse); :data:`LEAK_SCORE` for a leak.

        A leak is the only way to a positive -score: while the fills stay apart,
        newin + newout <= free cells <= inside + outside + extra, so -score <= 0.
        """
        return LEAK_SCORE if self.leak else float(-self.score)


def grid_score_parts(
    rest, removed, rows: int, cols: int, dense_trajectory, radius: float = 10.0, rule: str = "points",
    shape: np.ndarray | None = None,
) -> GridScoreParts:
    """Every count of :func:`grid_score`, for debugging and tests (same arguments).

    ``shape``: the (rows, cols) :func:`shape_cells` of these arguments when the caller has them already
    (they depend on the rest mesh and the trajectory only, not on the cut).
    """
    removed = np.asarray(removed)
    if removed.shape != (rows * cols,) or removed.dtype != bool:
        raise InvalidInput(f"invalid removed mask {removed.dtype} {removed.shape}; valid: bool ({rows * cols},)")
    if shape is None:
        shape = shape_cells(rest, rows, cols, dense_trajectory, radius, rule)
    elif shape.shape != (rows, cols) or shape.dtype != bool:
        raise InvalidInput(f"invalid shape cells {shape.dtype} {shape.shape}; valid: bool ({rows}, {cols})")
    outside = flood_fill(~shape, (0, 0))
    n_shape, n_out = int(shape.sum()), int(outside.sum())
    inside = rows * cols - n_out - n_shape
    cut = dilate2x2(removed.reshape(rows, cols))
    free = ~cut & ~shape
    out_fill = flood_fill(free, OUTSIDE_SEED)
    centre = (rows // 2, cols // 2)
    newout = int(out_fill.sum())
    newin = int(flood_fill(free, centre).sum())
    extra = int((cut ^ shape).sum())
    score = (inside - newin) + (n_out - newout) + extra
    leak = bool(newout and out_fill[centre])
    return GridScoreParts(n_shape, n_out, inside, int(cut.sum()), extra, newout, newin, score, leak)


def grid_score(
    rest, removed, rows: int, cols: int, dense_trajectory, radius: float = 10.0, rule: str = "points"
) -> float:
    """The 2017 grid score, as reported by the study: ``-score`` (0 = perfect, lower is worse).

    Args:
        rest: (N, 3) or (N, 2) rest positions, row-major, sim units.
        removed: (N,) bool, vertices no longer part of the sheet (``~alive``).
        rows, cols: mesh size, N = rows * cols.
        dense_trajectory: (M, 2) interpolated trajectory points, sim units.
        radius: shape radius in sim units (10 at the default mesh; pass
            ``SheetConfig.cut_radius_at`` at other resolutions).
        rule: "points" (2017: distance to the sampled points) or "polyline".

    With the default 2017 mesh, vertex [0, 0] is always removed, so even a
    perfect cut scores a few cells below 0 (8 when the corner is outside).
    """
    return grid_score_parts(rest, removed, rows, cols, dense_trajectory, radius, rule).reported


def score_state(state, trajectory_dense, radius: float = 10.0, rule: str = "points") -> float:
    """:func:`grid_score` of a final :class:`~benchmark.physics.base.SheetState`."""
    return grid_score(state.rest, ~np.asarray(state.alive, dtype=bool), state.rows, state.cols, trajectory_dense, radius, rule)


# --------------------------------------------------------------------------- geometric metric


def _polygonal(geom):
    """The polygonal part of a geometry (drops points and lines), possibly empty."""
    parts = [g for g in shapely.get_parts(geom) if g.geom_type in ("Polygon", "MultiPolygon")]
    return shapely.union_all(parts) if parts else Polygon()


def _closed_region(path: np.ndarray):
    """Region enclosed by the closed ring through ``path``; self-intersections repaired."""
    if len(path) < 3:
        return Polygon()
    return _polygonal(shapely.make_valid(Polygon(path), method="structure", keep_collapsed=False))


def _end_direction(path: np.ndarray) -> np.ndarray | None:
    """Unit tangent pointing out of the path's last point, or None if all points coincide."""
    last = path[-1]
    for p in path[-2::-1]:
        d = last - p
        n = float(np.hypot(d[0], d[1]))
        if n > 1e-12:
            return d / n
    return None


def _extended(path: np.ndarray, reach: float) -> np.ndarray | None:
    """``path`` with both ends prolonged along their tangents by ``reach``; None if degenerate."""
    head, tail = _end_direction(path[::-1]), _end_direction(path)
    if head is None:
        return None
    return np.vstack([path[0] + reach * head, path, path[-1] + reach * tail])


def _two_colour(pieces: list) -> tuple[list, list]:
    """Split sheet pieces into the two sides of the cut line (pieces sharing an edge differ)."""
    n = len(pieces)
    colour = [-1] * n
    scale = max(np.sqrt(sum(p.area for p in pieces)), 1.0)
    for start in range(n):
        if colour[start] >= 0:
            continue
        colour[start] = 0
        queue = deque([start])
        while queue:
            a = queue.popleft()
            for b in range(n):
                if colour[b] < 0 and pieces[a].boundary.intersection(pieces[b].boundary).length > 1e-9 * scale:
                    colour[b] = 1 - colour[a]
                    queue.append(b)
    sides = ([], [])
    for piece, c in zip(pieces, colour):
        sides[c].append(piece)
    return sides


def _open_sides(path: np.ndarray, square) -> tuple | None:
    """The two regions (geometries) the extended ``path`` splits ``square`` into, or None."""
    if len(path) < 2:
        return None
    lo, _, hi, _ = square.bounds
    centre = np.array([(lo + hi) / 2, (lo + hi) / 2])
    reach = 2.0 * (float(np.max(np.hypot(*(path - centre).T))) + (hi - lo) * np.sqrt(2.0))
    line = _extended(path, reach)
    if line is None:
        return None
    pieces = [g for g in split(square, LineString(line)).geoms if g.area > 0]
    if len(pieces) < 2:
        return None
    a, b = _two_colour(pieces)
    return shapely.union_all(a), shapely.union_all(b)


def _open_ideal(path: np.ndarray, square):
    sides = _open_sides(path, square)
    if sides is None:
        raise InvalidInput("open contour does not cross the sheet; valid: a curve from sheet edge to sheet edge")
    return min(sides, key=lambda g: g.area)


def _open_actual(path: np.ndarray, square, ideal):
    sides = _open_sides(path, square)
    if sides is None:
        return Polygon()
    # Most overlap with the ideal region wins; on a tie the smaller side.
    return max(sides, key=lambda g: (g.intersection(ideal).area, -g.area))


def symdiff_area(
    contour_dense, closed: bool, cut_path, sheet_min: float = 50.0, sheet_max: float = 530.0
) -> float:
    """Area (sim units^2) of the symmetric difference between ideal and actual cut-out regions.

    Args:
        contour_dense: (M, 2) contour points in the rest (sheet) frame, in order.
        closed: True for a loop (region = the polygon of the points, ring closed
            by a straight chord); False for a curve from sheet edge to sheet edge.
        cut_path: (K, 2) ONE polyline in the rest frame, in the contour's order
            and direction: the material points the scissors actually cut.
            Fewer than 2 points means nothing was cut (actual region empty).
        sheet_min, sheet_max: the rest sheet square [min, max]^2, sim units.

    Closed: both point lists are read as polygons, self-intersections repaired
    with ``shapely.make_valid`` (every enclosed lobe counts). Open: each
    polyline is prolonged along its end tangents beyond the square and splits
    it into two sides (the two colour classes of the pieces when the line
    crosses itself); the ideal region is the smaller side, the actual region
    the side of the cut line that overlaps the ideal region most.
    """
    contour = _xy_array(contour_dense, "contour", min_rows=2)
    cut = np.asarray(cut_path, dtype=np.float64)
    cut = _xy_array(cut.reshape(-1, 2) if cut.size == 0 else cut, "cut path")
    if not (np.isfinite(sheet_min) and np.isfinite(sheet_max) and sheet_min < sheet_max):
        raise InvalidInput(f"invalid sheet span [{sheet_min!r}, {sheet_max!r}]; valid: finite min < max")
    if closed:
        ideal = _closed_region(contour)
        actual = _closed_region(cut)
    else:
        square = box(sheet_min, sheet_min, sheet_max, sheet_max)
        ideal = _open_ideal(contour, square)
        actual = _open_actual(cut, square, ideal)
    return float(shapely.symmetric_difference(ideal, actual).area)


# --------------------------------------------------------------------------- comparisons


def improvement(score: float, score_none: float) -> float:
    """Relative improvement of a method over no tensioning: (S - S_none) / |S_none|.

    Scores are reported values (higher is better), so a positive result is an
    improvement. When S_none == 0 (no-tensioning was already perfect) the ratio
    is undefined: it is 0.0 when S == 0 too (no change), nan otherwise.
    """
    s, s0 = float(score), float(score_none)
    if s0 == 0.0:
        return 0.0 if s == 0.0 else float("nan")
    return (s - s0) / abs(s0)
