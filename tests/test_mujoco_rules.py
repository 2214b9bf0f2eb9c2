"""The corrected 2017 rules on the MuJoCo backend: the pinch drift, cutting held vertices, the spring rule of
removal, and agreement with the `spring` backend on them."""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.metrics import grid_score
from benchmark.physics import make_backend, spring_kernel
from benchmark.physics.mujoco_backend import MujocoBackend, removal
from benchmark.physics.mujoco_layout import owned_springs
from benchmark.physics.mujoco_model import SCALE
from benchmark.physics.spring import SpringBackend
from tests.mujoco_sheet import CUT_ROW, MID, OLD, cut_across, gap, no_warnings, pull, settled


def _mocap(backend: MujocoBackend) -> np.ndarray:
    return backend.data.mocap_pos[backend.layout.pinch_mocap] / SCALE


def test_pinch_command_drifts_on_decaying_by_damping():
    """Rule: a command (1, 0, 0) moves the pinch by 1, then 0.99, then 0.99^2 over the next 2 updates."""
    backend = settled()
    backend.pinch(MID, MID)
    start = _mocap(backend)
    assert backend.move_pinch(1.0, 0.0, 0.0)
    assert np.allclose(_mocap(backend) - start, [1.0, 0.0, 0.0], atol=1e-9)
    backend.update()
    assert np.allclose(_mocap(backend) - start, [1.0 + 0.99, 0.0, 0.0], atol=1e-9)
    backend.update()
    assert np.allclose(_mocap(backend) - start, [1.0 + 0.99 + 0.9801, 0.0, 0.0], atol=1e-9)
    assert backend.move_pinch(0.0, 0.0, 0.0)  # a zero command stops the patch
    backend.update()
    assert np.allclose(_mocap(backend) - start, [2.9701, 0.0, 0.0], atol=1e-9)
    assert np.allclose(backend.pinch_displacement(), [1.0, 0.0, 0.0])  # the limit counts commands only
    # y drifts the same way; z gets no drift
    start = _mocap(backend)
    assert backend.move_pinch(0.0, 1.0, 1.0)
    backend.update()
    backend.update()
    assert np.allclose(_mocap(backend) - start, [0.0, 2.9701, 1.0], atol=1e-9)


def test_without_pinned_velocity_a_command_moves_exactly_once():
    backend = settled(pinned_velocity=False)
    backend.pinch(MID, MID)
    start = _mocap(backend)
    assert backend.move_pinch(1.0, 0.0, 0.0)
    for _ in range(3):
        backend.update()
        assert np.allclose(_mocap(backend) - start, [1.0, 0.0, 0.0], atol=1e-9)


def test_release_new_pinch_reset_and_settle_cache_stop_the_drift():
    backend = settled()
    backend.pinch(MID, MID)
    backend.move_pinch(0.0, 1.0, 0.0)
    backend.release()
    parked = _mocap(backend)
    backend.update()
    assert np.array_equal(_mocap(backend), parked)
    backend.pinch(MID, MID)
    backend.move_pinch(0.0, 1.0, 0.0)
    backend.pinch(MID, 400.0)  # a new pinch starts at rest
    placed = _mocap(backend)
    backend.update()
    assert np.array_equal(_mocap(backend), placed)
    backend.move_pinch(0.0, 1.0, 0.0)
    backend.reset(0)
    backend.settle()  # from the cache
    backend.pinch(MID, MID)
    placed = _mocap(backend)
    backend.update()
    assert np.array_equal(_mocap(backend), placed)


def _patch_path(name: str, commands) -> np.ndarray:
    """Mean displacement (K, 3) of the pinched patch after each RL step: a command, then 2 updates."""
    backend = make_backend(name, SheetConfig())
    backend.reset(0)
    backend.settle()
    backend.pinch(MID, 350.0)
    start = backend.positions()[backend.pinched].mean(axis=0)
    path = []
    for command in commands:
        backend.move_pinch(*command)
        backend.update()
        backend.update()
        path.append(backend.positions()[backend.pinched].mean(axis=0) - start)
    return np.array(path)


def test_pinch_drift_moves_the_patch_as_on_spring():
    """On spring the pinched vertices move rigidly: 10 steps of (1, 0, 0.5) move the patch by 10 x 2.9701 in x
    and 5 in z. MuJoCo's patch follows the mocap through the near-hard pinch connects, which lag behind a
    moving target by about half a unit (models/gauze/README.md; here the target moves about 1.5 units per
    update, hence 1 unit while moving) and settle within 0.05 units once it stops (5 held steps)."""
    commands = [(1.0, 0.0, 0.5)] * 10 + [(0.0, 0.0, 0.0)] * 5
    spring, mujoco_ = _patch_path("spring", commands), _patch_path("mujoco", commands)
    assert np.allclose(spring[9], [10 * 2.9701, 0.0, 5.0], atol=1e-6)
    assert np.abs(mujoco_ - spring).max() < 1.0
    assert np.abs(mujoco_[-1] - spring[-1]).max() < 0.05


def _vertex_at(backend, row: int, col: int) -> int:
    return row * backend.cols + col


def _own(backend) -> np.ndarray:
    return backend.own if isinstance(backend, SpringBackend) else owned_springs(backend.layout, backend.intact)


@pytest.mark.parametrize("cut_pinned", [True, False])
@pytest.mark.parametrize("name", ["spring", "mujoco"])
def test_scissors_cut_a_clipped_vertex_only_with_cut_pinned(name, cut_pinned):
    """Rule: with cut_pinned the clipped vertex (0, 12) under the scissors is cut, loses the spring it owns
    (to (0, 11)) and is removed; the spring (0, 13) owns towards it stays (rule "owned")."""
    backend = make_backend(name, SheetConfig(cut_pinned=cut_pinned))
    backend.reset(0)
    backend.settle()
    v = _vertex_at(backend, 0, 12)
    backend.set_scissors(*backend.rest[v, :2])
    backend.update()
    state, own = backend.state(), _own(backend)
    assert state.clipped[v]
    assert state.cut[v] == cut_pinned and state.cut.sum() == int(cut_pinned)
    assert own[v, 1] != cut_pinned and own[v + 1, 1] and own[v + backend.cols, 0]
    assert state.alive[v] != cut_pinned
    assert np.array_equal(state.positions[state.clipped], state.rest[state.clipped])


@pytest.mark.parametrize("cut_pinned", [True, False])
def test_scissors_cut_a_pinched_vertex_only_with_cut_pinned(cut_pinned):
    """Rule: a pinched vertex under the scissors is cut with cut_pinned; it stays held (as on spring, where
    it stays pinned) and is removed, owning no spring."""
    backend = settled(cut_pinned=cut_pinned)
    backend.pinch(MID, MID)
    v = _vertex_at(backend, CUT_ROW, 12)
    assert backend.pinched[v]
    backend.set_scissors(*backend.positions()[v, :2])
    backend.update()
    state = backend.state()
    assert state.cut[v] == cut_pinned and state.alive[v] != cut_pinned and state.pinched[v]
    assert backend.data.eq_active[backend.layout.pinch_eq[v]] == 1
    assert no_warnings(backend)


@pytest.mark.parametrize("clip", ["edges", "corners"])
def test_vertex_zero_is_removed_at_the_first_update(clip):
    """Rule: vertex (0, 0) owns no spring, so it is removed at the first update (as on spring)."""
    backend = MujocoBackend(SheetConfig(clip=clip))
    assert backend.state().alive.all()
    backend.update()
    alive = backend.state().alive
    assert not alive[0] and alive[1:].all()


@pytest.mark.parametrize("cut_rule", ["owned", "all"])
def test_removal_rule_is_the_spring_kernel_rule(cut_rule):
    """The same cut vertices and torn springs give the same owned springs and alive mask as the spring kernel."""
    rng = np.random.default_rng(5)
    config = SheetConfig(cut_rule=cut_rule)
    spring, mujoco_ = SpringBackend(config), MujocoBackend(config)
    assert np.array_equal(owned_springs(mujoco_.layout, mujoco_.intact), spring.own)
    for _ in range(3):
        hit = rng.random(config.n_vertices) < 0.05
        torn = rng.random(spring.own.shape) < 0.05
        for v in np.flatnonzero(hit):
            spring_kernel._cut_vertex(v, spring.own, config.cols, cut_rule == "all")
        spring.own &= ~torn
        spring.cut |= hit
        spring_kernel._remove_and_perturb(spring.pos, spring.fixed, spring.alive, spring.own, np.zeros((0, 3)))
        mujoco_._cut(hit)
        torn_edges = mujoco_.layout.own_edge[torn & (mujoco_.layout.own_edge >= 0)]
        mujoco_.intact[torn_edges] = False
        mujoco_._remove()
        assert np.array_equal(owned_springs(mujoco_.layout, mujoco_.intact), spring.own)
        assert np.array_equal(mujoco_.alive, spring.alive) and np.array_equal(mujoco_.cut, spring.cut)
    fresh = SpringBackend(config).own  # the uncut mesh: only vertex (0, 0) owns no spring
    assert np.array_equal(np.flatnonzero(removal(np.ones(config.n_vertices, dtype=bool), fresh)), [0])


def test_identical_straight_cut_gives_identical_alive_mask_and_score():
    """A cut along row 12 cuts the same vertices on both backends, so the removal rule gives the same alive
    mask and the same grid score (vertex (0, 0) removed on both)."""
    states = {}
    points = np.stack([np.linspace(50.0, 530.0, 100), np.full(100, MID)], axis=1)
    for name in ("spring", "mujoco"):
        backend = make_backend(name, SheetConfig())
        backend.reset(0)
        backend.settle()
        cut_across(backend)
        states[name] = backend.state()
    spring, mujoco_ = states["spring"], states["mujoco"]
    assert np.array_equal(spring.cut, mujoco_.cut) and spring.grid(spring.cut)[CUT_ROW].all()
    assert np.array_equal(spring.alive, mujoco_.alive) and not spring.alive[0]
    scores = [grid_score(s.rest, ~s.alive, 25, 25, points) for s in (spring, mujoco_)]
    assert scores[0] == scores[1]


@pytest.mark.parametrize("cut_rule", ["owned", "all"])
def test_old_rules_cut_test_still_separates_the_halves(cut_rule):
    """THE CUT TEST under pinned_velocity=False, cut_pinned=False (the behaviour before the correction)."""
    backend = settled(cut_rule=cut_rule, **OLD)
    backend.pinch(MID, 410.0)
    cut_across(backend)
    pull(backend, dy=1.0)
    assert gap(backend) > 3.0 * 40.0
    assert not backend.state().cut[backend.state().clipped].any()
    assert no_warnings(backend)
