"""`python -m benchmark.video`: offscreen PNG frames, MP4 videos and the media cost of one episode.

Examples::

    python -m benchmark.video --frame results/frames/cut_spring_top.png --backend spring --camera top
    python -m benchmark.video --mp4 cut.mp4 --backend mujoco --camera oblique --size 640x480
    python -m benchmark.video --bench              # slow-down factor of --record + --video at 25 x 25

Frames and videos are drawn by :mod:`benchmark.media` (MuJoCo's renderer, EGL or OSMesa).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmark.core.atomic_io import check_replaceable, check_writable_dir
from benchmark.core.contours import BUILTIN_CONTOURS, parse_shapes
from benchmark.core.errors import BenchmarkError, InvalidInput
from benchmark.experiments.cli import (
    add_sheet_args,
    check_at_least,
    exit_on_user_error,
    parse_point,
    parse_size,
    sheet_config_from_args,
)
from benchmark.media.frames import bench, episode_setup, write_frame
from benchmark.media.observers import EpisodeMedia, MediaOptions
from benchmark.media.render import CAMERAS, check_camera, configure_gl
from benchmark.media.video_writer import DEFAULT_FPS, DEFAULT_SIZE
from benchmark.physics import BACKENDS, check_backend


def build_parser() -> argparse.ArgumentParser:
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
    args = build_parser().parse_args(argv)
    with exit_on_user_error():
        check_camera(args.camera)
        size = parse_size(args.size)
        configure_gl()
        config = sheet_config_from_args(args)
        check_backend(args.backend)
        shape = parse_shapes(str(args.shape), BUILTIN_CONTOURS)
        if len(shape) != 1:
            raise InvalidInput(f"invalid --shape {args.shape!r}; valid: one contour id")
        pinch = None if args.pinch is None else parse_point(args.pinch, "--pinch")
        check_at_least("--repeats", args.repeats, 1)
        for target in (args.frame, args.mp4):
            if target is not None:
                if not target.strip():
                    raise InvalidInput(f"invalid path {target!r}; valid: a non-empty file path")
                check_replaceable(target)
                check_writable_dir(Path(target).parent)
        if args.frame:
            episode, policy = episode_setup(args.backend, config, shape[0], args.method, pinch, args.seed)
            path = write_frame(args.frame, episode, policy, args.step, args.camera, size, seed=args.seed)
            print(f"wrote {path}")
        elif args.mp4:
            episode, policy = episode_setup(args.backend, config, shape[0], args.method, pinch, args.seed)
            path = Path(args.mp4)
            media = MediaOptions(video_dir=str(path.parent or "."), camera=args.camera, size=size,
                                 fps=args.fps).validate()
            observer = EpisodeMedia(None, path, config, media.camera, media.size, media.fps)
            result = episode.run(policy, seed=args.seed, observer=observer)
            if observer.errors:
                raise BenchmarkError(observer.errors[0])
            print(f"wrote {path} ({len(episode.steps)} frames, score {result.score:g})")
        else:
            episode, policy = episode_setup(args.backend, config, shape[0], args.method, pinch, args.seed)
            media = MediaOptions(camera=args.camera, size=size, fps=args.fps)
            out = bench(episode, policy, media, repeats=args.repeats, seed=args.seed)
            print(f"backend={args.backend} mesh={args.rows}x{args.cols} steps={out['steps']} camera={args.camera} "
                  f"size={args.size}: episode {out['plain_s'] * 1e3:.1f} ms; --record {out['record_s'] * 1e3:.1f} ms "
                  f"(x{out['record_factor']:.2f}); --video {out['video_s'] * 1e3:.1f} ms (x{out['video_factor']:.2f}); "
                  f"both {out['both_s'] * 1e3:.1f} ms")
            print(f"media_factor={out['both_factor']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
