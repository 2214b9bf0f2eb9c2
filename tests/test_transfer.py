"""Transfer between the backends: prepared on one physics, tested on the other (benchmark.transfer)."""

import csv
import json
import subprocess
import sys

import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import InvalidInput
from benchmark.experiments.runner import UnitSpec
from benchmark.experiments.transfer import parse_directions
from benchmark.tasks.episode import TaskConfig
from benchmark.transfer import main

FAST = ["--directions", "spring:mujoco", "--shapes", "11", "--methods", "no-tension,fixed", "--episodes", "1",
        "--candidates", "2", "--selection-episodes", "1", "--workers", "1", "--no-progress"]


def _spec(backend, method="drl", **kwargs):
    return UnitSpec(backend, BUILTIN_CONTOURS[11], method, 5, 0, SheetConfig(), TaskConfig(), **kwargs)


def test_a_transfer_unit_is_prepared_as_its_source_and_keyed_apart_from_both():
    native, moved = _spec("spring"), _spec("mujoco", prepare_backend="spring")
    assert moved.source() == native  # the same preparation: the same policy folder and training jobs
    assert moved.train_key() == native.train_key()
    assert moved.policy_dir() == native.policy_dir()
    assert moved.train_key() != _spec("mujoco").train_key()  # trained on mujoco is another policy
    assert len({native.key(), moved.key(), _spec("mujoco").key()}) == 3
    same = _spec("mujoco", prepare_backend="mujoco")  # prepared where it is tested: a plain unit
    assert (same.key(), same.train_key()) == (_spec("mujoco").key(), _spec("mujoco").train_key())


@pytest.mark.parametrize("text", ["spring:spring", "spring", "spring:nope", "a:b:c"])
def test_a_bad_direction_names_itself_and_the_valid_pairs(text):
    with pytest.raises(InvalidInput, match="spring:mujoco"):
        parse_directions(text)


def test_directions_parse_in_order_without_repeats():
    assert parse_directions("mujoco:spring, spring:mujoco,mujoco:spring") == [("mujoco", "spring"),
                                                                            ("spring", "mujoco")]


@pytest.fixture(scope="module")
def transferred(tmp_path_factory):
    out = tmp_path_factory.mktemp("results") / "transfer"
    assert main(FAST + ["--out", str(out)]) == 0
    return out


def test_the_transferred_fixed_method_keeps_the_pinch_point_chosen_on_the_source(transferred):
    units = json.loads((transferred / "config.json").read_text())["units"]
    fixed = {(u["backend"], u["prepared_on"]): u for u in units if u["method"] == "fixed"}
    assert set(fixed) == {("spring", "spring"), ("mujoco", "spring")}  # own physics and the other one
    chosen = [(fixed[k]["policy"]["pinch_x"], fixed[k]["policy"]["pinch_y"]) for k in sorted(fixed)]
    assert chosen[0] == chosen[1]
    baselines = {(u["backend"], u["prepared_on"]) for u in units if u["method"] == "no-tension"}
    assert baselines == {("spring", "spring"), ("mujoco", "mujoco")}  # each backend's own no-tension


def test_the_folder_has_its_rows_table_and_config(transferred):
    with open(transferred / "results.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {(r["backend"], r["method"], r["prepared_on"]) for r in rows} == {
        ("spring", "no-tension", "spring"), ("spring", "fixed", "spring"),
        ("mujoco", "no-tension", "mujoco"), ("mujoco", "fixed", "spring")}
    text = (transferred / "transfer.md").read_text()
    assert "## Prepared on `spring`, tested on `spring` and on `mujoco`" in text and "| fixed |" in text
    config = json.loads((transferred / "config.json").read_text())
    assert config["directions"] == [["spring", "mujoco"]] and config["wall_s_from_scratch"] > 0


def test_bad_input_exits_2_with_one_line(transferred):
    proc = subprocess.run([sys.executable, "-m", "benchmark.transfer", *FAST[2:], "--directions", "spring:spring",
                           "--out", str(transferred)], capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "'spring:spring'" in proc.stderr


def test_the_report_has_the_transfer_section(transferred):
    from benchmark.report import main as report_main

    assert report_main(["--results", str(transferred.parent)]) == 0
    text = (transferred.parent / "README.md").read_text()
    assert "## Transfer between the backends (`transfer/`)" in text
    assert "### Prepared on `spring`, tested on `spring` and on `mujoco`" in text and "Wall time from scratch" in text
