"""Single-pinch-point DRL (Thananjeyan et al. 2017): one TRPO policy per candidate pinch point, best kept.

``prepare(task, backend)`` samples the candidates as the fixed baseline does
(``sample_candidates``, ``n_candidates`` of them), trains a TRPO policy
(sb3-contrib) on the suite's MDP for each, scores each with one deterministic
evaluation episode and keeps the best. With ``run_dir`` set (the runner sets
it), every candidate's checkpoint (an sb3 ``.zip`` that also carries the pinch
point and the training settings), ``best.zip`` and ``config.json`` (args,
command, hyperparameters, per-candidate scores) are written there, and a rerun
loads the checkpoints it finds instead of training again.

The trained policy acts through the common interface: ``act`` maps the
observation's RL state (:func:`benchmark.envs.gym_adapter.state_vector`) through the sb3
policy to a one-unit pinch move.
"""

from __future__ import annotations

import copy
import io
import json
import random
import time
import zipfile
from pathlib import Path

import numpy as np
import torch
import yaml
from sb3_contrib import TRPO
from stable_baselines3.common.vec_env import DummyVecEnv

from benchmark.core.atomic_io import write_bytes_atomic, write_json_atomic
from benchmark.core.errors import BenchmarkError, InvalidInput, unknown_choice
from benchmark.core.provenance import command_line, package_version
from benchmark.envs import suite
from benchmark.envs.gym_adapter import CuttingEnv, state_vector
from benchmark.envs.suite.cutting import ACTIONS, action_to_move
from benchmark.tasks.candidates import sample_candidates
from benchmark.tasks.episode import CuttingTask, Episode, Observation

from .base import ScriptedPolicy

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams" / "trpo.yml"
HYPERPARAM_KEYS = ("net_arch", "activation", "n_steps", "n_envs", "iterations", "target_kl", "gamma", "gae_lambda",
                   "learning_rate", "n_critic_updates", "batch_size", "cg_max_steps", "cg_damping",
                   "line_search_max_iter", "line_search_shrinking_factor", "normalize_advantage")
ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}
META_NAME = "drl_meta.json"  # extra member of the sb3 zip: what the policy was trained for
FORMAT = "baselines.drl/1"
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
    for key in params:
        if key not in HYPERPARAM_KEYS:
            raise unknown_choice("TRPO hyperparameter", key, HYPERPARAM_KEYS)
    missing = [k for k in HYPERPARAM_KEYS if k not in params]
    if missing:
        raise InvalidInput(f"hyperparameters of {task_name!r} lack {', '.join(missing)}; valid: set them in "
                           f"{str(path)!r}")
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


def train(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
          action: str = "discrete") -> TRPO:
    """Train one TRPO policy for ``task`` pinched at ``point`` (sim units); ``params``: load_hyperparams().

    The environments of the batch run on ``backend`` and deep copies of it.
    """
    seed_everything(seed)
    n_envs, per_env = batch_layout(params, len(task.schedule()))
    backends = [backend] + [copy.deepcopy(backend) for _ in range(n_envs - 1)]

    def factory(b):
        return lambda: CuttingEnv(suite.make_environment(task, b, pinch_point=point, action=action, random=seed))

    env = DummyVecEnv([factory(b) for b in backends])
    batch = n_envs * per_env
    model = TRPO(
        "MlpPolicy", env, n_steps=per_env, batch_size=_closest_divisor(batch, params["batch_size"]),
        gamma=params["gamma"], gae_lambda=params["gae_lambda"], target_kl=params["target_kl"],
        learning_rate=params["learning_rate"], n_critic_updates=params["n_critic_updates"],
        cg_max_steps=params["cg_max_steps"], cg_damping=params["cg_damping"],
        line_search_max_iter=params["line_search_max_iter"],
        line_search_shrinking_factor=params["line_search_shrinking_factor"],
        normalize_advantage=params["normalize_advantage"], seed=seed, device="cpu", verbose=0,
        policy_kwargs={"net_arch": list(params["net_arch"]), "activation_fn": ACTIVATIONS[params["activation"]]},
    )  # fmt: skip
    model.learn(total_timesteps=params["iterations"] * batch)
    return model


def save_checkpoint(model: TRPO, path: str | Path, meta: dict) -> None:
    """Write the sb3 zip with ``meta`` as an extra member, atomically."""
    buffer = io.BytesIO()
    model.save(buffer)
    with zipfile.ZipFile(buffer, "a") as archive:
        archive.writestr(META_NAME, json.dumps({"format": FORMAT, **meta}, sort_keys=True))
    write_bytes_atomic(path, buffer.getvalue())


def load_checkpoint(path: str | Path) -> tuple[TRPO, dict]:
    """(model, meta) of a checkpoint; BenchmarkError (one line) when missing or unreadable."""
    path = Path(path)
    valid = "valid: a .zip checkpoint written by baselines.drl"
    if not path.is_file():
        raise BenchmarkError(f"DRL checkpoint {str(path)!r} not found; {valid}")
    try:
        with zipfile.ZipFile(path) as archive:
            meta = json.loads(archive.read(META_NAME))
        if meta.get("format") != FORMAT:
            raise ValueError(f"format {meta.get('format')!r}")
        model = TRPO.load(path, device="cpu")
    except Exception as err:  # noqa: BLE001 - any failure to read a user's file is that file's fault
        reason = f"{type(err).__name__}: {err}".splitlines()[0][:200]
        raise BenchmarkError(f"DRL checkpoint {str(path)!r} is unreadable ({reason}); {valid}") from None
    return model, meta


def candidate_seed(seed: int, contour_id: int, index: int) -> int:
    """Training seed of candidate ``index``: distinct per (run seed, contour, candidate)."""
    return int(np.random.SeedSequence([seed, contour_id, index]).generate_state(1)[0])


class DRL(ScriptedPolicy):
    """TRPO tensioning policy with one pinch point for the whole contour (the 2017 "DRL" method).

    Args:
        n_candidates: candidate pinch points to train (30 in the study).
        seed: run seed (candidates, training seeds, evaluation episode).
        action: "discrete" (the 2017 action set) or "continuous" (planar move).
        hyperparams: YAML file of TRPO settings (default: baselines/hyperparams/trpo.yml).
        overrides: settings that override the file's (e.g. {"iterations": 2} for a smoke test).
    """

    name = "drl"

    def __init__(self, n_candidates: int = 30, seed: int = 0, action: str = "discrete",
                 hyperparams: str | Path | None = None, overrides: dict | None = None):
        super().__init__()
        if action not in ACTIONS:
            raise unknown_choice("action", action, ACTIONS)
        if not isinstance(n_candidates, int) or n_candidates < 1:
            raise InvalidInput(f"invalid n_candidates {n_candidates!r}; valid: integers >= 1")
        self.n_candidates = n_candidates
        self.seed = seed
        self.action = action
        self.hyperparams = hyperparams
        self.overrides = dict(overrides or {})
        load_hyperparams("default", hyperparams, self.overrides)  # a bad file or setting fails before any training
        self.run_dir: Path | None = None
        self.model: TRPO | None = None
        self.meta: dict = {}
        self.candidates: list[dict] = []
        self._loaded = False

    # -- policy interface ------------------------------------------------------------------
    def prepare(self, task: CuttingTask, backend) -> None:
        """Train (or load) one policy per candidate pinch point and keep the best by evaluation."""
        if self._loaded:
            self._check_task(task)
            return
        name = suite.task_name_of(task.contour)
        params = load_hyperparams(name, self.hyperparams, self.overrides)
        rng = np.random.default_rng([self.seed, task.contour.id])
        points = sample_candidates(task.config, task.trajectory.dense, self.n_candidates, rng)
        if not len(points):
            raise InvalidInput(f"contour {task.contour.id} leaves no room for a pinch point; valid: a contour "
                               "with sheet outside its band")
        evaluation = Episode(task, backend, track_cut_path=False)
        self.candidates, best = [], None
        for index, (x, y) in enumerate(points):
            point = (float(x), float(y))
            meta = {"task": name, "contour_id": task.contour.id, "pinch_point": list(point), "action": self.action,
                    "hyperparams": params, "seed": candidate_seed(self.seed, task.contour.id, index),
                    "fiducial_ids": task.fiducial_ids.tolist(), "backend": backend.name}
            model, record = self._candidate(task, backend, index, meta)
            self.model, self.point, self.meta = model, point, meta
            record["score"] = float(evaluation.run(self, seed=self.seed).score)
            self.candidates.append(record)
            if best is None or record["score"] > best[0]["score"]:
                best = (record, model, point, meta)
            self._write_config(params, best[0])
        record, self.model, self.point, self.meta = best
        if self.run_dir is not None:
            save_checkpoint(self.model, Path(self.run_dir) / "best.zip", self.meta)

    def _candidate(self, task: CuttingTask, backend, index: int, meta: dict) -> tuple[TRPO, dict]:
        """Load candidate ``index``'s checkpoint when it matches ``meta``, else train (and save) it."""
        path = None if self.run_dir is None else Path(self.run_dir) / "candidates" / f"{index:02d}.zip"
        record = {"index": index, "pinch_x": meta["pinch_point"][0], "pinch_y": meta["pinch_point"][1],
                  "checkpoint": None if path is None else str(path)}
        if path is not None and path.is_file():
            try:
                model, saved = load_checkpoint(path)
                saved = {k: v for k, v in saved.items() if k not in ("format", "train_s")}
                if saved == json.loads(json.dumps(meta)):
                    return model, {**record, "resumed": True, "train_s": 0.0}
            except BenchmarkError:
                pass  # a stale or broken checkpoint of ours is trained again and overwritten
        began = time.perf_counter()
        model = train(task, backend, tuple(meta["pinch_point"]), meta["hyperparams"], meta["seed"], self.action)
        train_s = round(time.perf_counter() - began, 3)
        if path is not None:
            save_checkpoint(model, path, {**meta, "train_s": train_s})
        return model, {**record, "resumed": False, "train_s": train_s}

    def _write_config(self, params: dict, best: dict) -> None:
        if self.run_dir is None:
            return
        write_json_atomic(Path(self.run_dir) / "config.json", {
            "method": self.name, "command": command_line(),
            "args": {"n_candidates": self.n_candidates, "seed": self.seed, "action": self.action,
                     "hyperparams": str(self.hyperparams or HYPERPARAMS), "overrides": self.overrides},
            "hyperparams": params, "candidates": self.candidates, "best": best,
            "versions": {"torch": torch.__version__, "sb3_contrib": package_version("sb3_contrib"),
                         "stable_baselines3": package_version("stable_baselines3")},
        })  # fmt: skip

    def pinch_point(self, segment_position: int) -> tuple[float, float] | None:
        return self.point

    def act(self, observation: Observation) -> np.ndarray:
        """One-unit pinch move (3,) sim units chosen by the trained policy (deterministic)."""
        if self.model is None:
            raise RuntimeError("DRL policy not prepared: call prepare(task, backend) or DRL.load(path)")
        state = state_vector(observation).astype(np.float32)
        action, _ = self.model.predict(state, deterministic=True)
        return action_to_move(action, self.action)

    def describe(self) -> dict:
        out = super().describe()
        best = max(self.candidates, key=lambda c: c["score"]) if self.candidates else {}
        out.update(candidate=best.get("index"), eval_score=best.get("score"), action=self.action,
                   n_candidates=len(self.candidates), train_s=round(sum(c["train_s"] for c in self.candidates), 2),
                   resumed=sum(c["resumed"] for c in self.candidates),
                   checkpoint=None if self.run_dir is None else str(Path(self.run_dir) / "best.zip"))
        return out

    # -- checkpoints ------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path) -> DRL:
        """A ready policy from a checkpoint (its pinch point, action variant and settings included)."""
        model, meta = load_checkpoint(path)
        policy = cls(seed=int(meta.get("seed", 0)), action=meta.get("action", "discrete"))
        policy.model, policy.meta, policy._loaded = model, meta, True
        policy.point = tuple(float(v) for v in meta["pinch_point"])
        return policy

    def _check_task(self, task: CuttingTask) -> None:
        """A loaded policy only makes sense on the task it was trained for (same contour and fiducials)."""
        want = (self.meta.get("contour_id"), self.meta.get("fiducial_ids"))
        have = (task.contour.id, task.fiducial_ids.tolist())
        if want != have:
            raise InvalidInput(f"DRL checkpoint was trained on contour {want[0]} with fiducials {want[1]}; "
                               f"this task is contour {have[0]} with fiducials {have[1]} (valid: the same task "
                               "and task seed)")
