"""The `mujoco` backend: protocol semantics, clips, pinch, the cut test, determinism, errors, speed."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput, SimulationUnstable
from benchmark.physics import make_backend
from benchmark.physics import mujoco_backend as mb
from benchmark.physics.base import Backend, rest_grid
from benchmark.physics.mujoco_backend import MujocoBackend
from tests.mujoco_sheet import CUT_ROW, MID, OLD, cut_across, gap, no_warnings, pull, settled


def test_is_a_backend_with_the_protocol_state():
    backend = make_backend("mujoco")
    assert isinstance(backend, Backend) and backend.name == "mujoco"
    state = backend.state()
    assert state.positions.shape == state.rest.shape == (625, 3)
    assert np.allclose(state.positions, rest_grid(backend.config), atol=1e-9)
    assert state.alive.all() and not state.cut.any() and not state.pinched.any()
    assert state.clipped.sum() == 50 and state.updates == 0 and state.time == 0.0


def test_settled_sheet_sags_like_the_2017_sheet_and_stays_clean():
    backend = settled()
    state = backend.state()
    assert state.updates == 200 and state.time == pytest.approx(3.2)
    centre = state.grid(state.positions)[12, 12]
    assert -120.0 < centre[2] < -30.0  # the 2017 sheet sags 60-76 units at its centre
    assert np.allclose(centre[:2], MID, atol=1.0)
    assert no_warnings(backend)


def test_gravity_of_the_config_is_used():
    flat = settled(gravity=0.0, variation="fixed").state()
    assert np.abs(flat.positions - flat.rest).max() < 1e-9


@pytest.mark.parametrize("clip", ["edges", "corners"])
def test_clipped_vertices_stay_put(clip):
    backend = settled(clip=clip)
    backend.pinch(200.0, 380.0)
    for k in range(60):
        backend.set_scissors(60.0 + 7.0 * k, 250.0)
        backend.move_pinch(0.5, 0.5, 0.3)
        backend.update()
    state = backend.state()
    assert np.array_equal(state.positions[state.clipped], state.rest[state.clipped])
    assert state.cut.any()
    assert no_warnings(backend)


def test_pinched_region_follows_the_mocap():
    backend = settled(**OLD)  # no drift: the patch ends exactly 30 units away
    grabbed = backend.pinch(MID, 400.0)
    assert 5 <= grabbed <= 12  # about pi * 31.6^2 / 20^2 vertices
    start = backend.state().positions[backend.pinched]
    pull(backend, dy=1.0, moves=30, hold=10)
    state = backend.state()
    assert np.allclose(backend.pinch_displacement(), [0.0, 30.0, 0.0])
    assert np.abs(state.positions[state.pinched] - (start + [0.0, 30.0, 0.0])).max() < 0.5
    backend.release()
    assert not backend.state().pinched.any() and not backend.pinch_displacement().any()


@pytest.mark.parametrize("cut_rule", ["owned", "all"])
def test_cut_across_the_sheet_lets_the_halves_separate(cut_rule):
    """THE CUT TEST: a full cut between the clipped edges, then a pull away from it."""
    gaps = {}
    for cut in (True, False):
        backend = settled(cut_rule=cut_rule)
        backend.pinch(MID, 410.0)
        if cut:
            cut_across(backend)
        else:
            for _ in range(100):
                backend.update()
        pull(backend, dy=1.0)
        gaps[cut] = gap(backend)
        assert no_warnings(backend)
    rest = 40.0
    assert gaps[False] < 1.2 * rest  # uncut: keeps its spacing
    assert gaps[True] > 3.0 * rest  # cut: the halves separate


@pytest.mark.parametrize("cut_rule", ["owned", "all"])
def test_cut_removes_every_link_across_the_line_and_its_drawing(cut_rule):
    backend = settled(cut_rule=cut_rule)
    cut_across(backend)
    state = backend.state()
    cut_rows = np.flatnonzero(state.grid(state.cut).any(axis=1))
    assert np.array_equal(cut_rows, [CUT_ROW]) and state.grid(state.cut)[CUT_ROW].all()
    assert not (state.alive & state.cut).any()
    layout, intact = backend.layout, backend.intact
    edges = layout.edges[intact & ~layout.diagonal]
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(625, 625))
    _, label = connected_components(graph, directed=False)
    assert not np.intersect1d(label[:25], label[-25:]).size  # no intact path from the first row to the last
    span = slice(layout.edge_adr, layout.edge_adr + layout.n_edges)
    assert backend.model.flexedge_rigid[span][~intact | layout.diagonal].all()  # only intact springs constrain
    between_clips = state.clipped[layout.edges].all(axis=1)  # never move, so MuJoCo compiles them rigid
    assert not backend.model.flexedge_rigid[span][intact & ~layout.diagonal & ~between_clips].any()
    elem = backend.model.flex_elem.reshape(-1, 3)
    drawn = (elem[:, 0] != elem[:, 1]) | (elem[:, 1] != elem[:, 2])
    assert intact[layout.elem_edges[drawn]].all()  # no drawn triangle has a removed edge
    assert not drawn[~intact[layout.elem_edges].all(axis=1)].any()
    if cut_rule == "all":
        flex_cut = layout.flex_vert[np.flatnonzero(state.cut)]
        assert not np.isin(elem[drawn], flex_cut).any()  # nothing of a cut vertex is drawn


def _episode(config: SheetConfig, seed: int) -> np.ndarray:
    backend = MujocoBackend(config)
    backend.reset(seed)
    backend.settle()
    backend.pinch(MID, 400.0)
    for k in range(40):
        backend.set_scissors(100.0 + 5.0 * k, 250.0)
        backend.move_pinch(0.0, 1.0, 0.0)
        backend.update()
    return backend.state().positions


def test_same_seed_gives_identical_positions_bit_for_bit():
    config = SheetConfig()
    mb.MujocoBackend._settled_cache.clear()
    first = _episode(config, 3)  # settles for real
    second = _episode(config, 3)  # settles from the cache
    assert np.array_equal(first, second)
    noisy = SheetConfig(noise_sigma=0.5, settle_updates=20)
    assert np.array_equal(_episode(noisy, 7), _episode(noisy, 7))
    assert not np.array_equal(_episode(noisy, 7), _episode(noisy, 8))


def test_noise_moves_free_vertices_only():
    backend = MujocoBackend(SheetConfig(noise_sigma=1.0, gravity=0.0))
    backend.reset(1)
    backend.update()
    state = backend.state()
    moved = np.abs(state.positions - state.rest).max(axis=1) > 0
    assert np.array_equal(moved, ~state.clipped)


def test_move_past_the_displacement_limit_is_refused():
    backend = settled()
    assert not backend.move_pinch(1.0, 0.0, 0.0)  # nothing pinched
    backend.pinch(MID, MID)
    assert backend.move_pinch(0.0, 30.0, 0.0) and backend.move_pinch(0.0, 0.0, -40.0)  # norm exactly 50
    mocap = backend.data.mocap_pos[backend.layout.pinch_mocap].copy()
    assert not backend.move_pinch(0.0, 0.0, -0.1)
    assert not backend.move_pinch(0.0, 1.0, 0.0)
    assert np.array_equal(backend.pinch_displacement(), [0.0, 30.0, -40.0])
    assert np.array_equal(backend.data.mocap_pos[backend.layout.pinch_mocap], mocap)  # no motion
    assert backend.move_pinch(0.0, -1.0, 0.0)


@pytest.mark.parametrize(
    "call",
    [
        lambda b: b.pinch(600.0, MID),
        lambda b: b.pinch(float("nan"), MID),
        lambda b: b.move_pinch(float("inf"), 0.0, 0.0),
        lambda b: b.set_scissors(MID, float("nan")),
    ],
    ids=["pinch-off-sheet", "pinch-nan", "move-inf", "scissors-nan"],
)
def test_bad_input_is_one_line_invalid_input(call):
    backend = MujocoBackend()
    backend.pinch(MID, MID)
    with pytest.raises(InvalidInput) as err:
        call(backend)
    assert "\n" not in str(err.value)


def test_pinch_that_grabs_nothing_is_invalid_input():
    backend = MujocoBackend(SheetConfig(cut_rule="all"))
    backend.alive[:] = False  # a sheet with nothing left to hold
    with pytest.raises(InvalidInput, match="grabs no vertex"):
        backend.pinch(MID, MID)


@pytest.mark.parametrize("rows", [2, 150])
def test_resolution_the_model_cannot_build_is_invalid_input(rows):
    with pytest.raises(InvalidInput) as err:
        MujocoBackend(SheetConfig(rows=rows))
    assert "\n" not in str(err.value)


def test_non_finite_state_raises_simulation_unstable(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to ./MUJOCO_LOG.TXT
    backend = MujocoBackend()
    backend.data.qpos[backend.layout.qpos_index[300, 2]] = np.nan
    with pytest.raises(SimulationUnstable, match="update 1"):
        backend.update()


def test_vertex_flying_away_raises_simulation_unstable(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    backend = MujocoBackend()
    backend.data.qpos[backend.layout.qpos_index[300, 0]] = 1.0  # m: 10^4 units, far beyond the walls
    with pytest.raises(SimulationUnstable, match="flew away"):
        backend.update()


def test_reset_restores_an_uncut_sheet():
    backend = settled()
    rigid0 = backend.model.flexedge_rigid.astype(bool)  # uint8 before MuJoCo 3.9, bool since
    assert rigid0[backend.layout.diagonal].all()
    assert (~rigid0).sum() == 2 * 25 * 24 - 2 * 24  # the 2017 springs, less those joining two clipped vertices
    cut_across(backend, updates=30)
    backend.reset(0)
    state = backend.state()
    assert state.alive.all() and not state.cut.any() and backend.intact.all()
    assert np.allclose(state.positions, state.rest, atol=1e-9)
    backend.settle()
    assert np.array_equal(backend.model.flexedge_rigid, rigid0)


def test_a_whole_cut_raises_no_warning():
    """Settle (cached or not) + 150 cut updates of the 25 x 25 sheet (timed by benchmark.perf, not here)."""
    backend = settled()
    cut_across(backend, updates=150)
    assert no_warnings(backend)


def test_renders_top_and_oblique_views():
    backend = settled()
    cut_across(backend, updates=50)
    mujoco.mj_forward(backend.model, backend.data)
    with mujoco.Renderer(backend.model, 120, 160) as renderer:
        for camera in ("top", "oblique"):
            renderer.update_scene(backend.data, camera=camera)
            image = renderer.render()
            assert image.shape == (120, 160, 3) and image.std() > 5


# -- the corrected 2017 rules (docs/simulator.md, section 7) ---------------------------------------
