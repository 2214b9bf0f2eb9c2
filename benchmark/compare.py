"""`python -m benchmark.compare`: hold the `spring` and `mujoco` backends against each other.

Runs the same contours and methods on both backends (the segment order is the reference one, so both
cut the same task) and writes into ``--out``:

- ``compare.md``: per shape each backend's no-tension score and symdiff and each method's improvement,
  side by side, with the disagreements flagged; the rank agreement of the methods between backends
  (Kendall's tau per shape, Spearman's rho over every (shape, method) improvement); and a static
  deformation check: the same pinch pulls on both settled sheets, the RMS difference of the
  displacement fields in sim units next to each backend's own RMS displacement.
- ``compare.csv``.

The episodes run as the units of benchmark.run under ``--runs DIR/<backend>`` (default
``results/<backend>``): units are keyed by their settings, so those a benchmark.run with the same
settings already finished are reused, and an interrupted comparison resumes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmark.core.atomic_io import check_writable_dir
from benchmark.core.provenance import command_line
from benchmark.experiments.cli import (
    add_sheet_args,
    add_study_args,
    exit_on_user_error,
    resolve_study_args,
    sheet_config_from_args,
    study_executor,
)
from benchmark.experiments.comparison import run_comparison
from benchmark.experiments.table1 import DEFAULT_WORKERS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmark.compare", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_study_args(parser, episodes=5, workers=DEFAULT_WORKERS)
    parser.add_argument("--out", default="results/compare")
    parser.add_argument("--runs", default="results", help="root of the per-backend unit folders")
    add_sheet_args(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    command = command_line("python -m benchmark.compare", argv)
    with exit_on_user_error():
        study = resolve_study_args(args)
        sheet = sheet_config_from_args(args)
        with study_executor(args) as executor:
            out = check_writable_dir(args.out)
            text = run_comparison(study, episodes=args.episodes, seed=args.seed, candidates=args.candidates,
                                  sheet=sheet, out=out, runs=Path(args.runs), workers=args.workers,
                                  progress=not args.no_progress, command=command, args=vars(args),
                                  overwrite=args.overwrite, executor=executor)
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
