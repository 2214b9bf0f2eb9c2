"""Interval estimates and claims: hand-computed improvements, stratified CIs, verdicts on constructed rows."""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.experiments import claims, statistics


def rows_of(values: dict[tuple[int, str], list[float]]) -> list[dict]:
    """Episode rows: per (shape, method) one scored row per listed score, seeds 0, 1, 2, ..."""
    return [{"shape": shape, "method": method, "seed": k, "score": v, "symdiff": -v, "status": "ok"}
            for (shape, method), scores in values.items() for k, v in enumerate(scores)]


def test_run_improvements_are_paired_by_seed_and_scaled_by_the_no_tension_mean():
    rows = rows_of({(1, "no-tension"): [-10.0, -20.0], (1, "fixed"): [-5.0, -20.0]})
    # no-tension mean -15: seed 0 (-5 - -10) / 15 = 1/3, seed 1 (-20 - -20) / 15 = 0
    np.testing.assert_allclose(statistics.run_improvements(rows, 1, "fixed"), [1 / 3, 0.0])
    # symdiff (smaller is better), areas 10, 20 and 5, 20: (A_none - A) / mean A_none = (10 - 5) / 15, 0 / 15
    np.testing.assert_allclose(statistics.run_improvements(rows, 1, "fixed", "symdiff"), [1 / 3, 0.0], atol=1e-15)


def test_a_contour_with_nothing_to_improve_has_no_improvement():
    rows = rows_of({(1, "no-tension"): [0.0, 0.0], (1, "fixed"): [0.0, -1.0]})
    assert len(statistics.run_improvements(rows, 1, "fixed")) == 0
    summary = statistics.summarise_method(rows, [1], "fixed")
    assert summary.contours == 0 and np.isnan(summary.mean.value)


def test_a_perfect_cut_whose_area_is_rounding_has_no_symdiff_improvement():
    """A flat sheet (zero gravity) cuts perfectly: its symmetric difference is the rounding of the polygon
    operations (1e-11 sim units^2), and a ratio over it has no scale (it gave -1e16 %)."""
    rows = [{"shape": 1, "method": "no-tension", "seed": k, "score": -8.0, "symdiff": 1.1e-11, "status": "ok"}
            for k in range(3)] + [{"shape": 1, "method": "drl", "seed": k, "score": -14.0, "symdiff": 1210.0,
                                   "status": "ok"} for k in range(3)]
    assert len(statistics.run_improvements(rows, 1, "drl", "symdiff")) == 0
    np.testing.assert_allclose(statistics.run_improvements(rows, 1, "drl"), [-0.75] * 3)  # (-14 + 8) / 8


def test_identical_runs_have_a_zero_width_interval():
    interval = statistics.contour_interval(np.full(10, 0.25))
    assert interval.value == interval.low == interval.high == 0.25
    assert interval.excludes_zero() == 1


def test_the_interval_is_stratified_by_contour():
    """Mean over a constant contour (0.5) and a varying one: every resample keeps the constant contour's
    runs, so the interval is (0.5 + the varying contour's own interval) / 2, up to resampling noise."""
    varying = np.random.default_rng(0).normal(0.0, 0.2, 40)
    alone = statistics.bootstrap([varying], statistics.mean_of_means)
    both = statistics.bootstrap([np.full(40, 0.5), varying], statistics.mean_of_means)
    assert both.value == pytest.approx((0.5 + varying.mean()) / 2)
    assert both.high - both.low == pytest.approx((alone.high - alone.low) / 2, rel=0.15)
    assert both.low == pytest.approx((0.5 + alone.low) / 2, abs=0.01)


def test_contours_count_as_improved_only_beyond_their_intervals():
    base = [-20.0, -22.0, -18.0, -20.0, -21.0, -19.0]
    rows = rows_of({(1, "no-tension"): base, (1, "fixed"): [b + 10 for b in base],  # +50 %, every run
                    (2, "no-tension"): base, (2, "fixed"): [b + d for b, d in zip(base, [8, -8, 6, -6, 1, -1])],
                    (3, "no-tension"): base, (3, "fixed"): [b - 5 for b in base]})  # -25 %
    summary = statistics.summarise_method(rows, [1, 2, 3], "fixed")
    assert (summary.improved, summary.worse, summary.contours) == (1, 1, 3)
    assert summary.mean.value == pytest.approx((0.5 + 0.0 - 0.25) / 3)
    assert summary.std == pytest.approx(np.std([0.5, 0.0, -0.25]))
    assert summary.mean.low < summary.mean.value < summary.mean.high


def _two_methods(gap: float, spread: float) -> list[dict]:
    offsets = np.linspace(-spread, spread, 8)
    values = {}
    for shape in (1, 2, 3):
        values[(shape, "no-tension")] = [-40.0] * 8
        values[(shape, "drl")] = list(-30.0 + offsets)
        values[(shape, "mdrl")] = list(-30.0 + gap + offsets)
    return rows_of(values)


@pytest.mark.parametrize("gap, spread, verdict", [(8.0, 1.0, claims.HOLDS), (-8.0, 1.0, claims.FAILS),
                                                  (0.5, 10.0, claims.OPEN)])
def test_a_comparison_claim_follows_the_interval_of_the_difference(gap, spread, verdict):
    rows = _two_methods(gap, spread)
    assert claims.beats(rows, [1, 2, 3], "mdrl", "drl", "MDRL beats DRL", "test").verdict == verdict


def test_a_level_claim_holds_within_its_band():
    rows = _two_methods(0.0, 1.0)  # drl: (-30 - -40) / 40 = +25 %
    assert claims.level(rows, [1, 2, 3], "drl", 0.27, "", "").verdict == claims.HOLDS  # 25 in 22..32
    assert claims.level(rows, [1, 2, 3], "drl", 0.43, "", "").verdict == claims.FAILS  # 25 outside 38..48
    assert claims.level(rows, [1, 2, 3], "mdrl-none", 0.43, "", "").verdict == claims.MISSING
