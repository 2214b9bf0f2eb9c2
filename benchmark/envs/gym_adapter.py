"""A gymnasium adapter over a suite environment (what stable-baselines3 trains on).

The observation is the seed paper's RL state scaled to O(1), exactly
:meth:`benchmark.tasks.episode.Observation.vector` (see :func:`state_vector`), so a
policy trained here acts unchanged on the study's episodes: (40,) float32 =
[t / T, 12 x 3 fiducial displacements / 20, pinch displacement / 50]. The
action space is ``Discrete(7)`` (none, +x, -x, +y, -y, +z, -z), ``Box(-1, 1, (2,))`` (a planar
move, clipped to one unit) or ``Box(-1, 1, (3,))`` (``continuous-3d``). Reward and
termination are the suite task's: 0 until the cut ends, then the score.

Example::

    from benchmark.envs.gym_adapter import CuttingEnv
    env = CuttingEnv.load("cut_11_diagonal", backend="spring")
    obs, info = env.reset(seed=0)
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium
import numpy as np
from dm_control.rl import control

from benchmark.tasks.episode import Observation

from . import suite

SPACING = 20.0  # sim units: fiducial displacements are divided by this (Observation.vector's default)
MAX_DISPLACEMENT = 50.0  # sim units: the pinch displacement is divided by this (Observation.vector's default)


def state_vector(observation: Observation) -> np.ndarray:
    """The RL state of an observation: (1 + 3 F + 3,) float64 (:meth:`Observation.vector`)."""
    return observation.vector(spacing=SPACING, max_displacement=MAX_DISPLACEMENT)


def state_bounds(environment: control.Environment) -> tuple[np.ndarray, np.ndarray]:
    """Exact (low, high) of :func:`state_vector` from the suite task's observation spec, float64."""
    spec = environment.observation_spec()
    cutting = environment.task.cutting
    rest = environment.physics.rest_positions()[cutting.fiducial_ids]
    fid = spec["fiducials"]
    disp = spec["pinch_displacement"]
    low = np.concatenate([[0.0], ((fid.minimum - rest) / SPACING).ravel(), disp.minimum / MAX_DISPLACEMENT])
    high = np.concatenate([[1.0], ((fid.maximum - rest) / SPACING).ravel(), disp.maximum / MAX_DISPLACEMENT])
    return low, high


class CuttingEnv(gymnasium.Env):
    """gymnasium view of a suite :class:`dm_control.rl.control.Environment`."""

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(self, environment: control.Environment):
        self.environment = environment
        self.task = environment.task
        self.physics = environment.physics
        low, high = state_bounds(environment)
        self._low, self._high = low, high
        self.observation_space = gymnasium.spaces.Box(low.astype(np.float32), high.astype(np.float32),
                                                      dtype=np.float32)
        if self.task.action == "discrete":
            self.action_space = gymnasium.spaces.Discrete(environment.action_spec().num_values)
        else:
            spec = environment.action_spec()
            self.action_space = gymnasium.spaces.Box(spec.minimum.astype(np.float32),
                                                     spec.maximum.astype(np.float32), dtype=np.float32)
        self._needs_reset = True

    @classmethod
    def load(cls, task_name: str, backend: str = "spring", task_kwargs: dict | None = None,
             environment_kwargs: dict | None = None) -> CuttingEnv:
        """:func:`benchmark.envs.suite.load`, wrapped."""
        return cls(suite.load(task_name, backend, task_kwargs, environment_kwargs))

    def _state(self) -> np.ndarray:
        # the clip is a no-op unless a backend leaves its own bounds (see suite.cutting.position_bounds)
        return state_vector(self.physics.observation).clip(self._low, self._high).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``seed`` reseeds the task's episode-seed stream (gymnasium semantics)."""
        super().reset(seed=seed)
        if seed is not None:
            self.task.random.seed(seed)
        self.environment.reset()
        self._needs_reset = False
        return self._state(), {}

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("episode is over (or not started): call reset()")
        timestep = self.environment.step(action)
        terminated = timestep.last()
        self._needs_reset = terminated
        info = {"score": self.task.score} if terminated else {}
        return self._state(), float(timestep.reward), terminated, False, info

    def close(self) -> None:
        self._needs_reset = True

