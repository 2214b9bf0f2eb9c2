import json

import numpy as np
import pytest

from benchmark.core.contour_files import dump_contours, load_contours
from benchmark.core.contours import BUILTIN_CONTOURS, compress_ids, get_contour, is_loop, make_contour, parse_shapes
from benchmark.core.errors import InvalidInput
from benchmark.core.trajectory import build_trajectory

NAMES = {
    1: "circle",
    2: "oval",
    3: "oval_tilted",
    4: "rounded_square",
    5: "egg",
    6: "teardrop",
    7: "heart",
    8: "bean",
    9: "crescent",
    10: "hook",
    11: "diagonal",
    12: "arc",
    13: "s_curve",
    14: "wave",
    15: "hairpin",
    16: "switchback",
    17: "meander",
}


def write(tmp_path, data, name="contours.json"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


# ---------------------------------------------------------------- built-ins


def test_builtin_ids_names_and_kinds():
    assert sorted(BUILTIN_CONTOURS) == list(range(1, 18))
    assert {cid: c.name for cid, c in BUILTIN_CONTOURS.items()} == NAMES
    assert [c.id for c in BUILTIN_CONTOURS.values() if c.closed] == list(range(1, 11))
    for cid, c in BUILTIN_CONTOURS.items():
        assert c.id == cid and get_contour(cid) is c


@pytest.mark.parametrize("cid", range(1, 18))
def test_builtin_geometry(cid):
    c = BUILTIN_CONTOURS[cid]
    pts = c.points
    assert pts.dtype == np.float64 and pts.shape[1] == 2 and 20 <= len(pts) <= 40
    assert not pts.flags.writeable
    assert np.isfinite(pts).all() and pts.min() >= 50 and pts.max() <= 530
    assert c.closed == is_loop(pts)
    if c.closed:
        np.testing.assert_array_equal(pts[0], pts[-1])
        assert pts.min() >= 120 and pts.max() <= 480  # clear of the clipped rows
    else:
        for end in (pts[0], pts[-1]):
            assert end[0] in (50.0, 530.0) or end[1] in (50.0, 530.0)  # on a sheet edge
        inner = pts[1:-1]
        assert np.all((inner > 50) & (inner < 530))


@pytest.mark.parametrize("cid", range(1, 18))
def test_builtin_contours_keep_the_2017_score_meaningful(cid):
    """At 25 x 25 the shape band separates the score's fill seeds: corner (0, 0) and (4, 0) outside,
    the centre cell inside and off the band (otherwise a no-cut sheet would score as cut)."""
    from benchmark.core.config import SheetConfig
    from benchmark.core.metrics import flood_fill, shape_cells
    from benchmark.physics.base import rest_grid

    shape = shape_cells(rest_grid(SheetConfig()), 25, 25, build_trajectory(BUILTIN_CONTOURS[cid]).dense, 10.0)
    outside = flood_fill(~shape, (0, 0))
    assert outside[4, 0] and not outside[12, 12] and not shape[12, 12]


def test_builtin_scissors_steps_are_short():
    # even spacing keeps consecutive scissors positions within about the cut radius (10 units)
    for c in BUILTIN_CONTOURS.values():
        path = build_trajectory(c).points
        assert 100 <= len(path) <= 150
        assert np.hypot(*np.diff(path, axis=0).T).max() < 12, c.name


def test_builtin_segment_counts_are_spread_and_bounded():
    counts = {cid: build_trajectory(c).n_segments for cid, c in BUILTIN_CONTOURS.items()}
    assert all(1 <= n <= 5 for n in counts.values())
    assert all(counts[cid] % 2 == 0 for cid in range(1, 11))  # a loop has paired extrema
    assert sum(n == 1 for n in counts.values()) >= 3
    assert sum(n == 2 for n in counts.values()) >= 3
    assert sum(n >= 3 for n in counts.values()) >= 3


def test_make_contour_closes_loop_once():
    open_pts = [[100, 100], [200, 100], [200, 200]]
    c = make_contour(3, "tri", True, open_pts)
    assert len(c.points) == 4 and c.closed
    again = make_contour(3, "tri", True, c.points)
    assert len(again.points) == 4


# ---------------------------------------------------------------- files


def test_load_own_format_normalised(tmp_path):
    path = write(
        tmp_path,
        {
            "contours": [
                {"id": 4, "name": "tri", "closed": True, "points": [[0.25, 0.25], [0.75, 0.25], [0.5, 0.75]]},
                {"id": 9, "name": "cut", "closed": False, "points": [[0, 0.5], [0.5, 0.6], [1, 0.5]]},
            ]
        },
    )
    loaded = load_contours(path)
    assert sorted(loaded) == [4, 9]
    tri, cut = loaded[4], loaded[9]
    assert (tri.name, tri.closed, cut.name, cut.closed) == ("tri", True, "cut", False)
    np.testing.assert_allclose(tri.points, [[170, 170], [410, 170], [290, 410], [170, 170]])
    np.testing.assert_allclose(cut.points, [[50, 290], [290, 338], [530, 290]])


def test_load_design_grid_format(tmp_path):
    corners = [[0, 0, 0], [50, 0, 0], [0, 50, 0], [50, 50, 0]]
    path = write(
        tmp_path,
        {
            "source": "hand-made",
            "shapes": [
                {
                    "id": 2,
                    "closed": True,
                    "design_grid_corners": corners,
                    "points_design_grid": [[10, 20], [30, 20], [20, 35], [10, 20]],
                },
                {
                    "id": 7,
                    "closed": False,
                    "design_grid_corners": corners,
                    "points_design_grid": [[0, 12], [25, 30], [49, 49]],
                },
            ],
        },
    )
    loaded = load_contours(path)
    assert loaded[2].name == "design_2" and loaded[2].closed
    np.testing.assert_allclose(loaded[2].points, [[150, 250], [350, 250], [250, 400], [150, 250]])
    # a point one design cell beyond the sheet (sim 540) is moved onto the edge
    np.testing.assert_allclose(loaded[7].points, [[50, 170], [300, 350], [530, 530]])


def test_round_trip_builtins(tmp_path):
    path = tmp_path / "builtins.json"
    dump_contours(BUILTIN_CONTOURS, path)
    assert [p.name for p in tmp_path.iterdir()] == ["builtins.json"]  # no temporary file left
    loaded = load_contours(path)
    assert sorted(loaded) == sorted(BUILTIN_CONTOURS)
    for cid, c in BUILTIN_CONTOURS.items():
        back = loaded[cid]
        assert (back.name, back.closed) == (c.name, c.closed)
        assert back.points.shape == c.points.shape
        np.testing.assert_allclose(back.points, c.points, atol=1e-9)
        assert build_trajectory(back).n_segments == build_trajectory(c).n_segments


def own(points, closed=False, cid=5):
    return {"contours": [{"id": cid, "name": "x", "closed": closed, "points": points}]}


@pytest.mark.parametrize(
    "data, expected",
    [
        (
            own([[0.1, 0.1], [1.5, 0.2], [0.9, 0.9]]),
            r"contour 5: point 1 \(1\.5, 0\.2\) normalised = \(770, 146\) sim is outside.*\[50, 530\]",
        ),
        (own([[0.1, 0.1], [0.5, -0.25], [0.9, 0.9]]), r"point 1 \(0\.5, -0\.25\) normalised = \(290, -70\) sim"),
        (own([[0.1, 0.1], [0.9, 0.9]]), r"contour 5: 2 points; valid: at least 3"),
        (
            '{"contours": [{"id": 5, "name": "x", "closed": false, "points": [[0.1, 0.1], [NaN, 0.5], [0.9, 0.9]]}]}',
            r"point 1 \(nan, 0\.5\) normalised = \(nan, 290\) sim",
        ),
        (own([[0.1, 0.1], [0.5, 0.9], [0.11, 0.1]]), r"open, but its ends are 4\.8 units apart"),
        ('{"contours": [', r"not valid JSON"),
        ({"polygons": []}, r"unknown contour file format"),
        ([1, 2], r"unknown contour file format"),
        ({"contours": [{"id": 1, "closed": True, "points": [[0, 0]]}]}, r"entry 0 lacks key 'name'"),
        ({"contours": [{"id": "1", "name": "a", "closed": True, "points": []}]}, r"entry 0 has id '1'; valid: int"),
        (own([[0.1, 0.1], [0.2], [0.9, 0.9]]), r"malformed points"),
        ({"contours": own([[0, 0.5], [0.5, 0.5], [1, 0.5]])["contours"] * 2}, r"contour id 5 appears twice"),
        ({"contours": []}, r"no contours"),
        (
            {"shapes": [{"id": 3, "closed": False, "points_design_grid": [[0, 10], [25, 20], [51, 30]]}]},
            r"contour 3: point 2 \(51, 30\) design grid = \(560, 350\) sim is outside",
        ),
        (
            {"shapes": [{"id": 3, "closed": False, "points": [[0, 10], [25, 20], [40, 30]]}]},
            r"lacks key 'points_design_grid'",
        ),
    ],
)
def test_load_rejects_with_file_and_value(tmp_path, data, expected):
    path = write(tmp_path, data, "bad.json")
    with pytest.raises(InvalidInput, match=expected) as info:
        load_contours(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message


def test_load_missing_file(tmp_path):
    with pytest.raises(InvalidInput, match="nope.json: cannot read"):
        load_contours(tmp_path / "nope.json")


def test_make_contour_rejects_inf_in_sheet_frame():
    with pytest.raises(InvalidInput, match=r"contour 8: point 0 \(inf, 100\)"):
        make_contour(8, "x", False, [[np.inf, 100], [200, 200], [300, 300]])


# ---------------------------------------------------------------- shape specs


@pytest.mark.parametrize(
    "spec, ids",
    [
        ("1-17", list(range(1, 18))),
        ("3", [3]),
        ("1,4,7-9", [1, 4, 7, 8, 9]),
        (" 2 , 5-6 ", [2, 5, 6]),
        ("9,2,9,1-3", [9, 2, 1, 3]),
    ],
)
def test_parse_shapes(spec, ids):
    assert parse_shapes(spec, BUILTIN_CONTOURS) == ids


@pytest.mark.parametrize(
    "spec, expected",
    [
        ("99", r"^unknown shape 99; valid choices: 1-17$"),
        ("15-18", r"unknown shape 18; valid choices: 1-17"),
        ("a", r"invalid shape spec 'a'.*1-17"),
        ("5-3", r"invalid shape range '5-3'"),
        ("", r"invalid shape spec ''"),
        ("1,,2", r"invalid shape spec '1,,2'"),
    ],
)
def test_parse_shapes_errors(spec, expected):
    with pytest.raises(InvalidInput, match=expected):
        parse_shapes(spec, BUILTIN_CONTOURS)


def test_parse_shapes_custom_set_and_compression():
    available = {i: BUILTIN_CONTOURS[i] for i in (1, 2, 5, 7, 8, 9)}
    assert compress_ids(available) == "1-2,5,7-9"
    with pytest.raises(InvalidInput, match=r"unknown shape 3; valid choices: 1-2,5,7-9"):
        parse_shapes("1-3", available)
    with pytest.raises(InvalidInput, match=r"unknown shape 4"):
        get_contour(4, available)
