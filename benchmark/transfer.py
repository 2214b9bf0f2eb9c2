"""`python -m benchmark.transfer`: methods prepared on one backend, tested on the other.

For each direction ``A:B`` (default both: spring:mujoco,mujoco:spring) every method is prepared on A
(pinch point chosen, policy trained and chosen on A's selection episodes) and tested on A and on B, on
the same test seeds. ``transfer.md`` shows per method the mean improvement over each backend's own
no-tension, the change, and the methods' ranks under both physics. Example (DRL and MDRL trained on
spring, reusing Table 1's trained candidates)::

    python -m benchmark.transfer --directions spring:mujoco --methods no-tension,fixed,analytic,drl,mdrl \\
        --policies-from results/table1

Writes ``results.csv``, ``transfer.md`` and ``config.json`` into ``--out`` (default
``results/transfer``); finished units resume like benchmark.run.
"""

from __future__ import annotations

import argparse
import sys

from benchmark.core.atomic_io import check_writable_dir
from benchmark.core.provenance import command_line
from benchmark.experiments.cli import (
    add_sheet_args,
    add_study_args,
    check_policies_from,
    exit_on_user_error,
    resolve_study_args,
    sheet_config_from_args,
    study_executor,
)
from benchmark.experiments.table1 import DEFAULT_WORKERS
from benchmark.experiments.transfer import DEFAULT_DIRECTIONS, parse_directions, run_transfer


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmark.transfer", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--directions", default=DEFAULT_DIRECTIONS,
                        help=f"comma list of PREPARED_ON:TESTED_ON backend pairs (default {DEFAULT_DIRECTIONS})")
    add_study_args(parser, episodes=5, workers=DEFAULT_WORKERS)
    parser.add_argument("--out", default="results/transfer")
    parser.add_argument("--policies-from", default=None, metavar="DIR",
                        help="a results folder (e.g. results/table1) whose trained candidates of the same settings "
                             "are copied instead of trained again")
    add_sheet_args(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    command = command_line("python -m benchmark.transfer", argv)
    with exit_on_user_error():
        directions = parse_directions(args.directions)
        study = resolve_study_args(args)
        sheet = sheet_config_from_args(args)
        policies_from = check_policies_from(args.policies_from)
        with study_executor(args) as executor:
            out = check_writable_dir(args.out)
            text = run_transfer(directions, study, episodes=args.episodes, seed=args.seed,
                                candidates=args.candidates, sheet=sheet, out=out, workers=args.workers,
                                progress=not args.no_progress, command=command, args=vars(args),
                                overwrite=args.overwrite, executor=executor, policies_from=policies_from)
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
