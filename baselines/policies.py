"""The policy network class of the zero-baseline runs (rllab's ZeroBaseline): sb3's actor-critic, leaner rollouts.

With ``baseline: zero`` (the 2017 runs, :mod:`baselines.trpo`) the value head is zeroed and never fitted,
so every value it predicts is exactly 0 and the advantages are the Monte Carlo returns. sb3 still runs the
critic network at every rollout step and builds a ``Categorical`` distribution object to draw one action per
environment; at the suite's batch sizes (a few environments) those Python-level costs are about half of the
rollout's policy time. :class:`ZeroBaselinePolicy` returns the zero values without running the critic and,
for a categorical policy, draws the actions with the very operations ``torch.distributions.Categorical``
performs (normalised logits, softmax, ``torch.multinomial`` with replacement, the log-probability
gathered from the normalised logits), so the actions, log-probabilities and random-number stream, and
hence the trained weights, are bit for bit those of sb3's ``MlpPolicy`` (tests/test_trpo_learns.py checks
it). The weights and their names are sb3's, so checkpoints are unchanged.
"""

from __future__ import annotations

import torch
from stable_baselines3.common.distributions import CategoricalDistribution
from stable_baselines3.common.policies import ActorCriticPolicy


class ZeroBaselinePolicy(ActorCriticPolicy):
    """sb3's ``MlpPolicy`` whose value is identically 0 (the value head must be zeroed by the caller)."""

    def _zero_values(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.zeros((obs.shape[0], 1), dtype=torch.float32, device=obs.device)

    def forward(self, obs: torch.Tensor, deterministic: bool = False):
        """(actions (n,), values (n, 1) = 0, log-probabilities (n,)) of a batch of observations (n, obs_dim)."""
        if not isinstance(self.action_dist, CategoricalDistribution) or not self.share_features_extractor:
            actions, _, log_prob = super().forward(obs, deterministic)
            return actions, self._zero_values(obs), log_prob
        features = self.extract_features(obs)
        logits = self.action_net(self.mlp_extractor.forward_actor(features))
        logits = logits - logits.logsumexp(dim=-1, keepdim=True)  # Categorical(logits=...) normalises so
        probs = torch.softmax(logits, dim=-1)  # ... and derives its probs so
        if deterministic:
            actions = torch.argmax(probs, dim=1)
        else:
            actions = torch.multinomial(probs, 1, True).T.reshape(-1)  # Categorical.sample() for one draw each
        log_prob = logits.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)  # Categorical.log_prob
        return actions.reshape((-1, *self.action_space.shape)), self._zero_values(obs), log_prob

    def predict_values(self, obs: torch.Tensor) -> torch.Tensor:
        return self._zero_values(obs)
