"""A per-vertex pure-Python statement of the 2017 update rules, used to check the numba kernel.

Deliberately naive: it follows docs/simulator.md line by line, in the
sequential spring order (vertices row by row, upper spring then left spring).
"""

from __future__ import annotations

import math


def python_update(pos, prev, fixed, alive, cut, own, rest, cfg, scissors, noise=None, order=None):
    """One update in place on lists/arrays; ``own``/``rest`` are (N, 2) [upper, left].

    ``order``: the springs as (vertex, 0 upper | 1 left) pairs in the order to resolve them
    (default: row by row, upper then left).
    """
    rows, cols = cfg.rows, cfg.cols
    n = rows * cols
    tear = cfg.tear_length_at
    if order is None:
        order = [(v, s) for v in range(n) for s in (0, 1)]
    for _ in range(cfg.relax_passes):
        for v, s in order:
            b = v - cols if s == 0 else v - 1
            if not own[v][s]:
                continue
            d = [pos[v][k] - pos[b][k] for k in range(3)]
            length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            if length * length > tear * tear:
                own[v][s] = False
                continue
            if length == 0:
                continue
            f = (rest[v][s] - length) / length * (0.5 * cfg.elasticity)
            for k in range(3):
                if not fixed[v]:
                    pos[v][k] += d[k] * (f * 1.0)
                if not fixed[b]:
                    pos[b][k] -= d[k] * (f * 1.0)
    for v in range(n):
        if fixed[v]:
            continue
        for k in range(3):
            lo, hi = cfg.wall_lo[k], cfg.wall_hi[k]
            if pos[v][k] < lo:
                pos[v][k] = 2 * lo - pos[v][k]
            elif pos[v][k] > hi:
                pos[v][k] = 2 * hi - pos[v][k]
    r2 = cfg.cut_radius_at**2
    for v in range(n):
        if not alive[v]:
            continue
        near = scissors is not None and (pos[v][0] - scissors[0]) ** 2 + (pos[v][1] - scissors[1]) ** 2 < r2
        if near and (cfg.cut_pinned or not fixed[v]):
            cut[v] = True
            own[v][0] = own[v][1] = False
        if fixed[v]:  # held: no springs, no gravity; with pinned_velocity the x, y Verlet step
            if cfg.pinned_velocity:
                vx, vy = pos[v][0] - prev[v][0], pos[v][1] - prev[v][1]
                prev[v][:] = pos[v][:]
                pos[v][0] += cfg.damping * vx
                pos[v][1] += cfg.damping * vy
            continue
        vx, vy = pos[v][0] - prev[v][0], pos[v][1] - prev[v][1]
        prev[v][:] = pos[v][:]
        pos[v][0] += cfg.damping * vx
        pos[v][1] += cfg.damping * vy
        pos[v][2] += 0.5 * cfg.gravity * cfg.dt**2
    for v in range(n):
        if alive[v] and not own[v][0] and not own[v][1]:
            alive[v] = False
        if noise is not None and alive[v] and not fixed[v]:
            for k in range(3):
                pos[v][k] += noise[v][k]
