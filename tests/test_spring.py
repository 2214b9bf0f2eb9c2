"""Rules of the `spring` reference backend (docs/simulator.md) and its determinism."""

import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput
from benchmark.physics import make_backend
from benchmark.physics.spring import SpringBackend
from tests.spring_reference import python_update


def settled(config=None) -> SpringBackend:
    backend = SpringBackend(config or SheetConfig())
    backend.reset(0)
    backend.settle()
    return backend


def test_mesh_matches_2017_defaults():
    b = SpringBackend()
    s = b.state()
    assert s.rest.shape == (625, 3)
    assert s.rest[0].tolist() == [50, 50, 0] and s.rest[-1].tolist() == [530, 530, 0]
    assert b.own.sum() == 2 * 25 * 24
    assert s.clipped.reshape(25, 25)[[0, -1]].all() and not s.clipped.reshape(25, 25)[1:-1].any()


def test_unclipped_sags_and_clipped_never_moves():
    b = settled()
    s = b.state()
    grid = s.positions.reshape(25, 25, 3)
    assert grid[12, 12, 2] < -20  # the middle of the sheet sags under gravity
    np.testing.assert_array_equal(s.positions[s.clipped], s.rest[s.clipped])
    for _ in range(50):
        b.update()
    np.testing.assert_array_equal(b.state().positions[s.clipped], s.rest[s.clipped])


def test_corner_clip_rule_pins_only_corners():
    b = settled(SheetConfig(clip="corners"))
    s = b.state()
    assert s.clipped.sum() == 4
    assert s.positions.reshape(25, 25, 3)[0, 12, 2] < -5  # the free edge sags now


def test_vertex_zero_is_removed_at_first_update():
    b = SpringBackend()
    b.update()
    assert not b.state().alive[0] and b.state().alive[1:].all()


def test_cut_removes_vertex_within_radius_and_its_springs():
    b = settled()
    v = 12 * 25 + 12
    x, y = b.pos[v, :2]
    b.set_scissors(x + 9.0, y)  # within the 10 unit radius of the deformed position
    b.update()
    s = b.state()
    assert s.cut[v] and not s.alive[v] and not b.own[v].any()
    near = np.hypot(s.positions[:, 0] - x - 9, s.positions[:, 1] - y)
    assert s.cut.sum() >= 1 and not s.cut[near > 30].any()


def test_cut_rule_all_removes_springs_towards_the_vertex():
    b = settled(SheetConfig(cut_rule="all"))
    v = 12 * 25 + 12
    b.set_scissors(*b.pos[v, :2])
    b.update()
    assert not b.own[v + 25, 0] and not b.own[v + 1, 1]


def test_torn_spring_is_gone():
    b = settled()
    v = 12 * 25 + 12
    b.pos[v, 0] += 150.0  # stretch its springs beyond the tear length of 100
    b.prev[v, 0] += 150.0
    b.update()
    assert not b.own[v].any()
    assert not b.own[v + 1, 1] and not b.own[v + 25, 0]


def test_pinch_move_beyond_limit_is_refused():
    b = settled()
    assert b.pinch(290.0, 290.0) > 0
    for _ in range(50):
        assert b.move_pinch(1.0, 0.0, 0.0)
    before = b.state().positions.copy()
    assert not b.move_pinch(1.0, 0.0, 0.0)
    np.testing.assert_array_equal(b.state().positions, before)
    assert b.pinch_displacement().tolist() == [50.0, 0.0, 0.0]


def test_pinch_grabs_within_radius_and_errors():
    b = settled()
    n = b.pinch(290.0, 290.0)
    d = np.hypot(b.pos[:, 0] - 290, b.pos[:, 1] - 290)
    assert n == int(((d < np.sqrt(1000)) & ~b.clipped).sum())
    with pytest.raises(InvalidInput, match="outside the sheet"):
        b.pinch(700.0, 290.0)
    with pytest.raises(InvalidInput, match="non-finite"):
        b.move_pinch(float("nan"), 0.0, 0.0)


def test_walls_reflect():
    cfg = SheetConfig(relax_passes=0, gravity=0.0, clip="corners")
    b = SpringBackend(cfg)
    v = 12 * 25
    b.pos[v, 0] = b.prev[v, 0] = -5.0  # 6 units beyond the wall at x = 1
    b.update()
    # reflected to 7, then the Verlet step carries the velocity 7 - (-5) that the reflection created
    assert b.pos[v, 0] == pytest.approx(7.0 + 0.99 * 12.0)


@pytest.mark.parametrize("pinned_velocity", [True, False])
@pytest.mark.parametrize("cut_pinned", [True, False])
@pytest.mark.parametrize("variation", ["fixed", "seeded"])
def test_kernel_matches_the_per_vertex_python_rules(pinned_velocity, cut_pinned, variation):
    """The kernel follows the rules line by line: in the reference order ("fixed", bit for bit the
    row-by-row order through the anti-diagonal sweep) and in the seed's drawn spring order ("seeded")."""
    cfg = SheetConfig(rows=6, cols=7, noise_sigma=0.5, pinned_velocity=pinned_velocity, cut_pinned=cut_pinned,
                      variation=variation)
    b = SpringBackend(cfg)
    b.reset(3)
    rng = np.random.default_rng(1)
    b.pos += rng.normal(0, 3, b.pos.shape)
    b.pos[b.clipped] = b.rest[b.clipped]
    b.pinch(290.0, 242.0)
    assert b.move_pinch(4.0, -3.0, 2.0)  # a held patch with a velocity of its own (pinned_velocity)
    ref = {k: getattr(b, k).copy() for k in ("pos", "prev", "alive", "cut", "own")}
    ref["rest"], ref["fixed"] = b._rest.copy(), b.fixed.copy()
    order = None if b.order is None else [divmod(int(code), 2) for code in b.order]
    assert (order is None) == (variation == "fixed")
    noise_rng = np.random.default_rng(3)
    for k in range(30):
        scissors = (450.0, 434.0) if k < 15 else (290.0, 242.0) if k < 22 else (130.0, 50.0)  # then pinch, clips
        b.set_scissors(*scissors)
        b.update()
        noise = noise_rng.normal(0.0, cfg.noise_sigma, b.pos.shape)
        python_update(ref["pos"], ref["prev"], ref["fixed"], ref["alive"], ref["cut"], ref["own"], ref["rest"],
                      cfg, scissors, noise, order=order)
    np.testing.assert_allclose(b.pos, ref["pos"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(b.own, ref["own"])
    np.testing.assert_array_equal(b.alive, ref["alive"])
    assert b.cut.any()
    assert (b.cut & b.fixed).any() == cut_pinned  # held vertices are cut under the 2017 rule only


def test_same_seed_same_trajectory_bit_for_bit():
    cfg = SheetConfig(noise_sigma=1.0)

    def run(seed):
        b = make_backend("spring", cfg)
        b.reset(seed)
        b.settle()
        b.pinch(300.0, 400.0)
        b.set_scissors(200.0, 300.0)
        for k in range(40):
            b.move_pinch(0.0, 1.0, 0.0)
            b.set_scissors(200.0 + 2 * k, 300.0)
            b.update()
        return b.state().positions

    np.testing.assert_array_equal(run(7), run(7))
    assert not np.array_equal(run(7), run(8))


def test_settle_cache_gives_identical_sheets():
    a, b = settled(), settled()
    np.testing.assert_array_equal(a.state().positions, b.state().positions)
    a.pos[:] = 0  # the cache holds copies
    c = settled()
    np.testing.assert_array_equal(b.state().positions, c.state().positions)


def test_resolution_parameter_keeps_the_sheet_span():
    b = settled(SheetConfig(rows=10, cols=12))
    s = b.state()
    assert s.rest[:, 0].max() == 530 and s.rest[:, 1].max() == 530 and s.rest.shape == (120, 3)
    assert np.isfinite(s.positions).all()


def test_invalid_resolution_is_a_clear_error():
    with pytest.raises(InvalidInput, match="--rows 1"):
        SheetConfig(rows=1)
