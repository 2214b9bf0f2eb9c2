"""A method variant against its counterpart: arbitrary-direction tensioning against the 2017 discrete set.

The seed paper leaves open whether tensioning in arbitrary directions beats its few fixed ones. Table 1
answers it when it holds a continuous-action row beside its discrete counterpart (and PPO beside TRPO,
to tell the algorithm from the action space). For each pair (variant, counterpart) present:

- the mean over contours of the variant's mean improvement minus the counterpart's, in points of
  improvement, with a 95 % stratified bootstrap CI (every contour's runs of each method resampled on
  their own: :func:`benchmark.experiments.statistics.stratified_difference`);
- the contours where the variant is better / worse, each counted only when that contour's own CI of
  the difference excludes 0;
- a verdict: ``better`` / ``worse`` when the mean difference's CI excludes 0, else ``no difference
  shown``.

Used by the report (:mod:`benchmark.experiments.readme`); no number here is typed in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from . import statistics

# (variant, counterpart, what the comparison isolates)
PAIRS = (("drl-continuous", "drl", "action space (one pinch point)"),
         ("mdrl-continuous", "mdrl", "action space (several pinch points)"),
         ("drl-continuous-ppo", "drl-continuous", "algorithm (PPO vs TRPO, continuous, one pinch point)"),
         ("mdrl-continuous-ppo", "mdrl-continuous", "algorithm (PPO vs TRPO, continuous, several pinch points)"))
VERDICTS = {1: "better", -1: "worse", 0: "no difference shown"}


@dataclass(frozen=True)
class PairResult:
    variant: str
    counterpart: str
    isolates: str
    difference: statistics.Interval  # variant - counterpart, fraction of no-tension (x100: points)
    better: int  # contours where the variant is better beyond that contour's CI
    worse: int
    contours: int  # contours where both methods have at least 2 scored runs
    per_contour: dict[int, statistics.Interval] = field(default_factory=dict)  # contour id -> its difference

    @property
    def verdict(self) -> str:
        return VERDICTS[self.difference.excludes_zero()]


def compare(rows: list[dict], shapes: list[int], variant: str, counterpart: str, isolates: str = "") -> PairResult:
    """``variant`` against ``counterpart`` on the episode rows of one study (improvements paired with
    no-tension by test seed, as everywhere in the suite)."""
    pairs = {s: (statistics.run_improvements(rows, s, variant), statistics.run_improvements(rows, s, counterpart))
             for s in shapes}
    usable = {s: p for s, p in pairs.items() if len(p[0]) >= 2 and len(p[1]) >= 2}
    per_contour = {s: statistics.stratified_difference([p]) for s, p in usable.items()}
    signs = [i.excludes_zero() for i in per_contour.values()]
    return PairResult(variant, counterpart, isolates, statistics.stratified_difference(list(usable.values())),
                      signs.count(1), signs.count(-1), len(usable), per_contour)


def _cells(r: PairResult) -> str:
    """A pair's markdown cells: variant, counterpart, isolates, difference, contours, verdict."""
    return (f"{r.variant} | {r.counterpart} | {r.isolates} | {r.difference.text()} | "
            f"{r.better} / {r.worse} of {r.contours} | **{r.verdict}**")


def present_pairs(methods: list[str]) -> list[tuple[str, str, str]]:
    have = set(methods)
    return [p for p in PAIRS if p[0] in have and p[1] in have]


def section(rows: list[dict], shapes: list[int], methods: list[str]) -> list[str]:
    """The report's markdown lines for the pairs in ``methods`` (empty when none is there)."""
    results = [compare(rows, shapes, *p) for p in present_pairs(methods)]
    if not results:
        return []
    lines = ["| variant | against | isolates | difference (points of improvement, 95 % CI) | "
             "contours better / worse (CI) | verdict |", "|---|---|---|---|---|---|"]
    lines += [f"| {_cells(r)} |" for r in results]
    for r in results:
        if r.counterpart in ("drl", "mdrl"):
            lines += ["", f"Arbitrary-direction tensioning ({r.variant}) against the discrete set "
                          f"({r.counterpart}): **{r.verdict}** on average ({r.difference.text()} points), "
                          f"better on {r.better} and worse on {r.worse} of {r.contours} contours beyond "
                          "their CIs."]
    return lines


FIGURE = "open_question.png"  # written beside the report


def open_question(tables: dict[str, tuple[list[dict], list[int], list[str]]],
                  titles: dict[str, str]) -> tuple[list[str], bytes | None]:
    """The seed paper's open question, answered on every table that holds a continuous row beside its
    discrete counterpart: one line per (table, pair), the PPO pairs after the TRPO ones so that a reader
    tells the action space from the algorithm, and the figure of the differences per contour (PNG bytes,
    :data:`FIGURE`); nothing when no table has such a pair."""
    found = [(name, compare(rows, shapes, *p)) for name, (rows, shapes, methods) in tables.items()
             for p in present_pairs(methods)]
    if not found:
        return [], None
    lines = ["## The seed paper's open question: tensioning in arbitrary directions", "",
             "The seed paper's conclusion asks whether tensioning in an arbitrary direction would do better than "
             "its few fixed ones (none, +/-x, +/-y, +/-z). Every table below that holds a continuous-action row "
             "beside its discrete counterpart answers it on its own contours and test seeds (difference of the "
             "mean improvement over no-tension, in points, with a 95 % stratified bootstrap CI; contours counted "
             "where that contour's own CI excludes 0):", "",
             "| table | variant | against | isolates | difference (points, 95 % CI) | contours better / worse | "
             "verdict |", "|---|---|---|---|---|---|---|"]
    lines += [f"| {titles.get(name, name)} (`{name}/`) | {_cells(r)} |" for name, r in found]
    lines += ["", *summary(found), "", "Per contour (whiskers: 95 % CI; the last bar the mean over contours):", "",
              f"![the open question]({FIGURE})", ""]
    return lines, plot(found)


def summary(found: list[tuple[str, PairResult]]) -> list[str]:
    """The answer in words, one sentence per pair over the tables that hold it: in how many tables each
    verdict came out, the range of the mean differences (points) and the contours better / worse summed
    over those tables."""
    sentences = []
    for variant, counterpart, isolates in PAIRS:
        results = [r for _, r in found if (r.variant, r.counterpart) == (variant, counterpart)]
        if not results:
            continue
        counts = {v: sum(r.verdict == v for r in results) for v in VERDICTS.values()}
        tally = ", ".join(f"{v} in {n}" for v, n in counts.items() if n)
        values = sorted(round(r.difference.value * 100, 1) + 0.0 for r in results)  # + 0.0: no "-0.0"
        spread = f"{values[0]:+.1f}" if len(values) == 1 else f"{values[0]:+.1f} to {values[-1]:+.1f}"
        sentences.append(f"- {variant} against {counterpart}, isolating the {isolates}: {tally} of {len(results)} "
                         "table(s); "
                         f"mean difference {spread} points; better on {sum(r.better for r in results)} and "
                         f"worse on {sum(r.worse for r in results)} of {sum(r.contours for r in results)} "
                         "contour results beyond their CIs.")
    return ["In short:", "", *sentences]


def plot(found: list[tuple[str, PairResult]]) -> bytes:
    """One panel per (table, pair): the variant's improvement minus its counterpart's per contour and
    the mean over contours, in points, with 95 % CI whiskers. PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from benchmark.core.atomic_io import figure_bytes

    fig, axes = plt.subplots(len(found), 1, figsize=(9, 2.4 * len(found) + 0.6), squeeze=False)
    for ax, (name, r) in zip(axes[:, 0], found):
        shapes = sorted(r.per_contour)
        intervals = [r.per_contour[s] for s in shapes] + [r.difference]
        values = np.array([[i.value, i.low, i.high] for i in intervals], dtype=float) * 100
        errors = np.nan_to_num(np.abs(values[:, 1:].T - values[:, 0]), nan=0.0)
        colors = ["tab:green" if i.excludes_zero() > 0 else "tab:red" if i.excludes_zero() < 0 else "0.6"
                  for i in intervals]
        ax.bar(np.arange(len(intervals)), values[:, 0], 0.7, color=colors, yerr=errors, capsize=2,
               error_kw={"elinewidth": 0.8})
        ax.axhline(0, color="k", lw=0.8)
        ax.axvline(len(shapes) - 0.5, color="0.6", lw=0.8, ls="--")
        ax.set_xticks(np.arange(len(intervals)), [str(s) for s in shapes] + ["mean"], fontsize=8)
        ax.set_ylabel("points", fontsize=8)
        ax.set_title(f"{name}/: {r.variant} - {r.counterpart}: {r.verdict}", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[-1, 0].set_xlabel("contour (green: better beyond its CI, red: worse)")
    fig.tight_layout()
    return figure_bytes(fig, dpi=100)
