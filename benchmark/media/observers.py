"""The media hook of an episode: record (.rrd) and/or film (.mp4) it without ever failing it.

:class:`EpisodeMedia` drives a recorder and/or a video from one snapshot per
step and never lets a media failure reach the episode: the failure is kept in
``errors`` and that medium stops, the episode and its results go on.
:class:`MediaOptions` says what to record for every episode of a run and
builds each episode's observer.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from benchmark.core.atomic_io import check_writable_dir
from benchmark.core.errors import InvalidInput

from .recording import EpisodeRecorder
from .render import check_camera, check_size, configure_gl
from .snapshot import Snapshot, snapshot
from .video_writer import DEFAULT_FPS, DEFAULT_SIZE, VideoRecorder


class EpisodeMedia:
    """Recording and/or video of one episode; an episode observer that never raises.

    A medium that fails (no GL, a full disk) is closed, its error is appended to
    ``errors`` (one line each) and the episode goes on without it.
    """

    def __init__(self, record_path: str | Path | None = None, video_path: str | Path | None = None,
                 config=None, camera: str = "top", size: tuple[int, int] = DEFAULT_SIZE, fps: int = DEFAULT_FPS,
                 name: str | None = None):
        self.errors: list[str] = []
        self._media: dict[str, object] = {}
        self._last: Snapshot | None = None
        if record_path is not None:
            self._open("recording", lambda: EpisodeRecorder(record_path, name))
        if video_path is not None:
            self._open("video", lambda: VideoRecorder(video_path, config, camera, size, fps))

    def _open(self, kind: str, factory) -> None:
        try:
            self._media[kind] = factory()
        except Exception as err:  # noqa: BLE001 - reported, never fatal to the episode
            self._fail(kind, err)

    def _fail(self, kind: str, err: Exception) -> None:
        detail = " ".join(str(err).split()) or type(err).__name__
        self.errors.append(f"{kind}: {detail}")
        medium = self._media.pop(kind, None)
        try:
            if medium is not None:
                medium.close()
        except Exception:  # noqa: BLE001, S110 - the first error is the one worth reporting
            pass

    @property
    def active(self) -> list[str]:
        return list(self._media)

    def __call__(self, episode, phase: str) -> None:
        snap = None
        if phase == "step" and self._media:
            try:
                snap = self._last = snapshot(episode, previous=self._last)
            except Exception as err:  # noqa: BLE001
                for kind in list(self._media):
                    self._fail(kind, err)
                return
        for kind, medium in list(self._media.items()):
            try:
                medium(episode, phase, snap)
            except Exception as err:  # noqa: BLE001
                self._fail(kind, err)
        if phase == "end":
            self.close()

    def close(self) -> list[str]:
        """Finish every medium (also after an aborted episode); returns the errors. Idempotent."""
        for kind, medium in list(self._media.items()):
            try:
                medium.close()
            except Exception as err:  # noqa: BLE001
                self._fail(kind, err)
        self._media.clear()
        return self.errors


@dataclass(frozen=True)
class MediaOptions:
    """What to record for every episode of a run; picklable (travels to worker processes).

    Attributes:
        record_dir: folder of the .rrd recordings, or None.
        video_dir: folder of the .mp4 videos, or None.
        camera: one of :data:`benchmark.media.render.CAMERAS`.
        size: (width, height) of the video in pixels.
        fps: frames (= policy steps) per second of video.
    """

    record_dir: str | None = None
    video_dir: str | None = None
    camera: str = "top"
    size: tuple[int, int] = DEFAULT_SIZE
    fps: int = DEFAULT_FPS

    @property
    def enabled(self) -> bool:
        return self.record_dir is not None or self.video_dir is not None

    def validate(self) -> MediaOptions:
        """Raise InvalidInput for an unknown camera, a bad size or fps, or an unwritable folder."""
        check_camera(self.camera)
        check_size(*self.size)
        if not isinstance(self.fps, int) or not 1 <= self.fps <= 240:
            raise InvalidInput(f"invalid --fps {self.fps!r}; valid choices: integers 1..240")
        for folder in (self.record_dir, self.video_dir):
            if folder is not None:
                check_writable_dir(folder)
        return self

    def check_gl(self) -> None:
        """Pick the OpenGL platform now (before MuJoCo is imported); RenderUnavailable when none works."""
        if self.video_dir is not None:
            configure_gl()

    def without_video(self) -> MediaOptions:
        return replace(self, video_dir=None)

    def observer(self, name: str, config) -> EpisodeMedia | None:
        """The observer of one episode named ``name`` (file stem), or None when nothing is recorded."""
        if not self.enabled:
            return None
        record = None if self.record_dir is None else Path(self.record_dir) / f"{name}.rrd"
        video = None if self.video_dir is None else Path(self.video_dir) / f"{name}.mp4"
        return EpisodeMedia(record, video, config, self.camera, self.size, self.fps, name=name)


def episode_name(backend: str, shape: int, method: str, episode: int, seed: int) -> str:
    """File stem of an episode's media, e.g. ``spring-01-fixed-e000-s0``."""
    return f"{backend}-{shape:02d}-{method}-e{episode:03d}-s{seed}"
