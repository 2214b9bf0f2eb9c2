"""The study CLI: files written, resumability, and one-line errors that leave earlier output intact."""

import csv
import json
import subprocess
import sys

import pytest

from benchmark.run import main

FAST = ["--backend", "spring", "--shapes", "1,11", "--methods", "no-tension,fixed", "--episodes", "2",
        "--candidates", "3", "--no-progress"]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(FAST + ["--out", str(out)]) == 0
    return out


def test_run_writes_every_file(finished_run):
    for name in ("results.csv", "summary.csv", "table.md", "config.json", "improvement.png"):
        assert (finished_run / name).stat().st_size > 0
    with open(finished_run / "results.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * 2 * 2
    for column in ("backend", "shape", "method", "episode", "seed", "score", "symdiff"):
        assert column in rows[0]
    assert {r["status"] for r in rows} == {"ok"}
    config = json.loads((finished_run / "config.json").read_text())
    assert config["sheet"]["rows"] == 25 and config["versions"]["numpy"]
    assert "python -m benchmark.run" in config["command"]
    table = (finished_run / "table.md").read_text()
    assert "| **mean** |" in table and "fixed" in table
    seeds = config["seeds"]
    assert seeds["test"] == [0, 1] and not set(seeds["test"]) & set(seeds["selection"])  # held out
    for unit in config["units"]:
        assert unit["test_seeds"] == seeds["test"]
        if unit["method"] == "fixed":
            assert unit["policy"]["selection_seeds"] == seeds["selection"]


def test_rerun_resumes_without_recomputing(finished_run, capsys):
    before = {p.name: p.stat().st_mtime_ns for p in (finished_run / "units").iterdir()}
    assert main(FAST + ["--out", str(finished_run)]) == 0
    after = {p.name: p.stat().st_mtime_ns for p in (finished_run / "units").iterdir()}
    assert before == after


def test_same_seed_same_scores(finished_run, tmp_path):
    assert main(FAST + ["--out", str(tmp_path)]) == 0
    first = (finished_run / "results.csv").read_text().splitlines()
    second = (tmp_path / "results.csv").read_text().splitlines()
    strip = [lambda line: line.rsplit(",", 1)[0]]  # the last column is wall time
    assert [strip[0](a) for a in first] == [strip[0](b) for b in second]


BAD = [
    (["--shapes", "99"], "unknown shape 99"),
    (["--backend", "nope"], "unknown backend 'nope'"),
    (["--methods", "bogus"], "unknown method 'bogus'"),
    (["--rows", "1"], "invalid --rows 1"),
    (["--episodes", "0"], "invalid --episodes 0"),
]


@pytest.mark.parametrize("extra, message", BAD)
def test_bad_input_is_one_line_and_keeps_earlier_output(finished_run, extra, message):
    before = {p.name: p.read_bytes() for p in finished_run.iterdir() if p.is_file()}
    args = FAST + ["--out", str(finished_run)] + extra
    proc = subprocess.run([sys.executable, "-m", "benchmark.run", *args], capture_output=True, text=True, check=False)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "valid" in lines[0], proc.stderr
    after = {p.name: p.read_bytes() for p in finished_run.iterdir() if p.is_file()}
    assert before == after


def test_contour_file_outside_the_sheet_is_rejected(finished_run, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"contours": [{"id": 1, "name": "out", "closed": False,
                                             "points": [[0.1, 0.5], [0.5, 0.5], [1.4, 0.5]]}]}))
    proc = subprocess.run([sys.executable, "-m", "benchmark.run", *FAST, "--shapes", "1", "--contours", str(bad),
                           "--out", str(finished_run)], capture_output=True, text=True, check=False)
    assert proc.returncode != 0 and len(proc.stderr.strip().splitlines()) == 1
    assert "outside" in proc.stderr


def test_units_tested_on_other_sheets_share_the_training_key():
    from benchmark.core.config import SheetConfig
    from benchmark.core.contours import BUILTIN_CONTOURS
    from benchmark.experiments.runner import UnitSpec
    from benchmark.tasks.episode import TaskConfig

    nominal = SheetConfig()
    specs = [UnitSpec("spring", BUILTIN_CONTOURS[11], "drl", 5, 0, nominal.replace(gravity=g), TaskConfig(),
                      train_sheet=nominal) for g in (-1000.0, -3800.0)]
    assert specs[0].key() != specs[1].key()
    assert specs[0].train_key() == specs[1].train_key()
    other = UnitSpec("spring", BUILTIN_CONTOURS[11], "drl", 5, 0, nominal.replace(rows=10, cols=10), TaskConfig())
    assert other.train_key() != specs[0].train_key()


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failing_unit_keeps_the_finished_ones(tmp_path, workers):
    from benchmark.core.config import SheetConfig
    from benchmark.core.contours import BUILTIN_CONTOURS
    from benchmark.experiments.runner import UnitSpec, run_units
    from benchmark.tasks.episode import TaskConfig

    good = UnitSpec("spring", BUILTIN_CONTOURS[11], "no-tension", 1, 0, SheetConfig(), TaskConfig())
    bad = UnitSpec("spring", BUILTIN_CONTOURS[12], "fixed", 1, 0, SheetConfig(), TaskConfig(), {"n_candidates": "x"})
    with pytest.raises(RuntimeError, match="unit shape 12 / fixed crashed"):
        run_units([good, bad], tmp_path, workers=workers, progress=False)
    assert good.path(tmp_path).is_file() and not bad.path(tmp_path).exists()


def test_an_unstable_simulation_is_recorded_as_failed_not_scored(tmp_path, monkeypatch):
    from benchmark.core.config import SheetConfig
    from benchmark.core.contours import BUILTIN_CONTOURS
    from benchmark.core.errors import SimulationUnstable
    from benchmark.experiments import report
    from benchmark.experiments.runner import UnitSpec, run_units
    from benchmark.physics.spring import SpringBackend
    from benchmark.tasks.episode import TaskConfig

    real_update = SpringBackend.update

    def exploding(self):
        if self.updates >= 230:
            raise SimulationUnstable(f"spring backend went unstable at update {self.updates}")
        real_update(self)

    monkeypatch.setattr(SpringBackend, "update", exploding)
    spec = UnitSpec("spring", BUILTIN_CONTOURS[11], "no-tension", 2, 0, SheetConfig(), TaskConfig())
    [unit] = run_units([spec], tmp_path, progress=False)
    assert [r["status"] for r in unit["rows"]] == ["failed: spring backend went unstable at update 230"] * 2
    [entry] = report.summarise(unit["rows"], [11], ["no-tension"])
    assert entry["failed"] == 2 and entry["score_mean"] != entry["score_mean"]  # NaN: nothing was scored
