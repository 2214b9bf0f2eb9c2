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

from dataclasses import dataclass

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

    @property
    def verdict(self) -> str:
        return VERDICTS[self.difference.excludes_zero()]


def compare(rows: list[dict], shapes: list[int], variant: str, counterpart: str, isolates: str = "") -> PairResult:
    """``variant`` against ``counterpart`` on the episode rows of one study (improvements paired with
    no-tension by test seed, as everywhere in the suite)."""
    pairs = {s: (statistics.run_improvements(rows, s, variant), statistics.run_improvements(rows, s, counterpart))
             for s in shapes}
    usable = {s: p for s, p in pairs.items() if len(p[0]) >= 2 and len(p[1]) >= 2}
    signs = [statistics.stratified_difference([p]).excludes_zero() for p in usable.values()]
    return PairResult(variant, counterpart, isolates, statistics.stratified_difference(list(usable.values())),
                      signs.count(1), signs.count(-1), len(usable))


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
    lines += [f"| {r.variant} | {r.counterpart} | {r.isolates} | {r.difference.text()} | "
              f"{r.better} / {r.worse} of {r.contours} | **{r.verdict}** |" for r in results]
    first = results[0]
    if first.counterpart in ("drl", "mdrl"):
        lines += ["", f"Arbitrary-direction tensioning ({first.variant}) against the discrete set "
                      f"({first.counterpart}): {first.verdict} on average ({first.difference.text()} points), "
                      f"better on {first.better} and worse on {first.worse} of {first.contours} contours beyond "
                      "their CIs."]
    return lines
