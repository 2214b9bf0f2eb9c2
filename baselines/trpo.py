"""TRPO (sb3-contrib) on the suite's MDP: hyperparameters keyed by task, seeding, batch layout, the model.

``baselines/hyperparams/trpo.yml`` holds the settings, keyed by suite task with a
``default`` entry (the 2017 runs: MLP 32 x 32, 500 steps per iteration, 20
iterations, step size 0.01, discount 1, a zero baseline). :func:`make_model` builds the model that
training and checkpoint loading share; :func:`train` trains one policy for one
pinch point.
"""

from __future__ import annotations

import copy
import random
import warnings
from pathlib import Path

import numpy as np
import torch
import yaml
from sb3_contrib import TRPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from benchmark.core.errors import InvalidInput, unknown_choice
from benchmark.core.seeds import training_levels
from benchmark.envs import suite
from benchmark.envs.gym_adapter import CuttingEnv
from benchmark.tasks.episode import CuttingTask

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "trpo.yml"
HYPERPARAM_KEYS = ("net_arch", "activation", "n_steps", "n_envs", "iterations", "target_kl", "gamma", "gae_lambda",
                   "learning_rate", "n_critic_updates", "batch_size", "cg_max_steps", "cg_damping",
                   "line_search_max_iter", "line_search_shrinking_factor", "normalize_advantage", "baseline", "levels")
MAX_LEVELS = 100_000
BASELINES = ("zero", "critic")  # zero: rllab's ZeroBaseline (a value head fixed at 0, never fitted); critic: fitted
ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
MAX_LAYERS, MAX_WIDTH = 8, 1024  # net_arch bounds: a tampered setting cannot make the fresh model huge
MAX_ENVS = 16  # environments per batch in `n_envs: episodes` mode (short episodes: several per environment)


def load_hyperparams(task_name: str, path: str | Path | None = None, overrides: dict | None = None) -> dict:
    """The resolved TRPO settings of a task: ``default`` <- the task's entry <- ``overrides``."""
    path = Path(path) if path is not None else HYPERPARAMS
    try:
        table = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise InvalidInput(f"cannot read hyperparameter file {str(path)!r} ({err}); valid: a YAML file "
                           "keyed by task with a `default` entry") from None
    if not isinstance(table, dict) or not isinstance(table.get("default"), dict):
        raise InvalidInput(f"hyperparameter file {str(path)!r} has no `default` entry; valid: a YAML mapping "
                           "task -> settings with a `default` entry")
    params = {**table["default"], **(table.get(task_name) or {}), **(overrides or {})}
    return check_hyperparams(params, f"hyperparameters of {task_name!r}", f"set them in {str(path)!r}")


def check_hyperparams(params: dict, what: str = "hyperparameters", fix: str = "set every key") -> dict:
    """``params`` when it is a complete, valid set of TRPO settings, else InvalidInput (one line).

    ``what`` and ``fix`` name the settings' source and the remedy in the message about missing keys.
    """
    for key in params:
        if key not in HYPERPARAM_KEYS:
            raise unknown_choice("TRPO hyperparameter", key, HYPERPARAM_KEYS)
    missing = [k for k in HYPERPARAM_KEYS if k not in params]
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
    if params["baseline"] not in BASELINES:
        raise unknown_choice("baseline", params["baseline"], BASELINES)
    levels = params["levels"]
    if not (isinstance(levels, int) and not isinstance(levels, bool) and 1 <= levels <= MAX_LEVELS):
        raise InvalidInput(f"invalid levels {levels!r}; valid: integers 1..{MAX_LEVELS}")
    return params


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


def _closest_divisor(n: int, target: int) -> int:
    divisors = [d for d in range(1, n + 1) if n % d == 0]
    return min(divisors, key=lambda d: (abs(d - target), d))


def env_factory(task: CuttingTask, backend, point: tuple[float, float], action: str, seed: int, levels: int):
    """A gymnasium environment factory (for a DummyVecEnv) of ``task`` pinched at ``point``, its episodes drawn
    from the first ``levels`` training levels (:func:`benchmark.core.seeds.training_levels`)."""
    return lambda: CuttingEnv(suite.make_environment(task, backend, pinch_point=point, action=action, random=seed,
                                                     levels=training_levels(levels)))


def make_model(env: DummyVecEnv, per_env: int, params: dict, seed: int) -> TRPO:
    """A fresh TRPO model on ``env``, ``per_env`` steps per environment in a batch (``params``: load_hyperparams()).

    Training and checkpoint loading both build their model here, so a checkpoint's
    weights fit the network its settings describe. ``baseline: zero`` zeroes the value
    head (weights and bias: every value prediction is exactly 0) and never fits it
    (no critic updates, whatever ``n_critic_updates`` says), so with gamma = gae_lambda = 1
    the advantages are the Monte Carlo returns.
    """
    batch = env.num_envs * per_env
    zero = params["baseline"] == "zero"
    model = TRPO(
        "MlpPolicy", env, n_steps=per_env, batch_size=_closest_divisor(batch, params["batch_size"]),
        gamma=params["gamma"], gae_lambda=params["gae_lambda"], target_kl=params["target_kl"],
        learning_rate=params["learning_rate"], n_critic_updates=0 if zero else params["n_critic_updates"],
        cg_max_steps=params["cg_max_steps"], cg_damping=params["cg_damping"],
        line_search_max_iter=params["line_search_max_iter"],
        line_search_shrinking_factor=params["line_search_shrinking_factor"],
        normalize_advantage=params["normalize_advantage"], seed=seed, device="cpu", verbose=0,
        policy_kwargs={"net_arch": list(params["net_arch"]), "activation_fn": ACTIVATIONS[params["activation"]]},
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
    n_envs, per_env = batch_layout(params, len(task.schedule()))
    backends = [backend] + [copy.deepcopy(backend) for _ in range(n_envs - 1)]
    model = make_model(DummyVecEnv([env_factory(task, b, point, action, seed + k, params["levels"])
                                    for k, b in enumerate(backends)]), per_env, params, seed)
    return model, params["iterations"] * n_envs * per_env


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
    with warnings.catch_warnings():
        if zero_baseline:  # no critic updates: sb3 logs the mean of an empty list of value losses
            warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)
            warnings.filterwarnings("ignore", "invalid value encountered", RuntimeWarning)
        model.learn(total_timesteps=timesteps, callback=curve)
    return curve.returns


def train(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
          action: str = "discrete") -> tuple[TRPO, list[float]]:
    """Train one TRPO policy for ``task`` pinched at ``point`` (sim units); ``params``: load_hyperparams().

    Returns (the model, its learning curve: the mean return of each iteration's episodes).
    """
    model, timesteps = untrained(task, backend, point, params, seed, action)
    return model, learn(model, timesteps, params["baseline"] == "zero")
