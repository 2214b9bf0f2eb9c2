"""Summaries, the Table 1 markdown and plots of a study's episode rows."""

from __future__ import annotations

import math

import numpy as np

from baselines.registry import LEARNED_METHODS
from benchmark.core.atomic_io import figure_bytes
from benchmark.core.config import SheetConfig
from benchmark.core.metrics import LEAK_SCORE
from benchmark.core.seeds import selection_seeds, test_seeds
from benchmark.tasks.episode import TaskConfig

from . import statistics

SCORED = ("ok", "leak")  # statuses of an episode that was cut to the end and scored
SUMMARY_COLUMNS = ["backend", "shape", "name", "method", "episodes", "train_seeds", "failed", "leaks", "score_mean",
                   "score_std", "symdiff_mean", "symdiff_std", "improvement", "improvement_low", "improvement_high",
                   "improvement_symdiff", "improvement_symdiff_low", "improvement_symdiff_high", "reason"]


def _stats(values: list[float]) -> tuple[float, float]:
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return float("nan"), float("nan")
    return float(arr.mean()), float(arr.std())


def summarise(rows: list[dict], shapes: list[int], methods: list[str]) -> list[dict]:
    """One row per (shape, method): means, stds, failures and improvement over no-tension with its 95 % CI.

    ``improvement`` uses the grid score, (S - S_none) / |S_none| (higher is better);
    ``improvement_symdiff`` the area, (A_none - A) / A_none (a smaller area is better); each is the
    mean over the runs paired with no-tension by test seed, with a bootstrap CI
    (:mod:`benchmark.experiments.statistics`). ``reason`` says why a method has no score on a contour.
    """
    summary = []
    for shape in shapes:
        for method in methods:
            mine = [r for r in rows if r["shape"] == shape and r["method"] == method]
            if not mine:
                continue
            ok = [r for r in mine if r["status"] in SCORED]  # a leak is scored (the 2017 penalty), and counted
            score, score_std = _stats([r["score"] for r in ok])
            area, area_std = _stats([r["symdiff"] for r in ok])
            failures = [r["status"] for r in mine if r["status"] not in SCORED]
            entry = {"backend": mine[0]["backend"], "shape": shape, "name": mine[0]["name"], "method": method,
                     "episodes": len(mine), "train_seeds": len({r.get("train_seed", 0) for r in mine}),
                     "failed": len(failures), "leaks": sum(r["status"] == "leak" for r in mine),
                     "score_mean": score, "score_std": score_std, "symdiff_mean": area, "symdiff_std": area_std,
                     "reason": failures[0] if failures and not ok else ""}
            for metric, (_, key) in statistics.METRICS.items():
                interval = statistics.contour_interval(statistics.run_improvements(rows, shape, method, metric))
                entry.update({key: interval.value, f"{key}_low": interval.low, f"{key}_high": interval.high})
            summary.append(entry)
    return summary


def pct(value: float) -> str:
    """A ratio as a signed percentage with one decimal, "n/a" when undefined."""
    return "n/a" if value is None or not math.isfinite(value) else f"{100 * value:+.1f}"


def pm(mean: float, std: float, digits: int = 1) -> str:
    """"mean ± std", "n/a" when the mean is undefined."""
    return "n/a" if not math.isfinite(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def unit_train_s(unit: dict) -> float:
    """Seconds a unit's candidates trained, as their checkpoints record (``policy["train_s"]``; 0 when not
    recorded): candidates train as jobs of their own, outside the unit's wall time."""
    return float((unit.get("policy") or {}).get("train_s", 0.0))


def timing_line(units: list[dict], methods: list[str], workers: int) -> str:
    """Compute time per method: the sum of its units' wall times (preparation and tests) and of their candidates'
    training times (:func:`unit_train_s`)."""
    total = {m: sum(u["wall_s"] + unit_train_s(u) for u in units if u["method"] == m) for m in methods}
    parts = ", ".join(f"{m} {total[m] / 60:.1f} min" for m in methods)
    return (f"Compute time per method (sum over its units and their candidates' trainings, measured when each ran): "
            f"{parts}; "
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


def aggregates(rows: list[dict], shapes: list[int], methods: list[str]) -> dict:
    """(metric key, method) -> :class:`statistics.MethodSummary` for every tensioning method (no-tension aside)."""
    return {(key, m): statistics.summarise_method(rows, shapes, m, metric)
            for metric, (_, key) in statistics.METRICS.items() for m in methods if m != "no-tension"}


def _cell(entry: dict | None, key: str) -> str:
    if entry is None:
        return "n/a (not run)"
    if entry.get("reason"):
        return "n/a (see below)"
    text = statistics.Interval(entry.get(key, math.nan), entry.get(f"{key}_low", math.nan),
                               entry.get(f"{key}_high", math.nan)).text()
    text += f" ({entry['failed']} failed)" if entry.get("failed") else ""
    return text + (f" ({entry['leaks']} leaked)" if entry.get("leaks") else "")


def table_markdown(summary: list[dict], rows: list[dict], methods: list[str], title: str, command: str,
                   timing: str = "", rules: str = "", protocol: str = "") -> str:
    """The seed paper's Table 1: per shape the no-tension score and each method's improvement in % with its
    95 % CI; then per method the mean and IQM over contours (stratified bootstrap CIs), the std across
    shapes and the contours improved or made worse beyond their CIs."""
    others = [m for m in methods if m != "no-tension"]
    shapes = sorted({e["shape"] for e in summary})
    get = {(e["shape"], e["method"]): e for e in summary}
    agg = aggregates(rows, shapes, methods)
    lines = [f"# {title}", "", f"Produced by: `{command}`", ""] + ([protocol, ""] if protocol else []) \
        + ([rules, ""] if rules else []) + ([timing, ""] if timing else [])
    for key, label, base_label in (("improvement", "2017 grid score", "no-tension score"),
                                   ("improvement_symdiff", "geometric symmetric difference",
                                    "no-tension area (sim units²)")):
        lines += [f"## Improvement over no-tension, {label} (%, 95 % CI)", ""]
        header = ["shape", "name", base_label] + others
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for shape in shapes:
            base = get.get((shape, "no-tension"))
            name = next(e["name"] for e in summary if e["shape"] == shape)
            if base is None or base.get("reason"):
                cell = "n/a"
            elif key == "improvement":
                cell = pm(base["score_mean"], base["score_std"])
            else:
                cell = pm(base["symdiff_mean"], base["symdiff_std"], 0)
            lines.append("| " + " | ".join([str(shape), name, cell] + [_cell(get.get((shape, m)), key)
                                                                       for m in others]) + " |")
        for label_row, pick in (("mean", lambda a: a.mean.text()), ("IQM", lambda a: a.iqm.text()),
                                ("std across shapes", lambda a: pct(a.std)),
                                ("contours improved / worse (CI)", lambda a: f"{a.improved} / {a.worse} of {a.contours}")):
            lines.append("| " + " | ".join([f"**{label_row}**", "", ""] + [pick(agg[(key, m)]) for m in others]) + " |")
        lines.append("")
    missing = [e for e in summary if e.get("reason")]
    if missing:
        lines += ["Could not run (n/a above): " + "; ".join(
            f"shape {e['shape']} {e['method']}: {e['reason']}" for e in missing) + ".", ""]
    leaks = {m: sum(e.get("leaks", 0) for e in summary if e["method"] == m) for m in methods}
    episodes = {m: sum(e["episodes"] for e in summary if e["method"] == m) for m in methods}
    lines += [f"Leaky cuts (status=leak, scored {LEAK_SCORE:g} as the 2017 code did; see docs/metrics.md): "
              + ", ".join(f"{m} {leaks[m]}/{episodes[m]}" for m in methods) + ".", ""]
    return "\n".join(lines)


def protocol_line(episodes: int, seed: int, selection_episodes: int, train_seeds: int, methods: list[str]) -> str:
    """How the numbers were made: test and selection seeds, training seeds, what an interval is."""
    tests, chosen = test_seeds(seed, episodes), selection_seeds(seed, selection_episodes)
    learned = [m for m in methods if m in LEARNED_METHODS]
    return (f"Protocol: {episodes} test episodes per unit (seeds {tests[0]}..{tests[-1]}); every choice (pinch point, "
            f"checkpoint, combination) made on {selection_episodes} selection episodes (seeds "
            f"{chosen[0]}..{chosen[-1]}, disjoint from the test seeds)"
            + (f"; {', '.join(learned)} trained with {train_seeds} training seeds per contour" if learned else "")
            + "; improvements are paired with no-tension by test seed; [low, high] are 95 % bootstrap CIs "
              "(stratified over contours for the mean and IQM; docs/metrics.md).")


def _errors(entries: list[dict], key: str) -> np.ndarray:
    """(2, n) CI half-widths in % for matplotlib's yerr (0 where undefined)."""
    low = np.array([100 * (e.get(key, np.nan) - e.get(f"{key}_low", np.nan)) for e in entries])
    high = np.array([100 * (e.get(f"{key}_high", np.nan) - e.get(key, np.nan)) for e in entries])
    return np.nan_to_num(np.vstack([low, high]))


def plot_improvements(summary: list[dict], rows: list[dict], methods: list[str], title: str) -> bytes | None:
    """The seed paper's Fig. 4: per-shape improvement of each method with 95 % CI whiskers, and the mean over
    contours (stratified bootstrap CI) as a last group; grid score above, symdiff below. PNG bytes (None: no
    method to show)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    others = [m for m in methods if m != "no-tension"]
    if not others:
        return None
    shapes = sorted({e["shape"] for e in summary})
    get = {(e["shape"], e["method"]): e for e in summary}
    agg = aggregates(rows, shapes, methods)
    fig, axes = plt.subplots(2, 1, figsize=(max(7, 0.7 * len(shapes) + 3), 7.5), sharex=True)
    width = 0.8 / len(others)
    for ax, key, label in ((axes[0], "improvement", "grid score"), (axes[1], "improvement_symdiff", "symdiff")):
        for k, m in enumerate(others):
            mean = agg[(key, m)].mean
            entries = [get.get((s, m), {}) for s in shapes] + [
                {key: mean.value, f"{key}_low": mean.low, f"{key}_high": mean.high}]
            vals = [100 * e.get(key, np.nan) for e in entries]
            ax.bar(np.arange(len(entries)) + (k - (len(others) - 1) / 2) * width, vals, width, label=m,
                   yerr=_errors(entries, key), capsize=2, error_kw={"elinewidth": 0.8})
        ax.axhline(0, color="k", lw=0.8)
        ax.axvline(len(shapes) - 0.5, color="0.6", lw=0.8, ls="--")
        ax.set_ylabel(f"improvement, {label} (%)")
        ax.grid(axis="y", alpha=0.3)
        low, high = ax.get_ylim()  # a near-zero no-tension error makes ratios explode; keep the readable range
        ax.set_ylim(max(low, -150), min(high, 150))
    axes[0].legend(ncol=len(others), fontsize=8)
    axes[0].set_title(title + "\n(whiskers: 95 % bootstrap CI)", fontsize=10)
    axes[1].set_xticks(np.arange(len(shapes) + 1), [str(s) for s in shapes] + ["mean"])
    axes[1].set_xlabel("shape")
    fig.tight_layout()
    return figure_bytes(fig, dpi=110)
