"""Offscreen MP4 videos of episodes: one frame per policy step, encoded with imageio-ffmpeg.

A :class:`VideoRecorder` is an episode observer that draws one frame per policy
step (the state after that step) with :class:`benchmark.media.render.SheetRenderer`
and encodes them with imageio-ffmpeg (H.264, no system ffmpeg), first into a
temporary file renamed when the episode ends.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from benchmark.core.atomic_io import check_replaceable

from .render import check_camera, check_size, shared_renderer
from .snapshot import Snapshot, snapshot

DEFAULT_SIZE = (640, 480)  # pixels
DEFAULT_FPS = 15  # frames (= policy steps) per second of video


class VideoRecorder:
    """Writes one episode to ``path`` (.mp4), one frame per step; an episode observer."""

    def __init__(self, path: str | Path, config, camera: str = "top", size: tuple[int, int] = DEFAULT_SIZE,
                 fps: int = DEFAULT_FPS):
        import imageio.v2 as imageio

        self.path = check_replaceable(path)
        self._tmp = self.path.with_name(f".{self.path.stem}.part.mp4")
        self.renderer = shared_renderer(config, check_camera(camera), *check_size(*size))
        self._writer = imageio.get_writer(
            self._tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264", pixelformat="yuv420p",
            macro_block_size=2, ffmpeg_log_level="error", output_params=["-preset", "veryfast"],
        )  # fmt: skip
        self.frames = 0
        self.closed = False
        self._last: Snapshot | None = None

    def __call__(self, episode, phase: str, snap: Snapshot | None = None) -> None:
        if self.closed:
            return
        if phase == "step":
            snap = snap if snap is not None else snapshot(episode, previous=self._last)
            self._last = snap
            self.add_frame(self.renderer.render(snap))
        elif phase == "end":
            self.close()

    def add_frame(self, frame: np.ndarray) -> None:
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        """Finish the MP4 and move it to ``path`` (no file when no frame was drawn); idempotent."""
        if self.closed:
            return
        self.closed = True
        self._writer.close()
        if self.frames:
            check_replaceable(self.path)
            os.replace(self._tmp, self.path)
        elif self._tmp.exists():
            self._tmp.unlink()
