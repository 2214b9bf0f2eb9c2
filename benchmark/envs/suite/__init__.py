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


MAX_SEED = 2**32 - 1  # numpy's legacy seeding (used by sb3) takes 32-bit seeds


def _check_environment_kwargs(task: CuttingTask, kwargs: dict) -> None:
    """Refuse environment settings that would end an episode early, never end it, or crash dm_control."""
    for key in ("flat_observation", "legacy_step"):
        if key in kwargs and not isinstance(kwargs[key], bool):
            raise InvalidInput(f"invalid environment_kwargs {key}={kwargs[key]!r}; valid: True or False")
    if "n_sub_steps" in kwargs and "control_timestep" in kwargs:
        raise InvalidInput("environment_kwargs give both n_sub_steps and control_timestep; valid: one of them")
    step_s = task.config.dt * task.task_config.points_per_step  # one control step (Physics.timestep)
    sub = kwargs.get("n_sub_steps", 1)
    if "control_timestep" in kwargs:
        value = kwargs["control_timestep"]
        ratio = value / step_s if _is_number(value) and value > 0 else float("nan")
        if not (np.isfinite(ratio) and round(ratio) >= 1 and abs(ratio - round(ratio)) < 1e-6):
            raise InvalidInput(f"invalid environment_kwargs control_timestep={value!r}; valid: a positive multiple "
                               f"of the control step {step_s:g} s")
        sub = round(ratio)
    if isinstance(sub, bool) or not isinstance(sub, (int, np.integer)) or sub < 1:
        raise InvalidInput(f"invalid environment_kwargs n_sub_steps={sub!r}; valid: integers >= 1")
    if "time_limit" in kwargs:
        value = kwargs["time_limit"]
        needed = len(task.schedule()) * step_s
        if not _is_number(value) or value < needed - 1e-9:
            raise InvalidInput(f"invalid environment_kwargs time_limit={value!r}; valid: at least {needed:g} s (the "
                               "whole cut: an episode cut short would end with reward 0, a perfect score) or inf")


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) \
        and not np.isnan(value)


def make_environment(task: CuttingTask, backend: Backend, pinch_point="default", action: str = "discrete",
                     random=0, track_cut_path: bool = False, media=None, levels: list[int] | None = None,
                     **environment_kwargs) -> control.Environment:
    """A dm-control environment over an existing cutting task and backend (what DRL trains on).

    ``pinch_point``: (x, y) sim units, None (no tension) or "default" (:func:`default_pinch_point`).
    ``track_cut_path`` maps the scissors to the material each update (only needed for symdiff).
    ``levels``: the seeds episodes are drawn from (a learner's training levels), None for any seed.
    ``media``: a :class:`benchmark.media.observers.MediaOptions`; every episode is then recorded (.rrd) and/or
    filmed (.mp4) under its folders, like ``benchmark.run --record/--video``.
    """
    for key in environment_kwargs:
        if key not in ENVIRONMENT_KWARGS:
            raise unknown_choice("environment_kwargs key", key, ENVIRONMENT_KWARGS)
    _check_environment_kwargs(task, environment_kwargs)
    if isinstance(pinch_point, str) and pinch_point == "default":
        seed = random if isinstance(random, (int, np.integer)) else 0
        pinch_point = default_pinch_point(task, int(seed))
    suite_task = CuttingSuiteTask(task, pinch_point, action=action, random=random,
                                  media=media.validate() if media is not None else None, levels=levels)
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
            ``action`` ("discrete" | "continuous" | "continuous-3d"), ``pinch_point`` ((x, y), None or "default"),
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
    if not isinstance(random, (int, np.integer)) or isinstance(random, bool) or not 0 <= random <= MAX_SEED:
        raise InvalidInput(f"invalid random {random!r}; valid: an integer seed in 0..{MAX_SEED}")
    sheet = kwargs.get("sheet") or SheetConfig()
    if not isinstance(sheet, SheetConfig):
        raise InvalidInput(f"invalid sheet {sheet!r}; valid: a benchmark.core.config.SheetConfig")
    if not isinstance(kwargs.get("task_config") or TaskConfig(), TaskConfig):
        raise InvalidInput(f"invalid task_config {kwargs['task_config']!r}; "
                           "valid: a benchmark.tasks.episode.TaskConfig")
    if not isinstance(kwargs.get("track_cut_path", False), bool):
        raise InvalidInput(f"invalid track_cut_path {kwargs['track_cut_path']!r}; valid: True or False")
    media = kwargs.get("media")
    if media is not None and not all(callable(getattr(media, name, None)) for name in ("observer", "validate")):
        raise InvalidInput(f"invalid media {kwargs['media']!r}; valid: a benchmark.media.observers.MediaOptions")
    cutting = ordered_task(_CONTOURS[task_name], sheet, kwargs.get("task_config"), seed=int(random))
    return make_environment(cutting, make_backend(backend, sheet), pinch_point=kwargs.get("pinch_point", "default"),
                            action=action, random=int(random), track_cut_path=bool(kwargs.get("track_cut_path", False)),
                            media=kwargs.get("media"), **(environment_kwargs or {}))


__all__ = ["ACTIONS", "ALL_TASKS", "DISCRETE_MOVES", "DISCRETE_NAMES", "TASKS_BY_TAG", "CuttingSuiteTask",
           "Physics", "PhysicsError", "default_pinch_point", "load", "make_environment", "task_name_of"]
