"""`python -m benchmark.study AXIS`: robustness of the tensioning methods (the seed paper's Sec. 4.2).

AXIS is ``noise`` (process noise sigma, sim units), ``gravity`` (sim units/s^2, as a magnitude:
the sheet is pulled down by -G) or ``resolution`` (rows = cols). For noise and gravity the methods
are prepared (fixed: pinch point chosen; DRL: trained) on the nominal sheet and tested on the
perturbed one, as in the paper; for resolution they are prepared on each mesh. Example::

    python -m benchmark.study gravity --shape 15 --values 0,500,1000,1500,2000,2500,3000,3800

Writes ``results.csv``, ``summary.csv``, ``table.md``, ``robustness.png`` and ``config.json``
into ``--out`` (default ``results/robustness/<axis>``); finished units resume like benchmark.run.
"""

from __future__ import annotations

import argparse
import sys

from benchmark.core.atomic_io import check_writable_dir
from benchmark.core.config import SheetConfig
from benchmark.core.errors import unknown_choice
from benchmark.core.provenance import command_line
from benchmark.experiments.axes import AXES, parse_values, sheet_for
from benchmark.experiments.cli import (
    add_study_args,
    check_policies_from,
    exit_on_user_error,
    resolve_study_args,
    study_executor,
)
from benchmark.experiments.studies import run_study
from benchmark.physics import BACKENDS, check_backend


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmark.study", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("axis", help=f"one of {', '.join(AXES)}")
    parser.add_argument("--backend", default="spring", help=f"one of {', '.join(BACKENDS)}")
    add_study_args(parser, shapes_flag="--shape", shapes="15", episodes=10, workers=1,
                   shapes_help="contour id(s) (default 15, the hairpin: an open contour of 2 segments, so that "
                               "MDRL differs from DRL, as for the seed paper's shape 11)")
    parser.add_argument("--values", default=None, help="comma list of axis values (default: the paper's range)")
    parser.add_argument("--out", default=None)
    parser.add_argument("--policies-from", default=None, metavar="DIR",
                        help="a results folder (e.g. results/spring) whose trained candidates of the same settings "
                             "are copied instead of trained again")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    command = command_line("python -m benchmark.study", argv)
    with exit_on_user_error():
        if args.axis not in AXES:
            raise unknown_choice("axis", args.axis, AXES)
        check_backend(args.backend)
        study = resolve_study_args(args)
        values = parse_values(args.axis, args.values)
        for value in values:  # validates every value before anything is written
            sheet_for(args.axis, value, SheetConfig())
        policies_from = check_policies_from(args.policies_from)
        with study_executor(args) as executor:
            out = check_writable_dir(args.out or f"results/robustness/{args.axis}")
            table = run_study(args.axis, values, study, backend=args.backend, episodes=args.episodes, seed=args.seed,
                              candidates=args.candidates, out=out, workers=args.workers,
                              progress=not args.no_progress, command=command, args=vars(args),
                              overwrite=args.overwrite, executor=executor,
                              policies_from=policies_from)
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
