"""Run-to-run variation: the episode seed draws the 2017 study's variation between identical runs.

The 2017 code resolved its springs in a Python set's order, so identical runs differed; the spring
backend draws that order from the seed, the mujoco backend a jitter of the settled sheet
(docs/simulator.md). Same seed: the same episode; another seed: another episode; "fixed": one replay.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.contours import get_contour
from benchmark.physics import make_backend
from benchmark.physics.mujoco_backend import JITTER_SIGMA, MujocoBackend
from benchmark.physics.spring import SpringBackend
from benchmark.tasks.episode import Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task


def _cut(backend, seed: int, updates: int = 60) -> np.ndarray:
    backend.reset(seed)
    backend.settle()
    for k in range(updates):
        backend.set_scissors(530.0 - 6.0 * k, 290.0)
        backend.update()
    return backend.positions()


@pytest.mark.parametrize("name", ["spring", "mujoco"])
def test_same_seed_same_episode_other_seed_other_episode(name):
    backend = make_backend(name, SheetConfig(rows=12, cols=12))
    first, again, other = _cut(backend, 4), _cut(backend, 4), _cut(backend, 5)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 1e-3


@pytest.mark.parametrize("name", ["spring", "mujoco"])
def test_fixed_variation_is_one_replay(name):
    backend = make_backend(name, SheetConfig(rows=12, cols=12, variation="fixed"))
    np.testing.assert_array_equal(_cut(backend, 4), _cut(backend, 5))


def test_spring_order_is_a_permutation_of_every_spring():
    cfg = SheetConfig(rows=5, cols=6)
    backend = SpringBackend(cfg)
    backend.reset(9)
    # (rows - 1) * cols upper springs and rows * (cols - 1) left springs, each once
    assert len(backend.order) == (cfg.rows - 1) * cfg.cols + cfg.rows * (cfg.cols - 1)
    assert sorted(backend.order.tolist()) == sorted(np.flatnonzero(backend._has_spring.ravel()).tolist())
    backend.reset(10)
    other = backend.order.copy()
    backend.reset(9)
    assert not np.array_equal(backend.order, other)


def test_mujoco_jitter_has_the_stated_spread():
    cfg = SheetConfig(rows=20, cols=20)
    fixed, seeded = MujocoBackend(cfg.replace(variation="fixed")), MujocoBackend(cfg)
    fixed.reset(0)
    fixed.settle()
    seeded.reset(0)
    seeded.settle()
    offset = (seeded.positions() - fixed.positions())[~seeded.clipped]
    # 360 free vertices: the sample std is within 10 % of sigma (its relative std is 1 / sqrt(2 n) ~ 4 %)
    np.testing.assert_allclose(offset.std(axis=0), JITTER_SIGMA, rtol=0.1)
    assert np.isfinite(offset).all()
    assert np.array_equal(seeded.positions()[seeded.clipped], seeded.rest[seeded.clipped])


def test_no_tension_repeats_differ_on_the_spring_sheet():
    """The 2017 runs scored differently between identical runs; so do seeded repeats (here: a circle)."""
    sheet = SheetConfig()
    task = ordered_task(get_contour(1), sheet, TaskConfig(), seed=0)
    episode = Episode(task, make_backend("spring", sheet), track_cut_path=False)
    scores = {episode.run(None, seed=s).score for s in range(6)}
    assert len(scores) > 1
