"""TRPO (sb3-contrib) on the suite's MDP: its hyperparameters keyed by task, the model, training.

``baselines/hyperparams/trpo.yml`` holds the settings, keyed by suite task with a
``default`` entry (the 2017 runs: MLP 32 x 32, 500 steps per iteration, 20
iterations, step size 0.01, discount 1, a zero baseline) and a ``continuous`` entry for the
continuous-action variants. :func:`make_model` builds the model that training and checkpoint
loading share; :func:`train` trains one policy for one pinch point. What every algorithm shares
(seeding, the batch layout, the training levels, the learning curve) is in :mod:`baselines.training`.
"""

from __future__ import annotations

from pathlib import Path

import torch
from sb3_contrib import TRPO
from stable_baselines3.common.vec_env import DummyVecEnv

from benchmark.core.errors import unknown_choice
from benchmark.tasks.episode import CuttingTask

from .policies import ZeroBaselinePolicy
from .training import (  # noqa: F401 - re-exported: the names every caller of the TRPO baseline uses
    ACTIVATIONS,
    COMMON_KEYS,
    MAX_ENVS,
    MAX_LAYERS,
    MAX_LEVELS,
    MAX_WIDTH,
    LearningCurve,
    batch_layout,
    check_common,
    closest_divisor,
    env_factory,
    learn,
    policy_kwargs,
    read_settings,
    seed_everything,
    training_envs,
)

NAME = "trpo"
HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "trpo.yml"
HYPERPARAM_KEYS = ("net_arch", "activation", "n_steps", "n_envs", "iterations", "target_kl", "gamma", "gae_lambda",
                   "learning_rate", "n_critic_updates", "batch_size", "cg_max_steps", "cg_damping",
                   "line_search_max_iter", "line_search_shrinking_factor", "normalize_advantage", "baseline", "levels")
BASELINES = ("zero", "critic")  # zero: rllab's ZeroBaseline (a value head fixed at 0, never fitted); critic: fitted


def load_hyperparams(task_name: str, path: str | Path | None = None, overrides: dict | None = None,
                     action: str = "discrete") -> dict:
    """The resolved TRPO settings of a task: ``default`` <- ``continuous`` (a continuous ``action``) <- the
    task's entry <- ``overrides``."""
    path = Path(path) if path is not None else HYPERPARAMS
    params = read_settings(path, task_name, action, overrides, "TRPO")
    return check_hyperparams(params, f"hyperparameters of {task_name!r}", f"set them in {str(path)!r}")


def check_hyperparams(params: dict, what: str = "hyperparameters", fix: str = "set every key") -> dict:
    """``params`` when it is a complete, valid set of TRPO settings, else InvalidInput (one line).

    ``what`` and ``fix`` name the settings' source and the remedy in the message about missing keys.
    """
    check_common(params, HYPERPARAM_KEYS, "TRPO", what, fix)
    if params["baseline"] not in BASELINES:
        raise unknown_choice("baseline", params["baseline"], BASELINES)
    return params


def make_model(env: DummyVecEnv, per_env: int, params: dict, seed: int) -> TRPO:
    """A fresh TRPO model on ``env``, ``per_env`` steps per environment in a batch (``params``: load_hyperparams()).

    Training and checkpoint loading both build their model here, so a checkpoint's
    weights fit the network its settings describe. ``baseline: zero`` zeroes the value
    head (weights and bias: every value prediction is exactly 0) and never fits it
    (no critic updates, whatever ``n_critic_updates`` says), so with gamma = gae_lambda = 1
    the advantages are the Monte Carlo returns; its policy class, :class:`baselines.policies.ZeroBaselinePolicy`,
    then skips the critic in the rollouts (the same weights, actions and results as sb3's ``MlpPolicy``).
    """
    batch = env.num_envs * per_env
    zero = params["baseline"] == "zero"
    model = TRPO(
        ZeroBaselinePolicy if zero else "MlpPolicy", env, n_steps=per_env,
        batch_size=closest_divisor(batch, params["batch_size"]),
        gamma=params["gamma"], gae_lambda=params["gae_lambda"], target_kl=params["target_kl"],
        learning_rate=params["learning_rate"], n_critic_updates=0 if zero else params["n_critic_updates"],
        cg_max_steps=params["cg_max_steps"], cg_damping=params["cg_damping"],
        line_search_max_iter=params["line_search_max_iter"],
        line_search_shrinking_factor=params["line_search_shrinking_factor"],
        normalize_advantage=params["normalize_advantage"], seed=seed, device="cpu", verbose=0,
        policy_kwargs=policy_kwargs(params),
    )  # fmt: skip
    if zero:
        with torch.no_grad():
            for param in model.policy.value_net.parameters():
                param.zero_()
    return model


def untrained(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
              action: str = "discrete") -> tuple[TRPO, int]:
    """(the seeded fresh model that :func:`train` trains, its total_timesteps).

    The environments of the batch run on ``backend`` and deep copies of it.
    """
    seed_everything(seed)
    env, per_env = training_envs(task, backend, point, params, seed, action)
    return make_model(env, per_env, params, seed), params["iterations"] * env.num_envs * per_env


def train(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
          action: str = "discrete") -> tuple[TRPO, list[float]]:
    """Train one TRPO policy for ``task`` pinched at ``point`` (sim units); ``params``: load_hyperparams().

    Returns (the model, its learning curve: the mean return of each iteration's episodes).
    """
    model, timesteps = untrained(task, backend, point, params, seed, action)
    return model, learn(model, timesteps, params["baseline"] == "zero")
