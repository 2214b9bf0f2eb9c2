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
import shlex
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from . import report
from .cli_util import add_sheet_args, exit_on_user_error, sheet_config_from_args
from .config import SheetConfig
from .contours import BUILTIN_CONTOURS, load_contours, parse_shapes
from .io import check_writable_dir, write_csv_atomic, write_text_atomic
from .physics import make_backend
from .run import DEFAULT_WORKERS
from .runner import UnitSpec, run_units
from .task import TaskConfig

BACKEND_PAIR = ("spring", "mujoco")
PULLS = {"+y": (0.0, 1.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+z": (0.0, 0.0, 1.0)}  # unit directions


def deformation_field(backend_name: str, config: SheetConfig, point: tuple[float, float], direction,
                      distance: float = 30.0, hold_updates: int = 60) -> np.ndarray:
    """Displacement (N, 3) of every vertex from the settled sheet after pulling the pinch by
    ``distance`` units along ``direction`` (one unit per update) and holding it."""
    backend = make_backend(backend_name, config)
    backend.reset(0)
    backend.settle()
    settled = backend.state().positions
    backend.pinch(*point)
    step = np.asarray(direction, dtype=float)
    for _ in range(int(distance)):
        backend.move_pinch(*step)
        backend.update()
    for _ in range(hold_updates):
        backend.update()
    return backend.state().positions - settled


def static_check(config: SheetConfig, point=(290.0, 350.0), backends=BACKEND_PAIR) -> list[dict]:
    """RMS difference of the displacement fields of ``backends`` under each pull, sim units."""
    rows = []
    for label, direction in PULLS.items():
        fields = [deformation_field(b, config, point, direction) for b in backends]
        diff = fields[0] - fields[1]
        rows.append({"pull": label, "point": f"({point[0]:g}, {point[1]:g})",
                     "rms_diff": float(np.sqrt((diff**2).sum(axis=1).mean())),
                     **{f"rms_{b}": float(np.sqrt((f**2).sum(axis=1).mean())) for b, f in zip(backends, fields)}})
    return rows


def rank_agreement(summaries: dict[str, list[dict]], shapes: list[int], methods: list[str]) -> tuple[dict, float]:
    """Kendall's tau of the methods' mean scores per shape, Spearman's rho over all improvements."""
    get = {b: {(e["shape"], e["method"]): e for e in s} for b, s in summaries.items()}
    a, b = BACKEND_PAIR
    taus = {}
    for shape in shapes:
        xs = [get[a][(shape, m)]["score_mean"] for m in methods]
        ys = [get[b][(shape, m)]["score_mean"] for m in methods]
        taus[shape] = float(stats.kendalltau(xs, ys).statistic) if len(methods) > 1 else float("nan")
    others = [m for m in methods if m != "no-tension"]
    xs = [get[a][(s, m)].get("improvement", np.nan) for s in shapes for m in others]
    ys = [get[b][(s, m)].get("improvement", np.nan) for s in shapes for m in others]
    ok = np.isfinite(xs) & np.isfinite(ys)
    rho = float(stats.spearmanr(np.asarray(xs)[ok], np.asarray(ys)[ok]).statistic) if ok.sum() > 2 else float("nan")
    return taus, rho


def compare_markdown(summaries, shapes, methods, taus, rho, deformation, command) -> str:
    a, b = BACKEND_PAIR
    get = {k: {(e["shape"], e["method"]): e for e in s} for k, s in summaries.items()}
    others = [m for m in methods if m != "no-tension"]
    lines = [f"# Backend comparison: `{a}` vs `{b}`", "", f"Produced by: `{command}`", "",
             ("Scores are the 2017 grid score (-score, 0 perfect); improvements in % over no-tension. "
              "**disagree** marks a shape where the backends order the methods differently (Kendall tau < 1) "
              "or where one backend's improvement has the other sign."), "",
             "| shape | " + " | ".join(f"no-tension {k}" for k in BACKEND_PAIR) + " | "
             + " | ".join(f"{m} {k}" for m in others for k in BACKEND_PAIR) + " | tau | |",
             "|" + "---|" * (3 + 2 * len(others) + 2)]
    disagreements = []
    for shape in shapes:
        cells = [str(shape)] + [report._pm(get[k][(shape, "no-tension")]["score_mean"],
                                           get[k][(shape, "no-tension")]["score_std"]) for k in BACKEND_PAIR]
        flip = False
        for m in others:
            va, vb = (get[k][(shape, m)].get("improvement", np.nan) for k in BACKEND_PAIR)
            flip |= bool(np.isfinite(va) and np.isfinite(vb) and np.sign(va) != np.sign(vb))
            cells += [report._pct(va), report._pct(vb)]
        tau = taus[shape]
        disagree = flip or (np.isfinite(tau) and tau < 1 - 1e-9)
        disagreements += [shape] if disagree else []
        cells += [f"{tau:+.2f}" if np.isfinite(tau) else "n/a", "**disagree**" if disagree else ""]
        lines.append("| " + " | ".join(cells) + " |")
    finite = [t for t in taus.values() if np.isfinite(t)]
    mean_tau = float(np.mean(finite)) if finite else float("nan")
    lines += ["", (f"Rank agreement: mean Kendall tau over shapes {mean_tau:+.2f}; "
                   f"Spearman rho over all (shape, method) improvements {rho:+.2f}."), "",
              (f"The backends disagree on {len(disagreements)} of {len(shapes)} shapes"
               + (f" ({', '.join(map(str, disagreements))})." if disagreements else ".")), "",
              "## Static deformation check", "",
              "Same pinch, pulled 30 units (one per update) and held 60 updates, on both settled sheets.", "",
              "| pull | pinch | RMS difference | " + " | ".join(f"RMS displacement {k}" for k in BACKEND_PAIR) + " |",
              "|---|---|---|---|---|"]
    for row in deformation:
        lines.append(f"| {row['pull']} | {row['point']} | {row['rms_diff']:.2f} | "
                     + " | ".join(f"{row[f'rms_{k}']:.2f}" for k in BACKEND_PAIR) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from baselines.registry import parse_methods

    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m benchmark.compare", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", default="1-17")
    parser.add_argument("--methods", default="no-tension,fixed,analytic")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--candidates", type=int, default=30)
    parser.add_argument("--contours", default=None)
    parser.add_argument("--workers", type=int, default=DEFAULT_WORKERS)
    parser.add_argument("--out", default="results/compare")
    parser.add_argument("--runs", default="results", help="root of the per-backend unit folders")
    parser.add_argument("--no-progress", action="store_true")
    add_sheet_args(parser)
    args = parser.parse_args(argv)
    command = "python -m benchmark.compare " + shlex.join(argv)
    with exit_on_user_error():
        methods = parse_methods(args.methods)
        methods = methods if "no-tension" in methods else ["no-tension"] + methods
        contours = load_contours(args.contours) if args.contours else BUILTIN_CONTOURS
        shapes = parse_shapes(args.shapes, contours)
        sheet = sheet_config_from_args(args)
        out = check_writable_dir(args.out)
        summaries, rows = {}, []
        for backend in BACKEND_PAIR:
            specs = [UnitSpec(backend, contours[s], m, args.episodes, args.seed, sheet, TaskConfig(),
                              {} if m == "no-tension" else {"n_candidates": args.candidates},
                              str(Path(args.runs) / backend))
                     for s in shapes for m in methods]
            units = run_units(specs, check_writable_dir(Path(args.runs) / backend), workers=args.workers,
                              progress=not args.no_progress)
            backend_rows = [r for u in units for r in u["rows"]]
            rows += backend_rows
            summaries[backend] = report.summarise(backend_rows, shapes, methods)
        taus, rho = rank_agreement(summaries, shapes, methods)
        deformation = static_check(sheet)
        text = compare_markdown(summaries, shapes, methods, taus, rho, deformation, command)
        write_csv_atomic(out / "compare.csv", [e for s in summaries.values() for e in s], report.SUMMARY_COLUMNS)
        write_text_atomic(out / "compare.md", text)
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
