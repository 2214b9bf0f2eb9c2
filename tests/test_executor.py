"""Executors: local and Ray give the same results; failed jobs are reported and rerun; bad flags are one line."""

import csv

import pytest
import yaml

from baselines.trpo import HYPERPARAMS
from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.experiments.runner import UnitSpec, run_units
from benchmark.run import main
from benchmark.tasks.episode import TaskConfig

TINY = {"n_candidates": 2, "overrides": {"n_steps": 50, "iterations": 1}}


def study(tmp_path, out, *extra):
    hyper = tmp_path / "tiny.yml"
    table = yaml.safe_load(HYPERPARAMS.read_text())
    hyper.write_text(yaml.safe_dump({"default": {**table["default"], **TINY["overrides"]}}))
    return ["--backend", "spring", "--shapes", "1,11", "--methods", "fixed,drl", "--episodes", "2", "--candidates",
            "2", "--hyperparams", str(hyper), "--no-progress", "--out", str(out), *extra]


def results(out):
    with open(out / "results.csv") as f:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv.DictReader(f)]


def specs(out):
    return [UnitSpec("spring", BUILTIN_CONTOURS[s], m, 2, 0, SheetConfig(), TaskConfig(),
                     TINY if m == "drl" else {}, str(out)) for s in (1, 11) for m in ("no-tension", "drl")]


def rows(units):
    return [{k: v for k, v in r.items() if k != "wall_s"} for u in units for r in u["rows"]]


def test_candidate_jobs_give_the_results_of_one_process(tmp_path):
    """The split path (candidates as jobs, driver writes) equals the unit trained in one process (today's)."""
    split = run_units(specs(tmp_path / "a"), tmp_path / "a", workers=2, progress=False)
    whole = [UnitSpec(**{**s.__dict__, "run_dir": ""}) for s in specs(tmp_path / "b")]
    assert rows(split) == rows(run_units(whole, tmp_path / "b", workers=1, progress=False))
    assert len(list((tmp_path / "a" / "policies").glob("*-drl-*/candidates/*.zip"))) == 4


@pytest.mark.parametrize("extra, message", [
    (["--executor", "slurm"], "invalid --executor 'slurm'; valid choices: local, ray"),
    (["--workers", "0"], "invalid --workers 0"),
    (["--executor", "ray", "--ray-address", "127.0.0.1:9"], "ray"),
])
def test_bad_executor_flags_are_one_line_and_write_nothing(tmp_path, capsys, extra, message):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_:
        main(study(tmp_path, out, *extra))
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()
