"""The tensioning benchmark as a dm-control suite: one task per contour, on either backend.

Example::

    from benchmark.envs import suite
    env = suite.load("cut_1_circle", backend="spring", task_kwargs={"random": 0, "action": "discrete"})
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(0)          # hold still
    print(timestep.reward)              # the episode's score (0 perfect, negative worse)

Task names are ``cut_<id>_<name>`` for the built-in contours; :data:`ALL_TASKS`
lists them and :data:`TASKS_BY_TAG` groups them by tag (``closed``, ``open``,
``single_segment``, ``multi_segment``, ``benchmarking``).
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control

from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS, Contour
from benchmark.core.errors import InvalidInput, unknown_choice
from benchmark.core.trajectory import build_trajectory
from benchmark.physics import check_backend, make_backend
from benchmark.physics.base import Backend, check_on_sheet
from benchmark.tasks.candidates import sample_candidates
from benchmark.tasks.episode import CuttingTask, Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

from .cutting import ACTIONS, DISCRETE_MOVES, DISCRETE_NAMES, CuttingSuiteTask
from .physics import Physics, PhysicsError

DEFAULT_CANDIDATES = 30  # the default pinch point: the first of the 30 study candidates (as fixed and drl draw them)
TASK_KWARGS = ("random", "action", "pinch_point", "sheet", "task_config", "track_cut_path", "media")
ENVIRONMENT_KWARGS = ("time_limit", "control_timestep", "n_sub_steps", "flat_observation", "legacy_step")


def task_name_of(contour: Contour) -> str:
    """The suite name of a contour: ``cut_<id>_<name>``."""
    return f"cut_{contour.id}_{contour.name}"


def contour_tags(contour: Contour) -> tuple[str, ...]:
    """Tags of a contour's task (segments counted on the default 150-point trajectory)."""
    segments = build_trajectory(contour, max_points=TaskConfig().max_points).n_segments
    return ("closed" if contour.closed else "open", "single_segment" if segments == 1 else "multi_segment",
            "benchmarking")


_CONTOURS: dict[str, Contour] = {task_name_of(c): c for c in BUILTIN_CONTOURS.values()}
ALL_TASKS: tuple[str, ...] = tuple(_CONTOURS)
_by_tag: dict[str, list[str]] = collections.defaultdict(list)
for _name, _contour in _CONTOURS.items():
    for _tag in contour_tags(_contour):
        _by_tag[_tag].append(_name)
TASKS_BY_TAG: dict[str, tuple[str, ...]] = {tag: tuple(names) for tag, names in sorted(_by_tag.items())}
del _by_tag, _name, _contour, _tag


def default_pinch_point(task: CuttingTask, seed: int) -> tuple[float, float]:
    """The first candidate pinch point of ``sample_candidates`` for this task and seed (sim units)."""
    rng = np.random.default_rng([seed, task.contour.id])
    points = sample_candidates(task.config, task.trajectory.dense, DEFAULT_CANDIDATES, rng)
    if not len(points):
        raise InvalidInput(f"contour {task.contour.id} leaves no room for a pinch point; valid: give pinch_point")
    return float(points[0, 0]), float(points[0, 1])


def make_environment(task: CuttingTask, backend: Backend, pinch_point="default", action: str = "discrete",
                     random=0, track_cut_path: bool = False, media=None, **environment_kwargs) -> control.Environment:
    """A dm-control environment over an existing cutting task and backend (what DRL trains on).

    ``pinch_point``: (x, y) sim units, None (no tension) or "default" (:func:`default_pinch_point`).
    ``track_cut_path`` maps the scissors to the material each update (only needed for symdiff).
    ``media``: a :class:`benchmark.media.observers.MediaOptions`; every episode is then recorded (.rrd) and/or
    filmed (.mp4) under its folders, like ``benchmark.run --record/--video``.
    """
    for key in environment_kwargs:
        if key not in ENVIRONMENT_KWARGS:
            raise unknown_choice("environment_kwargs key", key, ENVIRONMENT_KWARGS)
    if isinstance(pinch_point, str) and pinch_point == "default":
        seed = random if isinstance(random, (int, np.integer)) else 0
        pinch_point = default_pinch_point(task, int(seed))
    suite_task = CuttingSuiteTask(task, pinch_point, action=action, random=random,
                                  media=media.validate() if media is not None else None)
    if suite_task.pinch is not None:
        check_on_sheet(task.config, *suite_task.pinch, "pinch_point")
    physics = Physics(Episode(task, backend, track_cut_path=track_cut_path))
    return control.Environment(physics, suite_task, **environment_kwargs)


def load(task_name: str, backend: str = "spring", task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None) -> control.Environment:
    """Build the environment of a suite task.

    Args:
        task_name: one of :data:`ALL_TASKS`.
        backend: "spring" or "mujoco".
        task_kwargs: ``random`` (int seed: fiducials, default pinch point, episode seeds; default 0),
            ``action`` ("discrete" | "continuous"), ``pinch_point`` ((x, y), None or "default"),
            ``sheet`` (SheetConfig), ``task_config`` (TaskConfig), ``track_cut_path`` (bool),
            ``media`` (:class:`benchmark.media.observers.MediaOptions`: record and/or film every episode).
        environment_kwargs: passed to ``dm_control.rl.control.Environment`` (e.g. ``flat_observation``).

    Raises:
        InvalidInput: unknown task, backend, keyword or value (one line naming the valid choices).
    """
    if task_name not in _CONTOURS:
        raise unknown_choice("task", task_name, ALL_TASKS)
    check_backend(backend)
    kwargs = dict(task_kwargs or {})
    for key in kwargs:
        if key not in TASK_KWARGS:
            raise unknown_choice("task_kwargs key", key, TASK_KWARGS)
    action = kwargs.get("action", "discrete")
    if action not in ACTIONS:
        raise unknown_choice("action", action, ACTIONS)
    random = kwargs.get("random", 0)
    if not isinstance(random, (int, np.integer)) or isinstance(random, bool):
        raise InvalidInput(f"invalid random {random!r}; valid: an integer seed")
    sheet = kwargs.get("sheet") or SheetConfig()
    cutting = ordered_task(_CONTOURS[task_name], sheet, kwargs.get("task_config"), seed=int(random))
    return make_environment(cutting, make_backend(backend, sheet), pinch_point=kwargs.get("pinch_point", "default"),
                            action=action, random=int(random), track_cut_path=bool(kwargs.get("track_cut_path", False)),
                            media=kwargs.get("media"), **(environment_kwargs or {}))


__all__ = ["ACTIONS", "ALL_TASKS", "DISCRETE_MOVES", "DISCRETE_NAMES", "TASKS_BY_TAG", "CuttingSuiteTask",
           "Physics", "PhysicsError", "default_pinch_point", "load", "make_environment", "task_name_of"]
