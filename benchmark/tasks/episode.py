"""The cutting task: the episode rules between a contour, a backend and a policy.

A :class:`CuttingTask` owns the trajectory (the contour resampled and split
into segments cut towards -x by default), the segment order, the fiducial points and the
schedule of one episode. An :class:`Episode` runs it step by step: at each
step the policy sees an :class:`Observation`, returns a pinch move (dx, dy, dz)
in sim units, and the scissors then advance ``points_per_step`` trajectory
points: each point is placed, then the backend makes one update (so each update
cuts at the point just placed). The scissors are lifted after every step and
lowered at the next step's first point; at a segment's start the policy may
re-pinch (multiple pinch points, the seed paper's MDRL). The rules are stated in
docs/episode.md.
"""

from __future__ import annotations

import collections
import copy
import dataclasses
import functools
from dataclasses import dataclass, field

import numpy as np

from benchmark.core import geometry, metrics
from benchmark.core.config import SheetConfig
from benchmark.core.contours import Contour
from benchmark.core.errors import InvalidInput, NothingToPinch
from benchmark.core.trajectory import DIRECTIONS, Trajectory, build_trajectory, reassemble_cut_path
from benchmark.physics.base import Backend, clip_mask

ORDER_RULES = ("best", "own")
SCHEDULES = ("2017", "halved")


@dataclass(frozen=True)
class TaskConfig:
    """Episode rules (defaults: the 2017 study; docs/episode.md).

    Attributes:
        max_points: the learned methods' trajectory is halved until it has at most this many points
            (None: never halved).
        points_per_step: trajectory points (= backend updates) per policy step of the learned methods.
        n_fiducials: fiducial vertices observed by learning policies.
        order: "best" (every segment permutation tried with no tension, best kept) or "own".
        track_cut_path: map the scissors to the material each update (needed for symdiff).
        schedule: "2017": the scripted methods (no-tension, fixed, analytic) cut the full 10 n-point
            trajectory, one point per step, and only the learned ones the halved one, ``points_per_step``
            points per step; "halved": every method the learned schedule.
        cut_direction: "-x" (2017: every segment from an x-maximum to an x-minimum) or "+x".
    """

    max_points: int | None = 150
    points_per_step: int = 2
    n_fiducials: int = 12
    order: str = "best"
    track_cut_path: bool = True
    schedule: str = "2017"
    cut_direction: str = "-x"

    def __post_init__(self):
        if self.order not in ORDER_RULES:
            raise InvalidInput(f"unknown segment order rule {self.order!r}; valid choices: {', '.join(ORDER_RULES)}")
        if self.schedule not in SCHEDULES:
            raise InvalidInput(f"unknown schedule {self.schedule!r}; valid choices: {', '.join(SCHEDULES)}")
        if self.cut_direction not in DIRECTIONS:
            raise InvalidInput(f"unknown cut direction {self.cut_direction!r}; valid choices: {', '.join(DIRECTIONS)}")

    def for_method(self, learned: bool) -> TaskConfig:
        """The rules a method's episodes follow: a scripted method under the 2017 schedule cuts the full
        trajectory, one point per step; a learned one (or any under "halved") keeps these settings."""
        if learned or self.schedule == "halved":
            return self
        return dataclasses.replace(self, max_points=None, points_per_step=1)


@dataclass(frozen=True)
class Step:
    """One policy step of the schedule: ``points`` (k, 2) scissors positions, k <= points_per_step."""

    segment_position: int  # position of the segment in the cutting order
    segment_index: int  # the segment's index in the contour's own order
    points: np.ndarray


@dataclass
class Observation:
    """What every policy sees before it acts. Lengths in sim units, sheet frame.

    Attributes:
        step, n_steps: index of this step and the episode's number of steps.
        segment_position, n_segments: current segment in the cutting order.
        segment_step, segment_steps: index of this step within its segment and the segment's steps.
        scissors: (2,) where the scissors are about to cut.
        direction: (2,) unit cutting direction at the scissors.
        pinch_point: (2,) the current pinch point, or None.
        pinch_displacement: (3,) accepted pinch move since the pinch.
        fiducials: (F, 3) current positions of the task's fiducial vertices.
        fiducials_rest: (F, 3) their rest positions.
        marked_error: (2,) from the scissors to the nearest not-yet-cut point of the
            contour as marked on the (deformed) gauze (computed on first access).
    """

    step: int
    n_steps: int
    segment_position: int
    n_segments: int
    segment_step: int
    segment_steps: int
    scissors: np.ndarray
    direction: np.ndarray
    pinch_point: np.ndarray | None
    pinch_displacement: np.ndarray
    fiducials: np.ndarray
    fiducials_rest: np.ndarray
    positions: np.ndarray = field(repr=False, default=None)  # (N, 3) the sheet now, a copy
    remaining: np.ndarray = field(repr=False, default=None)  # (K, 2) trajectory points not yet cut
    config: SheetConfig = field(repr=False, default=None)

    @functools.cached_property
    def marked_error(self) -> np.ndarray:
        if self.remaining is None or not len(self.remaining):
            return np.zeros(2)
        marked = geometry.world_points(self.positions, self.config, self.remaining)
        return marked[np.argmin(np.linalg.norm(marked - self.scissors, axis=1))] - self.scissors

    def vector(self, spacing: float = 20.0, max_displacement: float = 50.0) -> np.ndarray:
        """The RL state of the seed paper, scaled to O(1): (1 + 3 F + 3,) float64.

        [time index / n_steps, fiducial displacements / spacing, pinch displacement / max].
        """
        return np.concatenate([
            [self.step / max(self.n_steps, 1)],
            ((self.fiducials - self.fiducials_rest) / spacing).ravel(),
            self.pinch_displacement / max_displacement,
        ])  # fmt: skip


@dataclass
class EpisodeResult:
    """Outcome of one episode: ``score`` is the 2017 grid score (-score; 0 perfect), ``symdiff`` in sim units^2.

    ``leak``: the cut let the 2017 fills meet; ``score`` is then ``metrics.LEAK_SCORE``.
    """

    score: float
    symdiff: float
    leak: bool
    steps: int
    updates: int
    refused_moves: int
    pinch_points: list = field(default_factory=list)
    missed_pinches: int = 0  # pinches that grabbed no material (those segments went unpinched)
    cut_path: np.ndarray | None = None
    state: object = None

    @property
    def rank(self) -> tuple[bool, float]:
        """Sort key of a selection: any cut that does not leak before any that does, then the score."""
        return (not self.leak, self.score)


class CuttingTask:
    """Cutting one contour: trajectory, segment order, fiducials and schedule.

    ``seed`` picks the fiducial vertices (once per task, as in the seed paper).
    ``order`` is the cutting order of the segments; without it, a single segment
    or the rule "own" cut in the contour's own order, and a multi-segment task
    under the rule "best" needs the order of the permutation search
    (:func:`benchmark.tasks.segment_order.ordered_task` builds such a task).
    """

    def __init__(self, contour: Contour, config: SheetConfig | None = None, task_config: TaskConfig | None = None,
                 seed: int = 0, order: tuple[int, ...] | None = None):
        self.contour = contour
        self.config = config or SheetConfig()
        self.task_config = task_config or TaskConfig()
        self.seed = seed
        self.trajectory: Trajectory = build_trajectory(contour, max_points=self.task_config.max_points,
                                                       towards=self.task_config.cut_direction)
        self.n_segments = len(self.trajectory.segments)
        if order is None and (self.task_config.order == "own" or self.n_segments == 1):
            order = tuple(range(self.n_segments))
        self._order = None if order is None else self._checked_order(order)
        rng = np.random.default_rng(seed)
        candidates = np.flatnonzero(~clip_mask(self.config))
        self.fiducial_ids = np.sort(rng.choice(candidates, size=self.task_config.n_fiducials, replace=False))
        self.fiducial_ids.setflags(write=False)  # shared by with_order() copies

    # -- order -----------------------------------------------------------------------
    @property
    def order(self) -> tuple[int, ...]:
        """The cutting order of the segments (indices into ``trajectory.segments``)."""
        if self._order is None:
            raise InvalidInput(f"contour {self.contour.id} has {self.n_segments} segments and no cutting order; "
                               "valid: give order=..., or build the task with "
                               "benchmark.tasks.segment_order.ordered_task()")
        return self._order

    def local(self, segment_index: int) -> CuttingTask:
        """The same task cutting only one segment (the seed paper's local training, step 3)."""
        return self.with_order((segment_index,))

    def with_order(self, order: tuple[int, ...]) -> CuttingTask:
        """The same task (contour, sheet, fiducials; shared, read-only) cutting its segments in ``order``."""
        task = copy.copy(self)
        task._order = self._checked_order(order)
        return task

    def _checked_order(self, order) -> tuple[int, ...]:
        order = tuple(order)
        if len(set(order)) != len(order) or not set(order) <= set(range(self.n_segments)):
            raise InvalidInput(f"invalid segment order {order!r}; valid: distinct segments of 0..{self.n_segments - 1}")
        return order

    # -- schedule ----------------------------------------------------------------------
    def schedule(self) -> list[Step]:
        """The policy steps of one episode, in cutting order."""
        k = self.task_config.points_per_step
        steps = []
        for position, index in enumerate(self.order):
            pts = self.trajectory.segments[index].points
            steps += [Step(position, index, pts[s:s + k]) for s in range(0, len(pts), k)]
        return steps

    def grade(self, state) -> tuple[float, bool]:
        """(reported grid score, leak) of a final sheet state; a leak scores ``metrics.LEAK_SCORE``.

        A task cutting only some segments (MDRL's local training) leaves the contour open, so its
        fills always meet: it is scored by the plain formula and never called a leak.
        """
        parts = metrics.grid_score_parts(state.rest, ~state.alive, state.rows, state.cols, self.trajectory.dense,
                                         radius=self.config.cut_radius_at, shape=self._shape_cells(state))
        if not self.cuts_whole_contour:
            return parts.raw, False
        return parts.reported, parts.leak

    def _shape_cells(self, state) -> np.ndarray:
        """The grid score's shape cells of this task's trajectory on ``state``'s rest mesh, computed once per
        rest mesh (they do not depend on the cut)."""
        cached = getattr(self, "_shape_cache", None)
        if cached is None or cached[0].shape != state.rest.shape or not np.array_equal(cached[0], state.rest):
            cells = metrics.shape_cells(state.rest, state.rows, state.cols, self.trajectory.dense,
                                        radius=self.config.cut_radius_at)
            cached = (np.array(state.rest, copy=True), cells)
            self._shape_cache = cached
        return cached[1]

    @property
    def cuts_whole_contour(self) -> bool:
        return len(self.order) == self.n_segments

    def symdiff(self, cut_path: np.ndarray) -> float:
        return metrics.symdiff_area(self.trajectory.dense, self.trajectory.closed, cut_path,
                                    self.config.sheet_min, self.config.sheet_max)


class Episode:
    """One episode of a task on a backend; ``run(policy)`` or drive ``reset``/``step`` yourself."""

    def __init__(self, task: CuttingTask, backend: Backend, track_cut_path: bool | None = None):
        self.task = task
        self.backend = backend
        self.track = task.task_config.track_cut_path if track_cut_path is None else track_cut_path
        self.limited = True  # pinch moves past config.max_pinch_displacement are refused (run() asks the policy)
        self.steps = task.schedule()
        positions = [s.segment_position for s in self.steps]
        counts = collections.Counter(positions)  # linear: a scripted schedule has one step per point
        seen: collections.Counter = collections.Counter()
        self._segment_step = []
        for p in positions:
            self._segment_step.append(seen[p])
            seen[p] += 1
        self._segment_steps = [counts[p] for p in positions]
        self._directions = [self._direction(s) for s in self.steps]
        self._rest = backend.state().rest  # (N, 3) fixed for the backend's life
        self._fiducials_rest = self._rest[task.fiducial_ids]

    def _direction(self, step: Step) -> np.ndarray:
        """(2,) unit cutting direction at the step's first point (along its segment)."""
        seg = self.task.trajectory.segments[step.segment_index].points
        k = int(np.argmin(np.linalg.norm(seg - step.points[0], axis=1)))
        direction = seg[k + 1] - seg[k] if k + 1 < len(seg) else seg[-1] - seg[0]
        norm = np.linalg.norm(direction)
        return direction / norm if norm > 0 else np.array([1.0, 0.0])

    def reset(self, seed: int | None = None, pinch_point=None) -> Observation:
        self.backend.reset(seed)
        self.backend.settle()
        self.t = 0
        self.refused = 0
        self.pinch_points: list = []
        self.missed_pinches = 0  # pinches that grabbed no material (the segment went unpinched)
        self._pinch = None
        self._paths: dict[int, list] = {}
        self._remaining = np.concatenate([s.points for s in self.steps])
        self._consumed = 0
        self._pinch_provider = pinch_point
        self._enter_segment()
        return self.observe()

    @property
    def done(self) -> bool:
        return self.t >= len(self.steps)

    def _enter_segment(self) -> None:
        if self.done or self._pinch_provider is None:
            return
        step = self.steps[self.t]
        if self.t > 0 and self.steps[self.t - 1].segment_position == step.segment_position:
            return
        point = self._pinch_provider(step.segment_position)
        if point is None:
            if self._pinch is not None:
                self.backend.release()
            self._pinch = None
            return
        point = np.asarray(point, dtype=float)
        if self._pinch is None or not np.array_equal(point, self._pinch):
            try:
                self.backend.pinch(float(point[0]), float(point[1]))
            except NothingToPinch:
                # The point is on the sheet (checked) but over no material now: cut away before a re-pinch,
                # or moved off by noise or gravity from where the point was chosen on the nominal sheet.
                # The 2017 arm then holds nothing: this segment is cut unpinched, and counted.
                self.backend.release()
                self._pinch = None
                self.missed_pinches += 1
                return
            self._pinch = point
            self.pinch_points.append((step.segment_position, float(point[0]), float(point[1])))

    def observe(self) -> Observation:
        task = self.task
        k = min(self.t, len(self.steps) - 1)
        step = self.steps[k]
        positions = self.backend.positions()
        return Observation(
            step=self.t, n_steps=len(self.steps), segment_position=step.segment_position,
            n_segments=len(task.order), segment_step=self._segment_step[k], segment_steps=self._segment_steps[k],
            scissors=step.points[0].copy(), direction=self._directions[k].copy(),
            pinch_point=None if self._pinch is None else self._pinch.copy(),
            pinch_displacement=self.backend.pinch_displacement(), fiducials=positions[task.fiducial_ids],
            fiducials_rest=self._fiducials_rest.copy(), positions=positions,
            remaining=self._remaining[self._consumed:].copy(), config=task.config,
        )  # fmt: skip

    def step(self, action) -> Observation | None:
        """Apply a pinch move (3,) sim units, then cut this step's points; return the next observation."""
        if self.done:
            raise RuntimeError("episode is over: call reset()")
        action = np.asarray(action, dtype=float).reshape(-1)
        if action.shape != (3,) or not np.isfinite(action).all():
            raise InvalidInput(f"invalid action {action.tolist()!r}; valid: 3 finite numbers (dx, dy, dz)")
        # Every step commands the pinch, a zero move included: under the 2017 rule a command first stops
        # the drift of the previous one (docs/simulator.md, "Tensioning arm").
        if self._pinch is not None and not self.backend.move_pinch(*action, limited=self.limited):
            self.refused += 1
        step = self.steps[self.t]
        path = self._paths.setdefault(step.segment_index, [])
        for x, y in step.points:
            self.backend.set_scissors(x, y)
            if self.track:  # positions only: a full state() would copy every mask each update
                cfg = self.task.config
                path.append(geometry.to_rest_frame(self._rest, self.backend.positions(), cfg.rows, cfg.cols,
                                                   np.array([x, y])))
            self.backend.update()
        self.backend.set_scissors(None, None)
        self._consumed += len(step.points)
        self.t += 1
        self._enter_segment()
        return None if self.done else self.observe()

    def result(self, with_state: bool = True) -> EpisodeResult:
        state = self.backend.state()
        score, leak = self.task.grade(state)
        cut_path = None
        symdiff = float("nan")
        if self.track:
            per_segment = {k: np.asarray(self._paths.get(k, np.zeros((0, 2)))).reshape(-1, 2)
                           for k in range(self.task.n_segments)}
            cut_path = reassemble_cut_path(per_segment, self.task.trajectory)
            symdiff = self.task.symdiff(cut_path)
        return EpisodeResult(score=score, symdiff=symdiff, leak=leak, steps=self.t, updates=state.updates,
                             refused_moves=self.refused, pinch_points=list(self.pinch_points),
                             missed_pinches=self.missed_pinches,
                             cut_path=cut_path, state=state if with_state else None)

    def run(self, policy, seed: int | None = None, observer=None) -> EpisodeResult:
        """Run a whole episode with a policy (None = no tension).

        ``observer``, when given, is called as ``observer(episode, phase)`` after the
        reset ("reset"), after every step ("step") and once the episode is over
        ("end"); recordings and videos (:mod:`benchmark.media`) hook in this way.
        """
        provider = None if policy is None else policy.pinch_point
        self.limited = getattr(policy, "limited_pinch", True)
        if hasattr(policy, "start_episode"):
            policy.start_episode(seed)  # e.g. seed the sampler of a stochastic policy
        obs = self.reset(seed, pinch_point=provider)
        if observer is not None:
            observer(self, "reset")
        while not self.done:
            action = np.zeros(3) if policy is None else policy.act(obs)
            obs = self.step(action)
            if observer is not None:
                observer(self, "step")
        result = self.result()
        if observer is not None:
            observer(self, "end")
        return result
