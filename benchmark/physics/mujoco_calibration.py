"""Calibration of the MuJoCo springs on the `spring` sheet, per resolution, as code.

``python -m benchmark.physics.mujoco_model --calibrate`` (or ``python -m
benchmark.physics.mujoco_calibration``) fits, at every resolution of the
resolution study, the springs' constant impedance d (``solimp="d d 0.001"``,
at the stiffest time constant the step allows) so that the settled MuJoCo
sheet sags as deep as the `spring` sheet at equilibrium, and writes the fitted
values with the sags they give into ``models/gauze/calibration.json``, which
:func:`~benchmark.physics.mujoco_model.calibrated_impedance` reads.

The sag is the depth of the lowest vertex, sim units. For a soft constraint at
rest MuJoCo gives a violation r = (1 - d) d (timeconst)^2 a0, so the depth grows
as (1 - d) falls; the fit is a secant search on log(sag) against log(1 - d).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from benchmark.core.config import SheetConfig

from .mujoco_backend import MujocoBackend
from .mujoco_model import CALIBRATION_FILE, MujocoOptions
from .spring import SpringBackend

RESOLUTIONS = (5, 10, 15, 20, 25, 30, 40, 50)  # the resolution study's meshes (experiments/axes.py)
TOLERANCE = 0.002  # relative sag error at which the fit stops
D_RANGE = (0.05, 0.99999)


def spring_sag(config: SheetConfig, chunk: int = 500, max_updates: int = 20000) -> tuple[float, np.ndarray]:
    """Equilibrium depth of the `spring` sheet (its 200-update settle is not yet at rest) and its z field:
    updates in chunks until the depth changes by less than 0.01 units over a chunk."""
    backend = SpringBackend(config)
    backend.reset(0)
    last = math.inf
    for _ in range(max_updates // chunk):
        for _ in range(chunk):
            backend.update()
        sag = -float(backend.positions()[:, 2].min())
        if abs(sag - last) < 0.01:
            break
        last = sag
    return sag, backend.positions()[:, 2]


def mujoco_sag(config: SheetConfig, impedance: float | None = None,
               options: MujocoOptions | None = None) -> tuple[float, np.ndarray]:
    """Depth of the settled MuJoCo sheet (``config.settle_updates``) and its z field, with the springs'
    impedance ``impedance`` (None: the stored calibration, or ``options`` as given)."""
    options = options or MujocoOptions()
    if impedance is not None:
        options = MujocoOptions(**{**options.__dict__, "edge_solimp": (impedance, impedance, 0.001)})
    backend = MujocoBackend(config, options)
    backend.reset(0)
    backend.settle()
    z = backend.positions()[:, 2]
    return -float(z.min()), z


def fit_impedance(config: SheetConfig, target: float, start: float = 0.95) -> tuple[float, float]:
    """(d, sag): the impedance whose settled sag is ``target`` within TOLERANCE (secant on logs)."""
    lo, hi = D_RANGE
    x0 = math.log(1.0 - start)
    y0 = math.log(mujoco_sag(config, start)[0] / target)
    x1 = x0 + (0.3 if y0 < 0 else -0.3)
    for _ in range(20):
        d = min(hi, max(lo, 1.0 - math.exp(x1)))
        sag = mujoco_sag(config, d)[0]
        y1 = math.log(sag / target)
        if abs(sag / target - 1.0) < TOLERANCE:
            return d, sag
        slope = (y1 - y0) / (x1 - x0) if x1 != x0 else 1.0
        x0, y0 = x1, y1
        x1 = x1 - y1 / (slope if abs(slope) > 1e-3 else 1.0)
        x1 = min(math.log(1.0 - lo), max(math.log(1.0 - hi), x1))
    raise RuntimeError(f"impedance fit did not converge at {config.rows}x{config.cols} (target {target:.2f})")


def calibrate(resolutions=RESOLUTIONS, log=print) -> dict:
    """Fit every resolution; returns the calibration table (what :func:`write` stores)."""
    options = MujocoOptions()
    table = {}
    start = 0.95
    for n in resolutions:
        config = SheetConfig(rows=n, cols=n)
        target, z_spring = spring_sag(config)
        d, sag = fit_impedance(config, target, start)
        z = mujoco_sag(config, d)[1]
        table[str(n)] = {"impedance": round(d, 6), "spring_sag": round(target, 3), "mujoco_sag": round(sag, 3),
                         "z_rms_diff": round(float(np.sqrt(np.mean((z - z_spring) ** 2))), 3)}
        log(f"{n}x{n}: d = {d:.6f}, sag {sag:.2f} (spring {target:.2f}), z RMS diff {table[str(n)]['z_rms_diff']}")
        start = d
    cfg = SheetConfig()
    return {
        "about": "springs' solimp (d, d, 0.001) per mesh rows = cols, fitted by "
                 "`python -m benchmark.physics.mujoco_model --calibrate` so that the settled MuJoCo sheet sags "
                 "as deep as the spring sheet at equilibrium (depth of the lowest vertex, sim units)",
        "scheme": {"max_timestep": options.max_timestep, "substeps": options.substeps(cfg),
                   "edge_timeconst": options.edge_solref(cfg), "settle_updates": cfg.settle_updates},
        "resolutions": table,
    }


def write(calibration: dict, path: Path = CALIBRATION_FILE) -> Path:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(calibration, indent=2) + "\n")
    tmp.replace(path)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Fit the MuJoCo springs on the spring sheet per resolution.")
    parser.add_argument("--out", type=Path, default=CALIBRATION_FILE, help="default: models/gauze/calibration.json")
    parser.add_argument("--resolutions", default=",".join(map(str, RESOLUTIONS)))
    args = parser.parse_args(argv)
    print(write(calibrate([int(n) for n in args.resolutions.split(",")]), args.out))


if __name__ == "__main__":
    main()
