"""The study of the seed paper's Table 1 on one backend: units over contours and methods, then the tables.

:func:`build_units` turns validated settings into the (shape, method) units of
the runner; :func:`write_outputs` writes ``results.csv`` (one row per
episode), ``summary.csv``, ``table.md``, ``improvement.png`` and
``config.json`` (the command, every setting, package versions, the commit).
The command line over it is ``python -m benchmark.run``.
"""

from __future__ import annotations

import dataclasses
import gzip
import os
from pathlib import Path

from benchmark.core.atomic_io import csv_bytes, json_bytes, write_files_atomic
from benchmark.core.config import SheetConfig
from benchmark.core.errors import BenchmarkError
from benchmark.core.provenance import versions
from benchmark.core.seeds import selection_seeds, test_seeds
from benchmark.tasks.episode import TaskConfig
from benchmark.tasks.segment_order import check_searchable

from . import curves, report
from .cli import StudyArgs
from .runner import UnitSpec, run_units

RESULT_FILES = ["results.csv", "summary.csv", "table.md", "improvement.png", curves.CURVES_FILE,
                curves.LEGACY_CURVES_FILE,
                "learning_curves.png", "config.json"]
RESULT_COLUMNS = ["backend", "shape", "name", "method", "train_seed", "episode", "seed", "score", "symdiff", "status",
                  "steps",
                  "updates", "refused_moves", "missed_pinches", "pinch_points", "wall_s"]
# Noise-free episodes are deterministic, so repeats only matter with noise; MuJoCo episodes cost
# ~0.7 s each, and 5 keep the default mujoco study within 10 minutes on 2 cores.
DEFAULT_EPISODES = {"spring": 20, "mujoco": 5}
DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))


def build_units(backend: str, study: StudyArgs, episodes: int, seed: int, sheet: SheetConfig, task: TaskConfig,
                candidates: int, out: Path, train_sheet: SheetConfig | None = None) -> list[UnitSpec]:
    """One unit per (shape, method, training seed), shapes outermost, in the order given."""
    for shape in study.shapes:
        check_searchable(study.contours[shape], task)
    return [UnitSpec(backend, study.contours[s], m, episodes, seed, sheet, task, study.method_kwargs(m, candidates),
                     str(out), train_sheet=train_sheet, train_seed=r)
            for s in study.shapes for m in study.methods for r in study.runs(m)]


def units_after_failure(specs: list[UnitSpec], out: Path, error: str) -> list[dict]:
    """The unit records of ``specs`` after a run in which some failed: each stored unit as it is, each missing
    one as a record of failed episodes whose status names ``error`` (the table shows it as n/a with the reason).
    """
    from .runner import load_unit  # noqa: PLC0415

    reason = "failed: " + (error.strip().splitlines() or ["unknown error"])[-1][:300]
    records = []
    for spec in specs:
        record, _ = load_unit(spec, out)
        if record is None:
            rows = [{"backend": spec.backend, "shape": spec.contour.id, "name": spec.contour.name,
                     "method": spec.method, "train_seed": spec.train_seed, "episode": e, "seed": seed,
                     "status": reason, "score": float("nan"), "symdiff": float("nan")}
                    for e, seed in enumerate(test_seeds(spec.seed, spec.episodes))]
            record = {"key": spec.key(), "settings_key": spec.settings_key(), "git_commit": None,
                      "shape": spec.contour.id, "method": spec.method, "train_seed": spec.train_seed,
                      "test_seeds": test_seeds(spec.seed, spec.episodes), "order": [], "curves": [],
                      "prepare_s": 0.0, "wall_s": 0.0, "policy": {"failed": reason}, "rows": rows}
        records.append(record)
    return records


def run_recording_failures(specs: list[UnitSpec], out: Path, **kwargs) -> tuple[list[dict], BenchmarkError | None]:
    """``run_units(specs, out, **kwargs)``; when some units fail (BenchmarkError), the stored records and
    the failed ones as n/a (:func:`units_after_failure`), with the error, so that the tables are still written."""
    try:
        return run_units(specs, out, **kwargs), None
    except BenchmarkError as err:
        return units_after_failure(specs, out, str(err)), err


def write_outputs(out: Path, units: list[dict], study: StudyArgs, *, backend: str, episodes: int, seed: int,
                  sheet: SheetConfig, task: TaskConfig, workers: int, command: str, args: dict,
                  wall: dict, commit: str | None) -> tuple[list[dict], list[dict], str]:
    """Write the study's files into ``out``; returns (episode rows, summary, the table's markdown).

    ``wall``: the wall-time fields of config.json (:meth:`results_folder.Invocation.fields`).
    """
    rows = [row for unit in units for row in unit["rows"]]
    summary = report.summarise(rows, study.shapes, study.methods)
    title = f"Tensioning methods on the `{backend}` backend ({sheet.rows}x{sheet.cols} mesh, " \
            f"{episodes} test episodes, seed {seed})"
    timing = report.timing_line(units, study.methods, workers)
    protocol = report.protocol_line(episodes, seed, study.selection_episodes, study.train_seeds, study.methods)
    table = report.table_markdown(summary, rows, study.methods, title, command, timing,
                                  report.rules_line(sheet, task), protocol)
    files = {
        "results.csv": csv_bytes(rows, RESULT_COLUMNS),
        "summary.csv": csv_bytes(summary, report.SUMMARY_COLUMNS),
        "table.md": table.encode("utf-8"),
        "improvement.png": report.plot_improvements(summary, rows, study.methods, title),
    }
    trained = curves.curve_rows(units)
    if trained:
        files[curves.CURVES_FILE] = gzip.compress(csv_bytes(trained, curves.CURVE_COLUMNS), compresslevel=9, mtime=0)
        files["learning_curves.png"] = curves.plot_chosen(units, title)
    files["config.json"] = json_bytes({
        "command": command, "args": args, "sheet": dataclasses.asdict(sheet),
        "task": dataclasses.asdict(task), "shapes": study.shapes, "methods": study.methods,
        "seeds": {"test": test_seeds(seed, episodes), "selection": selection_seeds(seed, study.selection_episodes),
                  "train": list(range(study.train_seeds))},
        "units": [{"shape": u["shape"], "method": u["method"], "train_seed": u.get("train_seed", 0), "key": u["key"],
                   "settings_key": u["settings_key"], "git_commit": u.get("git_commit"), "order": u["order"],
                   "test_seeds": u.get("test_seeds"), "policy": u["policy"], "prepare_s": u["prepare_s"],
                   "wall_s": u["wall_s"]} for u in units],
        "versions": versions(), "git_commit": commit, **wall,
    })  # fmt: skip
    write_files_atomic({out / name: data for name, data in files.items() if data is not None})
    if curves.CURVES_FILE in files:
        (out / curves.LEGACY_CURVES_FILE).unlink(missing_ok=True)  # the same curves, now compressed
    return rows, summary, table
