"""The `mujoco` backend: the gauze as a MuJoCo flex (models/gauze/), cut at run time.

Physics: a flexcomp grid whose edges are soft length constraints (the 2017
springs as constraints), clipped vertices pinned to the world, a mocap pinch
holding the grabbed vertices through connect equalities, Stokes drag of the
medium for the 2017 sheet's quasi-static settling. Geometry in and out is in
the sheet frame (sim units); metres exist only inside, through
:data:`~benchmark.physics.mujoco_model.SCALE`. One :meth:`MujocoBackend.update`
is ``MujocoOptions.substeps(config)`` MuJoCo steps covering ``config.dt``: 2 steps of 8 ms
at the default dt = 0.016 s.

Cutting: MuJoCo has no cut, so a cut removes edges: each removed edge is marked
rigid in ``flexedge_rigid``, which drops its length constraint (and any
passive edge force) from the solver; per-edge, the rest of the flex is
untouched. Rule "all" removes every edge touching a cut vertex, rule "owned"
(the 2017 default) only the edges the vertex owns, i.e. those to neighbours
with a lower row-major index. A triangle that lost an edge is collapsed onto
one vertex in ``flex_elem`` so that no cut part of the mesh is drawn. With
``config.cut_pinned`` (2017) the scissors also cut clipped and pinched vertices.

Removal follows the `spring` rule exactly: at the end of each update a vertex
that owns no intact spring any more is removed (vertex (0, 0), which owns
none, at the first update), whatever its connectivity in MuJoCo; removed free
vertices carry their own weight (``xfrc_applied``), like the 2017 code's
removed vertices that are no longer integrated.

Pinch drift: with ``config.pinned_velocity`` (2017) a pinch command gives the
mocap a velocity equal to the move in x, y, which each update carries on,
decaying by ``config.damping``, until the next command.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput, NothingToPinch, SimulationUnstable

from .base import Backend, SheetState, check_on_sheet, clip_mask, rest_grid
from .mujoco_layout import SheetLayout, build_layout, owned_springs
from .mujoco_model import SCALE, MujocoOptions, compile_model

_MODEL_CACHE: dict[tuple[SheetConfig, MujocoOptions], tuple[mujoco.MjModel, SheetLayout]] = {}
PINCH_ALPHA = 0.35  # opacity of the pinch sphere while it holds the sheet
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
_FLAGS = ("intact", "cut", "alive")
# sim units per coordinate (x, y, z) of the seeded jitter: two seeded spring orders' settled 25 x 25 sheets differ
# by 0.56 units RMS in the plane and 0.16 in z (tools: see docs/simulator.md), i.e. 2 sigma_xy and sqrt(2) sigma_z
JITTER_SIGMA = np.array([0.28, 0.28, 0.11])
JITTER_STREAM = 0x5EED0
_WARNING_NAMES = {int(w): w.name for w in mujoco.mjtWarning.__members__.values() if w.name != "mjNWARNING"}


def _compiled(config: SheetConfig, options: MujocoOptions) -> tuple[mujoco.MjModel, SheetLayout]:
    """The compiled model and its layout for a config (noise does not change the model)."""
    key = (config.replace(noise_sigma=0.0), options)
    if key not in _MODEL_CACHE:
        model = compile_model(config, options)
        _MODEL_CACHE[key] = (model, build_layout(model, config))
    return _MODEL_CACHE[key]


def removal(alive: np.ndarray, own: np.ndarray) -> np.ndarray:
    """(N,) bool, the alive vertices that the `spring` rule removes: those owning no spring (``own`` (N, 2)).

    The rule of ``spring_kernel._remove_and_perturb``; a cut vertex has lost its owned springs under either
    cut rule, so it is removed by the same test.
    """
    return alive & ~own.any(axis=1)


class MujocoBackend(Backend):
    """MuJoCo flex gauze behind the Backend protocol; deterministic for a given seed.

    ``model`` and ``data`` are this instance's own MjModel / MjData (the model is
    edited at run time by cuts and pinches), exposed for rendering.
    """

    name = "mujoco"

    def __init__(self, config: SheetConfig | None = None, options: MujocoOptions | None = None):
        super().__init__(config)
        self.options = options or MujocoOptions()
        self._substeps = self.options.substeps(self.config)
        model, self.layout = _compiled(self.config, self.options)
        self.model = copy.copy(model)
        self.data = mujoco.MjData(self.model)
        self.rows, self.cols = self.config.rows, self.config.cols
        self.rest = rest_grid(self.config)
        self.clipped = clip_mask(self.config)
        span = slice(self.layout.edge_adr, self.layout.edge_adr + self.layout.n_edges)
        self._edge_span = span
        self._rigid0 = self.model.flexedge_rigid[span] | self.layout.diagonal  # only the 2017 springs constrain
        self._rgba0 = self.model.site_rgba[self.layout.scissors_site].copy()
        self._weight = self.layout.vertex_mass * -self.model.opt.gravity[2]  # N, per vertex
        lo = np.asarray(self.config.wall_lo) - self.config.span
        hi = np.asarray(self.config.wall_hi) + self.config.span
        self._bounds = (lo, hi)
        self._pinch_velocity = np.zeros(3)  # sim units per update, the drift of the pinch (2017 rule)
        free_flat = (np.flatnonzero(self.layout.free)[:, None] * 3 + np.arange(3)).ravel()
        self._free_flat, self._qpos_flat = free_flat, self.layout.qpos_index.ravel()
        self._springs = np.flatnonzero(~self.layout.diagonal)  # edge ids of the 2017 springs
        self._spring_ends = self.layout.edges[self._springs]
        self._tear2 = self.config.tear_length_at**2
        self._pos: np.ndarray | None = None  # positions cache, invalidated whenever qpos changes
        self.reset(0)

    # -- lifecycle -----------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        m, d, n = self.model, self.data, self.config.n_vertices
        mujoco.mj_resetData(m, d)
        self.intact = np.ones(self.layout.n_edges, dtype=bool)
        self.cut = np.zeros(n, dtype=bool)
        self.alive = np.ones(n, dtype=bool)
        self.pinched = np.zeros(n, dtype=bool)
        self.release()
        self.updates = 0
        self._pos = None
        self._springs_changed = True  # removal runs at the first update (vertex (0, 0) owns no spring)
        self._rng = np.random.default_rng(seed)
        self._seed = seed
        self._apply_edges()
        self._apply_alive()
        self.set_scissors(None, None)
        mujoco.mj_forward(m, d)

    def _settle_key(self):
        return (self.config, self.options)

    def settle(self) -> None:
        """The settle of :meth:`Backend.settle`, then (variation "seeded") the seed's jitter of the sheet.

        MuJoCo's solver is global, so no resolution order varies between runs; the stand-in for the
        2017 run-to-run variation is a seeded Gaussian offset of every free vertex of the settled sheet,
        :data:`JITTER_SIGMA` per coordinate: the spread by which two seeded spring orders' settled
        sheets differ (docs/simulator.md).
        """
        fresh = self.updates == 0 and not self.pinched.any()
        super().settle()
        if fresh and self.config.variation == "seeded":
            rng = np.random.default_rng(None if self._seed is None else [JITTER_STREAM, self._seed])
            jitter = rng.normal(0.0, 1.0, (self.config.n_vertices, 3)) * JITTER_SIGMA
            moved = self.alive & ~self.clipped
            self.data.qpos[self._free_dofs(moved)] += jitter[moved] * SCALE
            self._pos = None
            mujoco.mj_forward(self.model, self.data)

    def _snapshot(self) -> dict:
        state = np.empty(mujoco.mj_stateSize(self.model, _STATE_SPEC))
        mujoco.mj_getState(self.model, self.data, state, _STATE_SPEC)
        snap = {name: getattr(self, name).copy() for name in _FLAGS}
        snap.update(state=state, updates=self.updates, pinch_velocity=self._pinch_velocity.copy())
        return snap

    def _restore(self, snap: dict) -> None:
        mujoco.mj_setState(self.model, self.data, snap["state"], _STATE_SPEC)
        for name in _FLAGS:
            setattr(self, name, snap[name].copy())
        self.updates = int(snap["updates"])
        self._pinch_velocity = snap["pinch_velocity"].copy()
        self._pos = None
        self._springs_changed = True
        self._apply_edges()
        self._apply_alive()

    # -- geometry --------------------------------------------------------------------
    def positions(self) -> np.ndarray:
        """(N, 3) float64, current vertex positions in the sheet frame, sim units (a copy)."""
        return self._positions().copy()

    def _positions(self) -> np.ndarray:
        """The cached (N, 3) positions, read from qpos once after each change; callers must not modify it."""
        if self._pos is None:
            pos = self.layout.base.copy()
            flat = pos.reshape(-1)
            flat[self._free_flat] += self.data.qpos[self._qpos_flat] * (1.0 / SCALE)
            self._pos = pos
        return self._pos

    def _free_dofs(self, mask: np.ndarray) -> np.ndarray:
        """qvel addresses (K, 3) of the free vertices selected by a (N,) mask."""
        return self.layout.qpos_index[mask[self.layout.free]]

    # -- tensioning arm --------------------------------------------------------------
    def pinch(self, x: float, y: float) -> int:
        check_on_sheet(self.config, x, y, "pinch point")
        self.release()
        pos = self._positions()
        d2 = (pos[:, 0] - x) ** 2 + (pos[:, 1] - y) ** 2
        grabbed = (d2 < self.config.pinch_radius_at**2) & self.alive & ~self.clipped
        if not grabbed.any():
            raise NothingToPinch(
                f"pinch point ({x:g}, {y:g}) grabs no vertex of the sheet; valid: a point over the gauze"
            )
        anchor = np.array([x, y, pos[grabbed, 2].mean()])
        self.data.mocap_pos[self.layout.pinch_mocap] = anchor * SCALE
        eqs = self.layout.pinch_eq[grabbed]
        self.model.eq_data[eqs, 0:3] = 0.0  # on the vertex: its body origin
        self.model.eq_data[eqs, 3:6] = (pos[grabbed] - anchor) * SCALE  # on the pinch: where the vertex is now
        self.data.eq_active[eqs] = 1
        self.data.qvel[self._free_dofs(grabbed)] = 0.0
        self.model.site_rgba[self.layout.pinch_site, 3] = PINCH_ALPHA
        self.pinched = grabbed
        self._displacement = np.zeros(3)
        return int(grabbed.sum())

    def release(self) -> None:
        if self.pinched.any():
            self.data.eq_active[self.layout.pinch_eq[self.pinched]] = 0
            self.data.qvel[self._free_dofs(self.pinched)] = 0.0  # let go at rest, as the 2017 code does
        self.model.site_rgba[self.layout.pinch_site, 3] = 0.0
        self.pinched = np.zeros(self.config.n_vertices, dtype=bool)
        self._displacement = np.zeros(3)
        self._pinch_velocity = np.zeros(3)

    def _translate_pinch(self, move: np.ndarray) -> None:
        """Move the mocap by the command; with ``pinned_velocity`` the command becomes its x, y velocity.

        As on `spring` (previous position := current, then move): the drift of an earlier command stops,
        and this one carries on, ``damping * velocity`` per update (see :meth:`_drift`). No drift in z.
        """
        if self.config.pinned_velocity:
            self._pinch_velocity = np.array([move[0], move[1], 0.0])
        self.data.mocap_pos[self.layout.pinch_mocap] += move * SCALE

    def _drift(self) -> None:
        """Carry the pinch's velocity on: the `spring` Verlet step of a pinned vertex (x, y only)."""
        if self._pinch_velocity.any():
            self._pinch_velocity *= self.config.damping
            self.data.mocap_pos[self.layout.pinch_mocap] += self._pinch_velocity * SCALE

    def set_scissors(self, x: float | None, y: float | None) -> None:
        rgba = self.model.site_rgba[self.layout.scissors_site]
        if x is None or y is None:
            self._scissors = None
            rgba[3] = 0.0  # lifted: not drawn
            return
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InvalidInput(f"non-finite scissors position ({x!r}, {y!r}); valid: finite numbers")
        self._scissors = (float(x), float(y))
        pos = self._positions()
        nearest = np.argmin((pos[:, 0] - x) ** 2 + (pos[:, 1] - y) ** 2)
        self.data.mocap_pos[self.layout.scissors_mocap] = np.array([x, y, pos[nearest, 2]]) * SCALE
        rgba[:] = self._rgba0

    def update(self) -> None:
        """One update: scissors cut, pinch drift, ``substeps`` MuJoCo steps (config.dt in all), noise, tearing,
        removal, checks."""
        cfg = self.config
        if self._scissors is not None:
            self._cut_at(*self._scissors)
        self._drift()
        mujoco.mj_step(self.model, self.data, nstep=self._substeps)
        self._pos = None
        self.updates += 1
        if cfg.noise_sigma > 0:
            noise = self._rng.normal(0.0, cfg.noise_sigma, (cfg.n_vertices, 3))
            shaken = self.alive & ~self.clipped & ~self.pinched
            self.data.qpos[self._free_dofs(shaken)] += noise[shaken] * SCALE
        pos = self._positions()  # tearing, removal and the checks leave the positions as they are
        self._tear(pos)
        if self._springs_changed:
            self._remove()
        self._check(pos)

    def _cut_at(self, x: float, y: float) -> None:
        """Cut every alive vertex whose current xy lies within the cut radius of (x, y); held ones
        (clipped, pinched) only with ``config.cut_pinned``. A cut pinched vertex stays held by the pinch."""
        pos = self._positions()
        d2 = (pos[:, 0] - x) ** 2 + (pos[:, 1] - y) ** 2
        hit = (d2 < self.config.cut_radius_at**2) & self.alive
        if not self.config.cut_pinned:
            hit &= ~self.clipped & ~self.pinched
        if hit.any():
            self._cut(hit)

    def _cut(self, hit: np.ndarray) -> None:
        """Mark the (N,) ``hit`` vertices cut and remove their springs under ``config.cut_rule``."""
        self.cut |= hit
        edges = self.layout.edges
        if self.config.cut_rule == "all":
            lost = hit[edges[:, 0]] | hit[edges[:, 1]]
        else:
            lost = hit[self.layout.edge_owner]
        self.intact &= ~(lost & ~self.layout.diagonal)
        self._apply_edges()

    def _tear(self, pos: np.ndarray) -> None:
        """Remove edges stretched beyond the tear length (the 2017 springs' rule); ``pos`` (N, 3) sim units."""
        ends = self._spring_ends
        delta = pos[ends[:, 0]] - pos[ends[:, 1]]
        long = np.einsum("ij,ij->i", delta, delta) > self._tear2
        if long.any():
            torn = self._springs[long & self.intact[self._springs]]
            if torn.size:
                self.intact[torn] = False
                self._apply_edges()

    def _remove(self) -> None:
        """Remove every alive vertex that owns no intact spring (the `spring` rule, step 4 of an update)."""
        self._springs_changed = False
        died = removal(self.alive, owned_springs(self.layout, self.intact))
        if died.any():
            self.alive &= ~died
            self._apply_alive(died)

    def _apply_alive(self, died: np.ndarray | None = None) -> None:
        """Removed free vertices carry their own weight; those that just ``died`` stop (velocity zeroed)."""
        lay = self.layout
        dead_free = ~self.alive & lay.free
        self.data.xfrc_applied[:, 2] = 0.0
        self.data.xfrc_applied[lay.body[dead_free], 2] = self._weight[dead_free]
        if died is not None:
            died_free = died & lay.free
            if died_free.any():
                self.data.qvel[self._free_dofs(died_free)] = 0.0

    def _apply_edges(self) -> None:
        """Push the intact-spring mask into the model: constraints and drawn triangles.

        A diagonal counts as intact while the four springs of its cell are, so a triangle is drawn
        exactly while its whole cell is uncut.
        """
        m, lay = self.model, self.layout
        self._springs_changed = True
        self.intact[lay.diagonal_ids] = self.intact[lay.diagonal_cell].all(axis=1)
        m.flexedge_rigid[self._edge_span] = self._rigid0 | ~self.intact
        broken = ~self.intact[lay.elem_edges].all(axis=1)
        elem = lay.elem_verts.copy()
        elem[broken] = elem[broken, :1]  # collapse onto the first vertex: zero area, not drawn
        m.flex_elem[lay.elem_adr : lay.elem_adr + elem.size] = elem.ravel()

    def _check(self, pos: np.ndarray) -> None:
        """Raise SimulationUnstable on a MuJoCo warning, a non-finite state or a vertex that flew away."""
        lo, hi = self._bounds
        numbers = self.data.warning.number
        if not numbers.any() and (pos >= lo).all() and (pos <= hi).all():  # also False on NaN
            return
        warned = [f"{_WARNING_NAMES[i]} x{n}" for i, n in enumerate(numbers) if n > 0]
        where = f"mujoco backend unstable at update {self.updates}"
        if warned:
            raise SimulationUnstable(f"{where}: MuJoCo warning {', '.join(warned)}")
        if not np.isfinite(pos).all():
            raise SimulationUnstable(f"{where}: non-finite vertex positions")
        away = ((pos < lo) | (pos > hi)).any(axis=1)
        if away.any():
            v = int(np.flatnonzero(away)[0])
            raise SimulationUnstable(f"{where}: vertex {v} flew away to {np.round(pos[v], 1).tolist()}")

    def state(self) -> SheetState:
        return SheetState(
            rows=self.rows, cols=self.cols, rest=self.rest.copy(), positions=self._positions().copy(),
            alive=self.alive.copy(), cut=self.cut.copy(), clipped=self.clipped.copy(),
            pinched=self.pinched.copy(), time=self.updates * self.config.dt, updates=self.updates,
        )  # fmt: skip

    @property
    def time(self) -> float:
        return self.updates * self.config.dt
