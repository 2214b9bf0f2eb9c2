"""The seed sets of the evaluation protocol are disjoint for every run seed the command line accepts."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from benchmark.core import seeds
from benchmark.core.seeds import MAX_EPISODES, MAX_SELECTION_EPISODES, selection_seeds, training_levels
from benchmark.experiments.cli import MAX_SEED


@given(st.integers(0, MAX_SEED), st.integers(1, MAX_EPISODES), st.integers(1, MAX_SELECTION_EPISODES))
def test_a_runs_test_and_selection_seeds_never_meet(seed, episodes, selection):
    tests, chosen = seeds.test_seeds(seed, episodes), selection_seeds(seed, selection)
    assert len(tests) == episodes and len(chosen) == selection
    assert max(tests) < min(chosen)  # test seeds s + e, e < MAX_EPISODES; selection seeds from s + MAX_EPISODES


def test_the_extremes_stay_disjoint_and_below_the_training_levels():
    tests = seeds.test_seeds(MAX_SEED, MAX_EPISODES)
    chosen = selection_seeds(MAX_SEED, MAX_SELECTION_EPISODES)
    assert max(tests) < min(chosen)
    assert max(chosen) < min(training_levels(200))  # no training episode is ever a test or selection one
    assert len(set(training_levels(200))) == 200
