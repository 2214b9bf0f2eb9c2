"""Summaries, the Table 1 markdown and plots of a study's episode rows."""

from __future__ import annotations

import math

import numpy as np

from benchmark.core.atomic_io import figure_bytes
from benchmark.core.config import SheetConfig
from benchmark.core.metrics import LEAK_SCORE, improvement
from benchmark.tasks.episode import TaskConfig

SCORED = ("ok", "leak")  # statuses of an episode that was cut to the end and scored
SUMMARY_COLUMNS = ["backend", "shape", "name", "method", "episodes", "failed", "leaks", "score_mean", "score_std",
                   "symdiff_mean", "symdiff_std", "improvement", "improvement_symdiff"]


def _stats(values: list[float]) -> tuple[float, float]:
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return float("nan"), float("nan")
    return float(arr.mean()), float(arr.std())


def _area_gain(area: float, area_none: float) -> float:
    """(A_none - A) / A_none: the share of the no-tension error area removed (0 when both are 0)."""
    if area_none == 0:
        return 0.0 if area == 0 else float("nan")
    return (area_none - area) / area_none


def summarise(rows: list[dict], shapes: list[int], methods: list[str]) -> list[dict]:
    """One row per (shape, method): means, stds, failures and improvement over no-tension.

    ``improvement`` uses the grid score, (S - S_none) / |S_none| (higher is better);
    ``improvement_symdiff`` the area, (A_none - A) / A_none (a smaller area is better).
    """
    summary = []
    for shape in shapes:
        base = None
        for method in methods + ([] if "no-tension" in methods else ["no-tension"]):
            mine = [r for r in rows if r["shape"] == shape and r["method"] == method]
            if not mine:
                continue
            ok = [r for r in mine if r["status"] in SCORED]  # a leak is scored (the 2017 penalty), and counted
            score, score_std = _stats([r["score"] for r in ok])
            area, area_std = _stats([r["symdiff"] for r in ok])
            entry = {"backend": mine[0]["backend"], "shape": shape, "name": mine[0]["name"], "method": method,
                     "episodes": len(mine), "failed": len(mine) - len(ok),
                     "leaks": sum(r["status"] == "leak" for r in mine), "score_mean": score,
                     "score_std": score_std, "symdiff_mean": area, "symdiff_std": area_std}
            if method == "no-tension":
                base = entry
            summary.append(entry)
        for entry in summary:
            if entry["shape"] == shape and base is not None:
                entry["improvement"] = improvement(entry["score_mean"], base["score_mean"])
                entry["improvement_symdiff"] = _area_gain(entry["symdiff_mean"], base["symdiff_mean"])
    return [e for e in summary if e["method"] in methods]


def pct(value: float) -> str:
    """A ratio as a signed percentage with one decimal, "n/a" when undefined."""
    return "n/a" if value is None or not math.isfinite(value) else f"{100 * value:+.1f}"


def pm(mean: float, std: float, digits: int = 1) -> str:
    """"mean ± std", "n/a" when the mean is undefined."""
    return "n/a" if not math.isfinite(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def timing_line(units: list[dict], methods: list[str], workers: int) -> str:
    """Compute time per method: the sum of its units' wall times (preparation, training and tests)."""
    total = {m: sum(u["wall_s"] for u in units if u["method"] == m) for m in methods}
    parts = ", ".join(f"{m} {total[m] / 60:.1f} min" for m in methods)
    return (f"Compute time per method (sum over its units, measured when each unit ran): {parts}; "
            f"with {workers} worker process(es) the wall time is about the sum / {workers}.")


def rules_line(sheet, task) -> str:
    """Which simulator and episode rules a table ran under (``SheetConfig``, ``TaskConfig``; see docs/)."""
    default_sheet, default_task = SheetConfig(), TaskConfig()
    chosen = [
        ("segments cut towards -x", "segments cut towards +x", task.cut_direction == "-x"),
        ("the scripted methods cut every trajectory point, the learned ones the halved path",
         "every method cuts the halved path", task.schedule == "2017"),
        ("held vertices keep their velocity", "a pinch without velocity", sheet.pinned_velocity),
        ("the scissors cut held vertices", "held vertices are uncuttable", sheet.cut_pinned),
    ]
    parts = [on if flag else f"{off} (option)" for on, off, flag in chosen]
    same = (task.cut_direction, task.schedule, sheet.pinned_velocity, sheet.cut_pinned) == (
        default_task.cut_direction, default_task.schedule, default_sheet.pinned_velocity, default_sheet.cut_pinned)
    return (f"Rules: {'the 2017 rules' if same else 'modified 2017 rules'}: {'; '.join(parts)}; a leaky cut scores "
            f"{LEAK_SCORE:g} (docs/simulator.md, docs/episode.md, docs/metrics.md).")


def table_markdown(summary: list[dict], methods: list[str], title: str, command: str, timing: str = "",
                   rules: str = "") -> str:
    """The seed paper's Table 1: per shape the no-tension score and each method's improvement in %."""
    others = [m for m in methods if m != "no-tension"]
    shapes = sorted({e["shape"] for e in summary})
    get = {(e["shape"], e["method"]): e for e in summary}
    lines = [f"# {title}", "", f"Produced by: `{command}`", ""] + ([rules, ""] if rules else []) \
        + ([timing, ""] if timing else [])
    for metric, label, base_label in (("improvement", "2017 grid score", "no-tension score"),
                                      ("improvement_symdiff", "geometric symmetric difference",
                                       "no-tension area (sim units²)")):
        lines += [f"## Improvement over no-tension, {label} (%)", ""]
        header = ["shape", "name", base_label] + others
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        columns = {m: [] for m in others}
        for shape in shapes:
            base = get.get((shape, "no-tension"))
            name = next(e["name"] for e in summary if e["shape"] == shape)
            if base is None:
                cell = "n/a"
            elif metric == "improvement":
                cell = pm(base["score_mean"], base["score_std"])
            else:
                cell = pm(base["symdiff_mean"], base["symdiff_std"], 0)
            cells = [str(shape), name, cell]
            for m in others:
                entry = get.get((shape, m))
                value = entry.get(metric, float("nan")) if entry else float("nan")
                columns[m].append(value)
                failed = f" ({entry['failed']} failed)" if entry and entry["failed"] else ""
                failed += f" ({entry['leaks']} leaked)" if entry and entry.get("leaks") else ""
                cells.append(pct(value) + failed)
            lines.append("| " + " | ".join(cells) + " |")
        for stat, fn in (("mean", np.nanmean), ("std", np.nanstd)):
            cells = [stat, "", ""]
            for m in others:
                vals = np.asarray(columns[m], dtype=float)
                cells.append(pct(float(fn(vals))) if np.isfinite(vals).any() else "n/a")
            lines.append("| " + " | ".join(cells) + " |")
        if others:
            wins = {m: int(np.sum(np.asarray(columns[m], dtype=float) > 0)) for m in others}
            lines += ["", "Contours improved: " + ", ".join(f"{m} {wins[m]}/{len(shapes)}" for m in others)]
        lines.append("")
    leaks = {m: sum(e.get("leaks", 0) for e in summary if e["method"] == m) for m in methods}
    episodes = {m: sum(e["episodes"] for e in summary if e["method"] == m) for m in methods}
    lines += [f"Leaky cuts (status=leak, scored {LEAK_SCORE:g} as the 2017 code did; see docs/metrics.md): "
              + ", ".join(f"{m} {leaks[m]}/{episodes[m]}" for m in methods) + ".", ""]
    return "\n".join(lines)


def plot_improvements(summary: list[dict], methods: list[str], title: str) -> bytes | None:
    """Bar chart: per-shape improvement of each method (grid score and symdiff), PNG bytes (None: no method)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    others = [m for m in methods if m != "no-tension"]
    if not others:
        return None
    shapes = sorted({e["shape"] for e in summary})
    get = {(e["shape"], e["method"]): e for e in summary}
    fig, axes = plt.subplots(2, 1, figsize=(max(6, 0.6 * len(shapes) + 2), 7), sharex=True)
    width = 0.8 / len(others)
    for ax, metric, label in ((axes[0], "improvement", "grid score"), (axes[1], "improvement_symdiff", "symdiff")):
        for k, m in enumerate(others):
            vals = [100 * get.get((s, m), {}).get(metric, np.nan) for s in shapes]
            ax.bar(np.arange(len(shapes)) + (k - (len(others) - 1) / 2) * width, vals, width, label=m)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_ylabel(f"improvement, {label} (%)")
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(ncol=len(others), fontsize=8)
    axes[0].set_title(title)
    axes[1].set_xticks(np.arange(len(shapes)), [str(s) for s in shapes])
    axes[1].set_xlabel("shape")
    fig.tight_layout()
    return figure_bytes(fig, dpi=110)
