"""Mesh geometry shared by metrics, rendering and recording.

Everything is in the sheet frame (sim units). Vertices are numbered row-major:
index ``i * cols + j`` is row i, col j (see :mod:`benchmark.physics.base`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .errors import InvalidInput

_EPS = 1e-9  # barycentric slack, so that points on a shared edge are found


@lru_cache(maxsize=64)
def _triangle_table(rows: int, cols: int) -> np.ndarray:
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = (i * cols + j).ravel()
    b, c = a + 1, a + cols
    d = c + 1
    # Cell (i, j) -> (a, b, d) then (a, d, c): both triangles share the diagonal a-d.
    tri = np.stack([np.stack([a, b, d], axis=1), np.stack([a, d, c], axis=1)], axis=1)
    tri = np.ascontiguousarray(tri.reshape(-1, 3), dtype=np.int64)
    tri.flags.writeable = False
    return tri


@lru_cache(maxsize=64)
def _corner_indices(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tri = _triangle_table(rows, cols)
    return tuple(np.ascontiguousarray(tri[:, k]) for k in range(3))


def mesh_triangles(rows: int, cols: int) -> np.ndarray:
    """Triangulation of the rows x cols vertex grid.

    Returns a read-only ``(2 * (rows - 1) * (cols - 1), 3)`` int64 array of
    row-major vertex ids. Cells come in row-major order, two triangles each:
    with ``a`` the cell's top-left vertex (row i, col j), ``b = a + 1``,
    ``c = a + cols``, ``d = c + 1``, the triangles are ``(a, b, d)`` and
    ``(a, d, c)`` (counter-clockwise in the rest frame, x right, y up).
    Cached per (rows, cols); copy it before modifying.
    """
    if not (isinstance(rows, (int, np.integer)) and isinstance(cols, (int, np.integer)) and rows >= 2 and cols >= 2):
        raise InvalidInput(f"invalid mesh size {rows!r} x {cols!r}; valid choices: integers >= 2")
    return _triangle_table(int(rows), int(cols))


def _check_arrays(rest: np.ndarray, positions: np.ndarray, rows: int, cols: int) -> None:
    n = rows * cols
    for name, arr in (("rest", rest), ("positions", positions)):
        if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] < 2:
            raise InvalidInput(f"invalid {name} shape {arr.shape}; valid: ({n}, 3) for a {rows} x {cols} mesh")


def _barycentric(px: np.ndarray, py: np.ndarray, pos: np.ndarray, rows: int, cols: int):
    """Barycentric weights of K points in every deformed triangle: three (K, F) arrays."""
    ia, ib, ic = _corner_indices(rows, cols)
    x, y = pos[:, 0], pos[:, 1]
    ax, ay = x[ia], y[ia]
    e1x, e1y = x[ib] - ax, y[ib] - ay
    e2x, e2y = x[ic] - ax, y[ic] - ay
    det = e1x * e2y - e1y * e2x
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), np.nan)  # degenerate triangles contain nothing
    wx = px[:, None] - ax
    wy = py[:, None] - ay
    l1 = (wx * e2y - wy * e2x) * inv
    l2 = (e1x * wy - e1y * wx) * inv
    return 1.0 - l1 - l2, l1, l2


def to_rest_frame(rest: np.ndarray, positions: np.ndarray, rows: int, cols: int, xy: np.ndarray) -> np.ndarray:
    """Material (rest-frame) point under each deformed-sheet point.

    Args:
        rest: (N, 3) rest positions, sim units (only x, y are used).
        positions: (N, 3) current positions, sim units; their xy projection is searched.
        rows, cols: mesh size, N = rows * cols, row-major vertex ids.
        xy: (2,) or (K, 2) points in the sheet frame, sim units.

    Returns:
        Array of the same shape as ``xy``: each point is located in a triangle
        of :func:`mesh_triangles` deformed to ``positions`` (barycentric
        weights, an edge counts as inside) and mapped to the rest triangle
        with the same weights, so an affine deformation is undone exactly.
        Where the sheet is folded and several triangles contain the point, the
        topmost one (highest interpolated z) wins. A point that no triangle
        contains (off the deformed sheet) is moved back by the displacement of
        its nearest vertex in xy.
    """
    rest = np.asarray(rest, dtype=np.float64)
    positions = np.asarray(positions, dtype=np.float64)
    pts = np.asarray(xy, dtype=np.float64)
    _check_arrays(rest, positions, rows, cols)
    if pts.shape[-1:] != (2,) or pts.ndim > 2:
        raise InvalidInput(f"invalid point array shape {pts.shape}; valid: (2,) or (K, 2)")
    flat = pts.reshape(-1, 2)
    if not np.isfinite(flat).all():
        raise InvalidInput("non-finite point passed to to_rest_frame; valid: finite sheet-frame coordinates")
    l0, l1, l2 = _barycentric(flat[:, 0], flat[:, 1], positions, rows, cols)
    inside = (l0 >= -_EPS) & (l1 >= -_EPS) & (l2 >= -_EPS)
    ia, ib, ic = _corner_indices(rows, cols)
    if positions.shape[1] > 2:
        z = positions[:, 2]
        height = np.where(inside, l0 * z[ia] + l1 * z[ib] + l2 * z[ic], -np.inf)
    else:
        height = np.where(inside, 0.0, -np.inf)
    best = np.argmax(height, axis=1)  # first containing triangle on ties
    found = inside[np.arange(flat.shape[0]), best]
    rows_k = np.arange(flat.shape[0])
    w0, w1, w2 = l0[rows_k, best], l1[rows_k, best], l2[rows_k, best]
    r = rest[:, :2]
    out = w0[:, None] * r[ia[best]] + w1[:, None] * r[ib[best]] + w2[:, None] * r[ic[best]]
    if not found.all():
        miss = np.flatnonzero(~found)
        d2 = ((positions[None, :, :2] - flat[miss, None, :]) ** 2).sum(axis=2)
        nearest = np.argmin(d2, axis=1)
        out[miss] = flat[miss] - (positions[nearest, :2] - r[nearest])
    return out.reshape(pts.shape)


def world_points(positions: np.ndarray, config, rest_xy: np.ndarray) -> np.ndarray:
    """Where material points at rest (K, 2) are now: bilinear interpolation of (N, 3) positions -> (K, 2).

    ``config`` is the sheet's :class:`~benchmark.core.config.SheetConfig` (rows, cols, origin, spacing).
    """
    grid = positions[:, :2].reshape(config.rows, config.cols, 2)
    u = np.clip((rest_xy[:, 0] - config.origin) / config.spacing_x, 0, config.cols - 1 - 1e-9)
    w = np.clip((rest_xy[:, 1] - config.origin) / config.spacing_y, 0, config.rows - 1 - 1e-9)
    j, i = u.astype(int), w.astype(int)
    fu, fw = (u - j)[:, None], (w - i)[:, None]
    top = grid[i, j] * (1 - fu) + grid[i, j + 1] * fu
    bottom = grid[i + 1, j] * (1 - fu) + grid[i + 1, j + 1] * fu
    return top * (1 - fw) + bottom * fw
