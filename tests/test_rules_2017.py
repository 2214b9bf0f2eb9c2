"""The corrected 2017 rules, each on a case small enough to work out by hand (docs/simulator.md,
docs/episode.md, docs/methods.md), and the options that keep the earlier behaviour."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.analytic import Analytic, AnalyticSearch
from baselines.fixed import Fixed
from benchmark.core.config import SheetConfig
from benchmark.core.contours import make_contour
from benchmark.physics.spring import SpringBackend
from benchmark.tasks.episode import Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

DAMPING = 0.99


def settled(**options) -> SpringBackend:
    backend = SpringBackend(SheetConfig(**options))
    backend.reset(0)
    backend.settle()
    return backend


def test_a_pinch_command_carries_on_as_velocity_until_the_next_command():
    """A command first stops the patch, then moves it d; held vertices take the x, y Verlet step, so the
    next updates add 0.99 d and 0.99^2 d (no springs, no gravity on them); a zero command stops it."""
    b = settled()
    b.pinch(290.0, 290.0)
    held = b.pinched.copy()
    start = b.pos[held].copy()
    assert b.move_pinch(1.0, 0.0, 0.0)
    b.update()
    b.update()
    np.testing.assert_allclose(b.pos[held, 0] - start[:, 0], 1 + DAMPING + DAMPING**2, atol=1e-12)
    np.testing.assert_allclose(b.pos[held, 1:], start[:, 1:], atol=1e-12)  # y untouched, no drift in z
    assert b.move_pinch(0.0, 0.0, 0.0)  # the zero command
    stopped = b.pos[held].copy()
    b.update()
    np.testing.assert_allclose(b.pos[held], stopped, atol=1e-12)
    assert b.pinch_displacement().tolist() == [1.0, 0.0, 0.0]  # the limit counts commands, not the drift


def test_without_pinned_velocity_a_command_moves_exactly_its_length():
    b = settled(pinned_velocity=False)
    b.pinch(290.0, 290.0)
    held = b.pinched.copy()
    start = b.pos[held].copy()
    assert b.move_pinch(1.0, 0.0, 0.0)
    for _ in range(3):
        b.update()
    np.testing.assert_allclose(b.pos[held, 0] - start[:, 0], 1.0, atol=1e-12)


def test_clipped_vertices_never_drift():
    b = settled()
    clipped = b.clipped.copy()
    for _ in range(20):
        b.update()
    np.testing.assert_array_equal(b.pos[clipped], b.rest[clipped])


@pytest.mark.parametrize("cut_pinned", [True, False])
def test_the_scissors_cut_clipped_and_pinched_vertices(cut_pinned):
    """Vertex (0, 12) is clipped (first row) and owns its left spring; the scissors 5 units from it cut
    it under the 2017 rule: it loses its own spring and, owning none, leaves the sheet."""
    b = settled(cut_pinned=cut_pinned)
    v = 12  # row 0, column 12: at (290, 50)
    b.set_scissors(295.0, 50.0)
    b.update()
    assert b.cut[v] == cut_pinned and b.alive[v] == (not cut_pinned)
    b.pinch(290.0, 290.0)
    held = int(np.flatnonzero(b.pinched)[0])
    b.set_scissors(*b.pos[held, :2])
    b.update()
    assert b.cut[held] == cut_pinned


def _line(drawn_towards_plus_x: bool):
    xs = np.linspace(50.0, 530.0, 25)
    points = np.stack([xs if drawn_towards_plus_x else xs[::-1], np.full(25, 290.0)], axis=1)
    return make_contour(1, "line", False, points)


@pytest.mark.parametrize("drawn_towards_plus_x", [True, False])
def test_a_straight_cut_runs_towards_minus_x(drawn_towards_plus_x):
    """However the line is drawn, the 2017 right-hand arm enters at x = 530 and cuts towards x = 50."""
    task = ordered_task(_line(drawn_towards_plus_x), SheetConfig(), TaskConfig())
    schedule = task.schedule()
    assert schedule[0].points[0].tolist() == [530.0, 290.0] and schedule[-1].points[-1].tolist() == [50.0, 290.0]
    plus = ordered_task(_line(drawn_towards_plus_x), SheetConfig(), TaskConfig(cut_direction="+x")).schedule()
    assert plus[0].points[0].tolist() == [50.0, 290.0]  # the option cuts the other way


def test_scripted_methods_cut_every_point_learned_ones_the_halved_path():
    """25 contour points -> 250 dense points. Scripted (2017): 250 steps of one point. Learned: halved to
    125 points (<= 150), two per step -> 63 steps. The option "halved" gives every method the latter."""
    rules = TaskConfig()
    scripted = ordered_task(_line(True), SheetConfig(), rules.for_method(learned=False)).schedule()
    learned = ordered_task(_line(True), SheetConfig(), rules.for_method(learned=True)).schedule()
    assert len(scripted) == 250 and {len(s.points) for s in scripted} == {1}
    assert len(learned) == 63 and sum(len(s.points) for s in learned) == 125
    assert TaskConfig(schedule="halved").for_method(learned=False) == TaskConfig(schedule="halved")


def test_analytic_pinches_the_configured_point_with_no_search_and_no_limit():
    task = ordered_task(_line(True), SheetConfig(), TaskConfig().for_method(learned=False))
    backend = SpringBackend(task.config)
    policy = Analytic()
    policy.prepare(task, backend)
    assert policy.pinch_point(0) == (300.0, 300.0) and not policy.limited_pinch
    assert backend.updates == 0  # no candidate was evaluated
    b = settled()
    b.pinch(300.0, 300.0)
    for _ in range(80):  # 80 units in all: past the 50-unit limit of the other methods
        assert b.move_pinch(1.0, 0.0, 0.0, limited=False)
    assert not b.move_pinch(1.0, 0.0, 0.0)  # the limit still holds for a limited command
    result = Episode(task, SpringBackend(task.config), track_cut_path=False).run(Analytic(pinch=(300.0, 250.0)))
    assert result.pinch_points == [(0, 300.0, 250.0)] and result.refused_moves == 0


def test_analytic_search_chooses_like_fixed():
    assert issubclass(AnalyticSearch, Fixed) and AnalyticSearch.limited_pinch


def test_the_registry_knows_which_methods_learn():
    """The registry names the learned methods without importing torch; it must agree with the policies."""
    from baselines.registry import LEARNED_METHODS, METHODS, make_policy

    assert {m for m in METHODS if make_policy(m).learned} == set(LEARNED_METHODS)


def test_a_re_pinch_over_cut_away_material_leaves_the_segment_unpinched():
    """MDRL re-pinches at each segment start; where the first segments' cut removed the material there, the
    pinch grabs nothing (as the 2017 arm would hold nothing): the segment is cut with no pinch and counted."""
    from benchmark.core.contours import BUILTIN_CONTOURS
    from benchmark.core.errors import NothingToPinch
    from benchmark.physics.spring import SpringBackend
    from benchmark.tasks.episode import Episode
    from benchmark.tasks.segment_order import ordered_task

    class Cut(SpringBackend):
        def pinch(self, x, y):
            if self.updates > self.config.settle_updates:  # any pinch after the first: the material is gone
                raise NothingToPinch(f"pinch point ({x:g}, {y:g}) grabs no vertex of the sheet")
            return super().pinch(x, y)

    class TwoPinches:
        def pinch_point(self, segment):
            return (150.0, 450.0) if segment == 0 else (450.0, 150.0)

        def act(self, _obs):
            return np.zeros(3)

    task = ordered_task(BUILTIN_CONTOURS[5])  # 2 segments
    assert task.n_segments == 2
    result = Episode(task, Cut()).run(TwoPinches(), seed=0)
    assert result.missed_pinches == 1 and [p[0] for p in result.pinch_points] == [0]
    assert np.isfinite(result.score)


def test_a_first_pinch_over_no_material_cuts_as_no_tension():
    """Under noise or gravity the settled sheet can move away from a pinch point chosen on the nominal one;
    the arm then holds nothing (2017 rule), so the episode is the no-tension episode of the same seed,
    with the missed pinch counted (it used to fail the whole unit)."""
    from baselines.no_tension import NoTension
    from benchmark.core.config import SheetConfig
    from benchmark.core.contours import BUILTIN_CONTOURS
    from benchmark.core.errors import NothingToPinch
    from benchmark.physics.spring import SpringBackend
    from benchmark.tasks.episode import Episode
    from benchmark.tasks.segment_order import ordered_task

    class Moved(SpringBackend):
        def pinch(self, x, y):
            raise NothingToPinch(f"pinch point ({x:g}, {y:g}) grabs no vertex of the sheet")

    class Pinches:
        def pinch_point(self, segment):
            return (300.0, 300.0)

        def act(self, _obs):
            return np.array([1.0, 0.0, 0.0])

    sheet = SheetConfig(noise_sigma=1.0)
    task = ordered_task(BUILTIN_CONTOURS[5], sheet)
    missed = Episode(task, Moved(sheet)).run(Pinches(), seed=3)
    plain = Episode(task, SpringBackend(sheet)).run(NoTension(), seed=3)
    assert task.n_segments == 2
    assert missed.missed_pinches == 2  # each segment start asks for its point again, and misses again
    assert missed.pinch_points == []
    assert missed.score == plain.score and missed.symdiff == plain.symdiff
