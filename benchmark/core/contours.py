"""Contours to cut: the :class:`Contour` type, the loop rule and the project's 17 built-ins.

A :class:`Contour` holds its points in the sheet frame (sim units, x, y in
[50, 530], independent of the mesh resolution). Convention: a closed contour's
points end with a copy of the first point (the loop is closed explicitly, as in
the 2017 point files), so ``closed`` always equals the 2017 loop rule "first and
last points less than 10 units apart"; an open contour's ends are 10 or more
units apart. Ids 1-10 of the built-ins are closed, ids 11-17 are open curves
from one edge of the sheet to an edge (the left edge x = 50 or the bottom and top
edges y = 50, 530).

The contour files (the project's schema and the 2017 design grid) are read and
written by :mod:`benchmark.core.contour_files`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SheetConfig
from .errors import InvalidInput

SHEET_MIN = SheetConfig().sheet_min  # 50: the frame does not change with mesh resolution
SHEET_MAX = SheetConfig().sheet_max  # 530
SHEET_SPAN = SHEET_MAX - SHEET_MIN
MIN_POINTS = 3
MAX_POINTS = 2000  # 20,000 dense trajectory points; a longer contour is refused, not slowly cut
LOOP_TOL = 10.0  # sim units: a contour is a loop when its end points are closer than this (2017 rule)


def is_loop(points, tol: float = LOOP_TOL) -> bool:
    """The 2017 rule: a contour is a loop when its first and last points are < tol apart."""
    pts = np.asarray(points, dtype=np.float64)
    return bool(np.hypot(*(pts[0] - pts[-1])) < tol)


@dataclass(frozen=True, eq=False)
class Contour:
    """A contour to cut. ``points``: (n, 2) float64, read-only, sheet frame, sim units."""

    id: int
    name: str
    closed: bool
    points: np.ndarray

    @property
    def normalised(self) -> np.ndarray:
        """(n, 2) points in normalised sheet coordinates, [0, 1]^2."""
        return (self.points - SHEET_MIN) / SHEET_SPAN


def make_contour(cid: int, name: str, closed: bool, points, where: str = "", source=None) -> Contour:
    """Validate sim-frame points and build a Contour; a closed one gets its first point repeated at the end.

    Raises InvalidInput, prefixed by ``where`` (e.g. a file name), for fewer than 3
    points, non-finite or off-sheet points, or an open contour whose ends form a loop.
    ``source = (frame name, (n, 2) file values)`` adds a bad point's file value to the message.
    """
    prefix = f"{where}: " if where else ""
    if isinstance(cid, bool) or not isinstance(cid, (int, np.integer)) or cid < 1:
        raise InvalidInput(f"{prefix}contour id {cid!r}; valid: integers >= 1")
    if len(points) > MAX_POINTS:
        raise InvalidInput(f"{prefix}contour {cid}: {len(points)} points; valid: at most {MAX_POINTS} "
                           "(resample the contour: the scissors path is resampled to 10 points per point)")
    pts = np.array(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InvalidInput(f"{prefix}contour {cid}: points of shape {pts.shape}; valid: a list of [x, y] pairs")
    if len(pts) < MIN_POINTS:
        raise InvalidInput(f"{prefix}contour {cid}: {len(pts)} points; valid: at least {MIN_POINTS}")
    bad = ~np.isfinite(pts).all(axis=1) | ((pts < SHEET_MIN) | (pts > SHEET_MAX)).any(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        shown = f"({pts[k, 0]:g}, {pts[k, 1]:g})"
        if source is not None:
            shown = f"({source[1][k, 0]:g}, {source[1][k, 1]:g}) {source[0]} = {shown} sim"
        raise InvalidInput(
            f"{prefix}contour {cid}: point {k} {shown} is outside the sheet; "
            f"valid: finite x, y in [{SHEET_MIN:g}, {SHEET_MAX:g}] (sim units)"
        )
    if closed and not np.array_equal(pts[0], pts[-1]):
        pts = np.concatenate([pts, pts[:1]])
    if not closed and is_loop(pts):
        gap = float(np.hypot(*(pts[0] - pts[-1])))
        raise InvalidInput(
            f"{prefix}contour {cid}: open, but its ends are {gap:g} units apart (a loop); "
            f"valid: closed, or ends at least {LOOP_TOL:g} units apart"
        )
    pts.setflags(write=False)
    return Contour(id=int(cid), name=str(name), closed=bool(closed), points=pts)


# ---------------------------------------------------------------- built-ins
# Each shape is drawn densely from a parametric formula, as one or more pieces
# (split at sharp corners so that the corners stay exact), then resampled to
# points evenly spaced in arc length: the 2017 resampling is even in the point
# index, so even points give an even scissors path (steps under 10 units, the
# cut radius). Closed shapes sit inside [120, 460]^2; open curves run from one
# edge of the sheet to an edge (the hairpin from x = 50 back to x = 50).

DENSE = 721  # samples per parametric piece before the even resampling


def _resample(curve: np.ndarray, n: int) -> np.ndarray:
    """n points evenly spaced in arc length along a (k, 2) polyline, both ends kept."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(curve, axis=0).T))])
    u = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(u, s, curve[:, 0]), np.interp(u, s, curve[:, 1])], axis=1)


def _even(pieces, n: int, closed: bool) -> np.ndarray:
    """n points along consecutive pieces, intervals shared out by piece length.

    For a closed shape the last piece ends at the first point, which is left out
    (make_contour repeats it), so n counts that repeat.
    """
    lengths = np.array([np.hypot(*np.diff(p, axis=0).T).sum() for p in pieces])
    share = (n - 1) * lengths / lengths.sum()
    counts = np.maximum(1, np.floor(share).astype(int))
    for i in np.argsort(counts - share)[: n - 1 - counts.sum()]:
        counts[i] += 1  # largest remainders first
    parts = [_resample(p, k + 1)[(1 if i else 0) :] for i, (p, k) in enumerate(zip(pieces, counts))]
    points = np.concatenate(parts)
    return points[:-1] if closed else points


def _t(a0: float = 0.0, a1: float = 2 * np.pi) -> np.ndarray:
    return np.linspace(a0, a1, DENSE)


def _xy(x, y, centre=(290.0, 290.0)) -> np.ndarray:
    return np.stack([np.asarray(x, dtype=float) + centre[0], np.asarray(y, dtype=float) + centre[1]], axis=1)


def _rotate(xy: np.ndarray, degrees: float, centre=(290.0, 290.0)) -> np.ndarray:
    a = np.radians(degrees)
    turn = np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]])
    return (xy - centre) @ turn + centre


def _arc(cx, cy, r, a0, a1, n=DENSE) -> np.ndarray:
    a = np.radians(np.linspace(a0, a1, n))
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)


def _circle():
    return [_arc(290, 290, 130, 0, 360)]  # starts at the rightmost point, an x-extremum


def _oval():
    t = _t(np.pi / 2, 2.5 * np.pi)
    return [_xy(165 * np.cos(t), 100 * np.sin(t))]


def _oval_tilted():
    t = _t(np.radians(200), np.radians(560))
    return [_rotate(_xy(160 * np.cos(t), 85 * np.sin(t)), 35)]


def _rounded_square():
    lo, hi, r = 170.0, 410.0, 50.0  # straight sides at exactly x = 170 and x = 410
    corners = ((hi - r, hi - r, 0), (lo + r, hi - r, 90), (lo + r, lo + r, 180), (hi - r, lo + r, 270))
    ring = np.concatenate([_arc(cx, cy, r, a, a + 90, 60) for cx, cy, a in corners])
    start = 290.0, hi  # the middle of the top side
    return [np.concatenate([[start], ring[60:], ring[:60], [start]])]


def _egg():
    t = _t(-np.pi / 2, 1.5 * np.pi)
    return [_xy(115 * np.cos(t) * (1 + 0.18 * np.sin(t)), 150 * np.sin(t))]


def _teardrop():
    t = _t()  # t = 0 is the tip
    return [_rotate(_xy(150 * np.sin(t) * np.sin(t / 2), 165 * np.cos(t), (290, 295)), -25, (290, 295))]


def _heart():
    def piece(t):
        x = 16 * np.sin(t) ** 3
        y = 13 * np.cos(t) - 5 * np.cos(2 * t) - 2 * np.cos(3 * t) - np.cos(4 * t)
        return _xy(9.5 * x, 9.5 * (y + 2.5))

    return [piece(_t(0, np.pi)), piece(_t(np.pi, 2 * np.pi))]  # from the dent to the tip and back


def _bean():
    t = _t(np.pi, 3 * np.pi)
    r = 135 - 55 * np.exp(-(np.angle(np.exp(1j * t)) ** 2) / 0.3)  # a dent facing +x
    return [_xy(r * np.cos(t) + 15, 1.2 * r * np.sin(t))]


def _crescent():
    # Outer disc minus a disc shifted towards +x; the body, 100 units thick on the axis,
    # is centred on the sheet's centre so that the 2017 score's centre cell lies inside it.
    big, small, d, cx = 110.0, 95.0, 85.0, 350.0
    ix = (big**2 - small**2 + d**2) / (2 * d)
    a_out = np.degrees(np.arctan2(np.sqrt(big**2 - ix**2), ix))
    a_in = np.degrees(np.arctan2(np.sqrt(big**2 - ix**2), ix - d))
    return [_arc(cx, 290, big, a_out, 360 - a_out), _arc(cx + d, 290, small, 360 - a_in, a_in)]


def _hook():
    # A thick J: a stem down through the sheet's centre curling up into a hook; the outline of
    # the stroke buffered by 42 units, so the centre cell of the 2017 score lies inside it.
    from shapely.geometry import LineString

    stroke = np.concatenate([[[290.0, 430.0]], _arc(362, 250, 72, 180, 420, 120)])
    outline = LineString(stroke).buffer(42, quad_segs=32)
    return [np.asarray(outline.exterior.coords)[::-1]]  # counter-clockwise, like the others


def _curve(x_of_v, y_of_v):
    """Open parametric curve, v in [0, 1]."""
    v = np.linspace(0.0, 1.0, DENSE)
    return [np.stack([x_of_v(v) + 0.0 * v, y_of_v(v) + 0.0 * v], axis=1)]


# Open curves run from sheet edge to sheet edge through the sagging middle of the sheet, and keep
# the 2017 score meaningful: its fills seed at the corner (50, 50), at (50, 130) and at the centre
# (290, 290), so a curve keeps 40 units clear of all three and leaves the centre on the far side
# from the corner. Curves that end on the clipped rows (y = 50, 530) do so as the 2017 ones did.
# Ends sit on vertex lines: a curve ending midway between two vertices is 10 units from both,
# not strictly within the 2017 radius, and its shape band would leave a gap at the edge.
def _diagonal():  # left edge to the bottom edge
    return _curve(lambda v: 50 + 360 * v, lambda v: 330 - 280 * v)


def _arc_open():  # a quarter ellipse around the corner, left edge to the bottom edge
    a = np.radians(90 - 90 * np.linspace(0.0, 1.0, DENSE))
    return [np.stack([50 + 320 * np.cos(a), 50 + 260 * np.sin(a)], axis=1)]


def _s_curve():  # bottom edge to the top edge, left of the centre
    return _curve(lambda v: 165 + 55 * np.sin(2 * np.pi * v), lambda v: 50 + 480 * v)


def _wave():  # left edge to the bottom edge, with a ripple across the line
    return _curve(lambda v: 50 + 400 * v, lambda v: 350 - 300 * v + 28 * np.sin(3 * np.pi * v))


def _hairpin():  # left edge round the centre back to the left edge
    a = _t(-np.pi / 2, np.pi / 2)
    return [np.stack([SHEET_MIN + 370 * np.cos(a) ** 0.6, 310 + 120 * np.sin(a)], axis=1)]


def _switchback():  # bottom edge to the top edge, turning back twice in x
    return _curve(lambda v: 200 - 50 * v + 50 * np.sin(3 * np.pi * v), lambda v: 50 + 480 * v)


def _meander():  # bottom edge to the top edge, four turns
    return _curve(lambda v: 170 + 45 * np.sin(4 * np.pi * v), lambda v: 50 + 480 * v)


_BUILTIN_SPECS = (  # id, name, closed, shape, number of points (a closed one's repeat included)
    (1, "circle", True, _circle, 30),
    (2, "oval", True, _oval, 30),
    (3, "oval_tilted", True, _oval_tilted, 28),
    (4, "rounded_square", True, _rounded_square, 30),
    (5, "egg", True, _egg, 28),
    (6, "teardrop", True, _teardrop, 28),
    (7, "heart", True, _heart, 30),
    (8, "bean", True, _bean, 30),
    (9, "crescent", True, _crescent, 30),
    (10, "hook", True, _hook, 30),
    (11, "diagonal", False, _diagonal, 20),
    (12, "arc", False, _arc_open, 22),
    (13, "s_curve", False, _s_curve, 24),
    (14, "wave", False, _wave, 26),
    (15, "hairpin", False, _hairpin, 28),
    (16, "switchback", False, _switchback, 28),
    (17, "meander", False, _meander, 30),
)

# Rounded to 0.01 units so that mirror-symmetric points share x exactly.
BUILTIN_CONTOURS: dict[int, Contour] = {
    cid: make_contour(cid, name, closed, np.round(_even(shape(), n, closed), 2))
    for cid, name, closed, shape, n in _BUILTIN_SPECS
}


def compress_ids(ids) -> str:
    """'1-3,5,7-8' for [1, 2, 3, 5, 7, 8]."""
    ids = sorted({int(i) for i in ids})
    runs: list[list[int]] = []
    for i in ids:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    return ",".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def get_contour(cid: int, available: dict[int, Contour] | None = None) -> Contour:
    """The contour ``cid`` of ``available`` (default: the built-ins)."""
    available = BUILTIN_CONTOURS if available is None else available
    if cid not in available:
        raise InvalidInput(f"unknown shape {cid!r}; valid choices: {compress_ids(available)}")
    return available[cid]


def parse_shapes(spec: str, available: dict[int, Contour] | None = None) -> list[int]:
    """Ids from a spec like '1-17', '3' or '1,4,7-9', in the given order, without repeats."""
    available = BUILTIN_CONTOURS if available is None else available
    valid = compress_ids(available)
    ids: list[int] = []
    for token in str(spec).split(","):
        lo, sep, hi = token.strip().partition("-")
        try:
            a, b = int(lo), int(hi if sep else lo)
        except ValueError:
            raise InvalidInput(f"invalid shape spec {spec!r}; valid: ids or ranges of {valid}, e.g. 1,4,7-9") from None
        if a > b:
            raise InvalidInput(f"invalid shape range {token.strip()!r}; valid: low-high with low <= high, of {valid}")
        for cid in range(a, b + 1):
            get_contour(cid, available)
            if cid not in ids:
                ids.append(cid)
    return ids
