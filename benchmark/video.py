"""Offscreen MP4 videos and PNG frames of episodes, and the media hook of a run.

A :class:`VideoRecorder` is an episode observer that draws one frame per policy
step (the state after that step) with :class:`benchmark.render.SheetRenderer`
and encodes them with imageio-ffmpeg (H.264, no system ffmpeg), first into a
temporary file renamed when the episode ends. :class:`EpisodeMedia` drives a
recorder and/or a video from one snapshot per step and never lets a media
failure reach the episode: the failure is kept in ``errors`` and that medium
stops, the episode and its results go on.

Command line::

    python -m benchmark.video --frame results/frames/cut_spring_top.png --backend spring --camera top
    python -m benchmark.video --mp4 cut.mp4 --backend mujoco --camera oblique --size 640x480
    python -m benchmark.video --bench              # slow-down factor of --record + --video at 25 x 25
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .errors import BenchmarkError, InvalidInput
from .render import CAMERAS, check_camera, check_size, configure_gl, shared_renderer
from .snapshot import Snapshot, snapshot

DEFAULT_SIZE = (640, 480)
DEFAULT_FPS = 15


class VideoRecorder:
    """Writes one episode to ``path`` (.mp4), one frame per step; an episode observer."""

    def __init__(self, path: str | Path, config, camera: str = "top", size: tuple[int, int] = DEFAULT_SIZE,
                 fps: int = DEFAULT_FPS):
        import imageio.v2 as imageio

        self.path = Path(path)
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
            os.replace(self._tmp, self.path)
        elif self._tmp.exists():
            self._tmp.unlink()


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
            self._open("recording", lambda: _recorder(record_path, name))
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


def _recorder(path, name):
    from .recording import EpisodeRecorder

    return EpisodeRecorder(path, name)


@dataclass(frozen=True)
class MediaOptions:
    """What to record for every episode of a run; picklable (travels to worker processes).

    Attributes:
        record_dir: folder of the .rrd recordings, or None.
        video_dir: folder of the .mp4 videos, or None.
        camera: one of :data:`benchmark.render.CAMERAS`.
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
        from .io import check_writable_dir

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


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); InvalidInput otherwise."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InvalidInput(f"invalid --size {text!r}; valid: WIDTHxHEIGHT, e.g. 640x480") from None
    return check_size(width, height)


def add_media_args(parser: argparse.ArgumentParser) -> None:
    """--record, --video, --camera, --size, --fps (shared by benchmark.run and this module)."""
    group = parser.add_argument_group("recording and video")
    group.add_argument("--record", metavar="DIR", default=None, help="write a Rerun .rrd per episode into DIR")
    group.add_argument("--video", metavar="DIR", default=None, help="write an MP4 per episode into DIR")
    group.add_argument("--camera", default="top", help=f"video camera: {', '.join(CAMERAS)}")
    group.add_argument("--size", default="x".join(map(str, DEFAULT_SIZE)), help="video size WIDTHxHEIGHT")
    group.add_argument("--fps", type=int, default=DEFAULT_FPS, help="video frames (policy steps) per second")


def media_from_args(args: argparse.Namespace) -> MediaOptions:
    """Validated MediaOptions of parsed arguments (InvalidInput on a bad value)."""
    return MediaOptions(args.record, args.video, args.camera, parse_size(args.size), args.fps).validate()


# -- command line -----------------------------------------------------------------------------


class _Pull:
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


def _policy(args, task, backend):
    if args.pinch is not None:
        try:
            x, y = (float(v) for v in args.pinch.split(","))
        except ValueError:
            raise InvalidInput(f"invalid --pinch {args.pinch!r}; valid: X,Y in sheet units, e.g. 290,150") from None
        return _Pull((x, y))
    from baselines.registry import make_policy

    policy = make_policy(args.method)
    policy.prepare(task, backend)
    return policy


def _episode(args):
    from .cli_util import sheet_config_from_args
    from .contours import BUILTIN_CONTOURS, parse_shapes
    from .physics import make_backend
    from .task import CuttingTask, Episode

    config = sheet_config_from_args(args)
    shape = parse_shapes(str(args.shape), BUILTIN_CONTOURS)
    if len(shape) != 1:
        raise InvalidInput(f"invalid --shape {args.shape!r}; valid: one contour id")
    backend = make_backend(args.backend, config)
    task = CuttingTask(BUILTIN_CONTOURS[shape[0]], config, seed=args.seed)
    episode = Episode(task, backend)
    return episode, _policy(args, task, backend), config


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


def write_frame(args) -> Path:
    """Run one episode and write the PNG of step ``args.step`` from ``args.camera``."""
    import imageio.v3 as iio

    from .io import write_bytes_atomic

    episode, policy, config = _episode(args)
    capture = _Capture(args.step)
    episode.run(policy, seed=args.seed, observer=capture)
    if capture.snap is None:
        raise InvalidInput(f"invalid --step {args.step}; valid: -{len(episode.steps)}..{len(episode.steps) - 1}")
    frame = shared_renderer(config, args.camera, *parse_size(args.size)).render(capture.snap)
    path = Path(args.frame)
    write_bytes_atomic(path, iio.imwrite("<bytes>", frame, extension=".png"))
    return path


def bench(args) -> dict[str, float]:
    """Median episode wall time (s) without media, with --record, with --video and with both; factors to plain."""
    episode, policy, config = _episode(args)
    base = MediaOptions(camera=args.camera, size=parse_size(args.size), fps=args.fps)
    times: dict[str, list[float]] = {"plain": [], "record": [], "video": [], "both": []}
    with tempfile.TemporaryDirectory(prefix="gauze-media-bench-") as tmp:
        variants = {"plain": None, "record": replace(base, record_dir=tmp), "video": replace(base, video_dir=tmp),
                    "both": replace(base, record_dir=tmp, video_dir=tmp)}
        for k in range(args.repeats + 1):  # the first round warms up (JIT, GL context, imports)
            for label, media in variants.items():
                observer = None if media is None else media.observer(f"bench-{label}-{k}", config)
                began = time.perf_counter()
                episode.run(policy, seed=args.seed, observer=observer)
                times[label].append(time.perf_counter() - began)
                if observer is not None and observer.errors:
                    raise BenchmarkError(f"media failed during the benchmark: {observer.errors[0]}")
    median = {label: statistics.median(values[1:]) for label, values in times.items()}
    out = {f"{label}_s": value for label, value in median.items()}
    out.update({f"{label}_factor": median[label] / median["plain"] for label in ("record", "video", "both")})
    out["steps"] = len(episode.steps)
    return out


def build_parser() -> argparse.ArgumentParser:
    from .cli_util import add_sheet_args
    from .physics import BACKENDS

    parser = argparse.ArgumentParser(prog="python -m benchmark.video", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument("--frame", metavar="PNG", help="write the frame of one step as a PNG")
    what.add_argument("--mp4", metavar="PATH", help="write the video of one episode")
    what.add_argument("--bench", action="store_true", help="print the slow-down factor of --record + --video")
    parser.add_argument("--backend", default="spring", help=f"physics backend: {', '.join(BACKENDS)}")
    parser.add_argument("--shape", default="1", help="contour id (default 1)")
    parser.add_argument("--method", default="no-tension", help="tensioning method (ignored with --pinch)")
    parser.add_argument("--pinch", default=None, help="X,Y: hold a pinch there and pull it towards -y")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--step", type=int, default=-1, help="--frame: step to draw (default -1, the last)")
    parser.add_argument("--camera", default="top", help=f"camera: {', '.join(CAMERAS)}")
    parser.add_argument("--size", default="x".join(map(str, DEFAULT_SIZE)), help="WIDTHxHEIGHT in pixels")
    parser.add_argument("--fps", type=int, default=DEFAULT_FPS)
    parser.add_argument("--repeats", type=int, default=3, help="--bench: timed repeats")
    add_sheet_args(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    from .cli_util import exit_on_user_error

    args = build_parser().parse_args(argv)
    with exit_on_user_error():
        check_camera(args.camera)
        parse_size(args.size)
        configure_gl()
        if args.frame:
            print(f"wrote {write_frame(args)}")
        elif args.mp4:
            episode, policy, config = _episode(args)
            path = Path(args.mp4)
            media = MediaOptions(video_dir=str(path.parent or "."), camera=args.camera, size=parse_size(args.size),
                                 fps=args.fps).validate()
            observer = EpisodeMedia(None, path, config, media.camera, media.size, media.fps)
            result = episode.run(policy, seed=args.seed, observer=observer)
            if observer.errors:
                raise BenchmarkError(observer.errors[0])
            print(f"wrote {path} ({len(episode.steps)} frames, score {result.score:g})")
        else:
            out = bench(args)
            print(f"backend={args.backend} mesh={args.rows}x{args.cols} steps={out['steps']} camera={args.camera} "
                  f"size={args.size}: episode {out['plain_s'] * 1e3:.1f} ms; --record {out['record_s'] * 1e3:.1f} ms "
                  f"(x{out['record_factor']:.2f}); --video {out['video_s'] * 1e3:.1f} ms (x{out['video_factor']:.2f}); "
                  f"both {out['both_s'] * 1e3:.1f} ms")
            print(f"media_factor={out['both_factor']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
