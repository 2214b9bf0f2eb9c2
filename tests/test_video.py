"""Offscreen frames and MP4s of episodes on both backends; camera, size and GL errors; media never break results."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import BenchmarkError, InvalidInput
from benchmark.experiments.cli import parse_size
from benchmark.media import render
from benchmark.media.observers import MediaOptions
from benchmark.media.recording import read_recording
from benchmark.media.render import RenderUnavailable, gauze_fraction, shared_renderer
from benchmark.media.snapshot import snapshot
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task
from benchmark.video import main

SHORT = TaskConfig(max_points=40)
SIZE = (160, 120)


class Pull:
    def pinch_point(self, segment_position):
        return (290.0, 150.0)

    def act(self, observation):
        return np.array([0.0, -2.0, 1.0])


class Keep:
    """Observer keeping every step's snapshot."""

    def __init__(self):
        self.snaps = []

    def __call__(self, episode, phase):
        if phase == "step":
            self.snaps.append(snapshot(episode, previous=self.snaps[-1] if self.snaps else None))


def short_episode(backend="spring"):
    config = SheetConfig()
    return Episode(ordered_task(BUILTIN_CONTOURS[1], config, SHORT), make_backend(backend, config)), config


@pytest.mark.parametrize("backend", ["spring", "mujoco"])
@pytest.mark.parametrize("camera", ["top", "oblique"])
def test_frames_show_the_gauze_and_change_over_a_cut(backend, camera):
    episode, config = short_episode(backend)
    keep = Keep()
    episode.run(Pull(), seed=0, observer=keep)
    renderer = shared_renderer(config, camera, *SIZE)
    first, last = renderer.render(keep.snaps[0]), renderer.render(keep.snaps[-1])
    for frame in (first, last):
        assert frame.shape == (SIZE[1], SIZE[0], 3) and frame.dtype == np.uint8
        assert frame.astype(float).var() > 100.0
        assert gauze_fraction(frame) > 0.05
    assert np.abs(first.astype(float) - last).mean() > 2.0
    assert keep.snaps[-1].faces_alive.sum() < keep.snaps[0].faces_alive.sum()


def test_mp4_has_one_frame_per_step_at_the_chosen_size(tmp_path):
    episode, config = short_episode()
    media = MediaOptions(record_dir=str(tmp_path), video_dir=str(tmp_path), camera="oblique", size=SIZE).validate()
    observer = media.observer("spring-01-pull", config)
    result = episode.run(Pull(), seed=0, observer=observer)
    assert observer.errors == []
    reader = imageio.get_reader(tmp_path / "spring-01-pull.mp4")
    assert reader.count_frames() == result.steps
    assert tuple(reader.get_meta_data()["size"]) == SIZE
    assert read_recording(tmp_path / "spring-01-pull.rrd").steps.size == result.steps
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spring-01-pull.mp4", "spring-01-pull.rrd"]


@pytest.mark.parametrize("options, message", [
    ({"camera": "side"}, "unknown camera 'side'; valid choices: top, oblique"),
    ({"size": (161, 120)}, "invalid frame width 161"),
    ({"fps": 0}, "invalid --fps 0"),
])  # fmt: skip
def test_bad_media_options_are_one_line_invalid_input(options, message):
    with pytest.raises(InvalidInput) as err:
        MediaOptions(**options).validate()
    assert message in str(err.value) and "\n" not in str(err.value)


def test_unwritable_video_dir_and_bad_size_text(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(InvalidInput, match="not writable"):
        MediaOptions(video_dir=str(tmp_path / "file" / "videos")).validate()
    with pytest.raises(InvalidInput, match="WIDTHxHEIGHT"):
        parse_size("big")
    assert parse_size("320x240") == (320, 240)


@pytest.fixture
def no_gl(monkeypatch):
    """Every GL platform probe fails; the process's platform choice and renderers start afresh."""
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.setenv("PYOPENGL_PLATFORM", os.environ.get("PYOPENGL_PLATFORM", "egl"))
    monkeypatch.setattr(render, "_platform", None)
    monkeypatch.setattr(render, "_RENDERERS", {})
    monkeypatch.delitem(sys.modules, "OpenGL", raising=False)  # let the fallback be tried
    tried = []
    monkeypatch.setattr(render, "_probe", lambda platform: tried.append(platform) or f"{platform} is simulated away")
    return tried


def test_no_gl_at_all_is_one_benchmark_error_line(no_gl):
    with pytest.raises(RenderUnavailable) as err:
        render.configure_gl()
    assert isinstance(err.value, BenchmarkError) and "\n" not in str(err.value)
    assert no_gl == ["egl", "osmesa"] and "no working OpenGL" in str(err.value)


def test_osmesa_fallback_says_so(no_gl, monkeypatch, capsys):
    monkeypatch.setattr(render, "_probe", lambda platform: None if platform == "osmesa" else "no EGL device")
    assert render.configure_gl() == "osmesa"
    assert os.environ["MUJOCO_GL"] == "osmesa"
    assert "falling back to OSMesa" in capsys.readouterr().err


def test_media_failures_are_reported_and_results_kept(no_gl, tmp_path):
    episode, config = short_episode()
    media = MediaOptions(record_dir=str(tmp_path), video_dir=str(tmp_path), size=SIZE).validate()
    observer = media.observer("no-gl", config)
    result = episode.run(Pull(), seed=0, observer=observer)
    assert result.score == short_episode()[0].run(Pull(), seed=0).score
    assert len(observer.errors) == 1 and observer.errors[0].startswith("video: no working OpenGL")
    assert read_recording(tmp_path / "no-gl.rrd").steps.size == result.steps
    assert not (tmp_path / "no-gl.mp4").exists()


def test_a_renderer_failing_mid_episode_stops_only_the_video(tmp_path, monkeypatch):
    episode, config = short_episode()
    observer = MediaOptions(record_dir=str(tmp_path), video_dir=str(tmp_path), size=SIZE).observer("mid", config)
    video = observer._media["video"]
    calls = []

    def flaky(snap):
        calls.append(snap.step)
        if len(calls) == 3:
            raise OSError("disk full")
        return np.zeros((SIZE[1], SIZE[0], 3), dtype=np.uint8)

    monkeypatch.setattr(video.renderer, "render", flaky)
    result = episode.run(Pull(), seed=0, observer=observer)
    assert observer.errors == ["video: disk full"] and calls == [0, 1, 2]
    assert read_recording(tmp_path / "mid.rrd").steps.size == result.steps


def test_frame_command_writes_a_png(tmp_path):
    path = tmp_path / "frames" / "cut.png"
    assert main(["--frame", str(path), "--size", "96x64", "--pinch", "290,150", "--rows", "13", "--cols", "13"]) == 0
    frame = imageio.imread(path)
    assert frame.shape == (64, 96, 3) and gauze_fraction(frame) > 0.05


def test_frame_command_bad_camera_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as code:
        main(["--frame", str(tmp_path / "x.png"), "--camera", "side"])
    assert code.value.code == 2
    assert capsys.readouterr().err.strip() == "error: unknown camera 'side'; valid choices: top, oblique"


def test_real_missing_egl_gives_one_line_or_the_osmesa_note(tmp_path):
    env = dict(os.environ, MUJOCO_GL="egl", __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    env.pop("PYOPENGL_PLATFORM", None)
    out = subprocess.run([sys.executable, "-m", "benchmark.video", "--frame", str(tmp_path / "f.png"), "--size",
                          "32x24", "--rows", "5", "--cols", "5"], capture_output=True, text=True, env=env,
                         timeout=300, check=False)
    assert "Traceback" not in out.stderr
    if out.returncode == 0:  # a machine with OSMesa falls back
        assert "falling back to OSMesa" in out.stderr
    else:
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: no working OpenGL")


def test_bench_prints_the_factor(capsys):
    assert main(["--bench", "--repeats", "1", "--size", "32x24", "--rows", "9", "--cols", "9"]) == 0
    out = capsys.readouterr().out
    factor = float(out.strip().splitlines()[-1].split("=")[1])
    assert factor > 1.0 and "--record" in out
