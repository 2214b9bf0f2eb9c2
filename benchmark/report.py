"""`python -m benchmark.report`: write the study's report, ``results/README.md``, from the results folders.

Example::

    python -m benchmark.report --results results

Reads each folder's ``results.csv`` and ``config.json`` (Table 1 on both backends, the robustness
studies, the comparison), computes the aggregates with their confidence intervals and holds the
published claims against them; writes nothing but ``<results>/README.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from benchmark.core.errors import InvalidInput
from benchmark.experiments.cli import exit_on_user_error
from benchmark.experiments.readme import write_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.report", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", default="results", help="the results folder (default results)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    with exit_on_user_error():
        results = Path(args.results)
        if not str(args.results).strip() or not results.is_dir():
            raise InvalidInput(f"invalid --results {args.results!r}; valid: an existing results folder")
        print(f"wrote {write_report(results)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
