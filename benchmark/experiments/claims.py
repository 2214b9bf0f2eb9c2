"""The published claims held against a study's episode rows: holds / does not hold / inconclusive.

Each check returns a :class:`Verdict` with the figures behind it. Differences between methods are
mean improvements over contours (or over axis values) with 95 % stratified bootstrap CIs
(:mod:`benchmark.experiments.statistics`): a claim that one method beats another *holds* when the
CI of the difference lies on the claimed side of 0, *does not hold* when it lies on the other side,
and is *inconclusive* otherwise. A claimed level ("fixed improves about 30 %") holds when the CI of
the mean meets the band of +/- 5 percentage points around it and does not hold when it misses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from . import statistics

HOLDS, FAILS, OPEN, MISSING = "holds", "does not hold", "inconclusive", "not measured"
LEVEL_BAND = 0.05  # +/- 5 percentage points around a claimed level ("about 30 %")


@dataclass(frozen=True)
class Verdict:
    claim: str
    source: str
    verdict: str
    figures: str


def _runs(rows: list[dict], shapes: list[int], method: str) -> list[np.ndarray]:
    runs = [statistics.run_improvements(rows, s, method) for s in shapes]
    return [r for r in runs if len(r)]


def _diff(rows, shapes, a: str, b: str) -> statistics.Interval:
    """Mean improvement over contours of ``a`` minus that of ``b``, stratified bootstrap CI (contours both ran)."""
    return statistics.stratified_difference([(statistics.run_improvements(rows, s, a),
                                              statistics.run_improvements(rows, s, b)) for s in shapes])


def _side(interval: statistics.Interval, claimed: int) -> str:
    sign = interval.excludes_zero()
    if not math.isfinite(interval.value):
        return MISSING
    return HOLDS if sign == claimed else FAILS if sign == -claimed else OPEN


def beats(rows, shapes, a: str, b: str, claim: str, source: str) -> Verdict:
    d = _diff(rows, shapes, a, b)
    return Verdict(claim, source, _side(d, +1), f"{a} - {b}: {d.text()} points of improvement")


def smaller_spread(rows, shapes, a: str, b: str, claim: str, source: str) -> Verdict:
    """``a``'s std of per-contour mean improvements below ``b``'s: bootstrap over contours (paired)."""
    both = [(statistics.run_improvements(rows, s, a), statistics.run_improvements(rows, s, b)) for s in shapes]
    means = np.array([(x.mean(), y.mean()) for x, y in both if len(x) and len(y)])
    if len(means) < 3:
        return Verdict(claim, source, MISSING, "fewer than 3 contours with both methods")
    value = float(np.std(means[:, 0]) - np.std(means[:, 1]))
    result = stats.bootstrap((means[:, 0], means[:, 1]), lambda x, y, axis=-1: np.std(x, axis=axis) - np.std(y, axis=axis),
                             paired=True, vectorized=True, n_resamples=statistics.RESAMPLES, method="percentile",
                             rng=np.random.default_rng(statistics.BOOTSTRAP_SEED))
    d = statistics.Interval(value, float(result.confidence_interval.low), float(result.confidence_interval.high))
    return Verdict(claim, source, _side(d, -1), f"std across shapes, {a} - {b}: {d.text()} points")


def worst(rows, shapes, method: str, others: list[str], claim: str, source: str) -> Verdict:
    diffs = {o: _diff(rows, shapes, method, o) for o in others}
    sides = [_side(d, -1) for d in diffs.values()]
    verdict = MISSING if not diffs or MISSING in sides else HOLDS if all(s == HOLDS for s in sides) \
        else FAILS if FAILS in sides else OPEN
    return Verdict(claim, source, verdict, "; ".join(f"{method} - {o}: {d.text()}" for o, d in diffs.items()))


def level(rows, shapes, method: str, claimed: float, claim: str, source: str) -> Verdict:
    runs = _runs(rows, shapes, method)
    if not runs:
        return Verdict(claim, source, MISSING, f"{method} not in this study")
    mean = statistics.bootstrap(runs, statistics.mean_of_means)
    low, high = claimed - LEVEL_BAND, claimed + LEVEL_BAND
    meets = mean.high >= low and mean.low <= high
    return Verdict(claim, source, HOLDS if meets else FAILS,
                   f"{method}: {mean.text()} % (claimed {100 * claimed:.0f} % +/- {100 * LEVEL_BAND:.0f})")


def most_robust(rows: list[dict], method: str, others: list[str], axis: str, claim: str, source: str) -> Verdict:
    """``method``'s mean improvement over the axis values (runs resampled within each value and contour)
    above every other method's."""
    cells = sorted({(r["value"], r["shape"]) for r in rows})
    texts, sides = [], []
    for other in others:
        pairs = []
        for value, shape in cells:
            mine = [r for r in rows if r["value"] == value]
            pairs.append((statistics.run_improvements(mine, shape, method),
                          statistics.run_improvements(mine, shape, other)))
        d = statistics.stratified_difference(pairs)
        sides.append(_side(d, +1))
        texts.append(f"{method} - {other}: {d.text()}")
    verdict = MISSING if not sides or MISSING in sides else HOLDS if all(s == HOLDS for s in sides) \
        else FAILS if FAILS in sides else OPEN
    return Verdict(claim, source, verdict, f"mean over the {axis} values; " + "; ".join(texts))
