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
import dataclasses
import math
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from . import report
from .cli_util import exit_on_user_error
from .config import SheetConfig
from .contours import BUILTIN_CONTOURS, load_contours, parse_shapes
from .errors import InvalidInput, unknown_choice
from .io import check_writable_dir, write_bytes_atomic, write_csv_atomic, write_json_atomic, write_text_atomic
from .physics import BACKENDS, check_backend
from .run import RESULT_COLUMNS, _git_commit, _versions
from .runner import UnitSpec, run_units
from .task import TaskConfig

AXES = {
    "noise": ("process noise sigma (sim units)", [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]),
    "gravity": ("gravity magnitude (sim units/s²)", [0.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0, 3800.0]),
    "resolution": ("mesh rows = cols", [5, 10, 15, 20, 25, 30, 40, 50]),
}


def sheet_for(axis: str, value: float, nominal: SheetConfig) -> SheetConfig:
    if axis == "noise":
        return nominal.replace(noise_sigma=float(value))
    if axis == "gravity":
        return nominal.replace(gravity=-abs(float(value)))
    return nominal.replace(rows=int(value), cols=int(value))


def parse_values(axis: str, text: str | None) -> list[float]:
    if not text:
        return list(AXES[axis][1])
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InvalidInput(f"invalid --values {text!r}; valid: comma-separated numbers") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise InvalidInput(f"invalid --values {text!r}; valid: comma-separated finite numbers")
    if axis == "resolution":
        values = [int(v) for v in values]
    return values


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m benchmark.study", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("axis", help=f"one of {', '.join(AXES)}")
    parser.add_argument("--backend", default="spring", help=f"one of {', '.join(BACKENDS)}")
    parser.add_argument("--shape", default="15", help="contour id(s) (default 15, the hairpin: an open contour "
                        "of 2 segments, so that MDRL differs from DRL, as for the seed paper's shape 11)")
    parser.add_argument("--methods", default="no-tension,fixed,analytic")
    parser.add_argument("--values", default=None, help="comma list of axis values (default: the paper's range)")
    parser.add_argument("--episodes", type=int, default=10, help="test episodes per value and method")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--candidates", type=int, default=30)
    parser.add_argument("--contours", default=None)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default=None)
    parser.add_argument("--no-progress", action="store_true")
    return parser


def summarise_axis(rows: list[dict], values: list, shapes: list[int], methods: list[str]) -> list[dict]:
    summary = []
    for value in values:
        mine = [r for r in rows if r["value"] == value]
        for entry in report.summarise(mine, shapes, methods):
            summary.append({"value": value, **entry})
    return summary


def plot_axis(summary: list[dict], methods: list[str], axis: str, path: Path, title: str) -> None:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    colours = dict(zip(methods, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for method in methods:
        mine = [e for e in summary if e["method"] == method]
        xs = [e["value"] for e in mine]
        style = {"marker": "o", "label": method, "color": colours[method]}
        axes[0].errorbar(xs, [e["symdiff_mean"] for e in mine], [e["symdiff_std"] for e in mine], capsize=3, **style)
        if method != "no-tension":
            axes[1].plot(xs, [100 * e.get("improvement", np.nan) for e in mine], **style)
            axes[2].plot(xs, [100 * e.get("improvement_symdiff", np.nan) for e in mine], **style)
    for ax in axes[1:]:  # a near-zero no-tension error makes ratios explode; keep the readable range
        low, high = ax.get_ylim()
        ax.set_ylim(max(low, -100), min(high, 100))
    axes[0].set_ylabel("symmetric difference (sim units²)")
    axes[1].set_ylabel("improvement, grid score (%)")
    axes[2].set_ylabel("improvement, symdiff (%)")
    for ax in axes:
        ax.set_xlabel(AXES[axis][0])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    write_bytes_atomic(path, buffer.getvalue())


def table_axis(summary: list[dict], methods: list[str], axis: str, title: str, command: str) -> str:
    lines = [f"# {title}", "", f"Produced by: `{command}`", "",
             (f"| {AXES[axis][0]} | method | grid score | symdiff (sim units²) | improvement score (%) | "
              "improvement symdiff (%) | failed |"), "|---|---|---|---|---|---|---|"]
    for e in summary:
        lines.append(f"| {e['value']:g} | {e['method']} | {report._pm(e['score_mean'], e['score_std'])} | "
                     f"{report._pm(e['symdiff_mean'], e['symdiff_std'], 0)} | "
                     f"{report._pct(e.get('improvement', float('nan')))} | "
                     f"{report._pct(e.get('improvement_symdiff', float('nan')))} | {e['failed']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from baselines.registry import parse_methods

    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    command = "python -m benchmark.study " + shlex.join(argv)
    with exit_on_user_error():
        if args.axis not in AXES:
            raise unknown_choice("axis", args.axis, AXES)
        check_backend(args.backend)
        methods = parse_methods(args.methods)
        methods = methods if "no-tension" in methods else ["no-tension"] + methods
        contours = load_contours(args.contours) if args.contours else BUILTIN_CONTOURS
        shapes = parse_shapes(args.shape, contours)
        values = parse_values(args.axis, args.values)
        nominal = SheetConfig()
        sheets = [sheet_for(args.axis, v, nominal) for v in values]  # validates every value first
        out = check_writable_dir(args.out or f"results/robustness/{args.axis}")
        task = TaskConfig()
        specs, owner = [], []
        for value, sheet in zip(values, sheets):
            train = sheet if args.axis == "resolution" else nominal
            for shape in shapes:
                for m in methods:
                    kwargs = {} if m == "no-tension" else {"n_candidates": args.candidates}
                    specs.append(UnitSpec(args.backend, contours[shape], m, args.episodes, args.seed, sheet, task,
                                          kwargs, str(out), train_sheet=train))
                    owner.append(value)
        began = time.perf_counter()
        units = run_units(specs, out, workers=args.workers, progress=not args.no_progress)
        rows = [{**row, "value": value} for unit, value in zip(units, owner) for row in unit["rows"]]
        summary = summarise_axis(rows, values, shapes, methods)
        title = f"Robustness to {AXES[args.axis][0]}, shape(s) {args.shape}, `{args.backend}` backend"
        write_csv_atomic(out / "results.csv", rows, ["value"] + RESULT_COLUMNS)
        write_csv_atomic(out / "summary.csv", summary, ["value"] + report.SUMMARY_COLUMNS)
        write_text_atomic(out / "table.md", table_axis(summary, methods, args.axis, title, command))
        plot_axis(summary, methods, args.axis, out / "robustness.png", title)
        write_json_atomic(out / "config.json", {
            "command": command, "args": vars(args), "values": values, "nominal": dataclasses.asdict(nominal),
            "units": [{"value": value, "shape": u["shape"], "method": u["method"], "key": u["key"],
                       "policy": u["policy"], "wall_s": u["wall_s"]} for u, value in zip(units, owner)],
            "versions": _versions(), "git_commit": _git_commit(),
            "wall_s_this_invocation": round(time.perf_counter() - began, 2),
        })  # fmt: skip
        print(table_axis(summary, methods, args.axis, title, command))
    return 0


if __name__ == "__main__":
    sys.exit(main())
