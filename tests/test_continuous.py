"""Tensioning in arbitrary directions: the continuous-action rows (baselines/continuous.py).

Expected values: a move is at most one unit long (the 2017 step), so every move's norm is <= 1; the
planar variant never moves in z. The learning test's optimum is 0 (the target is 5 unit steps away,
within the 10 steps) and a policy that has not learned anything is several units off.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st
from stable_baselines3.common.vec_env import DummyVecEnv

from baselines import ppo, training, trpo
from baselines.continuous import DRLContinuous, DRLContinuousPPO
from baselines.drl import DRL
from baselines.registry import make_policy
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.envs.suite.cutting import action_to_move
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

TINY = {"n_steps": 100, "iterations": 2}
finite = st.floats(-1e6, 1e6, allow_nan=False)


@given(st.lists(finite, min_size=2, max_size=2))
def test_a_planar_move_is_at_most_one_unit_and_flat(action):
    move = action_to_move(action, "continuous")
    assert np.linalg.norm(move) <= 1.0 + 1e-12 and move[2] == 0.0


@given(st.lists(finite, min_size=3, max_size=3))
def test_a_3d_move_is_at_most_one_unit(action):
    move = action_to_move(action, "continuous-3d")
    assert np.linalg.norm(move) <= 1.0 + 1e-12
    small = np.asarray(action) / max(1.0, 2 * float(np.linalg.norm(action)))  # inside the unit ball: unchanged
    np.testing.assert_allclose(action_to_move(small, "continuous-3d"), small, atol=1e-12)


@pytest.fixture(scope="module")
def task_backend():
    return ordered_task(BUILTIN_CONTOURS[11], None, TaskConfig().for_method(True), seed=0), make_backend("spring")


@pytest.mark.parametrize("action", ["continuous", "continuous-3d"])
def test_a_trained_continuous_policys_moves_respect_the_bound(task_backend, action):
    policy = DRLContinuous(n_candidates=1, overrides=TINY, action=action, selection_episodes=1)
    policy.prepare(*task_backend)
    episode = Episode(*task_backend)
    obs = episode.reset(5, pinch_point=policy.pinch_point)
    policy.start_episode(5)
    moves = []
    while not episode.done:
        moves.append(policy.act(obs))
        obs = episode.step(moves[-1])
    moves = np.asarray(moves)
    assert np.all(np.linalg.norm(moves, axis=1) <= 1.0 + 1e-9)
    assert np.any(moves[:, 2] != 0.0) == (action == "continuous-3d")
    assert len({tuple(m) for m in moves.round(9)}) > 10  # sampled from a Gaussian: moves in many directions


class Reach2D(gymnasium.Env):
    """Move a point from (0, 0) by planar moves of at most one unit for 10 steps; reward -|p - (4, 3)| at the end."""

    def __init__(self):
        self.observation_space = gymnasium.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def _obs(self):
        return np.array([self.t / 10, *(self.p / 10)], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.p = 0, np.zeros(2)
        return self._obs(), {}

    def step(self, action):
        self.p = self.p + action_to_move(action, "continuous")[:2]
        self.t += 1
        done = self.t == 10
        return self._obs(), float(-np.linalg.norm(self.p - [4.0, 3.0])) if done else 0.0, done, False, {}


@pytest.mark.parametrize("algorithm", [trpo, ppo])
def test_a_tiny_training_improves_where_a_better_move_clearly_exists(algorithm):
    params = algorithm.load_hyperparams("default", action="continuous")
    training.seed_everything(0)
    n_envs, per_env = training.batch_layout(params, 10)
    model = algorithm.make_model(DummyVecEnv([Reach2D for _ in range(n_envs)]), per_env, params, seed=0)
    curve = training.learn(model, params["iterations"] * n_envs * per_env, zero_baseline=algorithm is trpo)
    assert curve[0] < -3.0  # the initial Gaussian policy (std 0.5 per component) ends about 5 units off
    assert np.mean(curve[-3:]) > curve[0] + 1.5  # learned: well over a unit closer to the target


@pytest.mark.parametrize("method, cls, algorithm", [("drl-continuous", DRLContinuous, "trpo"),
                                                    ("drl-continuous-ppo", DRLContinuousPPO, "ppo")])
def test_a_continuous_policy_round_trips_through_the_safe_loader(task_backend, tmp_path, method, cls, algorithm):
    policy = make_policy(method, n_candidates=1, overrides=TINY, selection_episodes=1)
    assert isinstance(policy, cls) and policy.algorithm == algorithm and policy.action == "continuous"
    policy.run_dir = tmp_path
    policy.prepare(*task_backend)
    loaded = DRL.load(tmp_path / "best.zip", *task_backend, greedy=True)
    assert loaded.algorithm == algorithm and loaded.meta.get("algorithm", "trpo") == algorithm  # TRPO: unnamed
    assert "log_std" in dict(loaded.model.policy.named_parameters())  # the Gaussian's spread is restored too
    policy.greedy = True
    obs = Episode(*task_backend).reset(0, pinch_point=policy.pinch_point)
    with torch.no_grad():
        np.testing.assert_array_equal(loaded.act(obs), policy.act(obs))
    saved, restored = policy.model.policy.state_dict(), loaded.model.policy.state_dict()
    assert list(restored) == list(saved)
    for key, value in saved.items():
        assert torch.equal(restored[key], value), key


def test_the_command_line_knows_the_continuous_rows():
    from baselines import continuous
    from baselines.registry import LEARNED_METHODS, METHOD_ALGORITHMS
    from benchmark.experiments import cli

    assert cli.CONTINUOUS_ACTION == continuous.ACTION
    assert set(cli.CONTINUOUS_METHODS) == {m for m in LEARNED_METHODS if "continuous" in m}
    assert {m: METHOD_ALGORITHMS[m] for m in cli.CONTINUOUS_METHODS} == {
        "drl-continuous": "trpo", "mdrl-continuous": "trpo", "drl-continuous-ppo": "ppo", "mdrl-continuous-ppo": "ppo"}
