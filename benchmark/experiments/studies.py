"""Robustness studies: the methods prepared on the nominal sheet and tested along one axis.

For noise and gravity the methods are prepared (fixed: pinch point chosen; DRL:
trained) on the nominal sheet and tested on the perturbed one, as in the seed
paper; for resolution they are prepared on each mesh. :func:`run_study` runs
the units and writes ``results.csv``, ``summary.csv``, ``table.md``,
``robustness.png`` and ``config.json``. The command line over it is
``python -m benchmark.study``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from benchmark.core.atomic_io import csv_bytes, figure_bytes, json_bytes, write_files_atomic
from benchmark.core.config import SheetConfig
from benchmark.core.errors import BenchmarkError
from benchmark.core.provenance import git_commit, versions
from benchmark.core.seeds import selection_seeds, test_seeds
from benchmark.tasks.episode import TaskConfig
from benchmark.tasks.segment_order import check_searchable

from . import report
from .axes import AXES, sheet_for
from .cli import StudyArgs
from .results_folder import Invocation, claim
from .runner import UnitSpec
from .table1 import RESULT_COLUMNS, run_recording_failures

STUDY_FILES = ["results.csv", "summary.csv", "table.md", "robustness.png", "config.json"]


def summarise_axis(rows: list[dict], values: list, shapes: list[int], methods: list[str]) -> list[dict]:
    summary = []
    for value in values:
        mine = [r for r in rows if r["value"] == value]
        for entry in report.summarise(mine, shapes, methods):
            summary.append({"value": value, **entry})
    return summary


def plot_axis(summary: list[dict], methods: list[str], axis: str, title: str) -> bytes:
    """The seed paper's Figs. 5 and 6: each method's improvement over no-tension against the axis with 95 %
    CI whiskers (grid score, symdiff), and the no-tension symmetric difference; PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    colours = dict(zip(methods, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for method in methods:
        mine = [e for e in summary if e["method"] == method]
        xs = [e["value"] for e in mine]
        style = {"marker": "o", "label": method, "color": colours[method], "capsize": 3}
        axes[0].errorbar(xs, [e["symdiff_mean"] for e in mine], [e["symdiff_std"] for e in mine], **style)
        if method == "no-tension":
            continue
        for ax, key in ((axes[1], "improvement"), (axes[2], "improvement_symdiff")):
            value = np.array([100 * e.get(key, np.nan) for e in mine])
            low = np.array([100 * e.get(f"{key}_low", np.nan) for e in mine])
            high = np.array([100 * e.get(f"{key}_high", np.nan) for e in mine])
            ax.errorbar(xs, value, np.nan_to_num(np.vstack([value - low, high - value])), **style)
    for ax in axes[1:]:  # a near-zero no-tension error makes ratios explode; keep the readable range
        low, high = ax.get_ylim()
        ax.set_ylim(max(low, -150), min(high, 150))
        ax.axhline(0, color="k", lw=0.8)
    axes[0].set_ylabel("symmetric difference (sim units², mean ± std)")
    axes[1].set_ylabel("improvement, grid score (%, 95 % CI)")
    axes[2].set_ylabel("improvement, symdiff (%, 95 % CI)")
    for ax in axes:
        ax.set_xlabel(AXES[axis][0])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return figure_bytes(fig, dpi=100)


def table_axis(summary: list[dict], methods: list[str], axis: str, title: str, command: str, rules: str = "",
               protocol: str = "") -> str:
    lines = [f"# {title}", "", f"Produced by: `{command}`", ""] + ([protocol, ""] if protocol else []) \
        + ([rules, ""] if rules else []) + [
             (f"| {AXES[axis][0]} | method | runs | grid score | symdiff (sim units²) | improvement score (%, 95 % CI) | "
              "improvement symdiff (%, 95 % CI) | failed | leaked |"), "|---|---|---|---|---|---|---|---|---|"]
    for e in summary:
        cells = [report._cell(e, key) if e["method"] != "no-tension" else "" for key in
                 ("improvement", "improvement_symdiff")]
        lines.append(f"| {e['value']:g} | {e['method']} | {e['episodes']} | {report.pm(e['score_mean'], e['score_std'])} | "
                     f"{report.pm(e['symdiff_mean'], e['symdiff_std'], 0)} | {cells[0]} | {cells[1]} | "
                     f"{e['failed']} | {e['leaks']} |")
    missing = [e for e in summary if e.get("reason")]
    if missing:
        lines += ["", "Could not run (n/a above): " + "; ".join(
            f"{e['value']:g} shape {e['shape']} {e['method']}: {e['reason']}" for e in missing) + "."]
    return "\n".join(lines) + "\n"


def run_study(axis: str, values: list, study: StudyArgs, *, backend: str, episodes: int, seed: int, candidates: int,
              out: Path, workers: int, progress: bool, command: str, args: dict, overwrite: bool = False,
              executor=None, policies_from: Path | None = None) -> str:
    """Run the study of ``axis`` over ``values`` and write its files into ``out``; returns the table.

    Refuses (InvalidInput) to replace result files of ``out`` made with other settings unless ``overwrite``.
    """
    nominal = SheetConfig()
    sheets = [sheet_for(axis, v, nominal) for v in values]
    task = TaskConfig()
    for shape in study.shapes:
        check_searchable(study.contours[shape], task)
    specs, owner = [], []
    for value, sheet in zip(values, sheets):
        train = sheet if axis == "resolution" else nominal
        for shape in study.shapes:
            for m in study.methods:
                for r in study.runs(m):
                    specs.append(UnitSpec(backend, study.contours[shape], m, episodes, seed, sheet, task,
                                          study.method_kwargs(m, candidates), str(out), train_sheet=train,
                                          train_seed=r))
                    owner.append(value)
    claim(out, STUDY_FILES, [s.settings_key() for s in specs], overwrite)
    commit = git_commit()  # read before any result file is rewritten
    invocation = Invocation(out, [(s, out) for s in specs])
    units, failure = run_recording_failures(specs, out, workers=workers, progress=progress, executor=executor,
                                            policies_from=policies_from)
    rows = [{**row, "value": value} for unit, value in zip(units, owner) for row in unit["rows"]]
    summary = summarise_axis(rows, values, study.shapes, study.methods)
    title = f"Robustness to {AXES[axis][0]}, shape(s) {args['shapes']}, `{backend}` backend"
    protocol = report.protocol_line(episodes, seed, study.selection_episodes, study.train_seeds, study.methods)
    table = table_axis(summary, study.methods, axis, title, command, report.rules_line(nominal, task), protocol)
    files = {
        "results.csv": csv_bytes(rows, ["value"] + RESULT_COLUMNS),
        "summary.csv": csv_bytes(summary, ["value"] + report.SUMMARY_COLUMNS),
        "table.md": table.encode("utf-8"),
        "robustness.png": plot_axis(summary, study.methods, axis, title),
    }
    files["config.json"] = json_bytes({
        "command": command, "args": args, "values": values, "nominal": dataclasses.asdict(nominal),
        "seeds": {"test": test_seeds(seed, episodes), "selection": selection_seeds(seed, study.selection_episodes),
                  "train": list(range(study.train_seeds))},
        "units": [{"value": value, "shape": u["shape"], "method": u["method"], "train_seed": u.get("train_seed", 0),
                   "key": u["key"], "test_seeds": u.get("test_seeds"),
                   "settings_key": u["settings_key"], "git_commit": u.get("git_commit"),
                   "policy": u["policy"], "wall_s": u["wall_s"]} for u, value in zip(units, owner)],
        "versions": versions(), "git_commit": commit, **invocation.fields(commit),
    })  # fmt: skip
    write_files_atomic({out / name: data for name, data in files.items()})
    if failure is not None:
        raise BenchmarkError(f"{failure}; the other units were written, the failed ones as n/a")
    return table
