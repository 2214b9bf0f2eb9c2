"""Mesh triangulation and the deformed -> rest frame map."""

import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput
from benchmark.core.geometry import mesh_triangles, to_rest_frame
from benchmark.physics.base import rest_grid

CONFIG = SheetConfig()
REST = rest_grid(CONFIG)
ROWS, COLS = CONFIG.rows, CONFIG.cols


def sheet_points(n, seed=0, lo=50.0, hi=530.0):
    return np.random.default_rng(seed).uniform(lo, hi, (n, 2))


def signed_areas(points, tri):
    a, b, c = points[tri[:, 0]], points[tri[:, 1]], points[tri[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def test_mesh_triangles_layout_and_coverage():
    tri = mesh_triangles(3, 4)
    assert tri.shape == (2 * 2 * 3, 3) and tri.dtype == np.int64
    assert tri[:2].tolist() == [[0, 1, 5], [0, 5, 4]]
    assert tri[-2:].tolist() == [[6, 7, 11], [6, 11, 10]]
    assert not tri.flags.writeable
    full = mesh_triangles(ROWS, COLS)
    areas = signed_areas(REST[:, :2], full)
    assert (areas > 0).all()
    assert areas.sum() == pytest.approx(CONFIG.span**2)
    with pytest.raises(InvalidInput):
        mesh_triangles(1, 5)


def test_identity_when_undeformed():
    pts = sheet_points(200)
    assert np.allclose(to_rest_frame(REST, REST, ROWS, COLS, pts), pts, atol=1e-9)
    v = REST[317, :2]
    assert np.allclose(to_rest_frame(REST, REST, ROWS, COLS, v), v, atol=1e-9)


def test_affine_deformation_is_undone_exactly():
    a = np.array([[1.3, 0.2], [-0.1, 0.8]])
    t = np.array([12.0, -7.5])
    positions = REST.copy()
    positions[:, :2] = REST[:, :2] @ a.T + t
    positions[:, 2] = 0.05 * REST[:, 0]  # sloped sheet: z plays no part in the projection
    p = sheet_points(150, seed=1, lo=51.0, hi=529.0)
    q = p @ a.T + t
    assert np.allclose(to_rest_frame(REST, positions, ROWS, COLS, q), p, atol=1e-8)
    one = to_rest_frame(REST, positions, ROWS, COLS, q[0])
    assert one.shape == (2,) and np.allclose(one, p[0], atol=1e-8)


def test_deformed_vertex_maps_to_its_rest_position():
    positions = REST.copy()
    positions[:, :2] += np.random.default_rng(2).normal(0.0, 3.0, (ROWS * COLS, 2))
    ids = [26, 300, 598]
    out = to_rest_frame(REST, positions, ROWS, COLS, positions[ids, :2])
    assert np.allclose(out, REST[ids, :2], atol=1e-8)


def test_fallback_off_the_sheet_uses_nearest_vertex_displacement():
    positions = REST.copy()
    positions[:, 0] += 30.0  # sheet now spans x in [80, 560]
    out = to_rest_frame(REST, positions, ROWS, COLS, np.array([[40.0, 300.0], [600.0, 10.0]]))
    assert np.allclose(out, [[10.0, 300.0], [570.0, 10.0]])


def test_fold_picks_the_topmost_layer():
    # 2 x 3 sheet, rest x = 0, 10, 20: the last column folded back onto x = 0, above.
    rest = np.array([[x, y, 0.0] for y in (0.0, 10.0) for x in (0.0, 10.0, 20.0)])
    positions = rest.copy()
    positions[[2, 5], 0] = 0.0
    positions[[2, 5], 2] = 5.0
    out = to_rest_frame(rest, positions, 2, 3, np.array([5.0, 5.0]))
    assert np.allclose(out, [15.0, 5.0])


def test_rejects_bad_shapes():
    with pytest.raises(InvalidInput, match="point array"):
        to_rest_frame(REST, REST, ROWS, COLS, np.zeros((3, 3)))
    with pytest.raises(InvalidInput, match="positions"):
        to_rest_frame(REST, REST[:-1], ROWS, COLS, np.zeros(2))
    with pytest.raises(InvalidInput, match="non-finite"):
        to_rest_frame(REST, REST, ROWS, COLS, np.array([np.nan, 1.0]))
