"""A reduced training budget (``--learned-candidates``) and the compute time a table states."""

from __future__ import annotations

from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.experiments.cli import MDRL_FEW_CANDIDATES, MDRL_METHODS, StudyArgs
from benchmark.experiments.report import timing_line


def _study(learned_candidates=None) -> StudyArgs:
    methods = ["no-tension", "fixed", "drl", "mdrl", "mdrl-continuous"]
    return StudyArgs(methods, BUILTIN_CONTOURS, [11], learned_candidates=learned_candidates)


def test_learned_candidates_budget_the_learned_methods_only():
    study = _study(learned_candidates=2)
    assert study.method_kwargs("fixed", 30)["n_candidates"] == 30  # the scripted baseline keeps its search
    assert study.method_kwargs("drl", 30)["n_candidates"] == 2
    # MDRL draws 10 per segment on contours of more than 2 segments (the paper); a budget of 2 bounds that too
    for method in ("mdrl", "mdrl-continuous"):
        assert study.method_kwargs(method, 30)["n_candidates"] == 2
        assert study.method_kwargs(method, 30)["few_candidates"] == 2


def test_without_a_budget_the_unit_settings_are_as_before():
    """Results computed before the flag existed keep their unit keys: no new keyword appears."""
    study = _study()
    assert study.method_kwargs("drl", 30) == {"n_candidates": 30, "selection_episodes": 3}
    assert study.method_kwargs("mdrl", 30) == {"n_candidates": 30, "selection_episodes": 3}


def test_the_compute_time_counts_the_candidates_trainings():
    """Candidates train as jobs of their own; their seconds are in the unit's policy record, not its wall time."""
    units = [{"method": "no-tension", "wall_s": 60.0, "policy": {}},
             {"method": "drl", "wall_s": 30.0, "policy": {"train_s": 90.0}},
             {"method": "drl", "wall_s": 30.0, "policy": {"train_s": 90.0}}]
    line = timing_line(units, ["no-tension", "drl"], workers=2)
    assert "no-tension 1.0 min" in line and "drl 4.0 min" in line  # (30 + 90) * 2 s = 4 min


def test_the_budget_knows_every_mdrl_row_and_mdrls_default():
    """The command line copies MDRL's default rather than importing torch with it: the copy must not drift."""
    import inspect

    from baselines.mdrl import MDRL
    from baselines.registry import make_policy

    assert inspect.signature(MDRL).parameters["few_candidates"].default == MDRL_FEW_CANDIDATES
    assert set(MDRL_METHODS) == {"mdrl", "mdrl-continuous", "mdrl-continuous-ppo"}
    assert all(isinstance(make_policy(m), MDRL) for m in MDRL_METHODS)
