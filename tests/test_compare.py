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


def test_disagreement_is_flagged():
    s = summaries(True)
    taus, rho = rank_agreement(s, [1, 2], ["no-tension", "fixed", "analytic"])
    assert taus[1] == 1.0 and taus[2] < 1.0
    deformation = [{"pull": "+y", "point": "(1, 2)", "rms_diff": 1.0, "rms_spring": 2.0, "rms_mujoco": 3.0}]
    text = compare_markdown(s, [1, 2], ["no-tension", "fixed", "analytic"], taus, rho, deformation, "cmd")
    row1 = next(line for line in text.splitlines() if line.startswith("| 1 |"))
    row2 = next(line for line in text.splitlines() if line.startswith("| 2 |"))
    assert "disagree" not in row1 and "**disagree**" in row2
    assert "Spearman" in text and "| +y |" in text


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
    """Analytic equals no-tension on mujoco (improvement 0.0) and is a little worse on spring: the methods are
    not ordered the opposite way (a tie), and 0.0 has no sign: no disagreement. A strict swap is one."""
    from benchmark.experiments.comparison import discordant

    s = summaries(False)
    s["spring"][5].update(score_mean=-42, improvement=-0.05)
    s["mujoco"][5].update(score_mean=-40, improvement=0.0)
    taus, rho = rank_agreement(s, [1, 2], ["no-tension", "fixed", "analytic"])
    text = compare_markdown(s, [1, 2], ["no-tension", "fixed", "analytic"], taus, rho, [], "cmd")
    rows = [line for line in text.splitlines() if line.startswith(("| 1 |", "| 2 |"))]
    assert len(rows) == 2 and not any("disagree" in row for row in rows) and "disagree on 0 of 2 shapes" in text
    assert not discordant([1, 2, 2], [1, 2, 3]) and discordant([1, 2], [2, 1])
