"""Single-pinch-point DRL (Thananjeyan et al. 2017): one TRPO policy per candidate pinch point, best kept.

``prepare(task, backend)`` samples the candidates as the fixed baseline does
(``sample_candidates``, ``n_candidates`` of them), trains a TRPO policy
(sb3-contrib) on the suite's MDP for each, scores each with one evaluation
episode (rolled out as the test episodes are) and keeps the best. With
``run_dir`` set (the runner sets it), every candidate's checkpoint, ``best.zip``
and ``config.json`` (args, command, hyperparameters, per-candidate scores) are
written there, and a rerun loads the checkpoints it finds instead of training again.

Checkpoints are stored and loaded without unpickling anything (:mod:`baselines.checkpoints`).
TRPO's settings and training live in :mod:`baselines.trpo`.

The trained policy acts through the common interface: ``act`` maps the
observation's RL state (:func:`benchmark.envs.gym_adapter.state_vector`) through the sb3
policy to a one-unit pinch move. As in the 2017 study (rllab) the move is sampled from
the policy's action distribution (categorical; diagonal Gaussian for the continuous
variant), with a sampler seeded per episode by :meth:`DRL.start_episode` (which
``Episode.run`` calls) from the policy's training seed and the episode seed: the same
seed replays the same episode. ``greedy=True`` takes the most likely action instead.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from sb3_contrib import TRPO  # the type of the 2017 runs' models (a PPO row's model is sb3's PPO)

from benchmark.core.atomic_io import json_bytes, write_bytes_atomic
from benchmark.core.errors import BenchmarkError, InvalidInput, unknown_choice
from benchmark.core.provenance import command_line, package_version
from benchmark.core.seeds import DEFAULT_SELECTION_EPISODES, selection_seeds
from benchmark.envs import suite
from benchmark.envs.gym_adapter import state_vector
from benchmark.envs.suite.cutting import ACTIONS, action_to_move
from benchmark.tasks.candidates import sample_candidates
from benchmark.tasks.episode import CuttingTask, Episode, Observation

from . import algorithms
from .base import ScriptedPolicy, evaluate, selection_rank
from .checkpoints import check_task, checkpoint_bytes, load_checkpoint, read_meta


def candidate_seed(seed: int, contour_id: int, index: int, train_seed: int = 0) -> int:
    """TRPO seed of candidate ``index``: distinct per (run seed, contour, candidate, training seed)."""
    return int(np.random.SeedSequence([seed, contour_id, index, train_seed]).generate_state(1)[0])


def train_candidate(task: CuttingTask, backend, meta: dict) -> tuple[TRPO, float, list[float]]:
    """(the policy of one candidate, trained as its ``meta`` says (TRPO unless ``meta["algorithm"]`` names
    another), the seconds it took, its learning curve)."""
    began = time.perf_counter()
    algorithm = algorithms.get(meta.get("algorithm", algorithms.DEFAULT))
    model, curve = algorithm.train(task, backend, tuple(meta["pinch_point"]), meta["hyperparams"], meta["seed"],
                                   meta["action"])
    return model, round(time.perf_counter() - began, 3), curve


def candidate_checkpoint(task: CuttingTask, backend, meta: dict) -> bytes:
    """Train one candidate and return its checkpoint's bytes (a worker's job: the driver writes the file)."""
    model, train_s, curve = train_candidate(task, backend, meta)
    return checkpoint_bytes(model, {**meta, "train_s": train_s, "curve": curve})



class DRL(ScriptedPolicy):
    """TRPO tensioning policy with one pinch point for the whole contour (the 2017 "DRL" method).

    Args:
        n_candidates: candidate pinch points to train (30 in the study).
        seed: run seed (candidates, TRPO seeds, selection episodes).
        train_seed: the training seed: another one samples other candidates and trains them with other
            TRPO seeds (a study trains each contour with several), judged on the same selection episodes.
        selection_episodes: episodes (seeds disjoint from the test seeds, :mod:`benchmark.core.seeds`) on which
            each candidate is scored; the best mean score among the candidates with the fewest leaks is kept.
        action: "discrete" (the 2017 action set), "continuous" (a planar move) or "continuous-3d".
        algorithm: "trpo" (the 2017 runs) or "ppo" (the reference of the continuous rows,
            :mod:`baselines.continuous`); its settings file is ``baselines/hyperparams/<algorithm>.yml``.
        hyperparams: YAML file of TRPO settings (default: baselines/hyperparams/trpo.yml).
        overrides: settings that override the file's (e.g. {"iterations": 2} for a smoke test).
        greedy: act with the most likely action (argmax / the Gaussian's mean) instead of sampling one;
            the evaluation episodes that pick the candidate are rolled out the same way.
    """

    name = "drl"
    learned = True

    def __init__(self, n_candidates: int = 30, seed: int = 0, action: str = "discrete",
                 hyperparams: str | Path | None = None, overrides: dict | None = None, greedy: bool = False,
                 train_seed: int = 0, selection_episodes: int = DEFAULT_SELECTION_EPISODES,
                 algorithm: str = algorithms.DEFAULT):
        super().__init__()
        if action not in ACTIONS:
            raise unknown_choice("action", action, ACTIONS)
        if not isinstance(n_candidates, int) or n_candidates < 1:
            raise InvalidInput(f"invalid n_candidates {n_candidates!r}; valid: integers >= 1")
        if not isinstance(greedy, bool):
            raise InvalidInput(f"invalid greedy {greedy!r}; valid: true or false")
        for name, value in (("train_seed", train_seed), ("selection_episodes", selection_episodes)):
            if not isinstance(value, int) or isinstance(value, bool) or value < (name == "selection_episodes"):
                raise InvalidInput(f"invalid {name} {value!r}; valid: integers >= {int(name == 'selection_episodes')}")
        self.n_candidates = n_candidates
        self.seed = seed
        self.train_seed = train_seed
        self.selection_episodes = selection_episodes
        self.action = action
        self.greedy = greedy
        self.hyperparams = hyperparams
        self.overrides = dict(overrides or {})
        self.algorithm = algorithm
        self._algorithm.load_hyperparams("default", hyperparams, self.overrides, action)  # fails before training
        self.run_dir: Path | None = None
        self.model: TRPO | None = None
        self.meta: dict = {}
        self.checkpoint: Path | None = None  # set by DRL.load: the weights are loaded by prepare(task, backend)
        self.candidates: list[dict] = []
        self._loaded = False
        self._sampler: torch.Generator | None = None  # this episode's action sampler (start_episode)
        self.outbox: dict[str, bytes] | None = None  # set: files go here (path -> bytes) for the driver to write

    @property
    def _algorithm(self):
        """The module of this policy's learning algorithm (:mod:`baselines.algorithms`; InvalidInput if unknown)."""
        return algorithms.get(self.algorithm)

    def _put(self, path: Path, data: bytes) -> None:
        """Write ``data`` to ``path``, or hand it to the driver through ``outbox`` (a worker writes nothing)."""
        if self.outbox is None:
            write_bytes_atomic(path, data)
        else:
            self.outbox[str(path)] = data

    # -- policy interface ------------------------------------------------------------------
    def prepare(self, task: CuttingTask, backend) -> None:
        """Train (or load) one policy per candidate pinch point and keep the best by evaluation."""
        if self._loaded:
            check_task(self.checkpoint, self.meta, task)
            if self.model is None:
                self.model, self.meta = load_checkpoint(self.checkpoint, task, backend, expect=self.meta)
            return
        params, metas = self._plan(task, backend.name)
        evaluation = Episode(task, backend, track_cut_path=False)
        seeds = selection_seeds(self.seed, self.selection_episodes)
        self.candidates, best = [], None
        for index, meta in enumerate(metas):
            point = tuple(meta["pinch_point"])
            model, record = self._candidate(task, backend, index, meta)
            self.model, self.point, self.meta = model, point, meta
            record.update(evaluate(evaluation, self, seeds))
            self.candidates.append(record)
            if best is None or selection_rank(record) > selection_rank(best[0]):  # a leaking cut is never preferred
                best = (record, model, point, meta)
            self._write_config(params, best[0])
        record, self.model, self.point, self.meta = best
        if self.run_dir is not None:
            self._put(Path(self.run_dir) / "best.zip", checkpoint_bytes(self.model, self.meta))

    def _plan(self, task: CuttingTask, backend_name: str) -> tuple[dict, list[dict]]:
        """(TRPO settings, the checkpoint metadata of every candidate): what ``prepare`` trains, in order."""
        name = suite.task_name_of(task.contour)
        params = self._algorithm.load_hyperparams(name, self.hyperparams, self.overrides, self.action)
        extra = {} if self.algorithm == algorithms.DEFAULT else {"algorithm": self.algorithm}
        rng = np.random.default_rng([self.seed, task.contour.id, self.train_seed])
        points = sample_candidates(task.config, task.trajectory.dense, self.n_candidates, rng)
        if not len(points):
            raise InvalidInput(f"contour {task.contour.id} leaves no room for a pinch point; valid: a contour "
                               "with sheet outside its band")
        return params, [{"task": name, "contour_id": task.contour.id, "pinch_point": [float(x), float(y)],
                         "action": self.action, "hyperparams": params,
                         "seed": candidate_seed(self.seed, task.contour.id, index, self.train_seed),
                         "fiducial_ids": task.fiducial_ids.tolist(), "backend": backend_name, **extra}
                        for index, (x, y) in enumerate(points)]

    def candidate_jobs(self, task: CuttingTask, backend_name: str) -> list[dict]:
        """The trainings ``prepare`` would run, as independent jobs for an executor: per candidate its
        checkpoint ``path`` (relative to ``run_dir``), ``meta`` and ``segment`` (None: the whole task).
        ``prepare`` then loads the checkpoints written there instead of training."""
        return [{"path": f"candidates/{i:02d}.zip", "meta": meta, "segment": None}
                for i, meta in enumerate(self._plan(task, backend_name)[1])]

    def _candidate(self, task: CuttingTask, backend, index: int, meta: dict) -> tuple[TRPO, dict]:
        """Load candidate ``index``'s checkpoint when it matches ``meta``, else train (and save) it."""
        path = None if self.run_dir is None else Path(self.run_dir) / "candidates" / f"{index:02d}.zip"
        record = {"index": index, "pinch_x": meta["pinch_point"][0], "pinch_y": meta["pinch_point"][1],
                  "checkpoint": None if path is None else str(path)}
        if path is not None and path.is_file():
            try:
                model, stored = load_checkpoint(path, task, backend, expect=meta)
                return model, {**record, "resumed": True, "train_s": float(stored.get("train_s", 0.0)),
                               "curve": list(stored.get("curve", []))}
            except BenchmarkError:
                pass  # a stale, broken or foreign checkpoint is trained again and overwritten
        model, train_s, curve = train_candidate(task, backend, meta)
        if path is not None:
            self._put(path, checkpoint_bytes(model, {**meta, "train_s": train_s, "curve": curve}))
        return model, {**record, "resumed": False, "train_s": train_s, "curve": curve}

    def _write_config(self, params: dict, best: dict) -> None:
        if self.run_dir is None:
            return
        self._put(Path(self.run_dir) / "config.json", json_bytes({
            "method": self.name, "command": command_line(),
            "args": {"n_candidates": self.n_candidates, "seed": self.seed, "train_seed": self.train_seed,
                     "selection_seeds": selection_seeds(self.seed, self.selection_episodes),
                     "action": self.action, "greedy": self.greedy, "algorithm": self.algorithm,
                     "hyperparams": str(self.hyperparams or self._algorithm.HYPERPARAMS), "overrides": self.overrides},
            "hyperparams": params, "candidates": self.candidates, "best": best,
            "versions": {"torch": torch.__version__, "sb3_contrib": package_version("sb3_contrib"),
                         "stable_baselines3": package_version("stable_baselines3")},
        }))  # fmt: skip

    def pinch_point(self, segment_position: int) -> tuple[float, float] | None:
        return self.point

    def start_episode(self, seed: int | None) -> None:
        """Seed the action sampler from (training seed, episode ``seed``); None: fresh entropy, as the backend."""
        entropy = None if seed is None else [int(self.meta.get("seed", self.seed)), int(seed)]
        state = np.random.SeedSequence(entropy).generate_state(1, np.uint64)[0]
        self._sampler = torch.Generator().manual_seed(int(state))

    def act(self, observation: Observation) -> np.ndarray:
        """One-unit pinch move (3,) sim units: sampled from the trained policy (``greedy``: its most likely one).

        Outside ``Episode.run`` (no ``start_episode``) the sampler starts as for episode seed 0.
        """
        if self.model is None:
            raise RuntimeError("DRL policy not prepared: call prepare(task, backend) (also after DRL.load(path)) "
                               "or DRL.load(path, task, backend)")
        state = state_vector(observation).astype(np.float32)
        if self.greedy:
            action, _ = self.model.predict(state, deterministic=True)
        else:
            action = self.sample(state)
        return action_to_move(action, self.action)

    def sample(self, state: np.ndarray):
        """An action of the policy's distribution at RL ``state``, drawn with this episode's sampler.

        Categorical: an index drawn with the policy's probabilities; Gaussian: mean + std * N(0, 1),
        clipped to the action box as sb3's ``predict`` clips.
        """
        if self._sampler is None:
            self.start_episode(0)
        policy = self.model.policy
        with torch.no_grad():
            dist = policy.get_distribution(policy.obs_to_tensor(state)[0]).distribution
            if self.action == "discrete":
                return int(torch.multinomial(dist.probs[0], 1, generator=self._sampler))
            noise = torch.randn(dist.mean.shape, generator=self._sampler, dtype=dist.mean.dtype)
            drawn = (dist.mean + dist.stddev * noise)[0].numpy()
        space = self.model.action_space
        return np.clip(drawn, space.low, space.high)

    def learning_curves(self) -> list[dict]:
        """Every trained candidate's learning curve: {candidate, pinch_x, pinch_y, chosen, curve}."""
        best = max(self.candidates, key=selection_rank)["index"] if self.candidates else None
        return [{"candidate": c["index"], "segment": None, "pinch_x": c["pinch_x"], "pinch_y": c["pinch_y"],
                 "chosen": c["index"] == best, "curve": c.get("curve", [])} for c in self.candidates]

    def describe(self) -> dict:
        out = super().describe()
        best = max(self.candidates, key=selection_rank) if self.candidates else {}
        out.update(candidate=best.get("index"), selection_score=best.get("score"), train_seed=self.train_seed,
                   selection_seeds=selection_seeds(self.seed, self.selection_episodes),
                   action=self.action, greedy=self.greedy,
                   n_candidates=len(self.candidates), train_s=round(sum(c["train_s"] for c in self.candidates), 2),
                   resumed=sum(c["resumed"] for c in self.candidates),
                   checkpoint=None if self.run_dir is None else str(Path(self.run_dir) / "best.zip"))
        return out

    # -- checkpoints ------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, task: CuttingTask | None = None, backend=None, greedy: bool = False) -> DRL:
        """A policy from a checkpoint: its pinch point, action variant and settings; ready once it has its task.

        ``greedy``: the rollout mode (a test-time choice: the checkpoint does not record it).

        The metadata is read and checked here (nothing is unpickled); the weights are loaded by
        ``prepare(task, backend)`` (what the runner calls), right away when ``task`` and ``backend`` are
        given. Either refuses a checkpoint of another task. InvalidInput (one line) for a bad file.
        """
        if (task is None) != (backend is None):
            raise InvalidInput("DRL.load needs both task and backend, or neither (then call prepare(task, backend))")
        meta = read_meta(path)
        policy = cls(seed=meta["seed"], action=meta["action"], greedy=greedy,
                     algorithm=meta.get("algorithm", algorithms.DEFAULT))
        policy.checkpoint, policy.meta, policy._loaded = Path(path), meta, True
        policy.point = tuple(float(v) for v in meta["pinch_point"])
        if task is not None:
            policy.prepare(task, backend)
        return policy

