"""A corpus of bad inputs and faults: each gives one line naming the bad value (exit 2) or runs correctly,
never a traceback, and never loses or corrupts results already written."""

from __future__ import annotations

import errno
import json
import os

import pytest

from benchmark import compare, perf, run, study, video, view
from benchmark.core.errors import InvalidInput

TINY = ["--shapes", "11", "--methods", "no-tension", "--episodes", "1", "--rows", "10", "--cols", "10",
        "--no-progress"]


def _snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A results folder of a finished tiny run: every bad call below must leave it byte for byte."""
    out = tmp_path_factory.mktemp("finished")
    assert run.main(TINY + ["--out", str(out)]) == 0
    return out


def _fails_in_one_line(main, argv, capsys, *needles):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_info.value.code == 2
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0], err
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


RUN_CASES = [  # (extra argv, what the line must name)
    (["--rows", "2"], "invalid --rows 2"),
    (["--rows", "150"], "invalid --rows 150"),  # the 2017 grid score leaks on ordinary cuts up there
    (["--seed", "-1"], "invalid --seed -1"),
    (["--episodes", "0"], "invalid --episodes 0"),
    (["--candidates", "-5"], "invalid --candidates -5"),
    (["--learned-candidates", "0"], "invalid --learned-candidates 0"),
    (["--workers", "0"], "invalid --workers 0"),
    (["--methods", "fixed,fixed"], "'fixed' is given twice"),
    (["--methods", "bogus"], "unknown method 'bogus'"),
    (["--out="], "invalid --out ''"),
    (["--contours", "/dev/zero"], "/dev/zero"),
    (["--backend", "nope"], "unknown backend 'nope'"),
    (["--shapes", "1-17"], "other settings"),  # the folder holds another study's results
]


@pytest.mark.parametrize("extra, needle", RUN_CASES, ids=[" ".join(c[0]) for c in RUN_CASES])
def test_run_bad_input(finished, capsys, extra, needle):
    before = _snapshot(finished)
    argv = TINY + ["--out", str(finished)] + extra
    if extra == ["--out="]:
        argv = TINY + extra
    _fails_in_one_line(run.main, argv, capsys, needle)
    assert _snapshot(finished) == before


STUDY_CASES = [
    (["noise", "--episodes", "0"], "invalid --episodes 0"),
    (["noise", "--candidates", "0"], "invalid --candidates 0"),
    (["noise", "--values", "1,1"], "given twice"),
    (["noise", "--values", "a"], "invalid --values 'a'"),
    (["noise", "--seed", "-1"], "invalid --seed -1"),
    (["noise", "--methods", "fixed,fixed"], "given twice"),
    (["wind"], "unknown axis 'wind'"),
    (["resolution", "--values", "2"], "invalid --rows 2"),
]


@pytest.mark.parametrize("argv, needle", STUDY_CASES, ids=[" ".join(c[0]) for c in STUDY_CASES])
def test_study_bad_input(finished, capsys, argv, needle):
    before = _snapshot(finished)
    _fails_in_one_line(study.main, argv + ["--out", str(finished), "--no-progress"], capsys, needle)
    assert _snapshot(finished) == before


COMPARE_CASES = [
    (["--episodes", "0"], "invalid --episodes 0"),
    (["--episodes", "-1"], "invalid --episodes -1"),
    (["--candidates", "0"], "invalid --candidates 0"),
    (["--seed", "-1"], "invalid --seed -1"),
    (["--runs="], "invalid --runs ''"),
]


@pytest.mark.parametrize("extra, needle", COMPARE_CASES, ids=[" ".join(c[0]) for c in COMPARE_CASES])
def test_compare_bad_input(finished, capsys, extra, needle):
    before = _snapshot(finished)
    _fails_in_one_line(compare.main, ["--out", str(finished), "--no-progress"] + extra, capsys, needle)
    assert _snapshot(finished) == before


@pytest.mark.parametrize("argv, needle", [
    (["--updates", "-1"], "invalid --updates -1"),
    (["--repeats", "0"], "invalid --repeats 0"),
    (["--backend", "nope"], "unknown backend 'nope'"),
    (["--training", "fixed"], "unknown --training 'fixed'"),
    (["--training", "drl", "--shape", "99"], "unknown --shape 99"),
])
def test_perf_bad_input(capsys, argv, needle):
    _fails_in_one_line(perf.main, argv, capsys, needle)


def test_video_refuses_a_fifo_a_directory_a_symlink_and_a_read_only_folder(tmp_path, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    link = tmp_path / "link.png"
    link.symlink_to(tmp_path / "elsewhere.png")
    for target, kind in ((fifo, "special file"), (tmp_path, "directory"), (link, "symlink")):
        _fails_in_one_line(video.main, ["--frame", str(target), "--rows", "5", "--cols", "5"], capsys, kind)
    assert fifo.is_fifo() and link.is_symlink() and not (tmp_path / "elsewhere.png").exists()
    _fails_in_one_line(video.main, ["--bench", "--repeats", "0"], capsys, "invalid --repeats 0")
    if os.geteuid() != 0:  # root writes into read-only folders anyway
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o555)
        _fails_in_one_line(video.main, ["--frame", str(locked / "f.png")], capsys, "not writable")


def test_view_refuses_a_truncated_recording(tmp_path, capsys):
    out = tmp_path / "out"
    assert run.main(TINY + ["--out", str(out), "--record", str(tmp_path / "rec")]) == 0
    [recording] = (tmp_path / "rec").glob("*.rrd")
    half = tmp_path / "half.rrd"
    data = recording.read_bytes()
    half.write_bytes(data[: len(data) // 2])
    _fails_in_one_line(view.main, ["--summary", str(half)], capsys, "truncated")
    assert view.main(["--summary", str(recording)]) == 0


def test_writers_never_replace_a_non_regular_file(tmp_path):
    from benchmark.core.atomic_io import write_bytes_atomic, write_json_atomic

    fifo = tmp_path / "results.csv"
    os.mkfifo(fifo)
    with pytest.raises(InvalidInput, match="special file"):
        write_bytes_atomic(fifo, b"x")
    with pytest.raises(InvalidInput, match="directory"):
        write_json_atomic(tmp_path, {})
    assert fifo.is_fifo() and not list(tmp_path.glob(".*.tmp"))


def test_a_full_disk_is_one_line_and_replaces_nothing(finished, capsys, monkeypatch):
    """ENOSPC while the new set is staged: the old files stay, whole, and no temporary file is left."""
    import benchmark.core.atomic_io as atomic_io

    before = _snapshot(finished)
    real_fdopen = os.fdopen
    calls = []

    def full_disk(fd, *args, **kwargs):
        calls.append(fd)
        if len(calls) > 2:  # the first files are staged, then the disk is full
            os.close(fd)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_fdopen(fd, *args, **kwargs)

    monkeypatch.setattr(atomic_io.os, "fdopen", full_disk)
    _fails_in_one_line(run.main, TINY + ["--out", str(finished)], capsys, "No space left on device")
    monkeypatch.undo()
    assert _snapshot(finished) == before


def test_overwrite_replaces_results_made_with_other_settings(tmp_path, capsys):
    out = tmp_path / "out"
    assert run.main(TINY + ["--out", str(out)]) == 0
    _fails_in_one_line(run.main, TINY + ["--out", str(out), "--seed", "1"], capsys, "other settings", "--overwrite")
    assert run.main(TINY + ["--out", str(out), "--seed", "1", "--overwrite"]) == 0
    assert json.loads((out / "config.json").read_text())["args"]["seed"] == 1
    assert run.main(TINY + ["--out", str(out), "--seed", "1"]) == 0  # its own results: a rerun may replace them


@pytest.mark.parametrize("content", [b"\x89\xfe random bytes \x00", b'{"rows": []}', b"{}", b'{"key": 1'])
def test_a_broken_unit_file_is_recomputed_with_a_warning(tmp_path, capsys, content):
    out = tmp_path / "out"
    assert run.main(TINY + ["--out", str(out)]) == 0
    good = (out / "results.csv").read_bytes()
    [unit] = (out / "units").glob("*.json")
    unit.write_bytes(content)
    assert run.main(TINY + ["--out", str(out)]) == 0
    assert "warning:" in capsys.readouterr().err
    assert (out / "results.csv").read_bytes().split(b"\n")[1].rsplit(b",", 1)[0] == \
        good.split(b"\n")[1].rsplit(b",", 1)[0]  # same episode row, wall time aside
    assert json.loads(unit.read_text())["rows"]


def test_too_many_workers_are_capped_and_said(tmp_path, capsys):
    assert run.main(TINY + ["--out", str(tmp_path / "out"), "--workers", "1000"]) == 0
    assert "capped at 1" in capsys.readouterr().err


SUITE_CASES = [
    ({"task_kwargs": {"random": -1}}, "invalid random -1"),
    ({"task_kwargs": {"random": 2**40}}, "invalid random 1099511627776"),
    ({"task_kwargs": {"random": 1.5}}, "invalid random 1.5"),
    ({"task_kwargs": {"sheet": "x"}}, "invalid sheet 'x'"),
    ({"task_kwargs": {"task_config": 3}}, "invalid task_config 3"),
    ({"task_kwargs": {"track_cut_path": "yes"}}, "invalid track_cut_path 'yes'"),
    ({"task_kwargs": {"pinch_point": "abc"}}, "invalid pinch_point 'abc'"),
    ({"task_kwargs": {"media": 1}}, "invalid media 1"),
    ({"task_kwargs": {"color": "red"}}, "unknown task_kwargs key 'color'"),
    ({"environment_kwargs": {"n_sub_steps": 0}}, "n_sub_steps=0"),
    ({"environment_kwargs": {"time_limit": 1.0}}, "time_limit=1.0"),
    ({"environment_kwargs": {"control_timestep": 0.01}}, "control_timestep=0.01"),
    ({"environment_kwargs": {"flat_observation": "no"}}, "flat_observation='no'"),
]


@pytest.mark.parametrize("kwargs, needle", SUITE_CASES, ids=[str(c[0]) for c in SUITE_CASES])
def test_suite_bad_kwargs(kwargs, needle):
    from benchmark.envs import suite

    with pytest.raises(InvalidInput) as err:
        suite.load("cut_11_diagonal", **kwargs)
    assert needle in str(err.value) and "valid" in str(err.value) and "\n" not in str(err.value)


def test_a_time_limit_covering_the_cut_ends_with_the_score():
    """An episode may only end at its last cut: with a time limit at least the cut's length, the last
    reward is the grid score of the whole cut (negative here), never the 0 of a cut-short episode."""
    from benchmark.envs import suite

    env = suite.load("cut_11_diagonal")
    steps = env.physics.n_steps()
    limited = suite.load("cut_11_diagonal", environment_kwargs={"time_limit": steps * env.physics.timestep()})
    for e in (env, limited):
        timestep = e.reset()
        while not timestep.last():
            timestep = e.step(0)
        assert timestep.reward < 0
