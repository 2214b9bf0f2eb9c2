"""`python -m benchmark.run`: the study of the seed paper's Table 1 on one backend.

Example::

    python -m benchmark.run --backend spring --shapes 1-17 \\
        --methods no-tension,fixed,analytic --episodes 20 --seed 0 --out results/spring

Writes into ``--out``: ``results.csv`` (one row per episode), ``summary.csv``,
``table.md`` (per shape the no-tension score and each method's improvement, a
mean and std row), ``improvement.png`` and ``config.json`` (everything needed to
rerun). Finished (shape, method) units are kept under ``units/``: a rerun
resumes. Every input is checked before anything is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import shlex
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

from . import report
from .cli_util import add_sheet_args, exit_on_user_error, sheet_config_from_args
from .contours import BUILTIN_CONTOURS, load_contours, parse_shapes
from .errors import InvalidInput
from .io import check_writable_dir, write_csv_atomic, write_json_atomic
from .physics import BACKENDS, check_backend
from .render import RenderUnavailable
from .runner import UnitSpec, run_units
from .task import TaskConfig
from .video import add_media_args, media_from_args

RESULT_COLUMNS = ["backend", "shape", "name", "method", "episode", "seed", "score", "symdiff", "status", "steps",
                  "updates", "refused_moves", "pinch_points", "wall_s"]
# Noise-free episodes are deterministic, so repeats only matter with noise; MuJoCo episodes cost
# ~0.7 s each, and 5 keep the default mujoco study within 10 minutes on 2 cores.
DEFAULT_EPISODES = {"spring": 20, "mujoco": 5}
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))
PACKAGES = ["numpy", "numba", "scipy", "shapely", "mujoco", "dm_control", "gymnasium", "torch",
            "stable_baselines3", "sb3_contrib", "gauze-tensioning-benchmark"]


def build_parser() -> argparse.ArgumentParser:
    from baselines.registry import METHODS

    parser = argparse.ArgumentParser(prog="python -m benchmark.run", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="spring", help=f"physics backend: {', '.join(BACKENDS)}")
    parser.add_argument("--shapes", default="1-17", help="contour ids, e.g. 1-17 or 1,4,11-13")
    parser.add_argument("--methods", default="no-tension,fixed,analytic", help=f"comma list of {', '.join(METHODS)}")
    parser.add_argument("--episodes", type=int, default=None,
                        help=f"test episodes per shape and method (default: {DEFAULT_EPISODES})")
    parser.add_argument("--seed", type=int, default=0, help="base seed: episode e uses seed + e")
    parser.add_argument("--out", default=None, help="output directory (default results/<backend>)")
    parser.add_argument("--contours", default=None, help="contour JSON file (project schema or 2017 design grid)")
    parser.add_argument("--candidates", type=int, default=30, help="candidate pinch points of fixed/analytic/drl")
    parser.add_argument("--order", default="best", help="segment order: best (permutation search) or own")
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                        help=f"processes to spread units over (default {DEFAULT_WORKERS}: the CPUs, at most 2)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    add_sheet_args(parser)
    add_media_args(parser)
    return parser


def _versions() -> dict:
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=False,
                             cwd=Path(__file__).resolve().parent)
        dirty = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True, timeout=5, check=False,
                               cwd=Path(__file__).resolve().parent).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def resolve(args: argparse.Namespace):
    """Validate every input and build the unit specs; raises InvalidInput before any file is written."""
    from baselines.registry import parse_methods

    check_backend(args.backend)
    if args.episodes is None:
        args.episodes = DEFAULT_EPISODES[args.backend]
    methods = parse_methods(args.methods)
    if "no-tension" not in methods:
        methods = ["no-tension"] + methods  # improvements need the baseline
    sheet = sheet_config_from_args(args)
    task = TaskConfig(order=args.order)
    contours = load_contours(args.contours) if args.contours else BUILTIN_CONTOURS
    shapes = parse_shapes(args.shapes, contours)
    for name, value, low in (("--episodes", args.episodes, 1), ("--workers", args.workers, 1),
                             ("--candidates", args.candidates, 1)):
        if value < low:
            raise InvalidInput(f"invalid {name} {value}; valid choices: integers >= {low}")
    kwargs = {"n_candidates": args.candidates}
    out = Path(args.out or f"results/{args.backend}")
    specs = [UnitSpec(args.backend, contours[s], m, args.episodes, args.seed, sheet, task,
                      {} if m == "no-tension" else dict(kwargs), str(out))
             for s in shapes for m in methods]
    return out, shapes, methods, sheet, task, specs


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    command = "python -m benchmark.run " + shlex.join(argv)
    with exit_on_user_error():
        out, shapes, methods, sheet, task, specs = resolve(args)
        media = media_from_args(args)  # InvalidInput: unknown camera, bad size, unwritable --record/--video
        check_writable_dir(out)
        gl_error = None
        try:
            media.check_gl()  # picks EGL or OSMesa before MuJoCo is imported
        except RenderUnavailable as err:
            gl_error, media = err, media.without_video()  # the study still runs and writes its results
        specs = [dataclasses.replace(s, media=media if media.enabled else None) for s in specs]
        began = time.perf_counter()
        units = run_units(specs, out, workers=args.workers, progress=not args.no_progress)
        wall = time.perf_counter() - began
        rows = [row for unit in units for row in unit["rows"]]
        summary = report.summarise(rows, shapes, methods)
        write_csv_atomic(out / "results.csv", rows, RESULT_COLUMNS)
        write_csv_atomic(out / "summary.csv", summary, report.SUMMARY_COLUMNS)
        title = f"Tensioning methods on the `{args.backend}` backend ({sheet.rows}x{sheet.cols} mesh, " \
                f"{args.episodes} episodes, seed {args.seed})"
        timing = report.timing_line(units, methods, args.workers)
        report.write_table(out / "table.md", report.table_markdown(summary, methods, title, command, timing))
        report.plot_improvements(summary, methods, out / "improvement.png", title)
        write_json_atomic(out / "config.json", {
            "command": command, "args": vars(args), "sheet": dataclasses.asdict(sheet),
            "task": dataclasses.asdict(task), "shapes": shapes, "methods": methods,
            "units": [{"shape": u["shape"], "method": u["method"], "key": u["key"], "order": u["order"],
                       "policy": u["policy"], "prepare_s": u["prepare_s"], "wall_s": u["wall_s"]} for u in units],
            "versions": _versions(), "git_commit": _git_commit(), "wall_s_this_invocation": round(wall, 2),
        })  # fmt: skip
        failed = sum(r["status"] != "ok" for r in rows)
        print(f"wrote {out}/table.md ({len(rows)} episodes, {failed} failed) in {wall:.1f} s")
        print(report.table_markdown(summary, methods, title, command).split("## Improvement over no-tension, geo")[0])
        for message in dict.fromkeys(m for unit in units for m in unit.get("media_errors", [])):
            print(f"warning: {message}", file=sys.stderr)
        if gl_error is not None:
            raise RenderUnavailable(f"{gl_error}; the results were written without videos")  # exit status 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
