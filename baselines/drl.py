"""Single-pinch-point DRL (Thananjeyan et al. 2017): one TRPO policy per candidate pinch point, best kept.

``prepare(task, backend)`` samples the candidates as the fixed baseline does
(``sample_candidates``, ``n_candidates`` of them), trains a TRPO policy
(sb3-contrib) on the suite's MDP for each, scores each with one deterministic
evaluation episode and keeps the best. With ``run_dir`` set (the runner sets
it), every candidate's checkpoint, ``best.zip`` and ``config.json`` (args,
command, hyperparameters, per-candidate scores) are written there, and a rerun
loads the checkpoints it finds instead of training again.

Checkpoints are loaded without unpickling anything, because a results folder
may come from someone else: a checkpoint is a ``.zip`` of ``drl_meta.json``
(plain JSON: what the policy was trained for) and ``policy.pth`` (the policy's
weights, read with ``torch.load(..., weights_only=True)``). The metadata is
read and checked first (against the task, and on a resume against everything
the candidate would be trained with); only then is a fresh TRPO model built from
the task's environment and the stored settings (:func:`make_model`, as training
builds it) and the weights loaded into it, strictly. Members are read with size
caps. The sb3 zips of earlier runs (format ``baselines.drl/1``) load the same
way: their pickled ``data`` and other members are never read.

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
META_NAME = "drl_meta.json"  # checkpoint member: what the policy was trained for (JSON)
WEIGHTS_NAME = "policy.pth"  # checkpoint member: the policy's state_dict (torch.save, tensors only)
FORMAT = "baselines.drl/2"  # drl_meta.json + policy.pth
FORMATS = ("baselines.drl/1", FORMAT)  # /1: the full sb3 zip of earlier runs; only its two members above are read
META_KEYS = ("task", "contour_id", "pinch_point", "action", "hyperparams", "seed", "fiducial_ids", "backend")
META_OPTIONAL = ("format", "train_s", "segment")  # segment: MDRL's locally trained candidates
MAX_FILE_BYTES = 256 * 2**20  # a checkpoint file (ours: about 30 KB with the 32 x 32 nets)
MAX_MEMBERS = 64  # zip entries of a checkpoint (the old sb3 zips have 7)
MAX_META_BYTES = 2**20
MAX_WEIGHTS_BYTES = 128 * 2**20  # policy.pth, and the sum of its own (stored, uncompressed) records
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


def _env_factory(task: CuttingTask, backend, point: tuple[float, float], action: str, seed: int):
    return lambda: CuttingEnv(suite.make_environment(task, backend, pinch_point=point, action=action, random=seed))


def make_model(env: DummyVecEnv, per_env: int, params: dict, seed: int) -> TRPO:
    """A fresh TRPO model on ``env``, ``per_env`` steps per environment in a batch (``params``: load_hyperparams()).

    Training and checkpoint loading both build their model here, so a checkpoint's
    weights fit the network its settings describe.
    """
    batch = env.num_envs * per_env
    return TRPO(
        "MlpPolicy", env, n_steps=per_env, batch_size=_closest_divisor(batch, params["batch_size"]),
        gamma=params["gamma"], gae_lambda=params["gae_lambda"], target_kl=params["target_kl"],
        learning_rate=params["learning_rate"], n_critic_updates=params["n_critic_updates"],
        cg_max_steps=params["cg_max_steps"], cg_damping=params["cg_damping"],
        line_search_max_iter=params["line_search_max_iter"],
        line_search_shrinking_factor=params["line_search_shrinking_factor"],
        normalize_advantage=params["normalize_advantage"], seed=seed, device="cpu", verbose=0,
        policy_kwargs={"net_arch": list(params["net_arch"]), "activation_fn": ACTIVATIONS[params["activation"]]},
    )  # fmt: skip


def train(task: CuttingTask, backend, point: tuple[float, float], params: dict, seed: int,
          action: str = "discrete") -> TRPO:
    """Train one TRPO policy for ``task`` pinched at ``point`` (sim units); ``params``: load_hyperparams().

    The environments of the batch run on ``backend`` and deep copies of it.
    """
    seed_everything(seed)
    n_envs, per_env = batch_layout(params, len(task.schedule()))
    backends = [backend] + [copy.deepcopy(backend) for _ in range(n_envs - 1)]
    model = make_model(DummyVecEnv([_env_factory(task, b, point, action, seed) for b in backends]), per_env,
                       params, seed)
    model.learn(total_timesteps=params["iterations"] * n_envs * per_env)
    return model


def save_checkpoint(model: TRPO, path: str | Path, meta: dict) -> None:
    """Write ``path`` (.zip: drl_meta.json with ``meta``, policy.pth with the policy's weights), atomically."""
    weights, buffer = io.BytesIO(), io.BytesIO()
    torch.save(model.policy.state_dict(), weights)
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr(META_NAME, json.dumps({**meta, "format": FORMAT}, sort_keys=True))
        archive.writestr(WEIGHTS_NAME, weights.getvalue())
    write_bytes_atomic(path, buffer.getvalue())


def _refuse(path: Path, what: str, valid: str = f"a .zip checkpoint written by baselines.drl ({META_NAME} + "
            f"{WEIGHTS_NAME})") -> InvalidInput:
    return InvalidInput(f"DRL checkpoint {str(path)!r} {what}; valid: {valid}")


def _reason(err: Exception) -> str:
    return f"{type(err).__name__}: {err}".splitlines()[0][:200]


def _read_member(path: Path, name: str, cap: int) -> bytes:
    """The bytes of member ``name`` of the zip at ``path``, at most ``cap`` of them (else ValueError)."""
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ValueError(f"file is over {MAX_FILE_BYTES} bytes")
    with zipfile.ZipFile(path) as archive:
        if len(archive.infolist()) > MAX_MEMBERS:
            raise ValueError(f"more than {MAX_MEMBERS} members")
        info = archive.getinfo(name)  # KeyError names the missing member
        if info.file_size > cap:
            raise ValueError(f"member {name} is {info.file_size} bytes, over the {cap}-byte cap")
        with archive.open(info) as member:
            data = member.read(cap + 1)  # the declared size may lie: never inflate more than the cap
    if len(data) > cap:
        raise ValueError(f"member {name} is over the {cap}-byte cap")
    return data


def _check_meta(meta) -> None:
    """ValueError, TypeError or InvalidInput naming what is wrong with a checkpoint's metadata."""
    if not isinstance(meta, dict):
        raise TypeError(f"{META_NAME} is not a JSON object")
    if meta.get("format") not in FORMATS:
        raise ValueError(f"format {meta.get('format')!r}, not one of {', '.join(FORMATS)}")
    missing = [k for k in META_KEYS if k not in meta]
    unknown = [k for k in meta if k not in META_KEYS + META_OPTIONAL]
    if missing or unknown:
        raise ValueError(f"keys missing: {missing}, unknown: {unknown}")

    def integer(v, low=-(2**63), high=2**63):
        return isinstance(v, int) and not isinstance(v, bool) and low <= v < high

    point = meta["pinch_point"]
    checks = {
        "task": isinstance(meta["task"], str), "backend": isinstance(meta["backend"], str),
        "contour_id": integer(meta["contour_id"]), "seed": integer(meta["seed"], 0, 2**32),
        "fiducial_ids": isinstance(meta["fiducial_ids"], list) and all(integer(i) for i in meta["fiducial_ids"]),
        "pinch_point": isinstance(point, list) and len(point) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in point),
        "action": meta["action"] in ACTIONS, "segment": integer(meta.get("segment", 0)),
        "hyperparams": isinstance(meta["hyperparams"], dict),
    }  # fmt: skip
    bad = [key for key, ok in checks.items() if not ok]
    if bad:
        raise ValueError(f"invalid {', '.join(bad)}")
    check_hyperparams(meta["hyperparams"], "stored hyperparameters", "a complete set")


def read_meta(path: str | Path) -> dict:
    """The checked ``drl_meta.json`` of a checkpoint (plain JSON, nothing else is read); InvalidInput (one line)."""
    path = Path(path)
    if not path.is_file():
        raise _refuse(path, "not found")
    try:
        meta = json.loads(_read_member(path, META_NAME, MAX_META_BYTES))
        _check_meta(meta)
    except Exception as err:  # noqa: BLE001 - any failure to read a user's file is that file's fault
        raise _refuse(path, f"is unreadable ({_reason(err)})") from None
    return meta


def check_task(path: str | Path, meta: dict, task: CuttingTask, expect: dict | None = None) -> None:
    """InvalidInput unless ``meta`` was trained for ``task`` (contour, fiducials) and matches ``expect``.

    ``expect``: the metadata the caller would train with (pinch point, action, hyperparameters, seed, ...);
    every key but ``format`` and ``train_s`` must be equal.
    """
    want = (meta["contour_id"], meta["fiducial_ids"], meta["task"])
    have = (task.contour.id, task.fiducial_ids.tolist(), suite.task_name_of(task.contour))
    if want != have:
        raise _refuse(Path(path), f"was trained on contour {want[0]} ({want[2]}) with fiducials {want[1]}, this "
                      f"task is contour {have[0]} ({have[2]}) with fiducials {have[1]}",
                      "a checkpoint of the same task and task seed")
    if expect is not None:
        expect = json.loads(json.dumps(expect))
        for key in sorted((set(meta) | set(expect)) - {"format", "train_s"}):
            if meta.get(key) != expect.get(key):
                raise _refuse(Path(path), f"was trained with {key} {meta.get(key)!r}, not the expected "
                              f"{expect.get(key)!r}", "a checkpoint of the same settings")


def read_weights(path: str | Path) -> dict[str, torch.Tensor]:
    """The policy's state_dict (name -> float tensor, CPU) from ``policy.pth``, loaded with weights_only=True."""
    path = Path(path)
    try:
        raw = _read_member(path, WEIGHTS_NAME, MAX_WEIGHTS_BYTES)
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:  # torch's own zip format: its records must be stored
            records = inner.infolist()
            if any(r.compress_type != zipfile.ZIP_STORED for r in records) or \
                    sum(r.file_size for r in records) > MAX_WEIGHTS_BYTES:
                raise ValueError(f"{WEIGHTS_NAME} has compressed or oversized records")
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
        if not (isinstance(state, dict) and state and all(
                isinstance(k, str) and isinstance(v, torch.Tensor) and v.is_floating_point() for k, v in state.items())):
            raise ValueError(f"{WEIGHTS_NAME} is not a state_dict of float tensors")
        if not all(bool(torch.isfinite(v).all()) for v in state.values()):
            raise ValueError(f"{WEIGHTS_NAME} has non-finite weights")
    except Exception as err:  # noqa: BLE001
        raise _refuse(path, f"has unreadable weights ({_reason(err)})") from None
    return state


def load_checkpoint(path: str | Path, task: CuttingTask, backend, expect: dict | None = None) -> tuple[TRPO, dict]:
    """(model, meta) of the checkpoint at ``path`` for ``task`` on ``backend``, without unpickling anything.

    Order: the metadata is read and checked (:func:`read_meta`, :func:`check_task` with ``expect``), then the
    weights are read (:func:`read_weights`), then a fresh model is built on one environment of ``task`` with the
    stored settings (:func:`make_model`) and the weights are loaded into its policy (strict: same names and shapes).
    InvalidInput (one line naming the file) at the first thing wrong.
    """
    path = Path(path)
    meta = read_meta(path)
    check_task(path, meta, task, expect)
    state = read_weights(path)
    point = tuple(float(v) for v in meta["pinch_point"])
    try:
        env = DummyVecEnv([_env_factory(task, backend, point, meta["action"], meta["seed"])])
        model = make_model(env, len(task.schedule()), meta["hyperparams"], meta["seed"])
        model.policy.load_state_dict(state, strict=True)
    except Exception as err:  # noqa: BLE001
        raise _refuse(path, f"does not fit its settings ({_reason(err)})") from None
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
        self.checkpoint: Path | None = None  # set by DRL.load: the weights are loaded by prepare(task, backend)
        self.candidates: list[dict] = []
        self._loaded = False

    # -- policy interface ------------------------------------------------------------------
    def prepare(self, task: CuttingTask, backend) -> None:
        """Train (or load) one policy per candidate pinch point and keep the best by evaluation."""
        if self._loaded:
            check_task(self.checkpoint, self.meta, task)
            if self.model is None:
                self.model, self.meta = load_checkpoint(self.checkpoint, task, backend, expect=self.meta)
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
                model, _ = load_checkpoint(path, task, backend, expect=meta)
                return model, {**record, "resumed": True, "train_s": 0.0}
            except BenchmarkError:
                pass  # a stale, broken or foreign checkpoint is trained again and overwritten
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
            raise RuntimeError("DRL policy not prepared: call prepare(task, backend) (also after DRL.load(path)) "
                               "or DRL.load(path, task, backend)")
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
    def load(cls, path: str | Path, task: CuttingTask | None = None, backend=None) -> DRL:
        """A policy from a checkpoint: its pinch point, action variant and settings; ready once it has its task.

        The metadata is read and checked here (nothing is unpickled); the weights are loaded by
        ``prepare(task, backend)`` (what the runner calls), right away when ``task`` and ``backend`` are
        given. Either refuses a checkpoint of another task. InvalidInput (one line) for a bad file.
        """
        if (task is None) != (backend is None):
            raise InvalidInput("DRL.load needs both task and backend, or neither (then call prepare(task, backend))")
        meta = read_meta(path)
        policy = cls(seed=meta["seed"], action=meta["action"])
        policy.checkpoint, policy.meta, policy._loaded = Path(path), meta, True
        policy.point = tuple(float(v) for v in meta["pinch_point"])
        if task is not None:
            policy.prepare(task, backend)
        return policy
