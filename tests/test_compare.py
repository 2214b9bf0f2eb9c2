"""The backend comparison: rank agreement, the side-by-side table and the static deformation check."""

import math

import numpy as np

from benchmark.core.config import SheetConfig
from benchmark.experiments.comparison import compare_markdown, rank_agreement, static_check


def entry(shape, method, score, improvement=None):
    e = {"shape": shape, "method": method, "score_mean": score, "score_std": 0.0}
    if improvement is not None:
        e["improvement"] = improvement
    return e


def summaries(flip_shape_2: bool):
    spring = [entry(1, "no-tension", -50, 0.0), entry(1, "fixed", -30, 0.4), entry(1, "analytic", -40, 0.2),
              entry(2, "no-tension", -40, 0.0), entry(2, "fixed", -20, 0.5), entry(2, "analytic", -30, 0.25)]
    mujoco = [dict(e) for e in spring]
    if flip_shape_2:  # analytic beats fixed on shape 2 in the other backend
        mujoco[4].update(score_mean=-35, improvement=0.125)
    return {"spring": spring, "mujoco": mujoco}


def test_rank_agreement_is_perfect_for_identical_backends():
    taus, rho = rank_agreement(summaries(False), [1, 2], ["no-tension", "fixed", "analytic"])
    assert taus == {1: 1.0, 2: 1.0} and math.isclose(rho, 1.0)


def episode_rows(means: dict[tuple[int, str], float], spread: float, n: int = 10) -> list[dict]:
    """n scored episodes per (shape, method): the mean plus a symmetric pattern of half-width ``spread``."""
    offsets = np.linspace(-spread, spread, n)
    return [{"shape": shape, "method": method, "seed": k, "score": mean + offsets[k], "status": "ok"}
            for (shape, method), mean in means.items() for k in range(n)]


MEANS = {(1, "no-tension"): -50, (1, "fixed"): -30, (1, "analytic"): -40,
         (2, "no-tension"): -40, (2, "fixed"): -20, (2, "analytic"): -30}


def _table(s, rows):
    taus, rho = rank_agreement(s, [1, 2], ["no-tension", "fixed", "analytic"])
    deformation = [{"pull": "+y", "point": "(1, 2)", "rms_diff": 1.0, "rms_spring": 2.0, "rms_mujoco": 3.0}]
    text = compare_markdown(s, [1, 2], ["no-tension", "fixed", "analytic"], taus, rho, deformation, "cmd",
                            rows=rows)
    return text, [next(line for line in text.splitlines() if line.startswith(f"| {k} |")) for k in (1, 2)]


def test_a_swap_beyond_the_cis_is_a_disagreement():
    """Shape 2: fixed beats analytic by 10 points on spring, loses by 5 on mujoco; scores within +/- 1."""
    s = summaries(True)
    flipped = {**MEANS, (2, "fixed"): -35}
    text, (row1, row2) = _table(s, {"spring": episode_rows(MEANS, 1.0), "mujoco": episode_rows(flipped, 1.0)})
    assert "disagree" not in row1 and "**disagree**" in row2
    assert "disagree beyond the CIs on 1 of 2 shapes" in text and "fixed > analytic on spring" in text
    assert "Spearman" in text and "| +y |" in text


def test_a_swap_within_the_cis_is_no_disagreement():
    """The same swap, but the episodes spread over +/- 30 points: the differences are within their CIs."""
    s = summaries(True)
    flipped = {**MEANS, (2, "fixed"): -35}
    text, rows = _table(s, {"spring": episode_rows(MEANS, 30.0), "mujoco": episode_rows(flipped, 30.0)})
    assert not any("disagree" in row for row in rows) and "disagree beyond the CIs on 0 of 2 shapes" in text


def test_static_check_is_zero_for_a_backend_against_itself():
    rows = static_check(SheetConfig(rows=10, cols=10), point=(290.0, 340.0), backends=("spring", "spring"))
    assert len(rows) == 3
    for row in rows:
        assert row["rms_diff"] == 0.0 and row["rms_spring"] > 0.5


def test_static_check_spring_against_mujoco_is_finite():
    rows = static_check(SheetConfig(rows=10, cols=10), point=(290.0, 340.0))
    for row in rows:
        assert np.isfinite([row["rms_diff"], row["rms_spring"], row["rms_mujoco"]]).all()
        assert row["rms_mujoco"] > 0.5


def test_compare_cli_runs_both_backends(tmp_path):
    from benchmark.compare import main

    args = ["--shapes", "11", "--methods", "no-tension,fixed", "--episodes", "1", "--candidates", "2",
            "--rows", "10", "--cols", "10", "--out", str(tmp_path / "cmp"), "--runs", str(tmp_path / "runs"),
            "--workers", "1", "--no-progress"]
    assert main(args) == 0
    text = (tmp_path / "cmp" / "compare.md").read_text()
    assert "| 11 |" in text and "Static deformation check" in text
    assert len(list((tmp_path / "runs" / "mujoco" / "units").iterdir())) == 2


def test_a_tie_on_one_backend_is_no_disagreement():
    """Analytic equals no-tension on mujoco (every episode the same score) and is worse on spring: a tie has no
    sign, so it is no disagreement."""
    s = summaries(False)
    tie = {**MEANS, (2, "analytic"): -40}
    worse = {**MEANS, (2, "analytic"): -45}
    text, rows = _table(s, {"spring": episode_rows(worse, 1.0), "mujoco": episode_rows(tie, 0.0)})
    assert not any("disagree" in row for row in rows) and "disagree beyond the CIs on 0 of 2 shapes" in text
