"""Fixed tensioning: pinch the best of N sampled candidate points and hold still.

Each candidate is evaluated with one full episode (pinch, hold, cut); the best
grid score among the cuts that do not leak wins. The chosen point is reported in the results table.
"""

from __future__ import annotations

import numpy as np

from benchmark.tasks.candidates import sample_candidates
from benchmark.tasks.episode import CuttingTask, Episode

from .base import ScriptedPolicy


class Fixed(ScriptedPolicy):
    name = "fixed"

    def __init__(self, n_candidates: int = 30, seed: int = 0):
        super().__init__()
        self.n_candidates = n_candidates
        self.seed = seed
        self.candidate_scores: list[tuple[float, float, float]] = []

    def prepare(self, task: CuttingTask, backend) -> None:
        rng = np.random.default_rng([self.seed, task.contour.id])
        candidates = sample_candidates(task.config, task.trajectory.dense, self.n_candidates, rng)
        episode = Episode(task, backend, track_cut_path=False)
        best, best_rank = None, None
        self.candidate_scores = []
        for x, y in candidates:
            self.point = (float(x), float(y))
            result = episode.run(self, seed=self.seed)
            self.candidate_scores.append((self.point[0], self.point[1], result.score))
            if best_rank is None or result.rank > best_rank:  # a leaking cut is never preferred
                best, best_rank = self.point, result.rank
        self.point = best

    def describe(self) -> dict:
        """The chosen point and how many candidates there were (0: the band around the contour left no room)."""
        return {**super().describe(), "candidates": len(self.candidate_scores)}
