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
import contextlib
import dataclasses
import sys
from pathlib import Path

from benchmark.core.atomic_io import check_writable_dir
from benchmark.core.errors import BenchmarkError
from benchmark.core.provenance import command_line, git_commit
from benchmark.experiments.cli import (
    add_media_args,
    add_sheet_args,
    add_study_args,
    exit_on_user_error,
    media_from_args,
    resolve_study_args,
    sheet_config_from_args,
    study_executor,
)
from benchmark.experiments.results_folder import Invocation, claim
from benchmark.experiments.table1 import (
    DEFAULT_EPISODES,
    DEFAULT_WORKERS,
    RESULT_FILES,
    build_units,
    run_recording_failures,
    write_outputs,
)
from benchmark.media.render import RenderUnavailable
from benchmark.physics import BACKENDS, check_backend
from benchmark.tasks.episode import TaskConfig


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmark.run", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--backend", default="spring", help=f"physics backend: {', '.join(BACKENDS)}")
    add_study_args(parser, workers=DEFAULT_WORKERS)
    parser.add_argument("--out", default=None, help="output directory (default results/<backend>)")
    parser.add_argument("--order", default="best", help="segment order: best (permutation search) or own")
    add_sheet_args(parser)
    add_media_args(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    command = command_line("python -m benchmark.run", argv)
    with exit_on_user_error():
        check_backend(args.backend)
        if args.episodes is None:
            args.episodes = DEFAULT_EPISODES[args.backend]
        study = resolve_study_args(args)
        stack = contextlib.ExitStack()
        executor = stack.enter_context(study_executor(args))  # a bad executor fails before anything is written
        sheet = sheet_config_from_args(args)
        task = TaskConfig(order=args.order)
        out = Path(args.out or f"results/{args.backend}")
        specs = build_units(args.backend, study, args.episodes, args.seed, sheet, task, args.candidates, out)
        claim(out, RESULT_FILES, [s.settings_key() for s in specs], args.overwrite)
        media = media_from_args(args)  # InvalidInput: unknown camera, bad size, unwritable --record/--video
        check_writable_dir(out)
        gl_error = None
        try:
            media.check_gl()  # picks EGL or OSMesa before MuJoCo is imported
        except RenderUnavailable as err:
            gl_error, media = err, media.without_video()  # the study still runs and writes its results
        specs = [dataclasses.replace(s, media=media if media.enabled else None) for s in specs]
        commit = git_commit()  # read before any result file is rewritten: the commit of the code that runs
        invocation = Invocation(out, [(s, out) for s in specs])
        with stack:
            units, failure = run_recording_failures(specs, out, workers=args.workers, progress=not args.no_progress,
                                                    executor=executor)
        wall = invocation.elapsed()
        rows, _, table = write_outputs(out, units, study, backend=args.backend, episodes=args.episodes,
                                       seed=args.seed, sheet=sheet, task=task, workers=args.workers,
                                       command=command, args=vars(args), wall=invocation.fields(commit),
                                       commit=commit)
        failed = sum(r["status"] != "ok" for r in rows)
        print(f"wrote {out}/table.md ({len(rows)} episodes, {failed} failed) in {wall:.1f} s")
        print(table.split("## Improvement over no-tension, geo")[0])
        for message in dict.fromkeys(m for unit in units for m in unit.get("media_errors", [])):
            print(f"warning: {message}", file=sys.stderr)
        if gl_error is not None:
            raise RenderUnavailable(f"{gl_error}; the results were written without videos")  # exit status 2
        if failure is not None:
            raise BenchmarkError(f"{failure}; the other units were written, the failed ones as n/a")
    return 0


if __name__ == "__main__":
    sys.exit(main())
