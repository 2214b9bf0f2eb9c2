"""Grid score, geometric symmetric difference and improvement, on hand-computed cases.

Most grid-score cases use a 12 x 12 "unit" mesh (vertex (i, j) rests at x = j,
y = i) with radius 0.5, so the cells near a trajectory through vertices are
exactly the vertices it visits. The ring visits rows/cols 3..8:

* ring vertices: the border of the 6 x 6 block [3..8]^2 (20 vertices);
* shape = ring widened by 2 x 2 = block [3..9]^2 minus the 3 x 3 block
  [5..7]^2 -> 49 - 9 = 40 cells;
* outside = 144 - 49 = 95 cells; inside = the 3 x 3 block = 9 cells.

A perfect cut under these rules removes exactly the ring vertices: its cut
cells (removed, widened) then equal the shape cells, extra = 0 and both fills
are unchanged, so it scores 0.
"""

import math

import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput
from benchmark.core.metrics import (
    dilate2x2,
    flood_fill,
    grid_score,
    grid_score_parts,
    improvement,
    near_vertices,
    score_state,
    shape_cells,
    symdiff_area,
)
from benchmark.physics.base import SheetState, rest_grid

R = 0.5  # radius for the unit mesh


def unit_rest(rows, cols):
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    return np.stack([j.ravel(), i.ravel(), np.zeros(rows * cols)], axis=1).astype(float)


def ring_cells(lo=3, hi=8):
    """(i, j) of the border of the square block [lo..hi]^2, walked once around."""
    top = [(lo, j) for j in range(lo, hi)]
    right = [(i, hi) for i in range(lo, hi)]
    bottom = [(hi, j) for j in range(hi, lo, -1)]
    left = [(i, lo) for i in range(hi, lo, -1)]
    return top + right + bottom + left + [(lo, lo)]


def traj_of(cells):
    return np.array([(j, i) for i, j in cells], dtype=float)  # x = col, y = row


def removed_of(cells, rows=12, cols=12):
    mask = np.zeros(rows * cols, dtype=bool)
    for i, j in cells:
        mask[i * cols + j] = True
    return mask


RING = ring_cells()
TRAJ = traj_of(RING)
REST = unit_rest(12, 12)


def parts(removed, traj=TRAJ, rule="points"):
    return grid_score_parts(REST, removed, 12, 12, traj, R, rule)


def test_dilate2x2_sets_down_right_and_stops_at_border():
    m = np.zeros((4, 5), dtype=bool)
    m[0, 0] = m[3, 4] = m[3, 1] = m[1, 4] = True
    out = dilate2x2(m)
    expected = np.zeros((4, 5), dtype=bool)
    expected[0:2, 0:2] = True  # interior: 2 x 2 block
    expected[3, 4] = True  # last row and col: only itself
    expected[3, 1:3] = True  # last row: spreads right only
    expected[1:3, 4] = True  # last col: spreads down only
    assert np.array_equal(out, expected)
    assert not m[0, 1]  # input untouched


def test_flood_fill_four_neighbour_and_unfree_seed():
    free = np.ones((5, 5), dtype=bool)
    free[2, :] = False
    free[3, 3] = False
    top = flood_fill(free, (0, 0))
    assert top.sum() == 10 and top[:2].all()
    diag = np.ones((3, 3), dtype=bool)
    diag[0, 1] = diag[1, 0] = False  # (0, 0) touches (1, 1) only diagonally
    assert flood_fill(diag, (0, 0)).sum() == 1
    assert not flood_fill(free, (2, 0)).any()  # seed not free: fills nothing
    assert not flood_fill(free, (7, 0)).any()  # seed off the grid: fills nothing


def test_ring_shape_outside_inside_counts():
    shape = shape_cells(REST, 12, 12, TRAJ, R)
    assert shape.sum() == 40
    assert shape[3:10, 3:10].sum() == 40 and not shape[5:8, 5:8].any()
    p = parts(np.zeros(144, dtype=bool))
    assert (p.shape, p.outside, p.inside) == (40, 95, 9)


def test_perfect_cut_scores_zero():
    p = parts(removed_of(RING))
    assert (p.cut, p.extra, p.newout, p.newin, p.score) == (40, 0, 95, 9, 0)
    assert grid_score(REST, removed_of(RING), 12, 12, TRAJ, R) == 0.0


def test_no_cut_scores_minus_shape_count():
    # Nothing cut: extra = every shape cell, both fills unchanged -> score 40.
    assert grid_score(REST, np.zeros(144, dtype=bool), 12, 12, TRAJ, R) == -40.0


def test_cut_that_misses_is_worse_than_no_cut():
    # Column 10 cut top to bottom: cut cells = cols 10..11 (24), all outside the shape.
    # extra = 40 + 24, newout = 95 - 24, newin = 9 -> score = 0 + 24 + 64 = 88.
    miss = removed_of([(i, 10) for i in range(12)])
    p = parts(miss)
    assert (p.cut, p.extra, p.newout, p.newin, p.score) == (24, 64, 71, 9, 88)
    assert p.reported < grid_score(REST, np.zeros(144, dtype=bool), 12, 12, TRAJ, R)


def test_centre_seed_cut_makes_newin_zero():
    # Perfect ring plus the centre vertex (6, 6): 4 extra cells inside, newin = 0.
    p = parts(removed_of(RING + [(6, 6)]))
    assert (p.extra, p.newin, p.newout, p.score) == (4, 0, 95, 13)


def test_outside_seed_cut_makes_newout_zero():
    # Vertex (3, 0) widened covers the seed (4, 0): newout = 0, extra = 4.
    p = parts(removed_of(RING + [(3, 0)]))
    assert (p.extra, p.newout, p.newin, p.score) == (4, 0, 9, 99)


def test_seed_off_small_grid_fills_nothing():
    rest = unit_rest(4, 4)
    p = grid_score_parts(rest, np.zeros(16, dtype=bool), 4, 4, np.array([[9.0, 9.0]]), R)
    assert (p.shape, p.outside, p.newout, p.newin) == (0, 16, 0, 16)
    # The fill from (4, 0), off this grid, loses all 16 outside cells; the centre
    # fill finds 16 cells where `inside` has 0: the terms (-16) and (+16) cancel.
    assert (p.inside - p.newin, p.outside - p.newout, p.score) == (-16, 16, 0)


def test_points_rule_leaves_gaps_polyline_does_not():
    corners = traj_of([(3, 3), (3, 8), (8, 8), (8, 3), (3, 3)])
    pts = parts(np.zeros(144, dtype=bool), corners, "points")
    assert (pts.shape, pts.outside, pts.inside) == (16, 128, 0)  # four 2 x 2 blocks, ring leaks
    line = parts(np.zeros(144, dtype=bool), corners, "polyline")
    assert (line.shape, line.outside, line.inside) == (40, 95, 9)


def test_shape_distance_is_strict():
    traj = np.array([[0.5, 0.0]])  # exactly 0.5 from vertices (0, 0) and (0, 1)
    assert not near_vertices(REST, traj, 0.5).any()
    assert near_vertices(REST, traj, 0.5 + 1e-9).sum() == 2


def test_default_mesh_perfect_cut_loses_corner_cells():
    # 2017 mesh: vertex [0, 0] owns no springs and is always removed. A perfect
    # ring cut then scores -8: 4 corner cells cut but not shape (extra) and the
    # same 4 cells missing from newout.
    config = SheetConfig()
    rest = rest_grid(config)
    corners = np.array([[150, 150], [430, 150], [430, 430], [150, 430], [150, 150]], dtype=float)
    dense = np.vstack([np.linspace(corners[k], corners[k + 1], 140, endpoint=False) for k in range(4)])
    ring = near_vertices(rest, dense, config.cut_radius_at)
    assert ring.sum() == 56  # border of the 15 x 15 vertex block [5..19]^2
    removed = ring.copy()
    assert grid_score(rest, removed, 25, 25, dense) == 0.0
    removed[0] = True
    p = grid_score_parts(rest, removed, 25, 25, dense)
    assert (p.extra, p.outside - p.newout, p.inside - p.newin) == (4, 4, 0)
    assert p.reported == -8.0


def test_score_state_uses_alive_mask():
    rest = REST.copy()
    alive = ~removed_of(RING)
    state = SheetState(
        rows=12, cols=12, rest=rest, positions=rest.copy(), alive=alive, cut=~alive,
        clipped=np.zeros(144, bool), pinched=np.zeros(144, bool), time=0.0, updates=0,
    )
    assert score_state(state, TRAJ, R) == 0.0
    assert score_state(state, TRAJ + [5.0, 0.0], R) < 0.0


def test_grid_score_rejects_bad_input():
    with pytest.raises(InvalidInput, match="shape rule"):
        grid_score(REST, np.zeros(144, bool), 12, 12, TRAJ, R, rule="segments")
    with pytest.raises(InvalidInput, match="removed"):
        grid_score(REST, np.zeros(143, bool), 12, 12, TRAJ, R)
    with pytest.raises(InvalidInput, match="trajectory"):
        grid_score(REST, np.zeros(144, bool), 12, 12, np.zeros((0, 2)), R)


# --------------------------------------------------------------------------- symdiff

SQUARE = np.array([[100, 100], [300, 100], [300, 300], [100, 300]], dtype=float)
LINE = np.array([[50, 200], [530, 200]], dtype=float)


def test_symdiff_closed_shifted_square():
    # Overlap of two 200 x 200 squares shifted by (10, 20): 190 x 180.
    area = symdiff_area(SQUARE, True, SQUARE + [10.0, 20.0])
    assert area == pytest.approx(2 * (200 * 200 - 190 * 180))
    assert symdiff_area(SQUARE, True, SQUARE) == 0.0


def test_symdiff_closed_overshoot_and_bowtie():
    overshoot = np.vstack([SQUARE, [[100, 100], [120, 100]]])  # retraces part of the first edge
    assert symdiff_area(SQUARE, True, overshoot) == pytest.approx(0.0, abs=1e-9)
    bowtie = np.array([[100, 100], [300, 300], [300, 100], [100, 300]], dtype=float)
    # Both lobes (triangles of area 10000 each) count: symdiff = 40000 - 20000.
    assert symdiff_area(SQUARE, True, bowtie) == pytest.approx(20000.0)


def test_symdiff_empty_cut_is_ideal_area():
    for cut in (np.zeros((0, 2)), [], [[150.0, 150.0]]):
        assert symdiff_area(SQUARE, True, cut) == pytest.approx(40000.0)
        assert symdiff_area(LINE, False, cut) == pytest.approx(480 * 150)


@pytest.mark.parametrize("d", [0.0, 5.0, -7.0, 30.0])
def test_symdiff_open_offset_line(d):
    assert symdiff_area(LINE, False, LINE + [0.0, d]) == pytest.approx(480 * abs(d))


def test_symdiff_open_short_reversed_cut_is_extended():
    cut = np.array([[480, 203], [100, 203]], dtype=float)  # inside the sheet, other direction
    assert symdiff_area(LINE, False, cut) == pytest.approx(480 * 3)


def test_symdiff_open_corner_and_self_crossing():
    corner = np.array([[50, 130], [130, 50]], dtype=float)
    assert symdiff_area(corner, False, []) == pytest.approx(80 * 80 / 2)
    # Crosses itself at (250, 200): the side below plus the small loop (parity of crossings).
    hook = np.array([[50, 200], [300, 200], [300, 250], [250, 250], [250, 150], [530, 150]], dtype=float)
    assert symdiff_area(hook, False, []) == pytest.approx(200 * 150 + 280 * 100 + 50 * 50)
    assert symdiff_area(hook, False, hook) == pytest.approx(0.0, abs=1e-6)


def test_symdiff_rejects_bad_input():
    with pytest.raises(InvalidInput):
        symdiff_area(np.array([[np.nan, 1.0], [2.0, 3.0]]), True, SQUARE)
    with pytest.raises(InvalidInput, match="does not cross"):
        symdiff_area(np.array([[600.0, 10.0], [700.0, 10.0]]), False, [])  # prolonged, still misses


# --------------------------------------------------------------------------- improvement


def test_improvement_sign_and_zero_case():
    assert improvement(-20.0, -40.0) == pytest.approx(0.5)
    assert improvement(-60.0, -40.0) == pytest.approx(-0.5)
    assert improvement(10.0, 20.0) == pytest.approx(-0.5)
    assert improvement(0.0, 0.0) == 0.0
    assert math.isnan(improvement(-5.0, 0.0))


def test_a_leak_is_flagged_and_never_rewarded():
    """Corner points only: the shape band is four 2 x 2 blocks (16 cells) with gaps, so with nothing cut the
    128 free cells are one region: both fills find all of it (newin = newout = 128), inside = 0,
    outside = 128, extra = cut XOR shape = the 16 uncut shape cells, and the plain formula gives
    -score = -((0 - 128) + (128 - 128) + 16) = +112, a reward for a cut that separated nothing.
    It is flagged and scored the 2017 penalty instead."""
    from benchmark.core.metrics import LEAK_SCORE

    corners = traj_of([(3, 3), (3, 8), (8, 8), (8, 3), (3, 3)])
    p = parts(np.zeros(144, dtype=bool), corners, "points")
    assert (p.shape, p.inside, p.outside, p.newin, p.newout, p.extra) == (16, 0, 128, 128, 128, 16)
    assert p.raw == 112.0 and p.leak and p.reported == LEAK_SCORE == -600.0
    assert grid_score(unit_rest(12, 12), np.zeros(144, dtype=bool), 12, 12, corners, R) == -600.0


def test_a_closed_cut_does_not_leak():
    # The dense ring band (40 cells) separates the 9 inside cells from the 95 outside ones: no leak.
    p = parts(removed_of(ring_cells()))
    assert not p.leak and (p.newin, p.newout) == (9, 95)
