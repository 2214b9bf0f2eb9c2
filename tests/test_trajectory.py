import math

import numpy as np
import pytest

from benchmark.core.contours import is_loop, make_contour
from benchmark.core.errors import InvalidInput
from benchmark.core.trajectory import (
    build_trajectory,
    halve,
    interpolate,
    reassemble_cut_path,
    scissors_path,
    segment_orders,
    split_segments,
)


def circle(n, start=0.0, r=100.0, c=(290.0, 290.0)):
    """Closed circle of n distinct points, counter-clockwise, first point repeated at the end."""
    a = start + np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    pts = np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], axis=1)
    return np.round(np.concatenate([pts, pts[:1]]), 6)


ZIGZAG = np.array([[0, 0], [1, 1], [2, 2], [1, 3], [0, 4], [1, 5], [2, 6]], dtype=float)


# ---------------------------------------------------------------- resampling


@pytest.mark.parametrize("n", [2, 7, 30])
def test_interpolate_length_endpoints_and_spacing(n):
    pts = np.stack([np.arange(n, dtype=float), np.zeros(n)], axis=1)
    dense = interpolate(pts)
    assert dense.shape == (10 * n, 2)
    np.testing.assert_array_equal(dense[0], pts[0])
    np.testing.assert_allclose(dense[-1], pts[-1])
    # t = linspace(0, n, n) sampled at linspace(0, n, 10 n): even steps of (n - 1) / (10 n - 1)
    np.testing.assert_allclose(np.diff(dense[:, 0]), (n - 1) / (10 * n - 1))


def test_interpolate_passes_through_corner_region_linearly():
    pts = np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 30.0]])
    dense = interpolate(pts, per_point=4)
    assert dense.shape == (12, 2)
    # every sample lies on one of the two legs of the polyline
    on_leg = np.isclose(dense[:, 1], 0.0) | np.isclose(dense[:, 0], 30.0)
    assert on_leg.all()


@pytest.mark.parametrize("bad", [0, -1, 2.5])
def test_interpolate_rejects_bad_per_point(bad):
    with pytest.raises(InvalidInput, match=str(bad)):
        interpolate(ZIGZAG, per_point=bad)


@pytest.mark.parametrize("m", [3, 149, 150, 151, 290, 300, 401])
def test_halve_bound_order_and_ends(m):
    pts = np.stack([np.arange(m, dtype=float), np.zeros(m)], axis=1)
    out = halve(pts)
    assert len(out) <= 150
    if m <= 150:
        np.testing.assert_array_equal(out, pts)
    np.testing.assert_array_equal(out[0], pts[0])
    np.testing.assert_array_equal(out[-1], pts[-1])
    assert np.all(np.diff(out[:, 0]) > 0)  # a subsequence, in order
    if 150 < m <= 300:
        assert len(out) == math.ceil(m / 2)  # one 2017 [::2] pass, same length


def test_halve_rejects_tiny_bound():
    with pytest.raises(InvalidInput, match="max_points 1"):
        halve(ZIGZAG, max_points=1)


def test_is_loop():
    assert is_loop(circle(12))
    assert is_loop([[0, 0], [50, 0], [9.9, 0]])
    assert not is_loop([[0, 0], [50, 0], [10, 0]])
    assert is_loop([[0, 0], [50, 0], [20, 0]], tol=25)


# ---------------------------------------------------------------- segments


def assert_towards_plus_x(segments):
    for seg in segments:
        assert np.all(np.diff(seg.points[:, 0]) >= -1e-9), seg.index


def assert_maps_back(segments, pts):
    for seg in segments:
        np.testing.assert_array_equal(seg.points, pts[seg.indices])


def test_circle_splits_at_leftmost_and_rightmost():
    pts = circle(24)  # starts at the rightmost point, leftmost is index 12
    segs = split_segments(pts, closed=True, towards="+x")
    assert len(segs) == 2
    assert_towards_plus_x(segs)
    assert_maps_back(segs, pts)
    upper, lower = segs
    assert (upper.start, upper.stop, upper.reversed) == (0, 12, True)
    assert (lower.start, lower.stop, lower.reversed) == (12, 24, False)
    # both are notched at the leftmost point and share both split points
    np.testing.assert_array_equal(upper.notch, pts[12])
    np.testing.assert_array_equal(lower.notch, pts[12])
    np.testing.assert_array_equal(upper.points[-1], lower.points[-1])
    assert upper.notch[0] == pts[:, 0].min() and upper.points[-1, 0] == pts[:, 0].max()


def test_loop_merges_pieces_around_the_start_point():
    pts = circle(24, start=np.pi / 2)  # starts at the top: rightmost index 18, leftmost index 6
    segs = split_segments(pts, closed=True, towards="+x")
    assert len(segs) == 2
    assert_towards_plus_x(segs)
    assert_maps_back(segs, pts)
    merged = segs[0]
    assert (merged.start, merged.stop) == (18, 6)  # wraps past the start point
    assert 0 in merged.indices and 24 not in merged.indices  # the exact repeat is dropped
    assert len(merged.points) == 13
    assert (segs[1].start, segs[1].stop) == (6, 18)
    # the same path treated as open is split at the start instead: three pieces
    assert len(split_segments(pts, closed=False, towards="+x")) == 3


def test_open_curve_right_left_right_has_three_segments():
    segs = split_segments(ZIGZAG, closed=False, towards="+x")
    assert [(s.start, s.stop, s.reversed) for s in segs] == [(0, 2, False), (2, 4, True), (4, 6, False)]
    assert_towards_plus_x(segs)
    np.testing.assert_array_equal(segs[1].points, ZIGZAG[[4, 3, 2]])
    np.testing.assert_array_equal(segs[1].notch, [0, 4])


def test_run_of_equal_x_is_one_extremum():
    pts = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [2, 3], [2, 4], [1, 4], [0, 4]], dtype=float)
    segs = split_segments(pts, closed=False, towards="+x")
    assert [(s.start, s.stop) for s in segs] == [(0, 4), (4, 8)]  # split at the middle of the run
    plateau = np.array([[0, 0], [1, 0], [1, 1], [1, 2], [2, 2], [3, 3]], dtype=float)
    assert len(split_segments(plateau, closed=False, towards="+x")) == 1


def test_constant_x_path_is_one_forward_segment():
    pts = np.array([[5, 0], [5, 1], [5, 2]], dtype=float)
    (seg,) = split_segments(pts, closed=False, towards="+x")
    assert not seg.reversed and (seg.start, seg.stop) == (0, 2)


def test_segments_run_towards_minus_x_by_default():
    """The 2017 right-hand arm cuts every segment from an x-maximum to an x-minimum."""
    line = np.array([[0, 0], [5, 1], [10, 2]], dtype=float)  # drawn towards +x
    (seg,) = split_segments(line, closed=False)
    assert seg.reversed and (seg.start, seg.stop) == (0, 2)  # start, stop: the piece in the contour's own order
    np.testing.assert_array_equal(seg.notch, [10, 2])  # the scissors enter at the x-maximum
    segs = split_segments(ZIGZAG, closed=False)
    assert [s.reversed for s in segs] == [True, False, True]  # each piece the other way round from +x
    for seg in segs:
        assert np.all(np.diff(seg.points[:, 0]) <= 1e-9)
    circle_segments = split_segments(circle(24), closed=True)  # starts at the rightmost point
    for seg in circle_segments:
        np.testing.assert_array_equal(seg.notch, circle(24)[0])  # both start at the rightmost point
    with pytest.raises(InvalidInput, match="cut direction"):
        split_segments(line, closed=False, towards="up")


def test_loop_starting_in_flat_run_at_an_extremum():
    # a square, starting in the middle of its right side (x = 2): that side is the maximum
    pts = np.array([[2, 1], [2, 2], [1, 2], [0, 2], [0, 1], [0, 0], [1, 0], [2, 0], [2, 1]], dtype=float)
    segs = split_segments(pts, closed=True, towards="+x")
    assert len(segs) == 2
    assert_towards_plus_x(segs)
    assert [(s.start, s.stop) for s in segs] == [(0, 4), (4, 8)]


# ---------------------------------------------------------------- trajectories


def test_build_trajectory_circle():
    contour = make_contour(1, "c", True, circle(28)[:-1])
    traj = build_trajectory(contour)
    assert traj.closed and traj.dense.shape == (290, 2)
    assert len(traj.points) == 145
    np.testing.assert_array_equal(traj.points[-1], traj.points[0])
    assert traj.n_segments == 2 and traj.notches.shape == (2, 2)
    assert_maps_back(traj.segments, traj.points)
    assert not traj.points.flags.writeable and not traj.segments[0].points.flags.writeable
    assert len(build_trajectory(contour, max_points=40).points) <= 40


def test_segment_orders():
    for n in range(1, 6):
        orders = list(segment_orders(n))
        assert len(orders) == math.factorial(n) == len(set(orders))
        assert orders[0] == tuple(range(n))
    with pytest.raises(InvalidInput, match="0"):
        segment_orders(0)


def test_scissors_path_follows_order():
    traj = build_trajectory(make_contour(16, "z", False, [[50, 100], [200, 150], [120, 300], [400, 400]]))
    assert traj.n_segments == 3
    paths = scissors_path(traj, (2, 0, 1))
    for path, i in zip(paths, (2, 0, 1)):
        assert path is traj.segments[i].points
    with pytest.raises(InvalidInput, match=r"\(0, 0, 1\)"):
        scissors_path(traj, (0, 0, 1))


def test_reassemble_open_curve_matches_contour():
    segs = split_segments(ZIGZAG, closed=False)
    traj = build_trajectory(make_contour(1, "z", False, 60 + 40 * ZIGZAG))
    np.testing.assert_array_equal(reassemble_cut_path({s.index: s.points for s in traj.segments}, traj), traj.points)
    assert len(segs) == traj.n_segments == 3


def test_reassemble_loop_is_rotation_of_contour():
    contour = make_contour(1, "c", True, circle(30, start=np.pi / 2)[:-1])
    traj = build_trajectory(contour)
    cut = reassemble_cut_path({s.index: s.points for s in traj.segments}, traj)
    ring = traj.points[:-1]  # the loop without its repeated start point
    start = traj.segments[0].start
    np.testing.assert_array_equal(cut[:-1], np.roll(ring, -start, axis=0))
    np.testing.assert_array_equal(cut[-1], cut[0])


def test_reassemble_with_uncut_segment_and_bad_keys():
    traj = build_trajectory(make_contour(1, "z", False, 60 + 40 * ZIGZAG))
    paths = {s.index: s.points for s in traj.segments}
    paths[1] = np.zeros((0, 2))
    cut = reassemble_cut_path(paths, traj)
    assert len(cut) == len(traj.segments[0].points) + len(traj.segments[2].points)
    with pytest.raises(InvalidInput, match=r"\[0, 1\]"):
        reassemble_cut_path({0: paths[0], 1: paths[1]}, traj)
