"""The suite's `Physics`: a cutting episode on either backend, behind dm-control's Physics interface.

The scissors are a scripted actuator: one control step moves the pinch by the
pending control (dx, dy, dz) in sim units and then lets the scissors cut the
step's ``points_per_step`` trajectory points, one backend update each. That
is exactly :meth:`benchmark.tasks.episode.Episode.step`, which this class delegates to,
so the suite and the study share one set of episode rules.

Named accessors return fresh arrays in the sheet frame (sim units).

Divergence follows dm_control's convention: a backend's ``SimulationUnstable``
is kept by :meth:`Physics.step` and raised by :meth:`Physics.check_divergence`
as a :class:`PhysicsError`, which is both dm_control's ``PhysicsError`` (so
agent loops written for dm_control handle it) and the suite's
``SimulationUnstable`` (so the study runner records the episode as failed).
"""

from __future__ import annotations

import numpy as np
from dm_control.rl import control

from benchmark.core.errors import SimulationUnstable
from benchmark.tasks.episode import Episode, Observation


class PhysicsError(control.PhysicsError, SimulationUnstable):
    """The sheet diverged inside a suite environment (non-finite or exploding state)."""


class Physics(control.Physics):
    """dm-control physics over a :class:`benchmark.tasks.episode.Episode` (spring or mujoco backend)."""

    def __init__(self, episode: Episode):
        self._episode = episode
        self._control = np.zeros(3)
        self._observation: Observation | None = None
        self._diverged: SimulationUnstable | None = None
        counts = np.array([len(s.points) for s in episode.steps])
        self._points_done = np.concatenate([[0], np.cumsum(counts)])  # (n_steps + 1,) points cut after t steps

    # -- dm-control Physics API ---------------------------------------------------------
    def step(self, n_sub_steps: int = 1) -> None:
        """Apply the pending pinch control, then cut ``n_sub_steps`` policy steps (fewer if the cut ends)."""
        try:
            for _ in range(n_sub_steps):
                if self._episode.done:
                    break
                self._observation = self._episode.step(self._control)
            if self._episode.done:
                self._observation = self._episode.observe()  # the final sheet, time index = 1
        except SimulationUnstable as err:
            self._diverged = err
        self.check_divergence()

    def check_divergence(self) -> None:
        """Raise :class:`PhysicsError` when the last step or reset left the sheet divergent."""
        if self._diverged is not None:
            raise PhysicsError(str(self._diverged)) from self._diverged

    def time(self) -> float:
        """Simulated seconds since the backend's reset (settle included)."""
        return self._episode.backend.time

    def timestep(self) -> float:
        """Simulated seconds per control step: ``points_per_step`` backend updates."""
        return self._episode.backend.config.dt * self._episode.task.task_config.points_per_step

    def set_control(self, control_move) -> None:
        """Pinch move (3,) sim units for the next step (validated by the task)."""
        self._control = control_move

    def reset(self) -> None:
        """Clear the pending control; the sheet itself is reset by :meth:`start_episode` (the pinch is state)."""
        self._control = np.zeros(3)
        self._observation = None
        self._diverged = None

    def after_reset(self) -> None:
        if self._observation is None:
            raise RuntimeError("the suite task did not start the episode in initialize_episode")

    def start_episode(self, seed: int | None, pinch_point) -> None:
        """Reset and settle the sheet, then pinch at ``pinch_point`` (x, y) sim units (None: no pinch)."""
        provider = None if pinch_point is None else (lambda _segment: pinch_point)
        try:
            self._observation = self._episode.reset(seed, pinch_point=provider)
        except SimulationUnstable as err:
            self._diverged = err
        self.check_divergence()

    # -- named accessors ----------------------------------------------------------------
    @property
    def episode(self) -> Episode:
        return self._episode

    @property
    def observation(self) -> Observation:
        """The episode's latest :class:`benchmark.tasks.episode.Observation` (the final one once done)."""
        return self._observation

    def done(self) -> bool:
        return self._episode.done

    def step_index(self) -> int:
        return self._episode.t

    def n_steps(self) -> int:
        return len(self._episode.steps)

    def vertex_positions(self) -> np.ndarray:
        """(N, 3) current vertex positions."""
        return self._episode.backend.positions()

    def rest_positions(self) -> np.ndarray:
        """(N, 3) rest positions of the vertices."""
        return self._episode.backend.state().rest

    def alive(self) -> np.ndarray:
        """(N,) bool, vertex still part of the sheet."""
        return self._episode.backend.state().alive

    def fiducial_positions(self) -> np.ndarray:
        """(F, 3) current positions of the task's fiducial vertices."""
        return self._observation.fiducials.copy()

    def pinch_point(self) -> np.ndarray | None:
        """(2,) where the arm pinched, or None."""
        point = self._observation.pinch_point
        return None if point is None else point.copy()

    def pinch_displacement(self) -> np.ndarray:
        """(3,) accepted pinch move since the pinch."""
        return self._episode.backend.pinch_displacement()

    def scissors_position(self) -> np.ndarray:
        """(2,) the next trajectory point the scissors cut (the last one once the cut is done)."""
        steps = self._episode.steps
        if self._episode.done:
            return steps[-1].points[-1].copy()
        return steps[self._episode.t].points[0].copy()

    def cut_progress(self) -> float:
        """Fraction of the trajectory's points cut so far, in [0, 1]."""
        return float(self._points_done[self._episode.t] / self._points_done[-1])

    def refused_moves(self) -> int:
        """Pinch moves refused so far (past the displacement limit)."""
        return self._episode.refused
