"""The `spring` and `mujoco` backends held against each other.

Both backends run the same contours and methods (the segment order is the
reference one, so both cut the same task). :func:`compare_markdown` puts, per
shape, each backend's no-tension score and each method's improvement side by
side with the disagreements flagged; :func:`rank_agreement` gives Kendall's tau
per shape and Spearman's rho over every (shape, method) improvement;
:func:`static_check` pulls the same pinch on both settled sheets and gives the
RMS difference of the displacement fields next to each backend's own RMS
displacement. The command line over it is ``python -m benchmark.compare``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from scipy import stats

from benchmark.core.atomic_io import check_writable_dir, csv_bytes, json_bytes, write_files_atomic
from benchmark.core.config import SheetConfig
from benchmark.core.provenance import git_commit, versions
from benchmark.core.seeds import selection_seeds, test_seeds
from benchmark.physics import make_backend
from benchmark.tasks.episode import TaskConfig

from . import report, statistics
from .cli import StudyArgs
from .results_folder import Invocation, claim
from .runner import run_units
from .table1 import build_units

BACKEND_PAIR = ("spring", "mujoco")
COMPARE_FILES = ["compare.md", "compare.csv", "config.json"]
PULLS = {"+y": (0.0, 1.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+z": (0.0, 0.0, 1.0)}  # unit directions


def deformation_field(backend_name, config: SheetConfig, point: tuple[float, float], direction,
                      distance: float = 30.0, hold_updates: int = 60) -> np.ndarray:
    """Displacement (N, 3) of every vertex from the settled sheet after pulling the pinch by
    ``distance`` units along ``direction`` (one unit per update) and holding it."""
    backend = make_backend(backend_name, config) if isinstance(backend_name, str) else backend_name(config)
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
    """RMS difference of the displacement fields of ``backends`` under each pull, sim units, and as a fraction
    of the first backend's (the reference's) RMS displacement. A backend is a name or a callable(config)."""
    rows = []
    names = [b if isinstance(b, str) else getattr(b, "label", "custom") for b in backends]
    for label, direction in PULLS.items():
        fields = [deformation_field(b, config, point, direction) for b in backends]
        diff = fields[0] - fields[1]
        rms = {f"rms_{n}": float(np.sqrt((f**2).sum(axis=1).mean())) for n, f in zip(names, fields)}
        rms_diff = float(np.sqrt((diff**2).sum(axis=1).mean()))
        rows.append({"pull": label, "point": f"({point[0]:g}, {point[1]:g})", "rms_diff": rms_diff,
                     "rms_diff_fraction": rms_diff / max(rms[f"rms_{names[0]}"], 1e-12), **rms})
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


def _scores(rows: list[dict], shape: int, method: str) -> np.ndarray:
    return np.asarray([float(r["score"]) for r in rows if r["shape"] == shape and r["method"] == method
                       and r["status"] in statistics.SCORED], dtype=float)


def significant_disagreement(rows: dict[str, list[dict]], shape: int, methods: list[str]) -> list[str]:
    """What the backends disagree on for ``shape``, beyond the 95 % CIs: a pair of methods whose mean scores
    differ with opposite signs on the two backends, each difference's CI excluding 0 (``"i > j"`` on one,
    ``"i < j"`` on the other); an empty list when every difference is within its CI or agrees."""
    a, b = BACKEND_PAIR
    found = []
    for i, mi in enumerate(methods):
        for mj in methods[i + 1:]:
            signs = [statistics.stratified_difference([(_scores(rows[k], shape, mi), _scores(rows[k], shape, mj))])
                     .excludes_zero() for k in (a, b)]
            if signs[0] * signs[1] == -1:
                found.append(f"{mi} {'>' if signs[0] > 0 else '<'} {mj} on {a}, the opposite on {b}")
    return found


def compare_markdown(summaries, shapes, methods, taus, rho, deformation, command, rules: str = "",
                     rows: dict[str, list[dict]] | None = None) -> str:
    a, b = BACKEND_PAIR
    get = {k: {(e["shape"], e["method"]): e for e in s} for k, s in summaries.items()}
    others = [m for m in methods if m != "no-tension"]
    lines = [f"# Backend comparison: `{a}` vs `{b}`", "", f"Produced by: `{command}`", ""]
    lines += ([rules, ""] if rules else []) + [
             ("Scores are the 2017 grid score (-score, 0 perfect); improvements in % over no-tension. "
              "**disagree** marks a shape where the backends order two methods the opposite way beyond the "
              "confidence intervals: on each backend the difference of the two methods' mean scores has a 95 % "
              "bootstrap CI that excludes 0, and the signs are opposite (a difference within its CI, or a tie, "
              "is no disagreement)."), "",
             "| shape | " + " | ".join(f"no-tension {k}" for k in BACKEND_PAIR) + " | "
             + " | ".join(f"{m} {k}" for m in others for k in BACKEND_PAIR) + " | tau | |",
             "|" + "---|" * (3 + 2 * len(others) + 2)]
    disagreements = []
    for shape in shapes:
        cells = [str(shape)] + [report.pm(get[k][(shape, "no-tension")]["score_mean"],
                                           get[k][(shape, "no-tension")]["score_std"]) for k in BACKEND_PAIR]
        for m in others:
            cells += [report._cell(get[k].get((shape, m)), "improvement") for k in BACKEND_PAIR]
        tau = taus[shape]
        found = significant_disagreement(rows, shape, methods) if rows is not None else []
        disagree = bool(found)
        disagreements += [(shape, found)] if disagree else []
        cells += [f"{tau:+.2f}" if np.isfinite(tau) else "n/a", "**disagree**" if disagree else ""]
        lines.append("| " + " | ".join(cells) + " |")
    finite = [t for t in taus.values() if np.isfinite(t)]
    mean_tau = float(np.mean(finite)) if finite else float("nan")
    lines += ["", (f"Rank agreement: mean Kendall tau over shapes {mean_tau:+.2f}; "
                   f"Spearman rho over all (shape, method) improvements {rho:+.2f}."), "",
              (f"The backends disagree beyond the CIs on {len(disagreements)} of {len(shapes)} shapes"
               + (": " + "; ".join(f"{s}: {', '.join(f)}" for s, f in disagreements) + "." if disagreements
                  else ".")), "",
              "## Static deformation check", "",
              "Same pinch, pulled 30 units (one per update) and held 60 updates, on both settled sheets.", "",
              "| pull | pinch | RMS difference | fraction of the displacement | "
              + " | ".join(f"RMS displacement {k}" for k in BACKEND_PAIR) + " |",
              "|---|---|---|---|---|---|"]
    for row in deformation:
        fraction = row.get("rms_diff_fraction", float("nan"))
        lines.append(f"| {row['pull']} | {row['point']} | {row['rms_diff']:.2f} | {fraction:.2f} | "
                     + " | ".join(f"{row[f'rms_{k}']:.2f}" for k in BACKEND_PAIR) + " |")
    return "\n".join(lines) + "\n"


def run_comparison(study: StudyArgs, *, episodes: int, seed: int, candidates: int, sheet: SheetConfig, out: Path,
                   runs: Path, workers: int, progress: bool, command: str, args: dict, overwrite: bool = False,
                   executor=None) -> str:
    """Run the units of both backends (under ``runs/<backend>``), write compare.md/.csv/config.json into ``out``.

    Refuses (InvalidInput) to replace a comparison of ``out`` made with other settings unless ``overwrite``.
    """
    specs = {backend: build_units(backend, study, episodes, seed, sheet, TaskConfig(), candidates, runs / backend)
             for backend in BACKEND_PAIR}
    claim(out, COMPARE_FILES, [s.settings_key() for b in BACKEND_PAIR for s in specs[b]], overwrite)
    commit = git_commit()  # read before any result file is rewritten
    summaries, records, rows = {}, [], {}
    invocation = Invocation(out, [(s, runs / b) for b in BACKEND_PAIR for s in specs[b]])
    for backend in BACKEND_PAIR:
        units = run_units(specs[backend], check_writable_dir(runs / backend), workers=workers, progress=progress,
                          executor=executor)
        rows[backend] = [r for u in units for r in u["rows"]]
        summaries[backend] = report.summarise(rows[backend], study.shapes, study.methods)
        records += [{"backend": backend, "shape": u["shape"], "method": u["method"], "key": u["key"],
                     "settings_key": u["settings_key"], "git_commit": u.get("git_commit"),
                     "wall_s": u["wall_s"]} for u in units]
    taus, rho = rank_agreement(summaries, study.shapes, study.methods)
    deformation = static_check(sheet)
    text = compare_markdown(summaries, study.shapes, study.methods, taus, rho, deformation, command,
                            report.rules_line(sheet, TaskConfig()), rows)
    write_files_atomic({
        out / "compare.csv": csv_bytes([e for s in summaries.values() for e in s], report.SUMMARY_COLUMNS),
        out / "compare.md": text.encode("utf-8"),
        out / "config.json": json_bytes({
            "command": command, "args": args, "sheet": dataclasses.asdict(sheet), "shapes": study.shapes,
            "methods": study.methods, "units": records, "deformation": deformation, "versions": versions(),
            "seeds": {"test": test_seeds(seed, episodes), "selection": selection_seeds(seed, study.selection_episodes),
                      "train": list(range(study.train_seeds))},
            "git_commit": commit, **invocation.fields(commit)}),
    })
    return text
