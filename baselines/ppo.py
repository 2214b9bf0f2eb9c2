"""PPO (stable-baselines3) on the suite's MDP: the reference algorithm beside TRPO for the continuous rows.

``baselines/hyperparams/ppo.yml`` holds the settings, keyed like ``trpo.yml`` (``default`` <-
``continuous`` <- a suite task's entry). The budget is TRPO's, 20 iterations of a 500-step batch
of whole episodes on the same training levels, so that a row's difference is the algorithm's;
unlike the 2017 TRPO, PPO fits a value function (GAE), as it is normally run. :func:`make_model`
builds the model that training and checkpoint loading share.
"""

from __future__ import annotations

import math
from pathlib import Path

from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from benchmark.core.errors import InvalidInput
from benchmark.tasks.episode import CuttingTask

from .training import check_common, closest_divisor, learn, policy_kwargs, read_settings, seed_everything, training_envs

NAME = "ppo"
HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "ppo.yml"
HYPERPARAM_KEYS = ("net_arch", "activation", "n_steps", "n_envs", "iterations", "gamma", "gae_lambda", "levels",
                   "learning_rate", "n_epochs", "batch_size", "clip_range", "ent_coef", "vf_coef", "max_grad_norm",
                   "normalize_advantage")
POSITIVE = ("learning_rate", "clip_range", "max_grad_norm")
NON_NEGATIVE = ("ent_coef", "vf_coef")
MAX_EPOCHS = 1000


def load_hyperparams(task_name: str, path: str | Path | None = None, overrides: dict | None = None,
                     action: str = "discrete") -> dict:
    """The resolved PPO settings of a task: ``default`` <- ``continuous`` <- the task's entry <- ``overrides``."""
    path = Path(path) if path is not None else HYPERPARAMS
    params = read_settings(path, task_name, action, overrides, "PPO")
    return check_hyperparams(params, f"PPO hyperparameters of {task_name!r}", f"set them in {str(path)!r}")


def check_hyperparams(params: dict, what: str = "PPO hyperparameters", fix: str = "set every key") -> dict:
    """``params`` when it is a complete, valid set of PPO settings, else InvalidInput (one line)."""
    check_common(params, HYPERPARAM_KEYS, "PPO", what, fix)
    for key in POSITIVE + NON_NEGATIVE + ("gamma", "gae_lambda"):
        value = params[key]
        low_ok = value > 0 if key in POSITIVE else value >= 0
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or not low_ok:
            raise InvalidInput(f"invalid PPO {key} {value!r}; valid: a finite number "
                               f"{'> 0' if key in POSITIVE else '>= 0'}")
    for key, high in (("n_epochs", MAX_EPOCHS), ("batch_size", 10**6)):
        value = params[key]
        if not (isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= high):
            raise InvalidInput(f"invalid PPO {key} {value!r}; valid: integers 1..{high}")
    if not isinstance(params["normalize_advantage"], bool):
        raise InvalidInput(f"invalid PPO normalize_advantage {params['normalize_advantage']!r}; valid: true, false")
    return params


def make_model(env: DummyVecEnv, per_env: int, params: dict, seed: int) -> PPO:
    """A fresh PPO model on ``env``, ``per_env`` steps per environment in a batch (``params``: load_hyperparams())."""
    batch = env.num_envs * per_env
    return PPO(
        "MlpPolicy", env, n_steps=per_env, batch_size=closest_divisor(batch, params["batch_size"]),
        n_epochs=params["n_epochs"], learning_rate=params["learning_rate"], gamma=params["gamma"],
        gae_lambda=params["gae_lambda"], clip_range=params["clip_range"], ent_coef=params["ent_coef"],
        vf_coef=params["vf_coef"], max_grad_norm=params["max_grad_norm"],
        normalize_advantage=params["normalize_advantage"], seed=seed, device="cpu", verbose=0,
        policy_kwargs=policy_kwargs(params),
    )  # fmt: skip


def untrained(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
              action: str = "continuous") -> tuple[PPO, int]:
    """(the seeded fresh model that :func:`train` trains, its total_timesteps)."""
    seed_everything(seed)
    env, per_env = training_envs(task, backend, point, params, seed, action)
    return make_model(env, per_env, params, seed), params["iterations"] * env.num_envs * per_env


def train(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
          action: str = "continuous") -> tuple[PPO, list[float]]:
    """Train one PPO policy for ``task`` pinched at ``point``; returns (the model, its learning curve)."""
    model, timesteps = untrained(task, backend, point, params, seed, action)
    return model, learn(model, timesteps, zero_baseline=False)
