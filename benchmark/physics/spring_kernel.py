"""Compiled update of the 2017 spring mesh (numba).

One call of :func:`step` is one update of docs/simulator.md (section 2): constraint
relaxation, walls, cut test + Verlet step, removal of spring-less vertices and
process noise. Arrays are modified in place.

The mesh is row-major with ``cols`` columns. Vertex ``v`` owns at most two
springs, stored in column ``s`` of the (N, 2) arrays ``own`` (still present)
and ``rest`` (rest length): ``s = 0`` joins it to its upper neighbour
``v - cols``, ``s = 1`` to its left neighbour ``v - 1``.

Relaxation order. The reference order is sequential (vertices row by row,
upper spring then left spring). A spring of row r, column j only shares
vertices with springs of rows r - 1..r + 1 and columns j - 1..j + 1, so
sweeping anti-diagonals ``t = j + 2 r`` visits every spring after all the
springs it depends on in the reference order and before all that depend on
it: the floating-point operations, and so the results, are identical bit for
bit, while the springs of one sweep are independent and overlap in the CPU.

Seeded order (the default, ``SheetConfig.variation = "seeded"``). The 2017 code
resolved its springs in the iteration order of a Python set, which differs from
run to run, so identical runs scored differently. :func:`relax_ordered` resolves
the springs in a given permutation instead (``order``: spring codes ``2 v + s``),
which the backend draws from the episode seed (and turns into each spring's ends once,
:func:`spring_ends`): repeats differ as the 2017 runs did, and the same seed replays the same episode.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OK, NON_FINITE = 0, 1


@njit(cache=True, fastmath={"contract"})
def relax(pos, free, own, rest, rows, cols, passes, elasticity, tear_length):
    """Gauss-Seidel constraint passes; a spring longer than ``tear_length`` tears (own -> False).

    ``free`` is (N,) float64, 1.0 for a movable vertex and 0.0 for a clipped
    or pinched one, so that the correction needs no branch.
    """
    tear2 = tear_length * tear_length
    half_e = 0.5 * elasticity
    for _ in range(passes):
        for t in range(cols + 2 * (rows - 1)):
            for r in range(max(0, (t - cols + 2) // 2), min(rows - 1, t // 2) + 1):
                a = r * cols + t - 2 * r
                for s in range(2):
                    if not own[a, s]:
                        continue
                    b = a - cols + s * (cols - 1)
                    dx = pos[a, 0] - pos[b, 0]
                    dy = pos[a, 1] - pos[b, 1]
                    dz = pos[a, 2] - pos[b, 2]
                    length2 = dx * dx + dy * dy + dz * dz
                    if length2 > tear2:
                        own[a, s] = False
                    elif length2 > 0.0:
                        length = math.sqrt(length2)
                        f = (rest[a, s] - length) / length * half_e
                        fa = f * free[a]
                        fb = f * free[b]
                        pos[a, 0] += dx * fa
                        pos[a, 1] += dy * fa
                        pos[a, 2] += dz * fa
                        pos[b, 0] -= dx * fb
                        pos[b, 1] -= dy * fb
                        pos[b, 2] -= dz * fb


@njit(cache=True, fastmath={"contract"})
def relax_ordered(pos, free, own, rest, ends, passes, elasticity, tear_length):
    """As :func:`relax`, the springs resolved in a given order: ``ends`` (3, K) int64 holds, per spring in that
    order, its vertex ``a``, its other end ``b`` and its column ``s`` in ``own`` (:func:`spring_ends`).

    ``pos`` (3 N,), ``own`` and ``rest`` (2 N,) are the flat views of the (N, 3) and (N, 2) arrays: the same
    operations in the same order as the 2-D indexing, about 10 % faster.
    """
    tear2 = tear_length * tear_length
    half_e = 0.5 * elasticity
    for _ in range(passes):
        for i in range(ends.shape[1]):
            a = ends[0, i]
            o = 2 * a + ends[2, i]
            if not own[o]:
                continue
            b = ends[1, i]
            a3 = 3 * a
            b3 = 3 * b
            dx = pos[a3] - pos[b3]
            dy = pos[a3 + 1] - pos[b3 + 1]
            dz = pos[a3 + 2] - pos[b3 + 2]
            length2 = dx * dx + dy * dy + dz * dz
            if length2 > tear2:
                own[o] = False
            elif length2 > 0.0:
                length = math.sqrt(length2)
                f = (rest[o] - length) / length * half_e
                fa = f * free[a]
                fb = f * free[b]
                pos[a3] += dx * fa
                pos[a3 + 1] += dy * fa
                pos[a3 + 2] += dz * fa
                pos[b3] -= dx * fb
                pos[b3 + 1] -= dy * fb
                pos[b3 + 2] -= dz * fb


def spring_ends(order, cols):
    """(3, K) int64 [a, b, s] of spring codes ``order`` (K,) ``2 a + s``: ``b`` is a's upper (s = 0) or left
    (s = 1) neighbour in a row-major mesh of ``cols`` columns."""
    a = order >> 1
    s = order & 1
    return np.stack([a, a - cols + s * (cols - 1), s]).astype(np.int64)


@njit(cache=True)
def _walls(pos, fixed, wall_lo, wall_hi):
    """Reflect every coordinate that left [wall_lo, wall_hi] back inside."""
    for v in range(pos.shape[0]):
        if fixed[v]:
            continue
        for k in range(3):
            if pos[v, k] < wall_lo[k]:
                pos[v, k] = 2.0 * wall_lo[k] - pos[v, k]
            elif pos[v, k] > wall_hi[k]:
                pos[v, k] = 2.0 * wall_hi[k] - pos[v, k]


@njit(cache=True)
def _cut_vertex(v, own, cols, cut_all):
    """Remove the springs vertex v owns; with ``cut_all`` also those its neighbours own towards it."""
    own[v, 0] = False
    own[v, 1] = False
    if cut_all:
        if v + cols < own.shape[0]:
            own[v + cols, 0] = False
        if (v + 1) % cols != 0:
            own[v + 1, 1] = False


@njit(cache=True)
def _integrate(pos, prev, fixed, alive, cut, own, cols, damping, force_x, force_y, half_g_dt2,
               scissors_on, sx, sy, cut_radius2, cut_all, cut_pinned, pinned_velocity):
    """Cut test then Verlet step of every vertex still in the sheet.

    A held vertex (clipped or pinched) is cut only with ``cut_pinned`` and, with ``pinned_velocity``,
    takes the Verlet step in x and y alone (no force, no gravity): it keeps the velocity a pinch
    command gave it. A clipped vertex never moves (its previous position is its position).
    """
    for v in range(pos.shape[0]):
        if not alive[v] or (fixed[v] and not cut_pinned and not pinned_velocity):
            continue
        if scissors_on and (cut_pinned or not fixed[v]):
            ex = pos[v, 0] - sx
            ey = pos[v, 1] - sy
            if ex * ex + ey * ey < cut_radius2:
                cut[v] = True
                _cut_vertex(v, own, cols, cut_all)
        if fixed[v]:
            if pinned_velocity:
                vx = pos[v, 0] - prev[v, 0]
                vy = pos[v, 1] - prev[v, 1]
                prev[v, 0] = pos[v, 0]
                prev[v, 1] = pos[v, 1]
                prev[v, 2] = pos[v, 2]
                pos[v, 0] += damping * vx
                pos[v, 1] += damping * vy
            continue
        vx = pos[v, 0] - prev[v, 0]
        vy = pos[v, 1] - prev[v, 1]
        prev[v, 0] = pos[v, 0]
        prev[v, 1] = pos[v, 1]
        prev[v, 2] = pos[v, 2]
        pos[v, 0] += damping * vx + force_x
        pos[v, 1] += damping * vy + force_y
        pos[v, 2] += half_g_dt2


@njit(cache=True)
def _remove_and_perturb(pos, fixed, alive, own, noise):
    """Remove vertices that own no spring; add process noise; report non-finite positions."""
    status = OK
    add_noise = noise.shape[0] == pos.shape[0]
    for v in range(pos.shape[0]):
        if alive[v] and not own[v, 0] and not own[v, 1]:
            alive[v] = False
        if add_noise and alive[v] and not fixed[v]:
            for k in range(3):
                pos[v, k] += noise[v, k]
        for k in range(3):
            if not math.isfinite(pos[v, k]):
                status = NON_FINITE
    return status


@njit(cache=True)
def step(pos, prev, fixed, free, alive, cut, own, rest, ints, floats, scissors_on, cut_all, noise,
         cut_pinned=True, pinned_velocity=True, ends=None):
    """Advance the mesh by one update in place; return OK or NON_FINITE.

    Args:
        pos, prev: (N, 3) float64, current and previous positions (sim units).
        fixed: (N,) bool, clipped or pinched (not moved by springs, no gravity); ``free`` = 1 - fixed as float64.
        alive, cut: (N,) bool, updated in place.
        own, rest: (N, 2) spring flags (updated in place) and rest lengths.
        ints: int64 [rows, cols, relax_passes].
        floats: float64 [elasticity, tear_length, damping, (Fx/2) dt^2, (Fy/2) dt^2, (g/2) dt^2,
            scissors x, scissors y, cut_radius^2, wall_lo x3, wall_hi x3].
        noise: (N, 3) float64 added to free alive vertices, or a (0, 3) array for none.
        cut_pinned: the scissors cut held vertices too (2017).
        pinned_velocity: held vertices keep their x, y velocity (2017).
        ends: (3, K) int64 :func:`spring_ends` of the spring codes in the order to resolve them, or None for
            the reference (row by row) order.
    """
    rows, cols, passes = ints[0], ints[1], ints[2]
    if ends is None:
        relax(pos, free, own, rest, rows, cols, passes, floats[0], floats[1])
    else:
        relax_ordered(pos.reshape(-1), free, own.reshape(-1), rest.reshape(-1), ends, passes, floats[0], floats[1])
    _walls(pos, fixed, floats[9:12], floats[12:15])
    _integrate(pos, prev, fixed, alive, cut, own, cols, floats[2], floats[3], floats[4], floats[5],
               scissors_on, floats[6], floats[7], floats[8], cut_all, cut_pinned, pinned_velocity)
    return _remove_and_perturb(pos, fixed, alive, own, noise)
