"""The policy interface every tensioning method implements.

A policy is prepared once per task (``prepare(task, backend)``: choose pinch
points, train, load a checkpoint), then acts on the task's observations. It
controls the tensioning arm only: where to pinch at the start of each segment
(``pinch_point``) and how to move the pinch at each step (``act``, a (3,) move
in sim units; the backend refuses moves past the displacement limit).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from benchmark.tasks.episode import CuttingTask, Episode, Observation


def evaluate(episode: Episode, policy, seeds: list[int]) -> dict:
    """A policy's selection record over the episodes of ``seeds`` (:func:`benchmark.core.seeds.selection_seeds`):
    ``score`` the mean grid score, ``leaks`` how many leaked, ``scores`` each episode's."""
    results = [episode.run(policy, seed=s) for s in seeds]
    return {"score": float(np.mean([r.score for r in results])), "leaks": int(sum(r.leak for r in results)),
            "scores": [float(r.score) for r in results]}


def selection_rank(record: dict) -> tuple[int, float]:
    """Sort key of a candidate's :func:`evaluate` record: fewest leaking episodes first, then the mean score.

    A leak scores ``metrics.LEAK_SCORE`` but is never preferred to a cut that does not leak, as in
    ``EpisodeResult.rank``.
    """
    return (-record["leaks"], record["score"])


@runtime_checkable
class Policy(Protocol):
    name: str

    def prepare(self, task: CuttingTask, backend) -> None:
        """Per-task set-up; may run episodes on ``backend``."""

    def pinch_point(self, segment_position: int) -> tuple[float, float] | None:
        """Where to pinch when segment ``segment_position`` (of the cutting order) starts; None = no pinch."""

    def act(self, observation: Observation) -> np.ndarray:
        """Pinch move (dx, dy, dz) for this step, sim units."""


class ScriptedPolicy:
    """Common base: no preparation, one pinch point for the whole contour, no motion.

    ``learned``: the method learns on the RL schedule (the halved trajectory); a scripted one
    cuts the full trajectory under the 2017 schedule (``TaskConfig.for_method``).
    ``limited_pinch``: its pinch moves are refused past ``SheetConfig.max_pinch_displacement``.
    """

    name = "scripted"
    learned = False
    limited_pinch = True

    def __init__(self) -> None:
        self.point: tuple[float, float] | None = None

    def prepare(self, task: CuttingTask, backend) -> None:
        return None

    def pinch_point(self, segment_position: int) -> tuple[float, float] | None:
        return self.point

    def act(self, observation: Observation) -> np.ndarray:
        return np.zeros(3)

    def describe(self) -> dict:
        """Facts about the prepared policy for the results table (e.g. the chosen pinch point)."""
        return {} if self.point is None else {"pinch_x": self.point[0], "pinch_y": self.point[1]}
