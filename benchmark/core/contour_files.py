"""Contour files: the project's JSON schema and the 2017 design grid, read and written.

File formats read by :func:`load_contours` (detected from the top-level key):

* ``{"contours": [{"id", "name", "closed", "points"}]}``: the project's own,
  points normalised to the sheet, (0, 0) = sim (50, 50), (1, 1) = sim (530, 530).
* ``{"shapes": [{"id", "closed", "points_design_grid", ...}]}``: the 2017 design
  grid, sim xy = 50 + 10 * design xy. Points up to one design cell beyond the
  sheet (the 2017 open curves end on design row 49, sim 540) are moved onto
  the sheet's edge; points further out are rejected.

:func:`dump_contours` writes the project's schema (atomically).
"""

from __future__ import annotations

import json

import numpy as np

from .atomic_io import write_text_atomic
from .contours import SHEET_MAX, SHEET_MIN, SHEET_SPAN, Contour, make_contour
from .errors import InvalidInput

MAX_FILE_BYTES = 16 * 2**20  # read no further: /dev/zero is not a contour file
DESIGN_ORIGIN, DESIGN_CELL = 50.0, 10.0  # 2017 design grid: sim = origin + cell * design


def _field(entry, key: str, kind, where: str, k: int):
    if not isinstance(entry, dict) or key not in entry:
        raise InvalidInput(f"{where}: entry {k} lacks key {key!r}; valid: objects with that key")
    value = entry[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise InvalidInput(f"{where}: entry {k} has {key} {value!r}; valid: {kind.__name__}")
    return value


def _raw_points(entry, key: str, where: str, k: int) -> np.ndarray:
    value = _field(entry, key, list, where, k)
    try:
        pts = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        pts = None
    if pts is None or pts.ndim != 2 or pts.shape[1:] != (2,):
        raise InvalidInput(f"{where}: entry {k} has malformed {key}; valid: a list of [x, y] number pairs")
    return pts


def _read_entries(entries, where: str, key: str, frame: str, to_sheet, name_of) -> list[Contour]:
    """Contours of one file format: ``to_sheet`` maps the file's (n, 2) points to the sheet frame."""
    contours = []
    for k, entry in enumerate(entries):
        cid = _field(entry, "id", int, where, k)
        name = name_of(entry, cid, k)
        closed = _field(entry, "closed", bool, where, k)
        raw = _raw_points(entry, key, where, k)
        contours.append(make_contour(cid, name, closed, to_sheet(raw), where, (frame, raw)))
    return contours


def _own_format(entries, where: str) -> list[Contour]:
    return _read_entries(entries, where, "points", "normalised", lambda raw: SHEET_MIN + SHEET_SPAN * raw,
                         lambda entry, cid, k: _field(entry, "name", str, where, k))


def _design_to_sheet(raw: np.ndarray) -> np.ndarray:
    """Design grid to sheet frame; points at most one design cell off the sheet snap onto its edge."""
    pts = DESIGN_ORIGIN + DESIGN_CELL * raw
    near = (pts >= SHEET_MIN - DESIGN_CELL) & (pts <= SHEET_MAX + DESIGN_CELL)
    return np.where(near, np.clip(pts, SHEET_MIN, SHEET_MAX), pts)


def _design_format(entries, where: str) -> list[Contour]:
    return _read_entries(entries, where, "points_design_grid", "design grid", _design_to_sheet,
                         lambda entry, cid, k: f"design_{cid}")


def load_contours(path) -> dict[int, Contour]:
    """Read a contour file of either format (see the module docstring); {id: Contour}."""
    where = str(path)
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
        if len(raw) > MAX_FILE_BYTES:
            raise InvalidInput(f"{where}: contour file larger than {MAX_FILE_BYTES // 2**20} MiB; valid: a JSON "
                               "contour file (at most 2000 points per contour)")
        data = json.loads(raw.decode("utf-8"))
    except OSError as err:
        raise InvalidInput(f"{where}: cannot read contour file ({err.strerror}); valid: a readable JSON file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise InvalidInput(f"{where}: not valid JSON ({err}); valid: a JSON contour file") from None
    formats = {"contours": _own_format, "shapes": _design_format}
    key = next((k for k in formats if isinstance(data, dict) and k in data), None)
    if key is None or not isinstance(data[key], list):
        raise InvalidInput(
            f"{where}: unknown contour file format; valid: an object with a list under 'contours' or 'shapes'"
        )
    result: dict[int, Contour] = {}
    for contour in formats[key](data[key], where):
        if contour.id in result:
            raise InvalidInput(f"{where}: contour id {contour.id} appears twice; valid: unique ids")
        result[contour.id] = contour
    if not result:
        raise InvalidInput(f"{where}: no contours; valid: at least one entry under {key!r}")
    return result


def dump_contours(contours, path) -> None:
    """Write contours (a dict or an iterable of Contour) in the project's format, atomically."""
    items = contours.values() if isinstance(contours, dict) else contours
    data = {
        "contours": [
            {"id": c.id, "name": c.name, "closed": c.closed, "points": c.normalised.tolist()}
            for c in sorted(items, key=lambda c: c.id)
        ]
    }
    write_text_atomic(path, json.dumps(data, indent=1))
