"""Single frames and the media cost benchmark: one episode run with a pinch or a method, then drawn.

:func:`write_frame` runs one episode and writes the PNG of one of its steps;
:func:`bench` times an episode plain, recorded, filmed and both. The command
line over them is ``python -m benchmark.video``.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from baselines.registry import make_policy
from benchmark.core.atomic_io import write_bytes_atomic
from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import BenchmarkError, InvalidInput
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode
from benchmark.tasks.segment_order import ordered_task

from .observers import MediaOptions
from .render import shared_renderer
from .snapshot import snapshot


class PullPolicy:
    """A held pinch at ``point`` pulled by ``move`` each step until the displacement limit: a visible tension."""

    name = "pull"

    def __init__(self, point: tuple[float, float], move=(0.0, -1.0, 0.5)):
        self.point, self.move = point, np.asarray(move, dtype=float)

    def prepare(self, task, backend) -> None:
        return None

    def pinch_point(self, segment_position: int):
        return self.point

    def act(self, observation) -> np.ndarray:
        return self.move


def episode_setup(backend: str, config: SheetConfig, shape: int, method: str = "no-tension",
                  pinch: tuple[float, float] | None = None, seed: int = 0):
    """(episode, prepared policy) of one built-in contour: a :class:`PullPolicy` at ``pinch``, else ``method``."""
    sim = make_backend(backend, config)
    task = ordered_task(BUILTIN_CONTOURS[shape], config, seed=seed)
    if pinch is not None:
        policy = PullPolicy(pinch)
    else:
        policy = make_policy(method)
        policy.prepare(task, sim)
    return Episode(task, sim), policy


class _Capture:
    """Observer keeping the snapshot of one step (negative: from the end)."""

    def __init__(self, step: int):
        self.step, self.snap, self._last = step, None, None

    def __call__(self, episode, phase: str) -> None:
        if phase == "step":
            self._last = snapshot(episode, previous=self._last)
            wanted = self.step if self.step >= 0 else len(episode.steps) + self.step
            if self._last.step == wanted:
                self.snap = self._last


def write_frame(path: str | Path, episode: Episode, policy, step: int, camera: str, size: tuple[int, int],
                seed: int = 0) -> Path:
    """Run the episode and write the PNG of policy step ``step`` (negative: from the end) from ``camera``."""
    import imageio.v3 as iio

    capture = _Capture(step)
    episode.run(policy, seed=seed, observer=capture)
    if capture.snap is None:
        raise InvalidInput(f"invalid --step {step}; valid: -{len(episode.steps)}..{len(episode.steps) - 1}")
    frame = shared_renderer(episode.task.config, camera, *size).render(capture.snap)
    path = Path(path)
    write_bytes_atomic(path, iio.imwrite("<bytes>", frame, extension=".png"))
    return path


def bench(episode: Episode, policy, media: MediaOptions, repeats: int = 3, seed: int = 0) -> dict[str, float]:
    """Median episode wall time (s) without media, with a recording, a video and both; factors to plain.

    ``media`` gives the camera, size and fps (its folders are ignored: a temporary one is used).
    """
    config = episode.task.config
    times: dict[str, list[float]] = {"plain": [], "record": [], "video": [], "both": []}
    with tempfile.TemporaryDirectory(prefix="gauze-media-bench-") as tmp:
        base = replace(media, record_dir=None, video_dir=None)
        variants = {"plain": None, "record": replace(base, record_dir=tmp), "video": replace(base, video_dir=tmp),
                    "both": replace(base, record_dir=tmp, video_dir=tmp)}
        for k in range(repeats + 1):  # the first round warms up (JIT, GL context, imports)
            for label, options in variants.items():
                observer = None if options is None else options.observer(f"bench-{label}-{k}", config)
                began = time.perf_counter()
                episode.run(policy, seed=seed, observer=observer)
                times[label].append(time.perf_counter() - began)
                if observer is not None and observer.errors:
                    raise BenchmarkError(f"media failed during the benchmark: {observer.errors[0]}")
    median = {label: statistics.median(values[1:]) for label, values in times.items()}
    out = {f"{label}_s": value for label, value in median.items()}
    out.update({f"{label}_factor": median[label] / median["plain"] for label in ("record", "video", "both")})
    out["steps"] = len(episode.steps)
    return out
