"""MJCF generator of the MuJoCo gauze: the cloth (``gauze.xml``) and its scene (``scene.xml``).

One template builds the model for every :class:`~benchmark.core.config.SheetConfig`
(resolution, clip rule, gravity), so ``models/gauze/*.xml`` are never edited by
hand: they are this module's output at the default configuration, rewritten by
``python -m benchmark.physics.mujoco_model`` (a test checks that they are up to
date). ``models/gauze/README.md`` explains every number below.

Units: MuJoCo runs in SI. One sim unit of the sheet frame is :data:`SCALE`
metres (0.1 mm), the world frame is the sheet frame scaled by it (same origin
and axes), so the default 480-unit sheet is a 48 mm gauze square.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from benchmark.core.config import REFERENCE_SPACING, SheetConfig
from benchmark.core.errors import InvalidInput

from .base import clip_mask

SCALE = 1e-4  # metres per sim unit: 1 unit = 0.1 mm
MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "gauze"
MAX_MUJOCO_RESOLUTION = 100  # rows and cols above this build but step too slowly to be useful
GAUZE_FILE, SCENE_FILE = "gauze.xml", "scene.xml"
INERTIA_BOX = REFERENCE_SPACING * SCALE  # m, side of each vertex's inertia box (sets its drag; see viscosity())
FLEX_NAME, PINCH_BODY, SCISSORS_BODY = "gauze", "pinch", "scissors"
CALIBRATION_FILE = MODEL_DIR / "calibration.json"  # written by `--calibrate` (mujoco_calibration.py)
DEFAULT_EDGE_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)  # MuJoCo's default solimp


@dataclass(frozen=True)
class MujocoOptions:
    """Solver and material settings of the MuJoCo gauze (see models/gauze/README.md for the why).

    Times in seconds, lengths in sim units unless the name says otherwise.
    """

    max_timestep: float = 0.008  # s; an update is the fewest equal MuJoCo steps of at most this (2 x 8 ms)
    integrator: str = "implicitfast"  # the medium's drag is integrated implicitly
    solver: str = "CG"  # equality-only problem: CG is 3x cheaper than Newton's sparse factorisation here
    iterations: int = 100
    # CG stops when the relative cost improvement falls below this. 1e-6 rather than 1e-8: 22 instead of 33
    # iterations per step while cutting and pulling, the sheet within 0.4 units of a 1e-10 solve over an
    # episode, the same scores (models/gauze/README.md)
    tolerance: float = 1e-6
    edge_timeconst: float | None = None  # solref of the springs; None: the stiffest allowed (2 x timestep)
    edge_solimp: tuple[float, ...] | None = None  # None: (d, d, 0.001), d calibrated per resolution (calibration.json)
    pinch_timeconst: float | None = None  # solref of the pinch connects; None: the stiffest allowed (2 x timestep)
    pinch_solimp: tuple[float, float, float] = (0.999, 0.9999, 0.001)  # near-hard: < 0.1 unit hold error
    pinch_dampratio: float = 0.7  # solref[1] of the pinch: < 1 shortens the lag behind a moving mocap (README)
    drag_rate: float = 40.0  # 1/s, Stokes drag / vertex mass: the sheet settles like the 2017 one in 200 updates
    areal_density: float = 0.025  # kg / m^2, surgical cotton gauze (20-40 g / m^2)
    radius: float = 1.0  # sim units, half-thickness of the flex (rendering and floor contact)

    def substeps(self, config: SheetConfig) -> int:
        """MuJoCo steps per update (4 at the default dt = 0.016 s)."""
        return max(1, math.ceil(config.dt / self.max_timestep - 1e-9))

    def timestep(self, config: SheetConfig) -> float:
        return config.dt / self.substeps(config)

    def edge_solref(self, config: SheetConfig) -> float:
        return self.edge_timeconst if self.edge_timeconst is not None else 2.0 * self.timestep(config)

    def pinch_solref(self, config: SheetConfig) -> float:
        return self.pinch_timeconst if self.pinch_timeconst is not None else 2.0 * self.timestep(config)

    def edge_impedance(self, config: SheetConfig) -> tuple[float, ...]:
        """solimp of the springs: the explicit one, else the calibrated constant impedance of this mesh."""
        if self.edge_solimp is not None:
            return self.edge_solimp
        d = calibrated_impedance(config)
        return (d, d, 0.001)

    def vertex_mass(self, config: SheetConfig) -> float:
        """kg per vertex (flexcomp spreads ``mass`` evenly over all points, clipped ones included)."""
        return self.areal_density * (config.span * SCALE) ** 2 / config.n_vertices

    def viscosity(self, config: SheetConfig) -> float:
        """Pa s of the medium giving ``drag_rate``: MuJoCo's inertia-box Stokes drag is 6 pi eta box per vertex."""
        return self.drag_rate * self.vertex_mass(config) / (6.0 * math.pi * INERTIA_BOX)


# The settings before the 2-step scheme and the per-resolution calibration (4 steps of 4 ms, springs solref
# 15.8 ms with MuJoCo's default solimp, calibrated at 25 x 25 only; solver tolerance 1e-8):
# `python -m benchmark.perf --baseline`.
BASELINE_OPTIONS = MujocoOptions(max_timestep=0.004, edge_timeconst=0.0158, edge_solimp=DEFAULT_EDGE_SOLIMP,
                                 pinch_timeconst=0.008, pinch_dampratio=1.0, tolerance=1e-8)

_CALIBRATION: dict | None = None


def load_calibration(path: Path = CALIBRATION_FILE) -> dict:
    """The stored calibration: {"resolutions": {"<n>": {"impedance": d, ...}}, ...} (see mujoco_calibration)."""
    global _CALIBRATION
    if path != CALIBRATION_FILE:
        return json.loads(path.read_text())
    if _CALIBRATION is None:
        _CALIBRATION = json.loads(path.read_text())
    return _CALIBRATION


def calibrated_impedance(config: SheetConfig) -> float:
    """The springs' impedance d fitted for this mesh: the stored value at rows = cols = n, else interpolated
    linearly in log(n) between the stored resolutions (n = sqrt(rows * cols), clamped to the stored range)."""
    table = load_calibration()["resolutions"]
    ns = sorted(int(k) for k in table)
    n = math.sqrt(config.rows * config.cols)
    if config.rows == config.cols and str(config.rows) in table:
        return float(table[str(config.rows)]["impedance"])
    logs = np.log(ns)
    values = [float(table[str(k)]["impedance"]) for k in ns]
    return float(np.interp(math.log(n), logs, values))


def sheet_center(config: SheetConfig) -> tuple[float, float]:
    """(x, y) of the sheet centre in the sheet frame, sim units."""
    mid = config.origin + 0.5 * config.span
    return mid, mid


def check_resolution(config: SheetConfig) -> None:
    """Raise InvalidInput for a mesh the MuJoCo model cannot build (or not usefully step)."""
    lo, hi = 3, MAX_MUJOCO_RESOLUTION
    for name in ("rows", "cols"):
        value = getattr(config, name)
        if not lo <= value <= hi:
            raise InvalidInput(f"invalid --{name} {value!r} for the mujoco backend; valid choices: integers {lo}..{hi}")


def _fmt(*values: float) -> str:
    return " ".join(f"{v + 0.0:.10g}" for v in values)  # + 0.0 turns -0.0 into 0


def _pins(config: SheetConfig) -> str:
    """flexcomp <pin> lines for the clip rule; grid coordinates are (col, row)."""
    last_c, last_r = config.cols - 1, config.rows - 1
    if config.clip == "edges":
        return (
            f'      <pin gridrange="0 0 {last_c} 0"/>  <!-- clip: first row, y = {config.sheet_min:g} -->\n'
            f'      <pin gridrange="0 {last_r} {last_c} {last_r}"/>  <!-- clip: last row, y = {config.sheet_max:g} -->\n'
        )
    return f'      <pin grid="0 0 {last_c} 0 0 {last_r} {last_c} {last_r}"/>  <!-- clip: the four corners -->\n'


def gauze_xml(config: SheetConfig, options: MujocoOptions = MujocoOptions()) -> str:
    """The cloth: one flexcomp grid, rows x cols, edge-length constraints, clipped vertices pinned."""
    cx, cy = sheet_center(config)
    mass = options.areal_density * (config.span * SCALE) ** 2
    spacing = _fmt(config.spacing_x * SCALE, config.spacing_y * SCALE, config.spacing_x * SCALE)
    return (
        f'<mujoco model="gauze">\n'
        f"  <!-- generated by benchmark/physics/mujoco_model.py for rows={config.rows} cols={config.cols} "
        f"clip={config.clip}; do not edit by hand -->\n"
        f"  <asset>\n"
        f'    <material name="gauze" rgba="0.93 0.92 0.86 1" specular="0.05" shininess="0.1"/>\n'
        f"  </asset>\n"
        f"  <worldbody>\n"
        f'    <flexcomp name="{FLEX_NAME}" type="grid" dim="2" count="{config.cols} {config.rows} 1"\n'
        f'              spacing="{spacing}" pos="{_fmt(cx * SCALE, cy * SCALE, 0.0)}"\n'
        f'              mass="{mass:.6g}" inertiabox="{INERTIA_BOX:.6g}" radius="{options.radius * SCALE:.6g}" '
        f'material="gauze">\n'
        f'      <edge equality="true" solref="{_fmt(options.edge_solref(config), 1.0)}" '
        f'solimp="{_fmt(*options.edge_impedance(config))}"/>\n'
        f'      <contact contype="1" conaffinity="1" condim="3" selfcollide="none"/>\n'
        f"{_pins(config)}"
        f"    </flexcomp>\n"
        f"  </worldbody>\n"
        f"</mujoco>\n"
    )


def body_name(config: SheetConfig, vertex: int) -> str:
    """Name flexcomp gives the body of sheet vertex ``vertex`` (row-major): points are numbered column-major."""
    row, col = divmod(vertex, config.cols)
    return f"{FLEX_NAME}_{col * config.rows + row}"


def pinch_eq_name(config: SheetConfig, vertex: int) -> str:
    row, col = divmod(vertex, config.cols)
    return f"pinch_r{row}_c{col}"


def _scene_head(config: SheetConfig, options: MujocoOptions) -> str:
    """<option>, <visual>, scene assets and the pinch defaults."""
    return (
        f'  <option timestep="{options.timestep(config):.10g}" gravity="{_fmt(0.0, 0.0, config.gravity * SCALE)}"\n'
        f'          integrator="{options.integrator}" solver="{options.solver}" iterations="{options.iterations}" '
        f'tolerance="{options.tolerance:g}"\n'
        f'          viscosity="{options.viscosity(config):.6g}" density="0" jacobian="sparse"/>\n'
        f"  <visual>\n"
        f'    <global offwidth="1280" offheight="960"/>\n'
        f'    <quality shadowsize="4096"/>\n'
        f'    <headlight ambient="0.3 0.3 0.3" diffuse="0.3 0.3 0.3" specular="0 0 0"/>\n'
        f"  </visual>\n"
        f"  <asset>\n"
        f'    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45" '
        f'width="256" height="256"/>\n'
        f'    <material name="table" texture="grid" texrepeat="8 8" reflectance="0.1"/>\n'
        f"  </asset>\n"
        f'  <default>\n    <default class="pinch">\n'
        f'      <equality active="false" solref="{_fmt(options.pinch_solref(config), options.pinch_dampratio)}" '
        f'solimp="{_fmt(*options.pinch_solimp)}"/>\n'
        f"    </default>\n  </default>\n"
    )


def _cameras(config: SheetConfig) -> str:
    """Camera "top" looks straight down on the whole sheet, "oblique" from the -y side, 30 degrees up."""
    cx, cy = sheet_center(config)
    top_h = 0.6 * config.span / math.tan(math.radians(22.5))
    pos = np.array([cx, cy - 1.6 * config.span, 1.1 * config.span])
    forward = np.array([cx, cy, -0.3 * config.span]) - pos
    z_axis = -forward / np.linalg.norm(forward)
    x_axis = np.array([1.0, 0.0, 0.0])
    y_axis = np.cross(z_axis, x_axis)
    return (
        f'    <camera name="top" pos="{_fmt(cx * SCALE, cy * SCALE, top_h * SCALE)}" fovy="45"/>\n'
        f'    <camera name="oblique" pos="{_fmt(*(pos * SCALE))}" xyaxes="{_fmt(*x_axis, *y_axis)}" fovy="45"/>\n'
    )


def _scene_world(config: SheetConfig) -> str:
    """Light, floor (at the 2017 lower z wall), cameras, and the pinch and scissors mocap bodies."""
    cx, cy = sheet_center(config)
    centre = _fmt(cx * SCALE, cy * SCALE, 0.0)
    size = _fmt(config.span * SCALE, config.span * SCALE, 0.01)
    return (
        f"  <worldbody>\n"
        f'    <light name="sun" directional="true" pos="{_fmt(cx * SCALE, cy * SCALE, 0.3)}" dir="0.2 0.3 -1" '
        f'diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1" castshadow="false"/>\n'
        f'    <geom name="floor" type="plane" pos="{_fmt(cx * SCALE, cy * SCALE, config.wall_lo[2] * SCALE)}" '
        f'size="{size}" material="table" contype="1" conaffinity="1"/>\n'
        f"{_cameras(config)}"
        f'    <body name="{PINCH_BODY}" mocap="true" pos="{centre}">\n'
        f'      <site name="{PINCH_BODY}" type="sphere" size="{config.pinch_radius_at * SCALE:.6g}" '
        f'rgba="0.2 0.45 1 0"/>  <!-- drawn (alpha > 0) while pinching -->\n'
        f"    </body>\n"
        f'    <body name="{SCISSORS_BODY}" mocap="true" pos="{centre}">\n'
        f'      <site name="{SCISSORS_BODY}" type="sphere" size="{config.cut_radius_at * SCALE:.6g}" '
        f'rgba="1 0.25 0.2 0.6"/>\n'
        f"    </body>\n"
        f"  </worldbody>\n"
    )


def scene_xml(config: SheetConfig, options: MujocoOptions = MujocoOptions(), gauze_file: str = GAUZE_FILE) -> str:
    """The scene around the included cloth; the pinch holds vertices through one connect per free vertex.

    The connects are inactive; the backend sets their anchors and switches on the grabbed ones at each pinch.
    """
    connects = "".join(
        f'    <connect class="pinch" name="{pinch_eq_name(config, v)}" body1="{body_name(config, v)}" '
        f'body2="{PINCH_BODY}" anchor="0 0 0"/>\n'
        for v in np.flatnonzero(~clip_mask(config))
    )
    return (
        f'<mujoco model="gauze scene">\n'
        f"  <!-- generated by benchmark/physics/mujoco_model.py; see README.md; do not edit by hand -->\n"
        f"{_scene_head(config, options)}"
        f'  <include file="{gauze_file}"/>\n'
        f"{_scene_world(config)}"
        f"  <equality>\n{connects}  </equality>\n"
        f"</mujoco>\n"
    )


def compile_model(config: SheetConfig, options: MujocoOptions = MujocoOptions()) -> mujoco.MjModel:
    """Compile the scene for ``config``; InvalidInput (one line) when MuJoCo cannot build it."""
    check_resolution(config)
    assets = {GAUZE_FILE: gauze_xml(config, options).encode()}
    try:
        return mujoco.MjModel.from_xml_string(scene_xml(config, options), assets=assets)
    except ValueError as err:
        detail = " ".join(str(err).split())
        raise InvalidInput(
            f"the mujoco backend cannot build rows={config.rows} cols={config.cols} clip={config.clip}: {detail}"
        ) from None


def write_models(directory: Path = MODEL_DIR, config: SheetConfig | None = None) -> list[Path]:
    """Write gauze.xml and scene.xml for ``config`` (default: the 2017 sheet) into ``directory``."""
    config = config or SheetConfig()
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in ((GAUZE_FILE, gauze_xml(config)), (SCENE_FILE, scene_xml(config))):
        path = directory / name
        tmp = path.with_suffix(".xml.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Regenerate models/gauze/{gauze,scene}.xml from SheetConfig.")
    parser.add_argument("--out", type=Path, default=MODEL_DIR, help="output folder (default: models/gauze)")
    parser.add_argument("--calibrate", action="store_true",
                        help="fit the springs on the spring sheet at every resolution of the resolution study and "
                             "write <out>/calibration.json (then regenerate the models with the new values)")
    args = parser.parse_args(argv)
    if args.calibrate:
        from .mujoco_calibration import calibrate, write  # it imports the backend, which imports us

        print(write(calibrate(), args.out / CALIBRATION_FILE.name))
        return
    for path in write_models(args.out):
        print(path)


if __name__ == "__main__":
    main()
