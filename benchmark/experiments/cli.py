"""The preamble shared by the command lines: sheet, study and media arguments, and one-line user errors.

``benchmark.run``, ``benchmark.study`` and ``benchmark.compare`` take the same
study arguments (:func:`add_study_args`) and resolve them the same way
(:func:`resolve_study_args`): methods with no-tension first, contours from the
built-ins or a file, shape ids, counts checked. A user error anywhere becomes
one line on stderr and exit status 2 (:func:`exit_on_user_error`).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from dataclasses import dataclass
from pathlib import Path

from baselines.registry import LEARNED_METHODS, METHOD_ALGORITHMS, METHODS, parse_methods
from benchmark.core.config import CLIP_RULES, SheetConfig
from benchmark.core.contour_files import load_contours
from benchmark.core.contours import BUILTIN_CONTOURS, Contour, parse_shapes
from benchmark.core.errors import BenchmarkError, InvalidInput, unknown_choice
from benchmark.core.seeds import DEFAULT_SELECTION_EPISODES, DEFAULT_TRAIN_SEEDS, MAX_EPISODES, MAX_SELECTION_EPISODES

MAX_TRAIN_SEEDS = 100
CONTINUOUS_ACTION = "continuous"  # baselines.continuous.ACTION: the rows' default
CONTINUOUS_ACTIONS = ("continuous", "continuous-3d")
MDRL_METHODS = tuple(m for m in LEARNED_METHODS if m.startswith("mdrl"))
MDRL_FEW_CANDIDATES = 10  # baselines.mdrl.MDRL's default few_candidates (not imported: it pulls in torch)
CONTINUOUS_METHODS = ("drl-continuous", "mdrl-continuous", "drl-continuous-ppo", "mdrl-continuous-ppo")
from benchmark.media.observers import MediaOptions
from benchmark.media.render import CAMERAS, check_size
from benchmark.media.video_writer import DEFAULT_FPS, DEFAULT_SIZE

from .executor import EXECUTORS, Executor, make_executor


def add_sheet_args(parser: argparse.ArgumentParser) -> None:
    """Mesh and physics options shared by every CLI (defaults = the 2017 simulator)."""
    defaults = SheetConfig()
    group = parser.add_argument_group("sheet")
    group.add_argument("--rows", type=int, default=defaults.rows, help="mesh rows (default 25)")
    group.add_argument("--cols", type=int, default=defaults.cols, help="mesh columns (default 25)")
    group.add_argument("--noise", type=float, default=defaults.noise_sigma, help="process noise sigma, sim units")
    group.add_argument("--gravity", type=float, default=defaults.gravity, help="gravity, sim units/s^2 (default -2500)")
    group.add_argument("--clip", default=defaults.clip, help=f"clip rule: {', '.join(CLIP_RULES)}")


def sheet_config_from_args(args: argparse.Namespace) -> SheetConfig:
    return SheetConfig(rows=args.rows, cols=args.cols, noise_sigma=args.noise, gravity=args.gravity, clip=args.clip)


def add_study_args(parser: argparse.ArgumentParser, *, shapes_flag: str = "--shapes", shapes: str = "1-17",
                   episodes: int | None = None, workers: int = 1, shapes_help: str | None = None) -> None:
    """The study arguments of run, study and compare: shapes, methods, episodes, seed, candidates,
    contour file, workers, progress."""
    parser.add_argument(shapes_flag, dest="shapes", default=shapes,
                        help=shapes_help or "contour ids, e.g. 1-17 or 1,4,11-13")
    parser.add_argument("--methods", default="no-tension,fixed,analytic", help=f"comma list of {', '.join(METHODS)}")
    parser.add_argument("--episodes", type=int, default=episodes, help="test episodes per shape and method")
    parser.add_argument("--seed", type=int, default=0, help="base seed: episode e uses seed + e")
    parser.add_argument("--candidates", type=int, default=30, help="candidate pinch points of fixed/analytic/drl")
    parser.add_argument("--learned-candidates", type=int, default=None, metavar="N",
                        help="candidate pinch points of the learned methods, each trained (default: --candidates); "
                             "MDRL draws min(N, 10) per segment of a contour with more than 2 segments")
    parser.add_argument("--selection-episodes", type=int, default=DEFAULT_SELECTION_EPISODES,
                        help="episodes each candidate is judged on, seeds disjoint from the test seeds "
                             f"(default {DEFAULT_SELECTION_EPISODES})")
    parser.add_argument("--continuous-action", default=CONTINUOUS_ACTION,
                        help="action of the continuous rows: continuous (planar, default) or continuous-3d")
    parser.add_argument("--train-seeds", type=int, default=DEFAULT_TRAIN_SEEDS,
                        help=f"training seeds of each learned method per contour (default {DEFAULT_TRAIN_SEEDS})")
    parser.add_argument("--analytic-pinch", default="300,300", metavar="X,Y",
                        help="pinch point of the 2017 analytic method, sim units (default 300,300)")
    parser.add_argument("--contours", default=None, help="contour JSON file (project schema or 2017 design grid)")
    parser.add_argument("--workers", type=int, default=workers,
                        help=f"local executor: processes to spread jobs over (default {workers})")
    parser.add_argument("--executor", default="local", help=f"where jobs run: {', '.join(EXECUTORS)} (default local)")
    parser.add_argument("--ray-address", default=None, metavar="ADDR",
                        help="--executor ray: join the cluster at ADDR (default $RAY_ADDRESS, else a local Ray)")
    parser.add_argument("--hyperparams", default=None, metavar="FILE",
                        help="TRPO settings of the TRPO methods (YAML keyed by task, default baselines/hyperparams/trpo.yml)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the output folder's result files even when other settings made them")


@dataclass(frozen=True)
class StudyArgs:
    """The resolved study arguments: ``methods`` with no-tension first, the contours and the chosen ids."""

    methods: list[str]
    contours: dict[int, Contour]
    shapes: list[int]
    analytic_pinch: tuple[float, float] = (300.0, 300.0)
    hyperparams: str | None = None  # drl/mdrl TRPO settings file (None: the default file)
    selection_episodes: int = DEFAULT_SELECTION_EPISODES
    train_seeds: int = DEFAULT_TRAIN_SEEDS
    continuous_action: str = CONTINUOUS_ACTION
    learned_candidates: int | None = None  # candidates of the learned methods (None: as the scripted ones)

    def method_kwargs(self, method: str, candidates: int) -> dict:
        """The keyword arguments of a method's policy in a study unit (the run and training seeds aside)."""
        if method == "no-tension":
            return {}
        if method == "analytic":
            return {"pinch": list(self.analytic_pinch)}
        if method in LEARNED_METHODS and self.learned_candidates is not None:
            candidates = self.learned_candidates
        kwargs = {"n_candidates": candidates, "selection_episodes": self.selection_episodes}
        if method in MDRL_METHODS and candidates < MDRL_FEW_CANDIDATES:
            kwargs["few_candidates"] = candidates  # a budget below the paper's 10 per segment bounds those too
        if METHOD_ALGORITHMS.get(method) == "trpo" and self.hyperparams:
            kwargs["hyperparams"] = self.hyperparams
        if method in CONTINUOUS_METHODS and self.continuous_action != CONTINUOUS_ACTION:
            kwargs["action"] = self.continuous_action  # the default is left out: unit keys stay as they were
        return kwargs

    def runs(self, method: str) -> range:
        """The training seeds of a method's units: ``train_seeds`` of them for a learned one, else one."""
        return range(self.train_seeds if method in LEARNED_METHODS else 1)


MAX_SEED = 2**31 - 1  # seeds reach numpy's legacy and torch's seeding, which take 32-bit values


def check_at_most(name: str, value: int, high: int) -> int:
    if value > high:
        raise InvalidInput(f"invalid {name} {value}; valid choices: integers <= {high}")
    return value


def check_at_least(name: str, value: int, low: int) -> int:
    if value < low:
        raise InvalidInput(f"invalid {name} {value}; valid choices: integers >= {low}")
    return value


PATH_FLAGS = ("out", "contours", "runs", "record", "video", "hyperparams")


def check_paths_given(args: argparse.Namespace) -> None:
    """An explicitly empty path (``--out=``) is an error, never the default folder."""
    for name in PATH_FLAGS:
        value = getattr(args, name, None)
        if value is not None and not str(value).strip():
            raise InvalidInput(f"invalid --{name} {value!r}; valid: a non-empty path (omit the flag for the default)")


def resolve_study_args(args: argparse.Namespace) -> StudyArgs:
    """Validate the study arguments (InvalidInput before anything is written)."""
    check_paths_given(args)
    check_at_most("--seed", check_at_least("--seed", args.seed, 0), MAX_SEED)
    check_at_most("--episodes", args.episodes, MAX_EPISODES)
    methods = parse_methods(args.methods)
    if "no-tension" not in methods:
        methods = ["no-tension"] + methods  # improvements need the baseline
    contours = load_contours(args.contours) if args.contours else BUILTIN_CONTOURS
    shapes = parse_shapes(args.shapes, contours)
    selection = getattr(args, "selection_episodes", DEFAULT_SELECTION_EPISODES)
    train_seeds = getattr(args, "train_seeds", DEFAULT_TRAIN_SEEDS)
    learned_candidates = getattr(args, "learned_candidates", None)
    if learned_candidates is not None:
        check_at_most("--learned-candidates", check_at_least("--learned-candidates", learned_candidates, 1), 1000)
    for name, value in (("--episodes", args.episodes), ("--workers", args.workers), ("--candidates", args.candidates),
                        ("--selection-episodes", selection), ("--train-seeds", train_seeds)):
        check_at_least(name, value, 1)
    check_at_most("--selection-episodes", selection, MAX_SELECTION_EPISODES)
    check_at_most("--train-seeds", train_seeds, MAX_TRAIN_SEEDS)
    continuous_action = getattr(args, "continuous_action", CONTINUOUS_ACTION)
    if continuous_action not in CONTINUOUS_ACTIONS:
        raise unknown_choice("--continuous-action", continuous_action, CONTINUOUS_ACTIONS)
    if getattr(args, "executor", "local") not in EXECUTORS:
        raise InvalidInput(f"invalid --executor {args.executor!r}; valid choices: {', '.join(EXECUTORS)}")
    hyperparams = getattr(args, "hyperparams", None)
    if hyperparams is not None:
        from baselines.trpo import load_hyperparams  # noqa: PLC0415 - torch only when a file is given

        load_hyperparams("default", hyperparams)  # InvalidInput: unreadable, no default entry, bad setting
        hyperparams = str(Path(hyperparams).resolve())
    return StudyArgs(methods, contours, shapes, parse_point(getattr(args, "analytic_pinch", "300,300"),
                                                            "--analytic-pinch"), hyperparams, selection, train_seeds,
                     continuous_action, learned_candidates)


def check_policies_from(folder: str | None) -> Path | None:
    """``--policies-from``: an existing folder (InvalidInput otherwise), or None."""
    if folder is None:
        return None
    if not str(folder).strip() or not Path(folder).is_dir():
        raise InvalidInput(f"invalid --policies-from {folder!r}; valid: an existing results folder, e.g. results/spring")
    return Path(folder)


@contextlib.contextmanager
def study_executor(args: argparse.Namespace):
    """The executor of ``--executor`` / ``--workers`` / ``--ray-address`` (InvalidInput before anything is written),
    closed on the way out (a local Ray instance is shut down)."""
    executor: Executor = make_executor(args.executor, args.workers, args.ray_address)
    try:
        yield executor
    finally:
        executor.close()


def parse_point(text: str, flag: str) -> tuple[float, float]:
    """'X,Y' in sim units on the sheet -> (x, y); InvalidInput otherwise."""
    try:
        x, y = (float(v) for v in str(text).split(","))
    except ValueError:
        raise InvalidInput(f"invalid {flag} {text!r}; valid: X,Y in sim units, e.g. 300,300") from None
    low, high = SheetConfig().sheet_min, SheetConfig().sheet_max
    if not (low <= x <= high and low <= y <= high):
        raise InvalidInput(f"invalid {flag} {text!r}; valid: X,Y in [{low:g}, {high:g}] sim units")
    return x, y


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); InvalidInput otherwise."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InvalidInput(f"invalid --size {text!r}; valid: WIDTHxHEIGHT, e.g. 640x480") from None
    return check_size(width, height)


def add_media_args(parser: argparse.ArgumentParser) -> None:
    """--record, --video, --camera, --size, --fps (benchmark.run)."""
    group = parser.add_argument_group("recording and video")
    group.add_argument("--record", metavar="DIR", default=None, help="write a Rerun .rrd per episode into DIR")
    group.add_argument("--video", metavar="DIR", default=None, help="write an MP4 per episode into DIR")
    group.add_argument("--camera", default="top", help=f"video camera: {', '.join(CAMERAS)}")
    group.add_argument("--size", default="x".join(map(str, DEFAULT_SIZE)), help="video size WIDTHxHEIGHT")
    group.add_argument("--fps", type=int, default=DEFAULT_FPS, help="video frames (policy steps) per second")


def media_from_args(args: argparse.Namespace) -> MediaOptions:
    """Validated MediaOptions of parsed arguments (InvalidInput on a bad value)."""
    return MediaOptions(args.record, args.video, args.camera, parse_size(args.size), args.fps).validate()


@contextlib.contextmanager
def exit_on_user_error():
    """Turn a BenchmarkError into one line on stderr and exit status 2."""
    try:
        yield
    except BenchmarkError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
