"""Analytic tensioning (Thananjeyan et al. 2017).

Pull perpendicular to the cutting direction, towards the pinch point's side,
with magnitude 0.01 x the distance from the scissors to the nearest not yet
cut point of the contour as marked on the deformed gauze. The pinch point is
chosen like the fixed method's (best of the sampled candidates with the pull on).
"""

from __future__ import annotations

import numpy as np

from benchmark.tasks.episode import Observation

from .fixed import Fixed

GAIN = 0.01


class Analytic(Fixed):
    name = "analytic"

    def act(self, observation: Observation) -> np.ndarray:
        if observation.pinch_point is None:
            return np.zeros(3)
        dx, dy = observation.direction
        normal = np.array([-dy, dx])
        if np.dot(normal, observation.pinch_point - observation.scissors) < 0:
            normal = -normal
        magnitude = GAIN * float(np.linalg.norm(observation.marked_error))
        return np.array([normal[0] * magnitude, normal[1] * magnitude, 0.0])
