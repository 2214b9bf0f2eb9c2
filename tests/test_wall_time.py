"""The from-scratch wall time a results folder records across invocations (config.json ``invocations``)."""

import json
import shutil

import pytest

from benchmark.experiments.readme import wall_time
from benchmark.run import main

FAST = ["--backend", "spring", "--shapes", "11", "--methods", "no-tension", "--episodes", "1", "--no-progress"]


def _config(out):
    return json.loads((out / "config.json").read_text())


@pytest.fixture
def scratch_then_resumed(tmp_path):
    out = tmp_path / "study"
    assert main(FAST + ["--out", str(out)]) == 0
    first = _config(out)
    assert main(FAST + ["--out", str(out)]) == 0  # resumed: every unit is stored already
    return out, first, _config(out)


def test_a_run_into_an_empty_folder_is_from_scratch(scratch_then_resumed):
    _, first, _ = scratch_then_resumed
    [entry] = first["invocations"]
    assert entry["units_reused"] == 0 and entry["checkpoint_folders_found"] == 0 and entry["units"] == 1  # one shape, one method
    assert first["wall_s_from_scratch"] == entry["wall_s"] == first["wall_s_this_invocation"] > 0


def test_a_resumed_run_adds_its_time_to_the_from_scratch_total(scratch_then_resumed):
    _, first, second = scratch_then_resumed
    assert len(second["invocations"]) == 2
    assert second["invocations"][0] == first["invocations"][0]  # the history is kept, not rewritten
    assert second["invocations"][1]["units_reused"] == 1  # the resume computed nothing
    total = sum(h["wall_s"] for h in second["invocations"])
    assert second["wall_s_from_scratch"] == pytest.approx(total, abs=0.011)
    assert "from scratch" in wall_time(second) and "2 invocations" in wall_time(second)


def test_a_resume_without_the_earlier_history_has_no_from_scratch_time(scratch_then_resumed, tmp_path):
    out, _, _ = scratch_then_resumed
    copy = tmp_path / "copy"
    shutil.copytree(out / "units", copy / "units")  # the units without the folder's config.json
    assert main(FAST + ["--out", str(copy)]) == 0
    config = _config(copy)
    assert config["wall_s_from_scratch"] is None and len(config["invocations"]) == 1
    assert "no from-scratch time" in wall_time(config)


def test_an_emptied_folder_starts_the_history_again(scratch_then_resumed):
    out, _, _ = scratch_then_resumed
    shutil.rmtree(out / "units")
    assert main(FAST + ["--out", str(out)]) == 0
    config = _config(out)
    assert len(config["invocations"]) == 1 and config["invocations"][0]["units_reused"] == 0
