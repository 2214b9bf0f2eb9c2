"""`python -m benchmark.perf`: updates per second of a backend.

Prints one line per repeat, the median, episodes per second of a no-tension
cut, and as its last line ``updates_per_s=<median>``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from benchmark.experiments.cli import add_sheet_args, check_at_least, exit_on_user_error, sheet_config_from_args
from benchmark.physics import BACKENDS, make_backend


def measure_updates(backend, updates: int) -> float:
    """Updates per second of a settled sheet with the scissors lowered in its centre."""
    cfg = backend.config
    backend.reset(0)
    backend.settle()
    centre = cfg.origin + 0.5 * cfg.span
    backend.set_scissors(centre, centre)
    backend.update()  # first call may compile
    start = time.perf_counter()
    for _ in range(updates):
        backend.update()
    return updates / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.perf", description=__doc__)
    parser.add_argument("--backend", default="spring", help=f"one of {', '.join(BACKENDS)}")
    parser.add_argument("--updates", type=int, default=None, help="updates per repeat (default: per backend)")
    parser.add_argument("--repeats", type=int, default=5)
    add_sheet_args(parser)
    args = parser.parse_args(argv)
    with exit_on_user_error():
        if args.updates is not None:
            check_at_least("--updates", args.updates, 1)
        check_at_least("--repeats", args.repeats, 1)
        config = sheet_config_from_args(args)
        backend = make_backend(args.backend, config)
        updates = args.updates or (2000 if args.backend == "spring" else 200)
        rates = []
        for k in range(args.repeats):
            rates.append(measure_updates(backend, updates))
            print(f"repeat {k}: {rates[-1]:,.0f} updates/s")
        median = statistics.median(rates)
        print(f"backend={args.backend} mesh={config.rows}x{config.cols} median {median:,.0f} updates/s "
              f"({1e6 / median:.1f} us per update, dt={config.dt} s)")
        print(f"updates_per_s={median:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
