"""What a frame of an episode shows: a :class:`Snapshot` of the sheet, the cut, the scissors and the pinch.

:func:`snapshot` reads a running :class:`~benchmark.tasks.episode.Episode` into numpy
arrays (no MuJoCo, no Rerun): the sheet's alive triangles, the cut vertices,
the contour as marked on the deformed gauze, the scissors and their path, the
pinch and its displacement, the fiducials, the rest-frame cut path. Recordings
(:mod:`benchmark.media.recording`) and videos (:mod:`benchmark.media`) both draw
snapshots, so they show the same things. Sheet frame, sim units, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from benchmark.core.config import SheetConfig
from benchmark.core.geometry import mesh_triangles, world_points

GAUZE_RGB = (0.93, 0.92, 0.86)  # the flex colour of models/gauze/gauze.xml
CONTOUR_RGB = (0.1, 0.3, 0.95)
SCISSORS_RGB = (0.9, 0.15, 0.1)
PINCH_RGB = (0.1, 0.75, 0.3)
MAX_CONTOUR_POINTS = 512  # longer contours are subsampled to this many points (the video's ribbon capacity)


@dataclass(frozen=True)
class Snapshot:
    """One step of an episode, ready to draw. Sheet frame, sim units, z up.

    Attributes:
        step, n_steps: the step just taken (0-based) and the episode's number of steps.
        positions: (N, 3) vertex positions.
        normals: (N, 3) unit vertex normals of the drawn triangles.
        faces_alive: (T,) bool over :func:`~benchmark.core.geometry.mesh_triangles`: the triangle's three
            vertices are alive (it is drawn).
        cut: (N,) bool, vertices cut by the scissors.
        contour: (K, 3) the contour as marked on the deformed gauze (closed loops repeat the first point).
        contour_rest: (K, 2) the same contour on the rest sheet.
        scissors: (3,) where the scissors are, or None before the first cut.
        scissors_path: (S, 3) where the scissors have been, at the sheet's height when they cut there.
        pinch: (3,) the pinched vertices' centre, or None when nothing is pinched.
        pinch_origin: (3,) where that pinch started (pinch - displacement), or None.
        displacement: (3,) accepted pinch move since the pinch.
        fiducials: (F, 3) the task's fiducial vertices.
        cut_path_rest: list of (k, 2) rest-frame cut paths, one per segment started.
        progress: fraction of the schedule done, in [0, 1].
        rows, cols: mesh resolution (vertex ids are row-major).
    """

    step: int
    n_steps: int
    positions: np.ndarray
    normals: np.ndarray
    faces_alive: np.ndarray
    cut: np.ndarray
    contour: np.ndarray
    contour_rest: np.ndarray
    scissors: np.ndarray | None
    scissors_path: np.ndarray
    pinch: np.ndarray | None
    pinch_origin: np.ndarray | None
    displacement: np.ndarray
    fiducials: np.ndarray
    cut_path_rest: list
    progress: float

    rows: int = 0
    cols: int = 0

    @property
    def triangles(self) -> np.ndarray:
        """(T', 3) vertex ids of the drawn (alive) triangles."""
        return mesh_triangles(self.rows, self.cols)[self.faces_alive]


def faces_alive(rows: int, cols: int, alive: np.ndarray) -> np.ndarray:
    """(T,) bool: the triangles of :func:`~benchmark.core.geometry.mesh_triangles` whose three vertices are alive."""
    return alive[mesh_triangles(rows, cols)].all(axis=1)


def vertex_normals(positions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(N, 3) unit normals: area-weighted mean of the incident triangles' normals, +z where there are none."""
    a, b, c = (positions[triangles[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    n = len(positions)
    ids = triangles.ravel()
    normals = np.column_stack([np.bincount(ids, np.repeat(face[:, d], 3), minlength=n) for d in range(3)])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.where(length > 1e-12, normals / np.maximum(length, 1e-12), np.array([0.0, 0.0, 1.0]))


def marked_points(positions: np.ndarray, config: SheetConfig, rest_xy: np.ndarray) -> np.ndarray:
    """(K, 3) where material points at rest (K, 2) are now: bilinear interpolation of (N, 3) positions."""
    xy = world_points(positions, config, rest_xy)
    # world_points interpolates the first two columns; feeding it z twice interpolates the height.
    z = world_points(np.repeat(positions[:, 2:3], 2, axis=1), config, rest_xy)[:, 0]
    return np.column_stack([xy, z])


def _surface_height(positions: np.ndarray, alive: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """(K,) z of the nearest alive vertex (in xy) under each (K, 2) point."""
    pool = positions[alive] if alive.any() else positions
    d2 = ((xy[:, None, :] - pool[None, :, :2]) ** 2).sum(axis=2)
    return pool[np.argmin(d2, axis=1), 2]


def _contour_rest(episode) -> np.ndarray:
    trajectory = episode.task.trajectory
    dense = np.asarray(trajectory.dense)
    if len(dense) > MAX_CONTOUR_POINTS - 1:
        dense = dense[np.linspace(0, len(dense) - 1, MAX_CONTOUR_POINTS - 1).round().astype(int)]
    return np.vstack([dense, dense[:1]]) if trajectory.closed else dense


def snapshot(episode, state=None, previous: Snapshot | None = None) -> Snapshot:
    """Read a running :class:`~benchmark.tasks.episode.Episode` (after reset, or after a step) into a Snapshot.

    ``previous`` (the snapshot of an earlier step of the same episode) saves recomputing the
    scissors path already known.
    """
    state = state if state is not None else episode.backend.state()
    config = episode.task.config
    pos, alive = state.positions, state.alive
    done = [s.points for s in episode.steps[: episode.t]]
    cut_xy = np.concatenate(done) if done else np.zeros((0, 2))
    known = previous.scissors_path if previous is not None and len(previous.scissors_path) <= len(cut_xy) else None
    known = np.zeros((0, 3)) if known is None else known
    new = cut_xy[len(known):]
    path = np.vstack([known, np.column_stack([new, _surface_height(pos, alive, new)])]) if len(new) else known
    pinch = origin = None
    displacement = np.asarray(episode.backend.pinch_displacement(), dtype=float)
    if state.pinched.any():
        pinch = pos[state.pinched].mean(axis=0)
        origin = pinch - displacement
    rest_contour = _contour_rest(episode)
    faces = faces_alive(state.rows, state.cols, alive)
    paths = getattr(episode, "_paths", {})  # per segment, filled while the episode tracks its cut path
    return Snapshot(
        step=max(episode.t - 1, 0), n_steps=len(episode.steps), positions=pos,
        normals=vertex_normals(pos, mesh_triangles(state.rows, state.cols)[faces]), faces_alive=faces,
        cut=state.cut, rows=state.rows, cols=state.cols,
        contour=marked_points(pos, config, rest_contour), contour_rest=rest_contour,
        scissors=path[-1] if len(path) else None, scissors_path=path, pinch=pinch, pinch_origin=origin,
        displacement=displacement, fiducials=pos[episode.task.fiducial_ids],
        cut_path_rest=[np.asarray(p).reshape(-1, 2) for p in paths.values() if len(p)],
        progress=episode.t / max(len(episode.steps), 1),
    )  # fmt: skip
