"""What every learning algorithm of the baselines shares: settings files, seeding, batch layout, learning curves.

An algorithm module (:mod:`baselines.trpo`, :mod:`baselines.ppo`) holds its own keys and model; this
module reads a settings file keyed by suite task (``default`` <- the action's entry, e.g.
``continuous`` <- the task's entry <- overrides), checks the keys every algorithm has, seeds the
libraries, lays a batch out as whole episodes, builds the training environments on the training
levels and records the learning curve.
"""

from __future__ import annotations

import copy
import random
import warnings
from pathlib import Path

import numpy as np
import torch
import yaml
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import DummyVecEnv

from benchmark.core.errors import InvalidInput, unknown_choice
from benchmark.core.seeds import training_levels
from benchmark.envs import suite
from benchmark.envs.gym_adapter import CuttingEnv
from benchmark.tasks.episode import CuttingTask

COMMON_KEYS = ("net_arch", "activation", "n_steps", "n_envs", "iterations", "gamma", "gae_lambda", "levels")
ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
MAX_LAYERS, MAX_WIDTH = 8, 1024  # net_arch bounds: a tampered setting cannot make the fresh model huge
MAX_ENVS = 16  # environments per batch in `n_envs: episodes` mode (short episodes: several per environment)
MAX_LEVELS = 100_000


def action_entry(action: str) -> str | None:
    """The settings-file entry that applies to every task of an action variant (None: ``default`` alone)."""
    return None if action == "discrete" else "continuous"


def read_settings(path: Path, task_name: str, action: str, overrides: dict | None, algorithm: str) -> dict:
    """``default`` <- the action's entry <- the task's entry <- ``overrides`` of the YAML file at ``path``."""
    try:
        table = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise InvalidInput(f"cannot read hyperparameter file {str(path)!r} ({err}); valid: a YAML file "
                           "keyed by task with a `default` entry") from None
    if not isinstance(table, dict) or not isinstance(table.get("default"), dict):
        raise InvalidInput(f"hyperparameter file {str(path)!r} has no `default` entry; valid: a YAML mapping "
                           f"task -> {algorithm} settings with a `default` entry")
    entry = action_entry(action)
    layers = [table["default"], table.get(entry) if entry else None, table.get(task_name), overrides]
    params: dict = {}
    for layer in layers:
        if layer is not None and not isinstance(layer, dict):
            raise InvalidInput(f"hyperparameter file {str(path)!r}: an entry is not a mapping; valid: "
                               "task -> settings")
        params.update(layer or {})
    return params


OPTIONAL_KEYS = ("log_std_init",)  # the Gaussian policy's initial log std (continuous actions; sb3's default 0)
MAX_LOG_STD = 5.0


def check_common(params: dict, keys: tuple[str, ...], algorithm: str, what: str, fix: str) -> None:
    """InvalidInput (one line) unless ``params`` has every one of ``keys`` (and at most :data:`OPTIONAL_KEYS`
    besides) and the shared ones are valid."""
    for key in params:
        if key not in keys + OPTIONAL_KEYS:
            raise unknown_choice(f"{algorithm} hyperparameter", key, keys + OPTIONAL_KEYS)
    if "log_std_init" in params:
        value = params["log_std_init"]
        if not (isinstance(value, (int, float)) and not isinstance(value, bool) and abs(value) <= MAX_LOG_STD):
            raise InvalidInput(f"invalid log_std_init {value!r}; valid: numbers in [-{MAX_LOG_STD:g}, {MAX_LOG_STD:g}]")
    missing = [k for k in keys if k not in params]
    if missing:
        raise InvalidInput(f"{what} lack {', '.join(missing)}; valid: {fix}")
    arch = params["net_arch"]
    if not (isinstance(arch, list) and 1 <= len(arch) <= MAX_LAYERS and all(
            isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_WIDTH for n in arch)):
        raise InvalidInput(f"invalid net_arch {arch!r}; valid: a list of 1 to {MAX_LAYERS} layer widths "
                           f"in 1..{MAX_WIDTH}")
    if params["activation"] not in ACTIVATIONS:
        raise unknown_choice("activation", params["activation"], ACTIVATIONS)
    n_steps, n_envs = params["n_steps"], params["n_envs"]
    split = isinstance(n_envs, int) and not isinstance(n_envs, bool) and n_envs >= 1
    if not (isinstance(n_steps, int) and n_steps >= 2 and (n_envs == "episodes" or (
            split and n_steps % n_envs == 0 and n_steps // n_envs >= 2))):
        raise InvalidInput(f"invalid n_steps {n_steps!r} / n_envs {n_envs!r}; valid: n_steps an integer >= 2, "
                           "n_envs 'episodes' or an integer dividing n_steps")
    if not isinstance(params["iterations"], int) or params["iterations"] < 1:
        raise InvalidInput(f"invalid iterations {params['iterations']!r}; valid: integers >= 1")
    levels = params["levels"]
    if not (isinstance(levels, int) and not isinstance(levels, bool) and 1 <= levels <= MAX_LEVELS):
        raise InvalidInput(f"invalid levels {levels!r}; valid: integers 1..{MAX_LEVELS}")


def seed_everything(seed: int) -> None:
    """Seed python, numpy and torch (one thread: the nets are tiny and workers share the cores)."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    torch.set_num_threads(1)


def batch_layout(params: dict, episode_steps: int) -> tuple[int, int]:
    """(n_envs, steps per environment) of one iteration's batch of about ``params["n_steps"]`` steps.

    ``n_envs: episodes`` fills the batch with round(n_steps / episode_steps)
    whole episodes (episodes have a fixed length, the task's schedule), one or
    more per environment and at most :data:`MAX_ENVS` environments, so that no
    episode is cut at the batch's end and bootstrapped by the value function;
    an integer splits exactly ``n_steps`` over that many environments.
    """
    if params["n_envs"] != "episodes":
        return params["n_envs"], params["n_steps"] // params["n_envs"]
    episodes = max(1, round(params["n_steps"] / episode_steps))
    per_env = -(-episodes // MAX_ENVS)
    return max(1, round(episodes / per_env)), per_env * episode_steps


def closest_divisor(n: int, target: int) -> int:
    divisors = [d for d in range(1, n + 1) if n % d == 0]
    return min(divisors, key=lambda d: (abs(d - target), d))


def env_factory(task: CuttingTask, backend, point: tuple[float, float], action: str, seed: int, levels: int):
    """A gymnasium environment factory (for a DummyVecEnv) of ``task`` pinched at ``point``, its episodes drawn
    from the first ``levels`` training levels (:func:`benchmark.core.seeds.training_levels`)."""
    return lambda: CuttingEnv(suite.make_environment(task, backend, pinch_point=point, action=action, random=seed,
                                                     levels=training_levels(levels)))


def training_envs(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
                  action: str) -> tuple[DummyVecEnv, int]:
    """(the batch's environments, steps per environment); they run on ``backend`` and deep copies of it."""
    n_envs, per_env = batch_layout(params, len(task.schedule()))
    backends = [backend] + [copy.deepcopy(backend) for _ in range(n_envs - 1)]
    return DummyVecEnv([env_factory(task, b, point, action, seed + k, params["levels"])
                        for k, b in enumerate(backends)]), per_env


class LearningCurve(BaseCallback):
    """Records the mean return of the episodes each iteration's batch finished (``returns``, one per iteration).

    The suite's reward is 0 until the last step and then the score, and the discount is 1, so an
    episode's return is its score; an iteration with no finished episode records nothing.
    """

    def __init__(self):
        super().__init__()
        self.returns: list[float] = []
        self._batch: list[float] = []
        self._running: np.ndarray | None = None

    def _on_step(self) -> bool:
        rewards, dones = np.asarray(self.locals["rewards"], dtype=float), np.asarray(self.locals["dones"])
        self._running = rewards if self._running is None else self._running + rewards
        self._batch += self._running[dones].tolist()
        self._running = np.where(dones, 0.0, self._running)
        return True

    def _on_rollout_end(self) -> None:
        if self._batch:
            self.returns.append(float(np.mean(self._batch)))
        self._batch = []


def learn(model, timesteps: int, zero_baseline: bool) -> list[float]:
    """Run ``model.learn`` for ``timesteps``; returns the learning curve (mean return per iteration)."""
    curve = LearningCurve()
    # sb3's default logger makes an empty folder in the temp directory at every `learn` (one per candidate
    # trained); a logger with no outputs writes nothing anywhere (the curve is recorded by the callback).
    model.set_logger(Logger(folder=None, output_formats=[]))
    # The policy's distributions are built from its own logits / means at every step; checking their
    # arguments each time costs ~5 % of a training and can never fail here.
    validating = torch.distributions.Distribution._validate_args
    torch.distributions.Distribution.set_default_validate_args(False)
    try:
        with warnings.catch_warnings():
            if zero_baseline:  # no critic updates: sb3 logs the mean of an empty list of value losses
                warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)
                warnings.filterwarnings("ignore", "invalid value encountered", RuntimeWarning)
            model.learn(total_timesteps=timesteps, callback=curve)
    finally:
        torch.distributions.Distribution.set_default_validate_args(validating)
    return curve.returns


def policy_kwargs(params: dict) -> dict:
    """The sb3 ``policy_kwargs`` of a settings dict (``log_std_init`` only where the settings give it)."""
    kwargs = {"net_arch": list(params["net_arch"]), "activation_fn": ACTIVATIONS[params["activation"]]}
    if "log_std_init" in params:
        kwargs["log_std_init"] = float(params["log_std_init"])
    return kwargs
