"""The MuJoCo springs' calibration (models/gauze/calibration.json) holds against the `spring` sheet."""

from __future__ import annotations

import pytest

from benchmark.core.config import SheetConfig
from benchmark.experiments.axes import AXES
from benchmark.physics.mujoco_calibration import RESOLUTIONS, mujoco_sag, spring_sag
from benchmark.physics.mujoco_model import MujocoOptions, calibrated_impedance, load_calibration


def test_calibration_covers_the_resolution_study():
    assert tuple(AXES["resolution"][1]) == RESOLUTIONS
    assert sorted(int(n) for n in load_calibration()["resolutions"]) == list(RESOLUTIONS)
    assert MujocoOptions().edge_impedance(SheetConfig()) == (calibrated_impedance(SheetConfig()),) * 2 + (0.001,)


@pytest.mark.parametrize("n", RESOLUTIONS)
def test_settled_sag_matches_the_spring_sheet(n):
    """Depth of the lowest vertex: within 2 % of the spring sheet's equilibrium at 25 x 25, 5 % elsewhere."""
    config = SheetConfig(rows=n, cols=n)
    reference, _ = spring_sag(config)
    sag, _ = mujoco_sag(config)
    assert sag == pytest.approx(reference, rel=0.02 if n == 25 else 0.05)
