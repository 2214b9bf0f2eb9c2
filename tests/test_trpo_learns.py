"""TRPO as configured here (the 2017 settings: zero baseline, KL step 0.01, 20 x 500 steps) learns.

The task: a point starts at x = 0 and the agent moves it by +1 (action 1), -1 (action 2) or not at
all (actions 0, 3..6: the other moves of the 2017 set) for T = 10 steps; the only reward is the
final -|x - 6|, as the cutting task's only reward is the final score. The uniform random policy
moves +1 or -1 with probability 1/7 each, so its expected return is computed exactly below (about
-6); the best policy reaches x = 6 and returns 0.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from baselines import trpo

T, TARGET = 10, 6


class Reach(gymnasium.Env):
    def __init__(self):
        self.observation_space = gymnasium.spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.action_space = gymnasium.spaces.Discrete(7)

    def _obs(self):
        return np.array([self.t / T, self.x / T], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.x = 0, 0
        return self._obs(), {}

    def step(self, action):
        self.x += {1: 1, 2: -1}.get(int(action), 0)
        self.t += 1
        done = self.t == T
        return self._obs(), float(-abs(self.x - TARGET)) if done else 0.0, done, False, {}


def random_policy_return() -> float:
    """E[-|x_T - 6|] for x_T the sum of T steps of +1, -1, 0 with probabilities 1/7, 1/7, 5/7 (exact)."""
    step = np.array([1, 5, 1]) / 7.0  # P(-1), P(0), P(+1)
    dist = np.array([1.0])
    for _ in range(T):
        dist = np.convolve(dist, step)  # support -T..T
    return float(-np.sum(dist * np.abs(np.arange(-T, T + 1) - TARGET)))


def test_trpo_improves_the_return_where_a_better_policy_clearly_exists():
    params = trpo.load_hyperparams("default")
    trpo.seed_everything(0)
    n_envs, per_env = trpo.batch_layout(params, T)
    model = trpo.make_model(DummyVecEnv([Reach for _ in range(n_envs)]), per_env, params, seed=0)
    curve = trpo.learn(model, params["iterations"] * n_envs * per_env, zero_baseline=True)
    expected_random = random_policy_return()
    assert -6.2 < expected_random < -5.8
    assert len(curve) == params["iterations"]  # one point per iteration: every batch holds whole episodes
    assert abs(curve[0] - expected_random) < 0.6  # the first batch is (nearly) the random policy's
    assert np.mean(curve[-3:]) > expected_random + 2.0  # learned: at least 2 units closer to the target
    env = Reach()
    returns = []
    for episode in range(200):  # the trained policy, sampled as the study rolls it out
        obs, _ = env.reset(seed=episode)
        done = False
        while not done:
            with torch.no_grad():
                action, _ = model.predict(obs, deterministic=False)
            obs, reward, done, _, _ = env.step(action)
        returns.append(reward)
    assert np.mean(returns) > expected_random + 2.0


def test_training_writes_nothing_to_the_temp_directory(tmp_path, monkeypatch):
    """sb3's default logger makes a folder in the temp directory per `learn`; a suite training makes none."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    params = {**trpo.load_hyperparams("default"), "iterations": 1}
    trpo.seed_everything(0)
    n_envs, per_env = trpo.batch_layout(params, T)
    model = trpo.make_model(DummyVecEnv([Reach for _ in range(n_envs)]), per_env, params, seed=0)
    trpo.learn(model, n_envs * per_env, zero_baseline=True)
    assert list(tmp_path.iterdir()) == []


def _trained_state(monkeypatch, reference: bool, iterations: int = 3) -> dict:
    """The weights after ``iterations`` of the 2017 settings on Reach, built by make_model; ``reference``: with
    sb3's ``MlpPolicy`` in place of the zero-baseline policy class (everything else the same)."""
    with monkeypatch.context() as patch:
        if reference:
            patch.setattr(trpo, "ZeroBaselinePolicy", "MlpPolicy")
        params = trpo.load_hyperparams("default")
        trpo.seed_everything(0)
        n_envs, per_env = trpo.batch_layout(params, T)
        model = trpo.make_model(DummyVecEnv([Reach for _ in range(n_envs)]), per_env, params, seed=0)
    if iterations:
        trpo.learn(model, iterations * n_envs * per_env, zero_baseline=True)
    return model.policy.state_dict()


def test_the_zero_baseline_policy_trains_exactly_as_sb3s_mlp_policy(monkeypatch):
    """The lean rollout of the zero-baseline runs (baselines.policies) changes no bit of the training."""
    from baselines.policies import ZeroBaselinePolicy

    ours, reference = _trained_state(monkeypatch, False), _trained_state(monkeypatch, True)
    assert type(trpo.make_model(DummyVecEnv([Reach]), 10, trpo.load_hyperparams("default"), 0).policy) \
        is ZeroBaselinePolicy
    assert ours.keys() == reference.keys()
    changed = [k for k in ours if not torch.equal(ours[k], reference[k])]
    assert changed == []
    untrained = _trained_state(monkeypatch, False, iterations=0)
    assert not torch.equal(ours["action_net.weight"], untrained["action_net.weight"])  # training moved the policy
