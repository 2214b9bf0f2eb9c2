"""Multiple-pinch-point DRL, MDRL (Nguyen et al. 2019, Sec. 3): one pinch point per segment.

``prepare(task, backend)`` follows the paper's four steps:

1. Candidates: the sheet's free vertices that do not conflict with the cut (outside the band
   around the contour of :func:`benchmark.tasks.candidates.band_width`), grouped per segment: a vertex is
   a candidate of segment i when it lies within ``delta`` of the segment (Eq. 4). The paper's
   delta (50 with more than 2 segments, else 100) is measured here from the band's edge, because
   the band itself is about 52 units wide. A segment with no such vertex (one tucked inside the
   contour) takes the free vertices nearest to it instead, within the same extra distance.
2. Pruning: the 8 grid neighbours of a kept candidate are dropped; 30 candidates are drawn per
   segment (10 with more than 2 segments).
3. Local training: a TRPO policy (the DRL baseline's settings) is trained for a candidate on its
   segment alone (:meth:`benchmark.tasks.episode.CuttingTask.local`). As in the paper only the last
   segment of the cutting order is tensioned by DRL, the other pinch points are held fixed, so
   only the last segment's candidates are trained.
4. The cutting order is the task's (the best no-tension permutation, the paper's step 4); then
   combinations of one candidate per segment cut the whole contour and the best score wins.
   Every combination is tried when there are at most ``max_combinations``; otherwise a seeded
   random subset of that size (always containing each segment's best fixed candidate paired
   with every trained policy) is tried. The paper tries all.

Every choice is made on selection episodes, whose seeds are disjoint from the test seeds
(:mod:`benchmark.core.seeds`): a segment's best fixed candidate by its mean score over them;
the combinations in two rounds: each on the first selection episode, then the ``shortlist``
best of them on all (fewest leaks, then the best mean score, wins).

The trained policy samples its moves (seeded per episode) unless ``greedy=True``, as
:class:`baselines.drl.DRL`; the combinations are scored in the same rollout mode.

With ``run_dir`` set, the trained candidates are checkpointed (resumable, like DRL) and the
chosen plan is written to ``config.json``.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from benchmark.core.atomic_io import json_bytes, write_bytes_atomic
from benchmark.core.errors import BenchmarkError, InvalidInput
from benchmark.core.seeds import DEFAULT_SELECTION_EPISODES, selection_seeds
from benchmark.envs import suite
from benchmark.physics.base import clip_mask, rest_grid
from benchmark.tasks.candidates import band_width
from benchmark.tasks.episode import CuttingTask, Episode, Observation

from . import algorithms, drl
from .base import ScriptedPolicy, evaluate, selection_rank


def segment_candidates(task: CuttingTask, segment_index: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """Steps 1-2 for one segment: (k, 2) candidate pinch points, sim units, k <= n."""
    cfg = task.config
    rest = rest_grid(cfg)[:, :2]
    margin = cfg.pinch_radius_at
    inside = np.all((rest >= cfg.sheet_min + margin) & (rest <= cfg.sheet_max - margin), axis=1)
    free = inside & ~clip_mask(cfg)
    clear = cKDTree(task.trajectory.dense).query(rest)[0] > band_width(cfg)
    n_segments = len(task.order)
    delta = band_width(cfg) + (50.0 if n_segments > 2 else 100.0)
    to_segment = cKDTree(task.trajectory.segments[segment_index].points).query(rest)[0]
    ids = np.flatnonzero(free & clear & (to_segment <= delta))
    if not len(ids):  # a segment tucked inside the contour (a hook's curl): widen Eq. 4 to the nearest free room
        allowed = np.flatnonzero(free & clear)
        ids = allowed[to_segment[allowed] <= to_segment[allowed].min() + delta - band_width(cfg)] \
            if len(allowed) else allowed
    kept: list[int] = []
    blocked = np.zeros(len(rest), dtype=bool)
    for v in rng.permutation(ids):  # prune direct neighbours of every kept vertex
        if blocked[v]:
            continue
        kept.append(int(v))
        i, j = divmod(int(v), cfg.cols)
        for di, dj in itertools.product((-1, 0, 1), repeat=2):
            if 0 <= i + di < cfg.rows and 0 <= j + dj < cfg.cols:
                blocked[(i + di) * cfg.cols + j + dj] = True
    chosen = rng.choice(kept, size=min(n, len(kept)), replace=False) if kept else np.zeros(0, dtype=int)
    return rest[np.sort(chosen)]


class _Plan(ScriptedPolicy):
    """Fixed pinches on every segment but the last, a trained policy on the last one."""

    name = "mdrl-plan"

    def __init__(self, points, last_policy):
        super().__init__()
        self.points = [tuple(map(float, p)) for p in points]
        self.last_policy = last_policy

    def pinch_point(self, segment_position: int):
        return self.points[segment_position]

    def start_episode(self, seed: int | None) -> None:
        if self.last_policy is not None:
            self.last_policy.start_episode(seed)  # seed its action sampler (Episode.run calls this)

    def act(self, observation: Observation) -> np.ndarray:
        if observation.segment_position != len(self.points) - 1 or self.last_policy is None:
            return np.zeros(3)
        local = dataclasses.replace(observation, step=observation.segment_step, n_steps=observation.segment_steps,
                                    segment_position=0, n_segments=1)  # as seen in local training
        return self.last_policy.act(local)


class MDRL(ScriptedPolicy):
    """Multiple pinch points, DRL on the last segment (see the module docstring)."""

    name = "mdrl"
    learned = True

    def __init__(self, n_candidates: int = 30, seed: int = 0, action: str = "discrete", hyperparams=None,
                 overrides: dict | None = None, max_combinations: int = 600, few_candidates: int = 10,
                 greedy: bool = False, train_seed: int = 0, selection_episodes: int = DEFAULT_SELECTION_EPISODES,
                 shortlist: int = 10, algorithm: str = algorithms.DEFAULT):
        super().__init__()
        for name, value, low in (("train_seed", train_seed, 0), ("selection_episodes", selection_episodes, 1),
                                 ("shortlist", shortlist, 1)):
            if not isinstance(value, int) or isinstance(value, bool) or value < low:
                raise InvalidInput(f"invalid {name} {value!r}; valid: integers >= {low}")
        self.train_seed, self.selection_episodes, self.shortlist = train_seed, selection_episodes, shortlist
        self.local_records: list[dict] = []  # the trained candidates of the last segment (index, curve, ...)
        self._chosen_local: int | None = None
        self.n_candidates, self.few_candidates = n_candidates, few_candidates
        self.seed, self.action, self.greedy = seed, action, greedy
        self.hyperparams, self.overrides = hyperparams, dict(overrides or {})
        self.max_combinations = max_combinations
        self.algorithm = algorithm
        algorithms.get(algorithm).load_hyperparams("default", hyperparams, self.overrides, action)  # fails early
        self.run_dir: Path | None = None
        self.plan: _Plan | None = None
        self.record: dict = {}
        self.outbox: dict[str, bytes] | None = None  # as DRL.outbox: set, files go to the driver, not the disk

    def _groups(self, task: CuttingTask) -> tuple[list[np.ndarray], np.random.Generator]:
        """Steps 1-2: the candidates of every segment in cutting order, and the rng that goes on to step 4."""
        order = task.order
        per_segment = self.few_candidates if len(order) > 2 else self.n_candidates
        rng = np.random.default_rng([self.seed, task.contour.id, 7, self.train_seed])
        groups = [segment_candidates(task, k, per_segment, rng) for k in order]
        if any(len(g) == 0 for g in groups):
            empty = [order[i] for i, g in enumerate(groups) if len(g) == 0]
            raise BenchmarkError(f"MDRL found no candidate pinch point for segment(s) {empty} of contour "
                                 f"{task.contour.id}; valid: contours whose segments have free sheet nearby")
        return groups, rng

    def _local_meta(self, task: CuttingTask, backend_name: str, segment_index: int, k: int, point) -> dict:
        name = suite.task_name_of(task.contour)
        return {"task": name, "contour_id": task.contour.id, "segment": int(segment_index),
                "pinch_point": [float(point[0]), float(point[1])], "action": self.action,
                "hyperparams": algorithms.get(self.algorithm).load_hyperparams(name, self.hyperparams,
                                                                               self.overrides, self.action),
                "seed": drl.candidate_seed(self.seed, task.contour.id, 1000 + k, self.train_seed),
                "fiducial_ids": task.fiducial_ids.tolist(), "backend": backend_name,
                **({} if self.algorithm == algorithms.DEFAULT else {"algorithm": self.algorithm})}

    def candidate_jobs(self, task: CuttingTask, backend_name: str) -> list[dict]:
        """Step 3's local trainings as independent jobs (as :meth:`baselines.drl.DRL.candidate_jobs`)."""
        groups, _ = self._groups(task)
        last = task.order[-1]
        return [{"path": f"segment{last}/candidates/{k:02d}.zip", "segment": int(last),
                 "meta": self._local_meta(task, backend_name, last, k, point)} for k, point in enumerate(groups[-1])]

    def prepare(self, task: CuttingTask, backend) -> None:
        began = time.perf_counter()
        self.local_records = []
        order = task.order
        groups, rng = self._groups(task)
        policies = self._train_last(task, backend, order[-1], groups[-1])
        # the best held candidate of every segment but the last (whose candidates are the trained policies)
        fixed_best = [self._best_fixed(task, backend, position, group) for position, group in enumerate(groups[:-1])]
        combos = self._combinations(groups, fixed_best, rng)
        episode = Episode(task, backend, track_cut_path=False)
        seeds = selection_seeds(self.seed, self.selection_episodes)
        plans = {combo: _Plan([groups[i][c] for i, c in enumerate(combo)], policies[combo[-1]]) for combo in combos}
        first = {combo: evaluate(episode, plans[combo], seeds[:1]) for combo in combos}  # round 1: one episode each
        shortlist = sorted(combos, key=lambda c: selection_rank(first[c]), reverse=True)[:self.shortlist]
        final = {combo: evaluate(episode, plans[combo], seeds) for combo in shortlist}  # round 2: every episode
        combo = max(shortlist, key=lambda c: selection_rank(final[c]))
        self.plan = plans[combo]
        self.record = {"order": list(order), "candidates_per_segment": [len(g) for g in groups],
                       "combinations_tried": len(combos), "shortlisted": len(shortlist), "best_combination": list(combo),
                       "pinch_points": [list(p) for p in self.plan.points], "selection_score": final[combo]["score"],
                       "selection_seeds": seeds, "train_seed": self.train_seed,
                       "train_s": round(sum(r["train_s"] for r in self.local_records), 2),  # when each was trained
                       "prepare_s": round(time.perf_counter() - began, 2)}
        self._chosen_local = combo[-1]
        if self.run_dir is not None:
            path, config = Path(self.run_dir) / "config.json", {"method": self.name, **self.record,
                              "args": {"n_candidates": self.n_candidates, "few_candidates": self.few_candidates,
                                       "seed": self.seed, "train_seed": self.train_seed,
                                       "selection_episodes": self.selection_episodes, "shortlist": self.shortlist,
                                       "action": self.action, "greedy": self.greedy, "algorithm": self.algorithm,
                                       "overrides": self.overrides,
                                       "max_combinations": self.max_combinations}}
            if self.outbox is None:
                write_bytes_atomic(path, json_bytes(config))
            else:
                self.outbox[str(path)] = json_bytes(config)

    def _train_last(self, task: CuttingTask, backend, segment_index: int, points: np.ndarray) -> list:
        """Step 3: a locally trained DRL policy per candidate of the last segment (checkpointed)."""
        local = task.local(segment_index)
        policies = []
        for k, point in enumerate(points):
            policy = drl.DRL(n_candidates=1, seed=self.seed, action=self.action, hyperparams=self.hyperparams,
                             overrides=self.overrides, greedy=self.greedy, train_seed=self.train_seed,
                             algorithm=self.algorithm)
            meta = self._local_meta(task, backend.name, segment_index, k, point)
            policy.outbox = self.outbox
            policy.run_dir = None if self.run_dir is None else Path(self.run_dir) / f"segment{segment_index}"
            policy.model, record = policy._candidate(local, backend, k, meta)
            self.local_records.append({**record, "segment": int(segment_index)})
            policy.point, policy.meta = tuple(meta["pinch_point"]), meta  # meta["seed"] seeds its sampler
            policies.append(policy)
        return policies

    def _best_fixed(self, task: CuttingTask, backend, position: int, group: np.ndarray) -> int:
        """Index of the candidate that cuts its segment best when held still (local, no DRL)."""
        local = Episode(task.local(task.order[position]), backend, track_cut_path=False)
        seeds = selection_seeds(self.seed, self.selection_episodes)
        records = [evaluate(local, _Plan([p], None), seeds) for p in group]
        return max(range(len(group)), key=lambda k: selection_rank(records[k]))

    def _combinations(self, groups, fixed_best: list[int], rng: np.random.Generator) -> list[tuple[int, ...]]:
        sizes = [len(g) for g in groups]
        total = int(np.prod(sizes))
        if total <= self.max_combinations:
            return list(itertools.product(*(range(s) for s in sizes)))
        seeded = {tuple(fixed_best) + (last,) for last in range(sizes[-1])}
        while len(seeded) < self.max_combinations:
            seeded.add(tuple(int(rng.integers(s)) for s in sizes))
        return sorted(seeded)

    def pinch_point(self, segment_position: int):
        return self.plan.pinch_point(segment_position)

    def start_episode(self, seed: int | None) -> None:
        self.plan.start_episode(seed)

    def act(self, observation: Observation) -> np.ndarray:
        return self.plan.act(observation)

    def learning_curves(self) -> list[dict]:
        """The learning curve of every locally trained candidate (as :meth:`baselines.drl.DRL.learning_curves`)."""
        chosen = self._chosen_local
        return [{"candidate": r["index"], "segment": r["segment"], "pinch_x": r["pinch_x"], "pinch_y": r["pinch_y"],
                 "chosen": r["index"] == chosen, "curve": r.get("curve", [])} for r in self.local_records]

    def describe(self) -> dict:
        return dict(self.record)
