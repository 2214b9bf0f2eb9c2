"""Index maps between the sheet's row-major vertices and a compiled MuJoCo gauze model.

flexcomp numbers grid points column-major and gives bodies only to unclipped
points; the backend works on the sheet numbering (vertex ``i * cols + j`` is
row i, col j). :class:`SheetLayout` holds every array the backend needs to go
between the two without Python loops at run time.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from benchmark.core.config import SheetConfig

from .base import clip_mask, rest_grid
from .mujoco_model import FLEX_NAME, PINCH_BODY, SCALE, SCISSORS_BODY, body_name, pinch_eq_name


@dataclass(frozen=True)
class SheetLayout:
    """Arrays indexed by sheet vertex (N,), flex edge (E,) or flex element (T,).

    Attributes:
        flex_vert: (N,) flex vertex id of each sheet vertex.
        body: (N,) body id, 0 (world) for clipped vertices.
        free: (N,) bool, vertex has its own body (not clipped).
        qpos_index: (F, 3) qpos addresses of the x, y, z slides of the free vertices (in ``free`` order);
            the same numbers index qvel, each body having three slide joints and nothing else.
        base: (N, 3) float64, sim units, position of each vertex at qpos = 0 (the rest grid).
        edges: (E, 2) sheet vertices of each flex edge, in flex edge order.
        edge_owner: (E,) the endpoint with the larger row-major index ("owns" the edge, as in the 2017 mesh).
        own_edge: (N, 2) edge id of the spring each vertex owns, -1 where it owns none: column 0 to the
            previous row (the `spring` backend's slot 0), column 1 to the previous column (slot 1).
        diagonal: (E,) bool, the edge is a cell diagonal that flexcomp's triangulation adds; the 2017 mesh
            has no such spring, so diagonals carry no constraint (the others are the 2017 springs).
        diagonal_ids: (D,) edge ids of the diagonals.
        diagonal_cell: (D, 4) edge ids of the four springs around each diagonal's cell.
        elem_edges: (T, 3) flex edge ids of each triangle.
        elem_verts: (T, 3) flex vertex ids of each triangle as compiled (``flex_elem``).
        pinch_eq: (N,) id of the connect equality joining a vertex to the pinch, -1 for clipped vertices.
        vertex_mass: (N,) kg, 0 for clipped vertices.
    """

    flex_vert: np.ndarray
    body: np.ndarray
    free: np.ndarray
    qpos_index: np.ndarray
    base: np.ndarray
    edges: np.ndarray
    edge_owner: np.ndarray
    own_edge: np.ndarray
    diagonal: np.ndarray
    diagonal_ids: np.ndarray
    diagonal_cell: np.ndarray
    elem_edges: np.ndarray
    elem_verts: np.ndarray
    pinch_eq: np.ndarray
    vertex_mass: np.ndarray
    edge_adr: int
    elem_adr: int
    pinch_mocap: int
    scissors_mocap: int
    scissors_site: int
    pinch_site: int

    @property
    def n_edges(self) -> int:
        return len(self.edges)


def _flex_vertex_of_sheet(model: mujoco.MjModel, config: SheetConfig, flex: int) -> np.ndarray:
    """Match flex vertices to sheet vertices by their rest positions (exact up to rounding)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_flex(model, data)
    adr, num = model.flex_vertadr[flex], model.flex_vertnum[flex]
    xyz = data.flexvert_xpos[adr : adr + num] / SCALE
    col = np.rint((xyz[:, 0] - config.origin) / config.spacing_x).astype(int)
    row = np.rint((xyz[:, 1] - config.origin) / config.spacing_y).astype(int)
    sheet = row * config.cols + col
    order = np.empty(config.n_vertices, dtype=int)
    order[sheet] = np.arange(num)
    if num != config.n_vertices or len(np.unique(sheet)) != num:
        raise RuntimeError("flexcomp grid does not match the sheet's rest grid")
    return order


def owned_springs(layout: SheetLayout, intact: np.ndarray) -> np.ndarray:
    """(N, 2) bool, the springs each vertex still owns (the `spring` backend's ``own``) from an (E,) intact mask."""
    has = layout.own_edge >= 0
    return has & intact[np.where(has, layout.own_edge, 0)]


def _own_edges(edges: np.ndarray, diagonal: np.ndarray, n: int, cols: int) -> np.ndarray:
    """(N, 2) edge id of each vertex's slot-0 (previous row) and slot-1 (previous column) spring, -1 if none."""
    own_edge = np.full((n, 2), -1, dtype=int)
    springs = np.flatnonzero(~diagonal)
    owner = edges[springs].max(axis=1)
    slot = (edges[springs].min(axis=1) // cols == owner // cols).astype(int)  # same row: the left spring
    own_edge[owner, slot] = springs
    return own_edge


def _diagonal_cells(edges: np.ndarray, cols: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Find the cell diagonals among the edges and, for each, the four springs bounding its cell."""
    rows_of, cols_of = np.divmod(edges, cols)
    diagonal = (rows_of[:, 0] != rows_of[:, 1]) & (cols_of[:, 0] != cols_of[:, 1])
    edge_id = {(int(a), int(b)): e for e, (a, b) in enumerate(np.sort(edges, axis=1))}
    diagonal_ids = np.flatnonzero(diagonal)
    cells = np.empty((len(diagonal_ids), 4), dtype=int)
    for k, e in enumerate(diagonal_ids):
        r0, r1 = sorted(rows_of[e])
        c0, c1 = sorted(cols_of[e])
        corner = [[r * cols + c for c in (c0, c1)] for r in (r0, r1)]
        sides = [corner[0], corner[1], [corner[0][0], corner[1][0]], [corner[0][1], corner[1][1]]]
        cells[k] = [edge_id[(a, b)] for a, b in sides]
    return diagonal, diagonal_ids, cells


def build_layout(model: mujoco.MjModel, config: SheetConfig) -> SheetLayout:
    """Derive every index map of ``model`` (compiled by :func:`mujoco_model.compile_model` for ``config``)."""
    name = mujoco.mjtObj
    flex = mujoco.mj_name2id(model, name.mjOBJ_FLEX, FLEX_NAME)
    flex_vert = _flex_vertex_of_sheet(model, config, flex)
    clipped = clip_mask(config)
    n = config.n_vertices
    body = np.zeros(n, dtype=int)
    pinch_eq = np.full(n, -1, dtype=int)
    for v in np.flatnonzero(~clipped):
        body[v] = mujoco.mj_name2id(model, name.mjOBJ_BODY, body_name(config, v))
        pinch_eq[v] = mujoco.mj_name2id(model, name.mjOBJ_EQUALITY, pinch_eq_name(config, v))
    vadr = model.flex_vertadr[flex]
    if not np.array_equal(model.flex_vertbodyid[vadr + flex_vert], body):
        raise RuntimeError("flex vertex bodies do not follow flexcomp's naming")
    free = ~clipped
    jnt = model.body_jntadr[body[free]]
    qpos_index = model.jnt_qposadr[jnt[:, None] + np.arange(3)]
    compiled = np.zeros((n, 3))
    compiled[free] = model.body_pos[body[free]] / SCALE
    compiled[clipped] = model.flex_vert[vadr + flex_vert[clipped]] / SCALE
    base = rest_grid(config)  # exact rest; the compiled positions differ by rounding only
    if np.abs(compiled - base).max() > 1e-6:
        raise RuntimeError("compiled flex vertices are not at the sheet's rest positions")

    sheet_of_flex = np.empty(n, dtype=int)
    sheet_of_flex[flex_vert] = np.arange(n)
    eadr, enum = model.flex_edgeadr[flex], model.flex_edgenum[flex]
    edges = sheet_of_flex[model.flex_edge[eadr : eadr + enum]]
    tnum = model.flex_elemnum[flex]
    dataadr = model.flex_elemdataadr[flex]
    elem_verts = model.flex_elem[dataadr : dataadr + 3 * tnum].reshape(tnum, 3).copy()
    diagonal, diagonal_ids, diagonal_cell = _diagonal_cells(edges, config.cols)
    edgeadr = model.flex_elemedgeadr[flex]
    elem_edges = model.flex_elemedge[edgeadr : edgeadr + 3 * tnum].reshape(tnum, 3).copy()
    return SheetLayout(
        flex_vert=flex_vert, body=body, free=free, qpos_index=qpos_index, base=base,
        edges=edges, edge_owner=edges.max(axis=1), own_edge=_own_edges(edges, diagonal, n, config.cols),
        diagonal=diagonal, diagonal_ids=diagonal_ids,
        diagonal_cell=diagonal_cell, elem_edges=elem_edges, elem_verts=elem_verts,
        pinch_eq=pinch_eq, vertex_mass=np.where(free, model.body_mass[body], 0.0),
        edge_adr=int(eadr), elem_adr=int(dataadr),
        pinch_mocap=int(model.body_mocapid[mujoco.mj_name2id(model, name.mjOBJ_BODY, PINCH_BODY)]),
        scissors_mocap=int(model.body_mocapid[mujoco.mj_name2id(model, name.mjOBJ_BODY, SCISSORS_BODY)]),
        scissors_site=int(mujoco.mj_name2id(model, name.mjOBJ_SITE, SCISSORS_BODY)),
        pinch_site=int(mujoco.mj_name2id(model, name.mjOBJ_SITE, PINCH_BODY)),
    )  # fmt: skip
