"""The suite's `Task`: the tensioning MDP of the 2017 runs and the seed paper.

Observation (an ordered dict of exact, bounded specs):

* ``time``: (1,) time index t / T in [0, 1];
* ``fiducials``: (12, 3) positions of the fiducial vertices (chosen once per
  task from its seed), sim units;
* ``pinch_displacement``: (3,) accepted pinch move since the pinch, sim units.

Action: ``"discrete"`` (the 2017 set: none, +x, -x, +y, -y, +z, -z, one unit
each), ``"continuous"`` (a planar move (dx, dy) in [-1, 1]^2, its length
clipped to one unit) or ``"continuous-3d"`` (a move (dx, dy, dz) in [-1, 1]^3, its length clipped
to one unit): the tensioning direction is then arbitrary, in the plane or in space. Reward: 0 at every step but the last, then the
episode's score (the 2017 grid score, 0 perfect, negative worse). The episode
ends when the trajectory is cut (discount 0).
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control
from dm_env import specs

from benchmark.core.errors import InvalidInput, unknown_choice
from benchmark.tasks.episode import CuttingTask

from .physics import Physics

ACTIONS = ("discrete", "continuous", "continuous-3d")
CONTINUOUS_DIMS = {"continuous": 2, "continuous-3d": 3}
DISCRETE_MOVES = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                          dtype=np.float64)
DISCRETE_NAMES = ("none", "+x", "-x", "+y", "-y", "+z", "-z")
MAX_STEP = 1.0  # sim units per step, both action variants


def position_bounds(config) -> tuple[np.ndarray, np.ndarray]:
    """(3,), (3,) bounds of any vertex position: the 2017 walls widened by one sheet span.

    The spring backend keeps vertices inside its walls; the mujoco backend
    raises SimulationUnstable when a vertex flies beyond this box.
    """
    return np.asarray(config.wall_lo) - config.span, np.asarray(config.wall_hi) + config.span


class CuttingSuiteTask(control.Task):
    """Cut one contour with a single pinch point held by a learning (or scripted) tensioning arm.

    Args:
        task: the :class:`benchmark.tasks.episode.CuttingTask` (trajectory, order, fiducials).
        pinch_point: (x, y) sim units where the arm pinches at the start, or None (no tension).
        action: "discrete", "continuous" (planar) or "continuous-3d".
        random: int seed (or a ``np.random.RandomState``) of the per-episode backend seeds.
        levels: when given, the episode seeds are drawn (with ``random``) from this list of seeds, e.g. a
            learner's training levels (:func:`benchmark.core.seeds.training_levels`); else from [0, 2**31 - 1).
        media: optional :class:`benchmark.media.observers.MediaOptions`: each episode is recorded and/or filmed.
    """

    def __init__(self, task: CuttingTask, pinch_point, action: str = "discrete", random=0, media=None,
                 levels: list[int] | None = None):
        if action not in ACTIONS:
            raise unknown_choice("action", action, ACTIONS)
        self.cutting = task
        self.action = action
        self.pinch = None if pinch_point is None else _check_point(pinch_point)
        self._random = random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)
        if levels is not None and (not len(levels) or not all(isinstance(v, (int, np.integer)) and v >= 0
                                                              for v in levels)):
            raise InvalidInput(f"invalid levels {levels!r}; valid: a non-empty list of seeds >= 0, or None")
        self.levels = None if levels is None else [int(v) for v in levels]
        self._score: float | None = None
        self.media = media
        self._observer = None
        self._episodes = 0
        self.episode_seed: int | None = None
        cfg = task.config
        lo, hi = position_bounds(cfg)
        n = task.task_config.n_fiducials
        limit = cfg.max_pinch_displacement
        self._obs_spec = collections.OrderedDict(
            time=specs.BoundedArray((1,), np.float64, np.zeros(1), np.ones(1), name="time"),
            fiducials=specs.BoundedArray((n, 3), np.float64, np.tile(lo, (n, 1)), np.tile(hi, (n, 1)),
                                         name="fiducials"),
            pinch_displacement=specs.BoundedArray((3,), np.float64, np.full(3, -limit), np.full(3, limit),
                                                  name="pinch_displacement"),
        )  # fmt: skip
        if action == "discrete":
            self._action_spec = specs.DiscreteArray(len(DISCRETE_MOVES), dtype=np.int64, name="move")
        else:
            dims = CONTINUOUS_DIMS[action]
            self._action_spec = specs.BoundedArray((dims,), np.float64, np.full(dims, -MAX_STEP),
                                                     np.full(dims, MAX_STEP), name="move")

    @property
    def random(self) -> np.random.RandomState:
        return self._random

    # -- episode -------------------------------------------------------------------------
    def initialize_episode(self, physics: Physics) -> None:
        if self.levels is None:
            seed = int(self._random.randint(2**31 - 1))
        else:
            seed = self.levels[int(self._random.randint(len(self.levels)))]
        self.episode_seed = seed  # the backend seed of this episode (its run-to-run variation and noise)
        self._score = None
        self.close_media()
        physics.start_episode(seed, self.pinch)
        if self.media is not None:
            name = f"suite-{physics.episode.backend.name}-{self.cutting.contour.id:02d}-e{self._episodes:03d}-s{seed}"
            self._observer = self.media.observer(name, self.cutting.config)
            self._notify(physics, "reset")
        self._episodes += 1

    def _notify(self, physics: Physics, phase: str) -> None:
        if self._observer is not None:
            self._observer(physics.episode, phase)

    def close_media(self) -> list[str]:
        """Finish the current episode's recording/video; returns its error messages (never raises)."""
        errors = self._observer.close() if self._observer is not None else []
        self._observer = None
        return errors

    def before_step(self, action, physics: Physics) -> None:
        physics.set_control(self.move(action))

    def after_step(self, physics: Physics) -> None:
        self._notify(physics, "step")
        if physics.done() and self._score is None:
            self._score = float(physics.episode.result(with_state=False).score)
            self._notify(physics, "end")
            self.close_media()

    def move(self, action) -> np.ndarray:
        """The pinch move (3,) sim units of an action; InvalidInput for a malformed one."""
        return action_to_move(action, self.action)

    # -- specs, observation, reward, termination --------------------------------------------
    def action_spec(self, physics: Physics):
        return self._action_spec

    def observation_spec(self, physics: Physics):
        return self._obs_spec

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        obs = physics.observation
        lo, hi = self._obs_spec["fiducials"].minimum, self._obs_spec["fiducials"].maximum
        return collections.OrderedDict(
            time=np.array([obs.step / max(obs.n_steps, 1)]),
            fiducials=obs.fiducials.clip(lo, hi),  # a no-op unless a backend breaks its own bounds
            pinch_displacement=np.array(obs.pinch_displacement, dtype=np.float64),
        )

    def get_reward(self, physics: Physics) -> float:
        return self._score if physics.done() else 0.0

    def get_termination(self, physics: Physics):
        return 0.0 if physics.done() else None

    @property
    def score(self) -> float | None:
        """The last finished episode's score (None while it runs)."""
        return self._score


def action_to_move(action, kind: str = "discrete") -> np.ndarray:
    """Map an action of the ``kind`` variant to a pinch move (3,) sim units; InvalidInput when malformed."""
    if kind == "discrete":
        return DISCRETE_MOVES[_discrete_index(action, len(DISCRETE_MOVES))].copy()
    if kind not in CONTINUOUS_DIMS:
        raise unknown_choice("action", kind, ACTIONS)
    dims = CONTINUOUS_DIMS[kind]
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (dims,) or not np.all(np.isfinite(a)):
        names = "(dx, dy)" if dims == 2 else "(dx, dy, dz)"
        raise InvalidInput(f"invalid action {np.asarray(action).tolist()!r}; valid: {dims} finite numbers "
                           f"{names} in [{-MAX_STEP:g}, {MAX_STEP:g}]")
    a = np.clip(a, -MAX_STEP, MAX_STEP)  # each component into the box, then the length to one unit
    norm = float(np.linalg.norm(a))
    if norm > MAX_STEP:
        a = a * (MAX_STEP / norm)
    return np.array([a[0], a[1], a[2] if dims == 3 else 0.0])


def _check_point(point) -> tuple[float, float]:
    try:
        p = np.asarray(point, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        p = np.zeros(0)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise InvalidInput(f"invalid pinch_point {point!r}; valid: (x, y), finite sim units on the sheet, or None")
    return float(p[0]), float(p[1])


def _discrete_index(action, n: int) -> int:
    if isinstance(action, (int, np.integer)) and not isinstance(action, bool) and 0 <= action < n:
        return int(action)  # what a learner passes (an integer of its action array); the checks below are slower
    a = np.asarray(action)
    valid = f"valid: one integer 0..{n - 1} ({', '.join(DISCRETE_NAMES)})"
    if a.size != 1 or a.dtype.kind not in "iuf" or not np.isfinite(a).all():
        raise InvalidInput(f"invalid action {a.tolist()!r}; {valid}")
    value = a.reshape(()).item()
    if value != int(value) or not 0 <= int(value) < n:
        raise InvalidInput(f"invalid action {value!r}; {valid}")
    return int(value)
