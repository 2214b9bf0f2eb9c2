"""Fixed tensioning: pinch the best of N sampled candidate points and hold still.

Each candidate is evaluated on the selection episodes (pinch, hold, cut; seeds disjoint
from the test seeds, :mod:`benchmark.core.seeds`); the best mean grid score among the
candidates with the fewest leaking cuts wins. The chosen point is reported in the results table.
"""

from __future__ import annotations

import numpy as np

from benchmark.core.errors import InvalidInput
from benchmark.core.seeds import DEFAULT_SELECTION_EPISODES, selection_seeds
from benchmark.tasks.candidates import sample_candidates
from benchmark.tasks.episode import CuttingTask, Episode

from .base import ScriptedPolicy, evaluate, selection_rank


class Fixed(ScriptedPolicy):
    name = "fixed"

    def __init__(self, n_candidates: int = 30, seed: int = 0, selection_episodes: int = DEFAULT_SELECTION_EPISODES):
        super().__init__()
        if not isinstance(selection_episodes, int) or isinstance(selection_episodes, bool) or selection_episodes < 1:
            raise InvalidInput(f"invalid selection_episodes {selection_episodes!r}; valid: integers >= 1")
        self.n_candidates = n_candidates
        self.seed = seed
        self.selection_episodes = selection_episodes
        self.candidate_scores: list[tuple[float, float, float]] = []
        self.selection_score: float | None = None

    def prepare(self, task: CuttingTask, backend) -> None:
        rng = np.random.default_rng([self.seed, task.contour.id])
        candidates = sample_candidates(task.config, task.trajectory.dense, self.n_candidates, rng)
        episode = Episode(task, backend, track_cut_path=False)
        seeds = selection_seeds(self.seed, self.selection_episodes)  # never a test episode's seed
        best, best_record = None, None
        self.candidate_scores = []
        for x, y in candidates:
            self.point = (float(x), float(y))
            record = evaluate(episode, self, seeds)
            self.candidate_scores.append((self.point[0], self.point[1], record["score"]))
            if best_record is None or selection_rank(record) > selection_rank(best_record):
                best, best_record = self.point, record
        self.point = best
        self.selection_score = None if best_record is None else best_record["score"]

    def describe(self) -> dict:
        """The chosen point, its selection score and how many candidates there were (0: the band around the
        contour left no room)."""
        return {**super().describe(), "candidates": len(self.candidate_scores), "selection_score": self.selection_score,
                "selection_seeds": selection_seeds(self.seed, self.selection_episodes)}
