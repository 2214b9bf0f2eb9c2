"""The 2017 TRPO's zero baseline and stochastic rollouts: the critic is 0 and never fitted, actions are sampled.

Stated from independent reasons: the zero baseline is checked on the value predictions, the critic's
parameters and the rollout buffer's reward-to-go (not on the settings that produce them); the sampler on
repeated episodes, on the argmax of the policy's probabilities and on sampled frequencies (chi-square).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy import stats

from baselines import trpo
from baselines.drl import DRL
from baselines.mdrl import _Plan
from baselines.trpo import load_hyperparams
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.envs.gym_adapter import state_vector
from benchmark.envs.suite.cutting import DISCRETE_MOVES
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode
from benchmark.tasks.segment_order import ordered_task

TINY = {"n_steps": 100, "iterations": 2}
SHAPE, NAME, POINT = 11, "cut_11_diagonal", (450.0, 450.0)  # the shortest episode (50 steps)
EMPTY_MEAN = "ignore:Mean of empty slice:RuntimeWarning", "ignore:invalid value encountered:RuntimeWarning"


@pytest.fixture(scope="module")
def task_backend():
    return ordered_task(BUILTIN_CONTOURS[SHAPE], seed=0), make_backend("spring")


def _critic(model) -> dict[str, torch.Tensor]:
    """The value function's own parameters (its MLP branch and head), copied."""
    return {k: v.detach().clone() for k, v in model.policy.named_parameters()
            if k.startswith(("value_net.", "mlp_extractor.value_net."))}


def _actor(model) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in model.policy.named_parameters() if k not in _critic(model)}


def _observations(n: int = 300) -> torch.Tensor:
    return torch.as_tensor(np.random.default_rng(7).uniform(-2.0, 2.0, size=(n, 40)).astype(np.float32))


def _reward_to_go(rewards: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Undiscounted sum of the rewards left in each step's episode; (steps, envs) arrays, whole episodes."""
    out, running = np.zeros_like(rewards, dtype=np.float64), np.zeros(rewards.shape[1])
    for t in range(len(rewards) - 1, -1, -1):
        ends = starts[t + 1] if t + 1 < len(rewards) else np.ones(rewards.shape[1])
        running = rewards[t] + running * (1.0 - ends)
        out[t] = running
    return out


# -- (a) zero baseline --------------------------------------------------------------------------------
@pytest.mark.filterwarnings(*EMPTY_MEAN)
@pytest.mark.parametrize("action", ["discrete", "continuous"])
def test_zero_baseline_predicts_zero_and_is_never_fitted(task_backend, action):
    params = load_hyperparams(NAME, overrides={**TINY, "iterations": 4, "n_envs": 2})  # 2 x 50 steps: 2 episodes
    model, timesteps = trpo.untrained(*task_backend, POINT, params, seed=3, action=action)
    obs = _observations()
    critic, actor = _critic(model), _actor(model)
    assert torch.equal(model.policy.predict_values(obs), torch.zeros(len(obs), 1))
    model.learn(total_timesteps=timesteps)
    assert torch.equal(model.policy.predict_values(obs), torch.zeros(len(obs), 1))
    assert all(torch.equal(v, _critic(model)[k]) for k, v in critic.items())
    assert any(not torch.equal(v, _actor(model)[k]) for k, v in actor.items())  # learn did update the policy
    buffer = model.rollout_buffer  # the last iteration's batch: advantages are the Monte Carlo returns
    assert np.all(buffer.values == 0.0)
    rtg = _reward_to_go(buffer.rewards, buffer.episode_starts).T.reshape(-1, 1)  # as sb3 flattened the batch
    assert np.allclose(buffer.advantages, rtg, rtol=1e-5, atol=1e-4) and np.allclose(buffer.returns, rtg, atol=1e-4)


def test_critic_baseline_keeps_the_fitted_value_function(task_backend):
    params = load_hyperparams(NAME, overrides={**TINY, "baseline": "critic"})
    model, timesteps = trpo.untrained(*task_backend, POINT, params, seed=3)
    critic = _critic(model)
    model.learn(total_timesteps=timesteps)
    assert any(not torch.equal(v, _critic(model)[k]) for k, v in critic.items())
    assert model.policy.predict_values(_observations()).abs().max() > 0


# -- (b) stochastic rollouts --------------------------------------------------------------------------
def _untrained_policy(task_backend, action: str = "discrete", greedy: bool = False, seed: int = 5) -> DRL:
    """A DRL policy with a fresh (near uniform) model, as prepare() leaves a trained one."""
    policy = DRL(n_candidates=1, action=action, greedy=greedy)
    policy.model, _ = trpo.untrained(*task_backend, POINT, load_hyperparams(NAME), seed=seed, action=action)
    policy.point, policy.meta = POINT, {"seed": seed}
    return policy


def _rollout(policy, task_backend, seed: int, check=None) -> tuple[np.ndarray, float]:
    """(moves, score) of one episode; ``check(observation, move)`` sees every step."""
    moves, act = [], policy.act

    def recording(observation):
        move = act(observation)
        if check is not None:
            check(observation, move)
        moves.append(move)
        return move

    policy.act = recording
    try:
        result = Episode(*task_backend, track_cut_path=False).run(policy, seed=seed)
    finally:
        del policy.act
    return np.array(moves), result.score


@pytest.mark.parametrize("action", ["discrete", "continuous"])
def test_same_seed_same_episode_other_seed_other_actions(task_backend, action):
    policy = _untrained_policy(task_backend, action)
    first, score = _rollout(policy, task_backend, seed=0)
    again, score_again = _rollout(policy, task_backend, seed=0)
    other, _ = _rollout(policy, task_backend, seed=1)
    assert np.array_equal(first, again) and score == score_again
    assert not np.array_equal(first, other)
    twin = _untrained_policy(task_backend, action)  # another object, same weights and seeds: same episode
    assert np.array_equal(_rollout(twin, task_backend, seed=0)[0], first)
    if action == "discrete":
        assert len({tuple(m) for m in first}) > 1  # near-uniform probabilities: several moves are drawn


def test_sampling_does_not_use_the_global_torch_rng(task_backend):
    policy = _untrained_policy(task_backend)
    torch.manual_seed(0)
    first, _ = _rollout(policy, task_backend, seed=0)
    torch.manual_seed(123)
    torch.rand(17)
    state = torch.get_rng_state()
    assert np.array_equal(_rollout(policy, task_backend, seed=0)[0], first)
    assert torch.equal(torch.get_rng_state(), state)


def test_greedy_takes_the_argmax_every_step(task_backend):
    policy = _untrained_policy(task_backend, greedy=True)
    steps = []

    def argmax(observation, move):
        state = torch.as_tensor(state_vector(observation).astype(np.float32))[None]
        probs = policy.model.policy.get_distribution(state).distribution.probs[0]
        assert np.array_equal(move, DISCRETE_MOVES[int(torch.argmax(probs))])
        steps.append(1)

    _rollout(policy, task_backend, seed=0, check=argmax)
    assert len(steps) == 50


def test_plan_seeds_its_policy_per_episode():
    seen = []

    class Last:
        def start_episode(self, seed):
            seen.append(seed)

    _Plan([POINT], Last()).start_episode(4)
    _Plan([POINT], None).start_episode(4)  # a fixed plan has nothing to seed
    assert seen == [4]


# -- (c) sampled frequencies ----------------------------------------------------------------------------
def test_sampled_frequencies_match_the_probabilities(task_backend):
    policy = _untrained_policy(task_backend)
    with torch.no_grad():  # skew the probabilities so that a uniform or argmax sampler would fail
        policy.model.policy.action_net.bias.copy_(torch.log(torch.tensor([.3, .2, .15, .1, .1, .1, .05])))
    obs = Episode(*task_backend).reset(0, pinch_point=policy.pinch_point)
    state = state_vector(obs).astype(np.float32)
    probs = policy.model.policy.get_distribution(torch.as_tensor(state)[None]).distribution.probs[0].detach().numpy()
    probs = probs.astype(np.float64)
    policy.start_episode(0)
    n = 2000
    counts = np.bincount([policy.sample(state) for _ in range(n)], minlength=len(probs))
    assert stats.chisquare(counts, probs / probs.sum() * n).pvalue > 1e-3
    assert np.abs(counts / n - probs).max() < 0.04


def test_gaussian_samples_have_the_policy_mean_and_std(task_backend):
    policy = _untrained_policy(task_backend, action="continuous")
    with torch.no_grad():
        policy.model.policy.log_std.fill_(np.log(0.1))  # narrow: the action box's clipping is negligible
    state = state_vector(Episode(*task_backend).reset(0, pinch_point=policy.pinch_point)).astype(np.float32)
    dist = policy.model.policy.get_distribution(torch.as_tensor(state)[None]).distribution
    policy.start_episode(0)
    draws = np.array([policy.sample(state) for _ in range(2000)])
    assert np.allclose(draws.mean(axis=0), dist.mean[0].detach().numpy(), atol=0.01)
    assert np.allclose(draws.std(axis=0), 0.1, rtol=0.06)
