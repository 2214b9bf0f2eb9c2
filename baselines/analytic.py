"""Analytic tensioning (Thananjeyan et al. 2017, its ``analytic_utils``), and a searched variant.

At every update (one trajectory point per step under the 2017 schedule) the arm
pulls perpendicular to the cutting direction, towards the pinch point's side,
with magnitude 0.01 x the distance from the scissors to the nearest not yet cut
point of the contour as marked on the deformed gauze.

``analytic`` (the 2017 method) pinches ONE configured point, (300, 300) sim units
by default (``--analytic-pinch X,Y``), with no search over candidates and no
displacement limit. ``analytic-search`` (this project's variant) chooses its
pinch point like the fixed method (best of the sampled candidates, each
evaluated with the pull on) and keeps the displacement limit.
"""

from __future__ import annotations

import numpy as np

from benchmark.tasks.episode import Observation

from .base import ScriptedPolicy
from .fixed import Fixed

GAIN = 0.01
DEFAULT_PINCH = (300.0, 300.0)  # sim units, near the sheet's centre (the 2017 default)


def perpendicular_pull(observation: Observation) -> np.ndarray:
    """(3,) the analytic move: GAIN x |marked error| along the cut's normal, towards the pinch point."""
    if observation.pinch_point is None:
        return np.zeros(3)
    dx, dy = observation.direction
    normal = np.array([-dy, dx])
    if np.dot(normal, observation.pinch_point - observation.scissors) < 0:
        normal = -normal
    magnitude = GAIN * float(np.linalg.norm(observation.marked_error))
    return np.array([normal[0] * magnitude, normal[1] * magnitude, 0.0])


class Analytic(ScriptedPolicy):
    """The 2017 analytic method: one configured pinch point, the perpendicular pull, no limit."""

    name = "analytic"
    limited_pinch = False  # the 2017 analytic arm has no displacement limit

    def __init__(self, pinch: tuple[float, float] = DEFAULT_PINCH, seed: int = 0):
        super().__init__()
        self.point = (float(pinch[0]), float(pinch[1]))  # no preparation: no search, no episode
        self.seed = seed

    def act(self, observation: Observation) -> np.ndarray:
        return perpendicular_pull(observation)


class AnalyticSearch(Fixed):
    """The perpendicular pull from the best of the fixed method's candidates (limited like fixed)."""

    name = "analytic-search"

    def act(self, observation: Observation) -> np.ndarray:
        return perpendicular_pull(observation)
