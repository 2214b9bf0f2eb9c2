"""Rerun recordings of episodes: one ``.rrd`` file per episode, on a ``step`` timeline.

An :class:`EpisodeRecorder` is an episode observer (``recorder(episode, phase)``
with phase "reset", "step" or "end"; see :meth:`benchmark.tasks.episode.Episode.run`).
Each recorder owns its episode's data and writes its own file (under a
temporary name, renamed when complete), so episodes and worker processes
never share a stream. Rerun is imported when a recorder is created, never by
the rest of the suite.

Step ``k`` of the timeline is the state after policy step ``k`` (0-based), so a
recording has one ``step`` value per policy step. Entities (sheet frame, sim
units, z up):

- ``world/sheet`` the alive triangles as a mesh; ``world/cut_vertices``;
  ``world/contour`` the contour as marked on the deformed gauze;
  ``world/cut_line`` where the scissors have been; ``world/scissors``;
  ``world/pinch`` and ``world/pinch/displacement`` (an arrow from where the
  pinch started); ``world/fiducials``.
- ``top/...`` the same seen from above (x, y; ``top/sheet`` is the alive vertices as points;
  Rerun's 2D views draw +y downwards).
- ``rest/contour`` and ``rest/cut_path`` the contour and the actual cut on the
  rest sheet, the two curves the symmetric-difference metric compares.
- ``metrics/progress`` (fraction of the schedule done), ``metrics/pinch_displacement``
  (norm, sim units), ``metrics/cut_vertices`` and, at the last step, ``metrics/score``.

The file's default blueprint shows the 3D view, the top-down 2D view, the rest
frame view and the time series.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmark.core.atomic_io import check_replaceable
from benchmark.core.errors import InvalidInput

from .snapshot import CONTOUR_RGB, GAUZE_RGB, PINCH_RGB, SCISSORS_RGB, Snapshot, snapshot

APPLICATION_ID = "gauze-tensioning-benchmark"
ENTITIES = ("world/sheet", "world/cut_vertices", "world/contour", "world/cut_line", "world/scissors",
            "world/pinch", "world/pinch/displacement", "world/fiducials", "top/sheet", "top/cut_vertices",
            "top/contour", "top/cut_line", "top/scissors", "top/pinch", "top/fiducials", "rest/contour",
            "rest/cut_path", "metrics/progress", "metrics/pinch_displacement", "metrics/cut_vertices",
            "metrics/score")
FIDUCIAL_RGB = (0.95, 0.65, 0.05)


def _rgb8(rgb) -> list[int]:
    return [round(255 * c) for c in rgb]


def blueprint():
    """The default layout: 3D view | top-down 2D and rest-frame 2D views | time series."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="sheet (3D)"),
            rrb.Vertical(rrb.Spatial2DView(origin="/top", name="top-down"),
                         rrb.Spatial2DView(origin="/rest", name="rest frame: contour vs cut")),
            rrb.TimeSeriesView(origin="/metrics", name="metrics"),
            column_shares=[3, 2, 2],
        ),
        collapse_panels=False,
    )


# entity -> (archetype name, component, colour, radius): the per-step geometry and its fixed look
_GEOMETRY = {
    "world/cut_vertices": ("Points3D", "positions", SCISSORS_RGB, 2.0),
    "world/contour": ("LineStrips3D", "strips", CONTOUR_RGB, 0.8),
    "world/cut_line": ("LineStrips3D", "strips", SCISSORS_RGB, 1.0),
    "world/scissors": ("Points3D", "positions", SCISSORS_RGB, 4.0),
    "world/pinch": ("Points3D", "positions", PINCH_RGB, 6.0),
    "world/fiducials": ("Points3D", "positions", FIDUCIAL_RGB, 3.0),
    "top/sheet": ("Points2D", "positions", GAUZE_RGB, 1.5),
    "top/cut_vertices": ("Points2D", "positions", SCISSORS_RGB, 2.0),
    "top/contour": ("LineStrips2D", "strips", CONTOUR_RGB, 0.8),
    "top/cut_line": ("LineStrips2D", "strips", SCISSORS_RGB, 1.0),
    "top/scissors": ("Points2D", "positions", SCISSORS_RGB, 4.0),
    "top/pinch": ("Points2D", "positions", PINCH_RGB, 6.0),
    "top/fiducials": ("Points2D", "positions", FIDUCIAL_RGB, 3.0),
    "rest/cut_path": ("LineStrips2D", "strips", SCISSORS_RGB, 1.0),
}
_SERIES = {"progress": (0.2, 0.5, 0.9), "pinch_displacement": PINCH_RGB, "cut_vertices": SCISSORS_RGB,
           "score": (0.4, 0.4, 0.4)}


def _geometry(snap: Snapshot) -> dict[str, list | np.ndarray]:
    """Per-entity data of one step: (k, D) point arrays, or lists of strips."""
    pos = snap.positions
    cut = pos[snap.cut]
    path = snap.scissors_path
    strip = [path] if len(path) > 1 else []
    scissors = np.zeros((0, 3)) if snap.scissors is None else snap.scissors[None]
    pinch = np.zeros((0, 3)) if snap.pinch is None else snap.pinch[None]
    alive = np.zeros(len(pos), dtype=bool)
    alive[snap.triangles.ravel()] = True
    return {
        "world/cut_vertices": cut, "world/contour": [snap.contour], "world/cut_line": strip,
        "world/scissors": scissors, "world/pinch": pinch, "world/fiducials": snap.fiducials,
        "top/sheet": pos[alive, :2], "top/cut_vertices": cut[:, :2], "top/contour": [snap.contour[:, :2]],
        "top/cut_line": [s[:, :2] for s in strip], "top/scissors": scissors[:, :2], "top/pinch": pinch[:, :2],
        "top/fiducials": snap.fiducials[:, :2], "rest/cut_path": list(snap.cut_path_rest),
    }  # fmt: skip


_BLUEPRINT: list[bytes] = []  # this process's default blueprint as .rbl bytes, made once


def _blueprint_bytes() -> bytes:
    """The default blueprint as the bytes of an .rbl file."""
    import tempfile

    if not _BLUEPRINT:
        with tempfile.TemporaryDirectory(prefix="gauze-blueprint-") as folder:
            blueprint().save(APPLICATION_ID, Path(folder) / "default.rbl")
            _BLUEPRINT.append((Path(folder) / "default.rbl").read_bytes())
    return _BLUEPRINT[0]


def _rerun_cli() -> list[str]:
    """The ``rerun`` binary shipped in rerun-sdk (called directly: no Python start-up), else ``python -m rerun_cli``."""
    import importlib.util
    import sys

    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        binary = Path(spec.origin).parent / ("rerun.exe" if sys.platform.startswith("win") else "rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return [str(binary)]
    return [sys.executable, "-m", "rerun_cli"]


def _merge_blueprint(recording: Path, out: Path) -> None:
    """Write ``out``: a recording merged with the default blueprint by ``rerun rrd merge`` (the CLI of rerun-sdk)."""
    import subprocess

    command = [*_rerun_cli(), "rrd", "merge", "-o", str(out)]  # reads the concatenated streams from stdin
    done = subprocess.run(command, input=recording.read_bytes() + _blueprint_bytes(), capture_output=True,
                          timeout=300, check=False, env=dict(os.environ, RUST_LOG="error"))
    if done.returncode != 0 or not out.exists():
        lines = [line for line in done.stderr.decode(errors="replace").splitlines() if line.strip()]
        raise RuntimeError(f"rerun rrd merge failed: {lines[-1] if lines else done.returncode}")


class EpisodeRecorder:
    """Writes one episode to ``path`` (.rrd); an episode observer.

    Steps are buffered as columns and turned into Rerun chunks (``rerun.chunk``),
    one per entity, written when the episode ends (also after an abort, through
    :meth:`close`) and merged with the default blueprint. The chunk API is used
    rather than one ``rr.RecordingStream`` per episode because, in rerun-sdk
    0.41, every RecordingStream keeps several MB alive after it is disconnected
    (measured: ~5 MB per recorded 25 x 25 episode), which a long run with
    ``--record`` cannot afford; chunks are freed with the recorder. Nothing is
    global, so every worker process writes its own files.

    Args:
        path: the recording file; its folder must exist and be writable.
        name: the recording id shown in the viewer (unique per episode).
        with_blueprint: merge the default blueprint into the file (a subprocess, ~50 ms).
    """

    def __init__(self, path: str | Path, name: str | None = None, flush_every: int = 128,
                 with_blueprint: bool = True):
        import rerun as rr
        from rerun.chunk import Chunk

        self._rr, self._chunk = rr, Chunk
        self.path = check_replaceable(path)
        self._tmp = self.path.with_name(f".{self.path.name}.part")
        self.name = name or self.path.stem
        self.flush_every = flush_every
        self.with_blueprint = with_blueprint
        self._chunks: list = []
        self._started = False
        self._last: Snapshot | None = None
        self._clear()
        self.steps = 0
        self.closed = False

    def _clear(self) -> None:
        self._times: list[int] = []
        self._rows: dict[str, list] = {entity: [] for entity in _GEOMETRY}
        self._mesh: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._arrows: list[tuple[np.ndarray, np.ndarray]] = []
        self._scalars: dict[str, list[float]] = {name: [] for name in ("progress", "pinch_displacement",
                                                                         "cut_vertices")}

    def __call__(self, episode, phase: str, snap: Snapshot | None = None) -> None:
        if self.closed:
            return
        if phase == "reset":
            self.start(episode)
        elif phase == "step":
            self.add_step(snap if snap is not None else snapshot(episode, previous=self._last))
        elif phase == "end":
            self.log_score(episode.result(with_state=False).score, max(episode.t - 1, 0))
            self.close()

    def _static(self, entity: str, columns) -> None:
        self._chunks.append(self._chunk.from_columns(entity, indexes=[], columns=columns))

    def start(self, episode) -> None:
        """Log what does not change over the episode: axes, the rest contour, colours and sizes."""
        rr = self._rr
        self._static("world", rr.ViewCoordinates.columns(xyz=rr.components.ViewCoordinates.RIGHT_HAND_Z_UP))
        rest = snapshot(episode).contour_rest
        self._static("rest/contour", rr.LineStrips2D.columns(strips=[rest], colors=[_rgb8(CONTOUR_RGB)],
                                                             radii=[1.0]))
        for entity, (kind, _, rgb, radius) in _GEOMETRY.items():
            self._static(entity, getattr(rr, kind).columns(colors=[_rgb8(rgb)], radii=[radius]))
        self._static("world/sheet", rr.Mesh3D.columns(albedo_factor=[[*_rgb8(GAUZE_RGB), 255]]))
        self._static("world/pinch/displacement", rr.Arrows3D.columns(colors=[_rgb8(PINCH_RGB)]))
        for name, rgb in _SERIES.items():
            self._static(f"metrics/{name}", rr.SeriesLines.columns(colors=[_rgb8(rgb)], names=[name]))
        self._started = True

    def add_step(self, snap: Snapshot) -> None:
        """Buffer the state after step ``snap.step``."""
        if not self._started:
            raise RuntimeError("EpisodeRecorder: notify 'reset' before 'step'")
        self._last = snap
        self._times.append(snap.step)
        for entity, data in _geometry(snap).items():
            self._rows[entity].append(data)
        pos = snap.positions.astype(np.float32)
        self._mesh.append((pos, snap.normals.astype(np.float32), snap.triangles.astype(np.uint32)))
        held = snap.pinch is not None
        self._arrows.append((snap.pinch_origin[None] if held else np.zeros((0, 3)),
                             snap.displacement[None] if held else np.zeros((0, 3))))
        self._scalars["progress"].append(snap.progress)
        self._scalars["pinch_displacement"].append(float(np.linalg.norm(snap.displacement)))
        self._scalars["cut_vertices"].append(float(snap.cut.sum()))
        self.steps += 1
        if len(self._times) >= self.flush_every:
            self.flush()

    def _temporal(self, entity: str, columns: list, times) -> None:
        index = self._rr.TimeColumn("step", sequence=times)
        self._chunks.append(self._chunk.from_columns(entity, indexes=[index], columns=columns))

    def _column(self, kind: str, component: str, rows: list) -> list:
        """One component column of an archetype, one partition per buffered step."""
        cls = getattr(self._rr, kind)
        if component == "strips":
            flat = [strip for row in rows for strip in row]
            return list(cls.columns(strips=flat).partition([len(row) for row in rows]))
        lengths = [len(row) for row in rows]
        return list(cls.columns(**{component: np.concatenate(rows)}).partition(lengths))

    def flush(self) -> None:
        """Turn the buffered steps into chunks (compact Arrow columns)."""
        if not self._times:
            return
        times = self._times
        for entity, (kind, component, _, _) in _GEOMETRY.items():
            self._temporal(entity, self._column(kind, component, self._rows[entity]), times)
        verts, normals, tris = zip(*self._mesh)
        self._temporal("world/sheet", self._column("Mesh3D", "vertex_positions", list(verts))
                       + self._column("Mesh3D", "vertex_normals", list(normals))
                       + self._column("Mesh3D", "triangle_indices", list(tris)), times)
        origins, vectors = zip(*self._arrows)
        self._temporal("world/pinch/displacement", self._column("Arrows3D", "origins", list(origins))
                       + self._column("Arrows3D", "vectors", list(vectors)), times)
        for name, values in self._scalars.items():
            self._temporal(f"metrics/{name}", list(self._rr.Scalars.columns(scalars=np.asarray(values, float))),
                           times)
        self._clear()

    def log_score(self, score: float, step: int) -> None:
        """The episode's grid score (0 is perfect), at the last step."""
        self._temporal("metrics/score", list(self._rr.Scalars.columns(scalars=[float(score)])), [step])

    def close(self) -> None:
        """Write the file and move it to ``path`` (also after an aborted episode); idempotent."""
        if self.closed:
            return
        self.closed = True
        from rerun.chunk import LazyChunkStream

        self.flush()
        check_replaceable(self.path)  # it may have become a directory or a device meanwhile
        plain = self.path.with_name(f".{self.path.name}.chunks")
        try:
            LazyChunkStream.from_iter(self._chunks).write_rrd(plain, application_id=APPLICATION_ID,
                                                              recording_id=self.name)
            self._chunks = []
            if not self.with_blueprint:
                os.replace(plain, self.path)
                return
            try:
                _merge_blueprint(plain, self._tmp)
            except (OSError, RuntimeError, ValueError) as err:
                os.replace(plain, self.path)  # the data is kept, without its layout
                raise RuntimeError(f"{self.path.name} written without its blueprint ({err})") from None
            os.replace(self._tmp, self.path)
        finally:
            for leftover in (plain, self._tmp):
                if leftover.exists():
                    leftover.unlink()


@dataclass(frozen=True)
class RecordingSummary:
    """What a ``.rrd`` file holds: entity paths, the ``step`` values, the last value of each scalar."""

    application_id: str
    recording_id: str
    entities: frozenset
    steps: np.ndarray
    scalars: dict
    has_blueprint: bool


def read_recording(path: str | Path) -> RecordingSummary:
    """Read a recording back with Rerun's own reader; InvalidInput when it is not a readable .rrd file."""
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise InvalidInput(f"recording {str(path)!r} does not exist; valid: an .rrd file written with --record")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            reader = RrdReader(path)
        if any("no footer" in str(w.message) for w in caught):
            # Rerun writes a footer (the file's manifest) last: without it the file was cut short, and a
            # whole-file scan would still report every step of the chunks that survived.
            raise InvalidInput(f"recording {str(path)!r} is truncated (it has no footer); valid: a complete .rrd "
                               "file written with --record")
        stores = reader.recordings()
        if not stores:
            raise ValueError("no recording in the file")
        chunks = list(reader.stream(store=stores[0]))
    except InvalidInput:
        raise
    except (OSError, ValueError, RuntimeError) as err:
        detail = " ".join(str(err).split())
        raise InvalidInput(f"cannot read recording {str(path)!r} ({detail}); valid: an .rrd file") from None
    entities, steps, scalars = set(), set(), {}
    for chunk in chunks:
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__"):
            continue  # Rerun's own properties
        entities.add(entity)
        if "step" not in chunk.timeline_names:
            continue
        batch = chunk.to_record_batch()
        step_values = batch.column("step").to_numpy(zero_copy_only=False)
        steps.update(int(s) for s in step_values)
        if "Scalars:scalars" in batch.schema.names:
            values = batch.column("Scalars:scalars").to_pylist()
            last = int(np.argmax(step_values))
            if values[last]:
                scalars[entity] = float(values[last][0])
    store = stores[0]
    return RecordingSummary(store.application_id, store.recording_id, frozenset(entities),
                            np.array(sorted(steps), dtype=np.int64), scalars, bool(reader.blueprints()))
