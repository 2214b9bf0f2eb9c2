"""The dm-control suite: registry, exact specs, the MDP's rules, determinism, accessors and bad input."""

from __future__ import annotations

import dm_env
import numpy as np
import pytest
from dm_env import specs

from benchmark.core.errors import InvalidInput
from benchmark.envs import suite
from benchmark.envs.suite.cutting import DISCRETE_MOVES
from benchmark.tasks.episode import Episode


def mujoco_cases(*names):
    return [pytest.param("mujoco", name, id=f"mujoco-{name}") for name in names]


CASES = [("spring", name) for name in suite.ALL_TASKS] + mujoco_cases(*suite.ALL_TASKS)


def _rollout(env, actions_rng: np.random.Generator):
    """Run one episode with random actions; returns the list of TimeSteps (FIRST included)."""
    spec = env.action_spec()
    timestep = env.reset()
    steps = [timestep]
    while not timestep.last():
        if isinstance(spec, specs.DiscreteArray):
            action = int(actions_rng.integers(spec.num_values))
        else:
            action = actions_rng.uniform(spec.minimum, spec.maximum)
        timestep = env.step(action)
        steps.append(timestep)
    return steps


def test_registry_names_and_tags():
    assert len(suite.ALL_TASKS) == 17
    assert suite.ALL_TASKS[0] == "cut_1_circle" and suite.ALL_TASKS[-1] == "cut_17_meander"
    tags = suite.TASKS_BY_TAG
    assert set(tags["closed"]) | set(tags["open"]) == set(suite.ALL_TASKS)
    assert not set(tags["closed"]) & set(tags["open"])
    assert len(tags["closed"]) == 10 and all(int(n.split("_")[1]) <= 10 for n in tags["closed"])
    assert set(tags["benchmarking"]) == set(suite.ALL_TASKS)
    assert set(tags["single_segment"]) | set(tags["multi_segment"]) == set(suite.ALL_TASKS)


@pytest.mark.parametrize("backend, name", CASES)
def test_episode_obeys_specs_and_reward_rule(backend, name):
    env = suite.load(name, backend=backend, task_kwargs={"random": 3})
    obs_spec = env.observation_spec()
    steps = _rollout(env, np.random.default_rng(0))
    assert steps[0].step_type == dm_env.StepType.FIRST and steps[-1].step_type == dm_env.StepType.LAST
    trajectory = env.task.cutting.trajectory
    assert len(trajectory.points) <= 150
    assert len(steps) - 1 == env.physics.n_steps() == sum(-(-len(s.points) // 2) for s in trajectory.segments)
    previous = None
    for timestep in steps:
        for key, spec in obs_spec.items():
            value = timestep.observation[key]
            spec.validate(value)
            assert np.all(np.isfinite(value))
            if previous is not None:
                assert not np.shares_memory(value, previous[key])
        previous = timestep.observation
    assert all(t.reward == 0.0 and t.discount == 1.0 for t in steps[1:-1])
    final = steps[-1]
    assert final.discount == 0.0 and np.isfinite(final.reward) and final.reward <= 0.0
    assert final.reward == env.task.score == env.physics.episode.result(with_state=False).score
    assert final.observation["time"][0] == 1.0 and env.physics.cut_progress() == 1.0


@pytest.mark.parametrize("action", ["discrete", "continuous"])
def test_action_specs_are_exact(action):
    env = suite.load("cut_11_diagonal", task_kwargs={"action": action})
    spec = env.action_spec()
    if action == "discrete":
        assert isinstance(spec, specs.DiscreteArray)
        assert (spec.num_values, spec.minimum, spec.maximum) == (7, 0, 6)
    else:
        assert isinstance(spec, specs.BoundedArray) and spec.shape == (2,)
        np.testing.assert_array_equal(spec.minimum, [-1.0, -1.0])
        np.testing.assert_array_equal(spec.maximum, [1.0, 1.0])
    obs = env.observation_spec()
    np.testing.assert_array_equal(obs["time"].minimum, [0.0])
    np.testing.assert_array_equal(obs["time"].maximum, [1.0])
    assert obs["fiducials"].shape == (12, 3)
    np.testing.assert_array_equal(obs["pinch_displacement"].maximum, [50.0] * 3)


@pytest.mark.parametrize("index", range(7))
def test_discrete_action_moves_the_pinch_one_unit(index):
    env = suite.load("cut_12_arc")
    env.reset()
    timestep = env.step(index)
    np.testing.assert_array_equal(timestep.observation["pinch_displacement"], DISCRETE_MOVES[index])
    np.testing.assert_array_equal(env.physics.pinch_displacement(), DISCRETE_MOVES[index])


def test_continuous_move_is_planar_and_clipped_to_one_unit():
    env = suite.load("cut_12_arc", task_kwargs={"action": "continuous"})
    env.reset()
    env.step([0.3, -0.4])
    np.testing.assert_allclose(env.physics.pinch_displacement(), [0.3, -0.4, 0.0])
    env.step([5.0, 5.0])  # clipped to the box, then to length 1
    np.testing.assert_allclose(env.physics.pinch_displacement(), [0.3 + 0.5**0.5, -0.4 + 0.5**0.5, 0.0])


@pytest.mark.parametrize("backend, name", [("spring", n) for n in ("cut_1_circle", "cut_17_meander")]
                         + mujoco_cases("cut_11_diagonal"))
def test_same_seed_same_trajectory(backend, name):
    runs = []
    for _ in range(2):
        env = suite.load(name, backend=backend, task_kwargs={"random": 7})
        runs.append(_rollout(env, np.random.default_rng(1)))
    assert len(runs[0]) == len(runs[1])
    for a, b in zip(*runs):
        assert a.reward == b.reward
        for key in a.observation:
            np.testing.assert_array_equal(a.observation[key], b.observation[key])
    other = suite.load(name, backend=backend, task_kwargs={"random": 8})
    assert not np.array_equal(other.task.cutting.fiducial_ids, env.task.cutting.fiducial_ids)


def test_hold_still_scores_as_the_study_episode():
    """The suite reuses benchmark.tasks.episode.Episode: holding still scores what a fixed pinch scores there."""
    env = suite.load("cut_5_egg", task_kwargs={"random": 0})
    steps = _rollout(env, np.random.default_rng(0))
    random_score = steps[-1].reward
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(0)
    point = env.task.pinch

    class Hold:
        def pinch_point(self, _segment):
            return point

        def act(self, _obs):
            return np.zeros(3)

    episode = Episode(env.task.cutting, env.physics.episode.backend, track_cut_path=False)
    assert timestep.reward == episode.run(Hold(), seed=env.task.episode_seed).score
    assert np.isfinite(random_score)


def test_physics_accessors():
    env = suite.load("cut_13_s_curve")
    env.reset()
    physics = env.physics
    assert physics.cut_progress() == 0.0
    first = physics.episode.steps[0].points[0]
    np.testing.assert_array_equal(physics.scissors_position(), first)
    assert physics.vertex_positions().shape == (625, 3) and physics.rest_positions().shape == (625, 3)
    assert physics.alive().shape == (625,) and physics.alive().sum() > 600
    np.testing.assert_array_equal(physics.pinch_point(), env.task.pinch)
    env.step(1)
    assert 0.0 < physics.cut_progress() < 1.0 and physics.step_index() == 1
    assert physics.timestep() == pytest.approx(2 * 0.016)
    fid = physics.fiducial_positions()
    fid[:] = 0.0  # a copy: the physics' own observation is untouched
    assert np.any(physics.fiducial_positions() != 0.0)


def test_no_pinch_and_flat_observation():
    env = suite.load("cut_14_wave", task_kwargs={"pinch_point": None}, environment_kwargs={"flat_observation": True})
    timestep = env.reset()
    assert timestep.observation["observations"].shape == (1 + 36 + 3,)
    timestep = env.step(1)
    np.testing.assert_array_equal(env.physics.pinch_displacement(), np.zeros(3))
    assert env.physics.pinch_point() is None


def test_default_pinch_point_is_the_first_study_candidate():
    env = suite.load("cut_2_oval", task_kwargs={"random": 4})
    assert env.task.pinch == suite.default_pinch_point(env.task.cutting, 4)


BAD_LOADS = [
    ({"task_name": "cut_99_nope"}, "unknown task 'cut_99_nope'; valid choices: cut_1_circle, "),
    ({"task_name": "cut_1_circle", "backend": "bullet"}, "unknown backend 'bullet'"),
    ({"task_name": "cut_1_circle", "task_kwargs": {"seed": 1}}, "unknown task_kwargs key 'seed'"),
    ({"task_name": "cut_1_circle", "task_kwargs": {"action": "joystick"}}, "unknown action 'joystick'"),
    ({"task_name": "cut_1_circle", "task_kwargs": {"random": 1.5}}, "invalid random 1.5"),
    ({"task_name": "cut_1_circle", "task_kwargs": {"pinch_point": (900.0, 10.0)}}, "pinch_point (900.0, 10.0) is "),
    ({"task_name": "cut_1_circle", "task_kwargs": {"pinch_point": "middle"}}, "invalid pinch_point 'middle'"),
    ({"task_name": "cut_1_circle", "environment_kwargs": {"frames": 2}}, "unknown environment_kwargs key 'frames'"),
]


@pytest.mark.parametrize("kwargs, message", BAD_LOADS)
def test_bad_load_is_one_clear_error(kwargs, message):
    with pytest.raises(InvalidInput) as err:
        suite.load(**kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)


BAD_ACTIONS = [
    ("discrete", [1, 2], "invalid action [1, 2]"),
    ("discrete", 7, "invalid action 7"),
    ("discrete", 2.5, "invalid action 2.5"),
    ("discrete", float("nan"), "invalid action nan"),
    ("continuous", [0.1, 0.2, 0.3], "invalid action [0.1, 0.2, 0.3]"),
    ("continuous", [float("nan"), 0.0], "invalid action [nan, 0.0]"),
]


@pytest.mark.parametrize("variant, action, message", BAD_ACTIONS)
def test_bad_action_is_one_clear_error(variant, action, message):
    env = suite.load("cut_11_diagonal", task_kwargs={"action": variant})
    env.reset()
    with pytest.raises(InvalidInput) as err:
        env.step(action)
    assert message in str(err.value) and "valid:" in str(err.value) and "\n" not in str(err.value)
    assert env.physics.step_index() == 0  # nothing was cut


@pytest.mark.parametrize("when", ["reset", "step"])
def test_a_diverging_sheet_raises_dm_controls_physics_error(when, monkeypatch):
    """dm_control's convention: divergence surfaces as control.PhysicsError (and stays a SimulationUnstable,
    so the study runner records the episode as failed)."""
    from dm_control.rl import control

    from benchmark.core.errors import SimulationUnstable
    from benchmark.physics.spring import SpringBackend

    def diverge(self, *args):
        raise SimulationUnstable("spring backend went unstable (non-finite positions)")

    env = suite.load("cut_11_diagonal")
    if when == "step":
        env.reset()
    monkeypatch.setattr(SpringBackend, "settle" if when == "reset" else "update", diverge)
    with pytest.raises(control.PhysicsError) as err:
        env.reset() if when == "reset" else env.step(0)
    assert isinstance(err.value, SimulationUnstable)
    assert isinstance(err.value, suite.PhysicsError)
