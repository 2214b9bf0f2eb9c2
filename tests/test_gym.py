"""The gymnasium adapter: sb3's check_env, spaces, the RL state, episode life cycle and seeding."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env

from benchmark.core.errors import InvalidInput
from benchmark.envs import suite
from benchmark.envs.gym_adapter import CuttingEnv, state_vector


@pytest.mark.parametrize("backend", ["spring", "mujoco"])
@pytest.mark.parametrize("action", ["discrete", "continuous"])
def test_check_env_passes_without_warnings(backend, action):
    env = CuttingEnv.load("cut_11_diagonal", backend=backend, task_kwargs={"action": action})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, warn=True)
    expected = gymnasium.spaces.Discrete(7) if action == "discrete" else gymnasium.spaces.Box(-1, 1, (2,))
    assert env.action_space == expected
    assert env.observation_space.shape == (40,) and env.observation_space.dtype == np.float32


@pytest.mark.parametrize("name", suite.ALL_TASKS)
def test_every_state_is_in_the_space_and_is_the_study_vector(name):
    env = CuttingEnv.load(name, task_kwargs={"random": 2})
    obs, info = env.reset(seed=5)
    rng = np.random.default_rng(0)
    rewards, terminated, previous = [], False, None
    while not terminated:
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs, state_vector(env.physics.observation).astype(np.float32))
        if previous is not None:
            assert not np.shares_memory(obs, previous)
        previous = obs
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(7)))
        rewards.append(reward)
        assert truncated is False
    assert env.observation_space.contains(obs) and obs[0] == 1.0
    assert all(r == 0.0 for r in rewards[:-1]) and rewards[-1] == info["score"] <= 0.0


def test_reset_seed_is_deterministic():
    env = CuttingEnv.load("cut_3_oval_tilted")
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        states, done = [obs], False
        while not done:
            obs, reward, done, _, _ = env.step(3)
            states.append(obs)
        runs.append((np.stack(states), reward))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


def test_step_outside_an_episode_is_refused():
    env = CuttingEnv.load("cut_11_diagonal")
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)
    env.reset()
    done = False
    while not done:
        done = env.step(0)[2]
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)


@pytest.mark.parametrize("action, bad", [("discrete", [0, 1]), ("discrete", np.nan),
                                         ("continuous", [np.nan, 0.0]), ("continuous", [1.0])])
def test_bad_action_is_one_clear_error(action, bad):
    env = CuttingEnv.load("cut_11_diagonal", task_kwargs={"action": action})
    env.reset()
    with pytest.raises(InvalidInput) as err:
        env.step(bad)
    assert "invalid action" in str(err.value) and "\n" not in str(err.value)
