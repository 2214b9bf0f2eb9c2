"""The segment order of a contour: every permutation cut with no tension, the best kept.

The seed paper's step 4 ("we assume there is no selected pinch point"): each
cutting order of the contour's segments is cut once with no tensioning on a
reference backend (noise off, the "fixed" variation: one exact replay, drawn from no
episode seed, so the choice uses none of the test or selection episodes) and the order with the best 2017 grid
score is kept (ties: the earlier permutation, the contour's own order first).
Every method and every backend then cuts in that order, so that backends are
compared on the same task. The reference backend is the ``spring`` mesh unless
another factory is given (see docs/episode.md, "Segment order").
"""

from __future__ import annotations

import functools
from collections.abc import Callable

from benchmark.core.config import SheetConfig
from benchmark.core.contours import Contour
from benchmark.core.errors import InvalidInput
from benchmark.core.trajectory import build_trajectory, segment_orders
from benchmark.physics import Backend, make_backend

from .episode import CuttingTask, Episode, TaskConfig

BackendFactory = Callable[[SheetConfig], Backend]
REFERENCE_BACKEND: BackendFactory = functools.partial(make_backend, "spring")

MAX_SEARCH_SEGMENTS = 6  # 6! = 720 no-tension episodes; the built-ins have at most 5 segments
_ORDER_CACHE: dict[tuple, tuple[int, ...]] = {}


def check_searchable(contour: Contour, task_config: TaskConfig) -> None:
    """InvalidInput when the permutation search of ``contour`` would take too long (n! episodes)."""
    if task_config.order != "best":
        return
    n = build_trajectory(contour, max_points=task_config.max_points, towards=task_config.cut_direction).n_segments
    if n > MAX_SEARCH_SEGMENTS:
        raise InvalidInput(f"contour {contour.id} has {n} segments: the segment-order search would cut {n}! orders; "
                           f"valid: contours of at most {MAX_SEARCH_SEGMENTS} segments, or --order own")


def reference_order(contour: Contour, config: SheetConfig, task_config: TaskConfig,
                    backend_factory: BackendFactory = REFERENCE_BACKEND) -> tuple[int, ...]:
    """The best no-tension cutting order of ``contour`` on ``backend_factory(config without noise)``.

    The search cuts with the no-tension method's own rules (``task_config.for_method(learned=False)``), so
    every method of a contour cuts the same order. Should the learned methods' halved path split into
    another number of segments (an imported contour), their order is searched on their own path.
    Cached per (contour, noise-free sheet, task rules, factory) for the life of the process.
    """
    scripted = task_config.for_method(learned=False)
    if scripted != task_config:
        n_scripted = CuttingTask(contour, config, scripted).n_segments
        if n_scripted == CuttingTask(contour, config, task_config).n_segments:
            return reference_order(contour, config, scripted, backend_factory)
    check_searchable(contour, task_config)
    reference = config.replace(noise_sigma=0.0, variation="fixed")
    key = (contour.id, contour.closed, contour.points.tobytes(), reference, task_config, backend_factory)
    if key in _ORDER_CACHE:
        return _ORDER_CACHE[key]
    task = CuttingTask(contour, reference, task_config)
    backend = backend_factory(reference)
    best_order, best_rank = None, None
    for order in segment_orders(task.n_segments):
        rank = Episode(task.with_order(order), backend, track_cut_path=False).run(None, seed=0).rank
        if best_rank is None or rank > best_rank:  # a leaking order is never preferred
            best_order, best_rank = order, rank
    _ORDER_CACHE[key] = best_order
    return best_order


def ordered_task(contour: Contour, config: SheetConfig | None = None, task_config: TaskConfig | None = None,
                 seed: int = 0, backend_factory: BackendFactory = REFERENCE_BACKEND) -> CuttingTask:
    """A :class:`CuttingTask` with its cutting order chosen by ``task_config.order``.

    "own" (or a single segment): the contour's own order; "best": :func:`reference_order`.
    """
    config = config or SheetConfig()
    task_config = task_config or TaskConfig()
    task = CuttingTask(contour, config, task_config, seed)
    if task._order is not None:
        return task
    return task.with_order(reference_order(contour, config, task_config, backend_factory))
