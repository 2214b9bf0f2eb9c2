"""Shared pieces of the command-line entry points: sheet arguments and one-line user errors."""

from __future__ import annotations

import argparse
import contextlib
import sys

from .config import CLIP_RULES, SheetConfig
from .errors import BenchmarkError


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


@contextlib.contextmanager
def exit_on_user_error():
    """Turn a BenchmarkError into one line on stderr and exit status 2."""
    try:
        yield
    except BenchmarkError as err:
        print(f"error: {err}", file=sys.stderr)
        raise SystemExit(2) from None
