"""Rerun recordings: what an .rrd holds, read back with Rerun's reader; no rerun on the hot path; the viewer CLI."""

import os
import subprocess
import sys

import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import InvalidInput
from benchmark.media.observers import MediaOptions
from benchmark.media.recording import ENTITIES, EpisodeRecorder, read_recording
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

SHORT = TaskConfig(max_points=40)


class Pull:
    """A held pinch pulled towards -y and up every step."""

    def pinch_point(self, segment_position):
        return (290.0, 150.0)

    def act(self, observation):
        return np.array([0.0, -2.0, 1.0])


def short_episode(backend="spring"):
    config = SheetConfig()
    return Episode(ordered_task(BUILTIN_CONTOURS[1], config, SHORT), make_backend(backend, config))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "episode.rrd"
    episode = short_episode()
    result = episode.run(Pull(), seed=0, observer=EpisodeRecorder(path, "test-episode"))
    return path, result, episode


def test_recording_holds_entities_and_one_step_value_per_step(recorded):
    path, result, episode = recorded
    info = read_recording(path)
    assert info.recording_id == "test-episode"
    assert set(ENTITIES) <= info.entities
    assert result.steps == len(episode.steps) > 5
    assert info.steps.tolist() == list(range(result.steps))
    assert info.scalars["metrics/score"] == pytest.approx(result.score)
    assert info.scalars["metrics/progress"] == pytest.approx(1.0)
    assert 0 < info.scalars["metrics/pinch_displacement"] <= 50.0 + 1e-9
    assert info.scalars["metrics/cut_vertices"] == result.state.cut.sum() > 0
    assert info.has_blueprint
    assert [p.name for p in path.parent.iterdir()] == ["episode.rrd"]  # no temporary file left


def test_recording_does_not_change_the_result(recorded):
    _, result, _ = recorded
    again = short_episode().run(Pull(), seed=0)
    assert again.score == result.score and again.symdiff == result.symdiff


def test_aborted_episode_still_leaves_a_readable_file(tmp_path):
    episode = short_episode()
    recorder = EpisodeRecorder(tmp_path / "partial.rrd")
    policy = Pull()
    obs = episode.reset(0, pinch_point=policy.pinch_point)
    recorder(episode, "reset")
    for _ in range(3):
        obs = episode.step(policy.act(obs))
        recorder(episode, "step")
    recorder.close()
    assert read_recording(tmp_path / "partial.rrd").steps.tolist() == [0, 1, 2]


def test_no_rerun_or_mujoco_import_without_recording():
    code = (
        "import sys\n"
        "from benchmark.core.config import SheetConfig\n"
        "from benchmark.core.contours import BUILTIN_CONTOURS\n"
        "from benchmark.physics import make_backend\n"
        "from benchmark.tasks.episode import Episode, TaskConfig\n"
        "from benchmark.tasks.segment_order import ordered_task\n"
        "import benchmark.run, benchmark.experiments.runner, benchmark.video, benchmark.media.recording\n"
        "import benchmark.media.observers\n"
        "c = SheetConfig()\n"
        "Episode(ordered_task(BUILTIN_CONTOURS[1], c, TaskConfig(max_points=20)), make_backend('spring', c)).run(None)\n"
        "assert benchmark.media.observers.MediaOptions().observer('x', c) is None\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rerun', 'rerun_bindings', 'mujoco', 'imageio')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_unwritable_record_dir_is_one_line_invalid_input(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(InvalidInput) as err:
        MediaOptions(record_dir=str(blocker / "recordings")).validate()
    assert "not writable" in str(err.value) and "\n" not in str(err.value)


def test_read_recording_rejects_missing_and_bad_files(tmp_path):
    with pytest.raises(InvalidInput, match="does not exist"):
        read_recording(tmp_path / "missing.rrd")
    (tmp_path / "junk.rrd").write_bytes(b"no rerun here")
    with pytest.raises(InvalidInput, match="cannot read recording"):
        read_recording(tmp_path / "junk.rrd")


def run_view(*args):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run([sys.executable, "-m", "benchmark.view", *map(str, args)], capture_output=True, text=True,
                          timeout=120, env=env, check=False)


def test_view_without_display_says_how_to_view(recorded):
    path, result, _ = recorded
    out = run_view(path)
    assert out.returncode == 0, out.stderr
    assert f"{result.steps} steps" in out.stdout and f"rerun {path}" in out.stdout
    assert "Traceback" not in out.stdout + out.stderr


def test_view_bad_file_is_one_error_line(tmp_path):
    out = run_view(tmp_path / "missing.rrd")
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and out.stderr.startswith("error: recording")


def test_suite_environment_records_each_episode(tmp_path):
    from benchmark.envs import suite
    from benchmark.media.observers import MediaOptions

    media = MediaOptions(record_dir=str(tmp_path))
    env = suite.load("cut_11_diagonal", task_kwargs={"media": media})
    for _ in range(2):
        timestep, steps = env.reset(), 0
        while not timestep.last():
            timestep, steps = env.step(0), steps + 1
    files = sorted(tmp_path.glob("suite-spring-11-*.rrd"))
    assert len(files) == 2
    assert read_recording(files[-1]).steps.size == steps
