"""The MuJoCo gauze models: checked-in scenes step cleanly, the generator builds every variant."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput
from benchmark.physics.base import clip_mask, rest_grid
from benchmark.physics.mujoco_layout import build_layout
from benchmark.physics.mujoco_model import (
    GAUZE_FILE,
    MODEL_DIR,
    PINCH_BODY,
    SCALE,
    SCENE_FILE,
    compile_model,
    gauze_xml,
    scene_xml,
)

MODELS_ROOT = MODEL_DIR.parent
SCENES = sorted(MODELS_ROOT.rglob("scene*.xml"))


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(data.warning) if w.number}


def _grab_centre(model: mujoco.MjModel, data: mujoco.MjData, mocap: int, radius: float) -> int:
    """Switch on the pinch connects of the free vertices within ``radius`` metres of the sheet centre."""
    mujoco.mj_forward(model, data)
    centre = data.mocap_pos[mocap].copy()
    grabbed = 0
    for eq in range(model.neq):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, eq) or ""
        if not name.startswith("pinch_"):
            continue
        xpos = data.xpos[model.eq_obj1id[eq]]
        if np.linalg.norm(xpos[:2] - centre[:2]) < radius:
            model.eq_data[eq, :3] = 0.0
            model.eq_data[eq, 3:6] = xpos - centre
            data.eq_active[eq] = 1
            grabbed += 1
    return grabbed


@pytest.mark.parametrize("path", SCENES, ids=[str(p.relative_to(MODELS_ROOT)) for p in SCENES])
def test_scene_steps_two_seconds_with_random_pinch_moves(path: Path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mocap = model.body_mocapid[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PINCH_BODY)]
    assert _grab_centre(model, data, mocap, radius=40 * SCALE) > 0
    home = data.mocap_pos[mocap].copy()
    rng = np.random.default_rng(0)
    steps_per_move = round(0.016 / model.opt.timestep)
    moves = np.vstack([np.eye(3), -np.eye(3)]) * SCALE  # one sim unit along +-x, +-y, +-z
    for step in range(round(2.0 / model.opt.timestep)):
        if step % steps_per_move == 0:
            target = data.mocap_pos[mocap] + moves[rng.integers(len(moves))]
            if np.linalg.norm(target - home) <= 50 * SCALE:
                data.mocap_pos[mocap] = target
        mujoco.mj_step(model, data)
    assert data.time == pytest.approx(2.0)
    assert _warnings(data) == {}
    assert np.isfinite(data.qpos).all()
    assert np.linalg.norm(data.mocap_pos[mocap] - home) > 0  # the pinch did move


def test_checked_in_models_are_the_generator_output():
    config = SheetConfig()
    assert (MODEL_DIR / GAUZE_FILE).read_text() == gauze_xml(config)
    assert (MODEL_DIR / SCENE_FILE).read_text() == scene_xml(config)
    assert (MODEL_DIR / "README.md").is_file()


@pytest.mark.parametrize(
    "rows, cols, clip", [(10, 10, "edges"), (50, 50, "edges"), (25, 25, "corners"), (7, 12, "edges"), (3, 3, "corners")]
)
def test_generator_builds_resolutions_and_clip_rules(rows, cols, clip):
    config = SheetConfig(rows=rows, cols=cols, clip=clip)
    model = compile_model(config)
    layout = build_layout(model, config)
    clipped = clip_mask(config)
    assert model.nflexvert == rows * cols
    assert np.array_equal(~layout.free, clipped)
    assert model.nv == 3 * int((~clipped).sum())
    assert np.allclose(layout.base, rest_grid(config), atol=1e-9)
    assert model.opt.gravity[2] == pytest.approx(config.gravity * SCALE)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=25)
    assert _warnings(data) == {}
    assert np.all(data.qpos[layout.qpos_index[:, 2]] < 0)  # every free vertex falls under gravity


def test_generator_follows_gravity_of_the_config():
    model = compile_model(SheetConfig(gravity=-1000.0))
    assert model.opt.gravity[2] == pytest.approx(-1000.0 * SCALE)


@pytest.mark.parametrize("rows", [2, 150])
def test_resolution_the_model_cannot_build_is_invalid_input(rows):
    with pytest.raises(InvalidInput) as err:
        compile_model(SheetConfig(rows=rows, cols=rows))
    assert "\n" not in str(err.value) and "rows" in str(err.value)
