"""`benchmark.study --policies-from`: a robustness study reuses Table 1's trained candidates instead of training."""

from __future__ import annotations

import pytest
import yaml

from baselines import drl
from baselines.trpo import load_hyperparams
from benchmark.run import main as run_main
from benchmark.study import main as study_main

TINY = {"n_steps": 100, "iterations": 2}


def test_a_study_copies_matching_candidates_and_trains_nothing(tmp_path, monkeypatch):
    params = tmp_path / "tiny.yml"
    params.write_text(yaml.safe_dump({"default": load_hyperparams("default", overrides=TINY)}))
    common = ["--methods", "no-tension,drl", "--candidates", "1", "--train-seeds", "1", "--episodes", "1",
              "--workers", "1", "--no-progress", "--hyperparams", str(params)]
    table1 = tmp_path / "table1"
    assert run_main(["--backend", "spring", "--shapes", "11", *common, "--out", str(table1)]) == 0
    [source] = (table1 / "policies").glob("11-drl-r0-*/candidates/00.zip")

    def no_training(*args, **kwargs):
        raise AssertionError("a candidate was trained again")

    monkeypatch.setattr(drl, "train_candidate", no_training)
    study = tmp_path / "noise"
    assert study_main(["noise", "--shape", "11", "--values", "0,1", *common, "--out", str(study),
                       "--policies-from", str(table1)]) == 0
    [copy] = (study / "policies").glob("11-drl-r0-*/candidates/00.zip")
    assert copy.read_bytes() == source.read_bytes() and copy.parent.parent.name == source.parent.parent.name


def test_a_missing_policies_folder_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        study_main(["noise", "--values", "0", "--policies-from", str(tmp_path / "nowhere"), "--out", str(tmp_path)])
    assert err.value.code == 2
    message = capsys.readouterr().err.strip()
    assert "--policies-from" in message and "\n" not in message
