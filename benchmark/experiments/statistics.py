"""Interval estimates of a study: improvements per run, stratified bootstrap CIs, IQM, contours improved.

A *run* of a method on a contour is one test episode of one trained policy (learned methods:
training seeds x test episodes; scripted methods: test episodes). Its improvement over
no-tension is paired by the test seed::

    improvement = (S - S_none(seed)) / |mean S_none|

(S the grid score, higher is better; the denominator is the contour's no-tension mean, so the
mean over runs is exactly the improvement of the means of the seed paper's Table 1). For the
geometric symmetric difference A (smaller is better) the run's value is
``(A_none(seed) - A) / mean A_none``.

Aggregates over contours follow rliable (Agarwal et al. 2021): the mean of the per-contour means
and the interquartile mean (IQM) of all runs, each with a 95 % *stratified* bootstrap confidence
interval (the runs are resampled within each contour), computed by :func:`scipy.stats.bootstrap`
with one sample per contour. ``std`` is the seed paper's spread: the std of the per-contour means.
A contour counts as improved (worse) only when its own 95 % CI lies above (below) zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

SCORED = ("ok", "leak")
CONFIDENCE = 0.95
RESAMPLES = 2000
BOOTSTRAP_SEED = 20170529  # the intervals are deterministic: the same rows give the same CI
METRICS = {"score": (+1, "improvement"), "symdiff": (-1, "improvement_symdiff")}
# A no-tension mean at or below this is zero: nothing to improve on. The grid score is an integer;
# a symmetric difference (sim units^2) this small is the rounding of the polygon operations of a
# perfect cut (e.g. 1.1e-11 on the flat sheet of zero gravity), not an area.
ZERO_BASELINE = {"score": 0.0, "symdiff": 1e-6}


@dataclass(frozen=True)
class Interval:
    """A point estimate and its 95 % CI (nan when undefined)."""

    value: float
    low: float
    high: float

    def excludes_zero(self) -> int:
        """+1 when the CI lies above 0, -1 when below, 0 otherwise (or undefined)."""
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return 0
        return 1 if self.low > 0 else -1 if self.high < 0 else 0

    def text(self, scale: float = 100.0, digits: int = 1) -> str:
        if not math.isfinite(self.value):
            return "n/a"
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return f"{scale * self.value:+.{digits}f}"
        return f"{scale * self.value:+.{digits}f} [{scale * self.low:+.{digits}f}, {scale * self.high:+.{digits}f}]"


NAN = Interval(float("nan"), float("nan"), float("nan"))


def run_improvements(rows: list[dict], shape: int, method: str, metric: str = "score") -> np.ndarray:
    """The improvement of each scored run of ``method`` on ``shape`` (1-D float array; empty when undefined).

    Undefined when no-tension has no scored episode on the contour, its mean is 0 (nothing to improve
    on, the ratio has no scale; :data:`ZERO_BASELINE`), or a run's test seed has no scored no-tension
    episode.
    """
    sign = METRICS[metric][0]
    base = {r["seed"]: float(r[metric]) for r in rows
            if r["shape"] == shape and r["method"] == "no-tension" and r["status"] in SCORED}
    values = [v for v in base.values() if math.isfinite(v)]
    if not values or abs(float(np.mean(values))) <= ZERO_BASELINE[metric]:
        return np.zeros(0)
    scale = abs(float(np.mean(values)))
    out = []
    for r in rows:
        if r["shape"] != shape or r["method"] != method or r["status"] not in SCORED:
            continue
        paired = base.get(r["seed"])
        if paired is None or not math.isfinite(float(r[metric])):
            continue
        out.append(sign * (float(r[metric]) - paired) / scale)
    return np.asarray(out, dtype=float)


def mean_of_means(*samples, axis=-1):
    return np.mean([np.mean(s, axis=axis) for s in samples], axis=0)


def iqm(*samples, axis=-1):
    return stats.trim_mean(np.concatenate(samples, axis=axis), 0.25, axis=axis)


def bootstrap(samples: list[np.ndarray], statistic) -> Interval:
    value = float(statistic(*samples))
    if any(len(s) < 2 for s in samples) or all(np.ptp(s) == 0 for s in samples):
        return Interval(value, value, value) if all(len(s) >= 2 for s in samples) else Interval(value, *[math.nan] * 2)
    result = stats.bootstrap(tuple(samples), statistic, n_resamples=RESAMPLES, confidence_level=CONFIDENCE,
                             method="percentile", vectorized=True, rng=np.random.default_rng(BOOTSTRAP_SEED))
    return Interval(value, float(result.confidence_interval.low), float(result.confidence_interval.high))


def contour_interval(runs: np.ndarray) -> Interval:
    """The mean improvement of one contour's runs and its 95 % bootstrap CI."""
    if not len(runs):
        return NAN
    return bootstrap([runs], mean_of_means)


@dataclass(frozen=True)
class MethodSummary:
    """A method's aggregate over contours: ``mean`` and ``iqm`` with CIs, the std of the per-contour means,
    per contour its interval, and the counts of contours improved / worse beyond their CIs."""

    method: str
    mean: Interval
    iqm: Interval
    std: float
    per_contour: dict[int, Interval]
    improved: int
    worse: int
    contours: int  # contours with a defined improvement
    runs: int  # runs in all


def summarise_method(rows: list[dict], shapes: list[int], method: str, metric: str = "score") -> MethodSummary:
    runs = {s: run_improvements(rows, s, method, metric) for s in shapes}
    per_contour = {s: contour_interval(r) for s, r in runs.items()}
    defined = [r for r in runs.values() if len(r)]
    if not defined:
        return MethodSummary(method, NAN, NAN, float("nan"), per_contour, 0, 0, 0, 0)
    means = [float(np.mean(r)) for r in defined]
    signs = [per_contour[s].excludes_zero() for s in shapes if len(runs[s])]
    return MethodSummary(method, bootstrap(defined, mean_of_means), bootstrap(defined, iqm), float(np.std(means)),
                         per_contour, signs.count(1), signs.count(-1), len(defined), sum(len(r) for r in defined))


def stratified_difference(pairs: list[tuple[np.ndarray, np.ndarray]]) -> Interval:
    """Mean over strata (contours, axis values) of method a's mean run minus that of method b, with a 95 %
    stratified bootstrap CI (every stratum's runs of each method resampled on their own).

    ``pairs``: per stratum (a's runs, b's runs); strata where either has fewer than 2 runs are left out.
    """
    pairs = [(x, y) for x, y in pairs if len(x) >= 2 and len(y) >= 2]
    if not pairs:
        return NAN
    k = len(pairs)

    def statistic(*samples, axis=-1):
        return mean_of_means(*samples[:k], axis=axis) - mean_of_means(*samples[k:], axis=axis)

    return bootstrap([x for x, _ in pairs] + [y for _, y in pairs], statistic)
