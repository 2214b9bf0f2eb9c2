"""Rows added to a committed table from a folder of their own are joined only under the table's protocol."""

from __future__ import annotations

import csv
import json
import shutil

import pytest

from benchmark.experiments import added_rows, readme
from benchmark.report import main as report_main
from benchmark.run import main as run_main

FLAGS = ["--backend", "spring", "--shapes", "11,12", "--episodes", "3", "--candidates", "2", "--rows", "10",
         "--cols", "10", "--workers", "1", "--no-progress"]


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """``table1/`` (no-tension, fixed) and ``table1-continuous/`` (no-tension, analytic), same protocol."""
    root = tmp_path_factory.mktemp("results")
    assert run_main(FLAGS + ["--methods", "no-tension,fixed", "--out", str(root / "table1")]) == 0
    assert run_main(FLAGS + ["--methods", "no-tension,analytic", "--out", str(root / "table1-continuous")]) == 0
    return root


def _copy(folders, tmp_path):
    root = tmp_path / "results"
    shutil.copytree(folders, root)
    return root


def _table1_section(root) -> str:
    assert report_main(["--results", str(root)]) == 0
    text = (root / "README.md").read_text()
    return text.split("## Table 1, `spring` backend (`table1/`)", 1)[1].split("\n## ", 1)[0]


def test_added_rows_join_the_table_with_the_improvements_they_have_on_their_own(folders, tmp_path):
    root = _copy(folders, tmp_path)
    section = _table1_section(root)
    assert "**Rows added from `table1-continuous/`** (analytic)" in section
    rows = [line for line in section.splitlines() if line.startswith("| ")]
    assert any(line.startswith("| fixed |") for line in rows) and any(line.startswith("| analytic |") for line in rows)
    # Improvements are paired with no-tension by test seed, and the two folders' no-tension runs are the
    # same episodes: analytic's row is what the added folder alone gives.
    config = readme.read_config(root / "table1-continuous")
    alone = readme.aggregate_table(readme.read_rows(root / "table1-continuous" / "results.csv"), config["shapes"],
                                   config["methods"])
    assert next(line for line in alone if line.startswith("| analytic |")) in rows
    assert "within the 2-hour budget of a Table 1" in section  # a 10x10 sheet, two contours: seconds


def test_a_different_protocol_is_not_joined_and_says_which_setting(folders, tmp_path):
    root = _copy(folders, tmp_path)
    shutil.rmtree(root / "table1-continuous")
    assert run_main(FLAGS + ["--methods", "no-tension,analytic", "--seed", "5",
                             "--out", str(root / "table1-continuous")]) == 0
    section = _table1_section(root)
    assert "not joined to this table, because --seed: 0 vs 5" in section
    assert not any(line.startswith("| analytic |") for line in section.splitlines())


def test_different_no_tension_episodes_are_not_joined(folders, tmp_path):
    root = _copy(folders, tmp_path)
    path = root / "table1-continuous" / "results.csv"
    with path.open() as f:
        rows = list(csv.DictReader(f))
    first = next(r for r in rows if r["method"] == "no-tension")
    first["score"] = str(float(first["score"]) + 1.0)  # one grid cell more: another episode
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    section = _table1_section(root)
    assert f"no-tension differs on contour {first['shape']}, seed {first['seed']}" in section


def test_the_budget_sentence_states_by_how_much_the_rows_exceed_two_hours(folders, tmp_path):
    root = _copy(folders, tmp_path)
    path = root / "table1-continuous" / "config.json"
    config = json.loads(path.read_text())
    config["wall_s_from_scratch"] = 7300.0  # 100 s over 2 h: 1.7 min
    path.write_text(json.dumps(config))
    assert "**121.7 min** of wall time from scratch on 1 workers: over by 1.7 min the 2-hour budget" in \
        _table1_section(root)


def test_protocol_difference_names_the_first_differing_setting():
    table = {"args": {"backend": "spring", "episodes": 20}, "seeds": {"test": [0, 1]}}
    assert added_rows.protocol_difference(table, json.loads(json.dumps(table))) == ""
    assert added_rows.protocol_difference(table, {**table, "args": {"backend": "spring", "episodes": 10}}) == \
        "--episodes: 20 vs 10"
    assert added_rows.protocol_difference(table, {**table, "seeds": {"test": [0, 2]}}) == "recorded seeds differ"


def test_compute_per_contour_is_the_hand_sum_over_contours():
    units = [{"method": "drl", "shape": 1, "wall_s": 30.0, "policy": {"train_s": 90.0}},
             {"method": "drl", "shape": 2, "wall_s": 30.0, "policy": {"train_s": 150.0}},
             {"method": "drl", "shape": 2, "wall_s": 60.0, "policy": {"train_s": 0.0}}]
    assert added_rows.compute_per_contour(units, "drl") == pytest.approx((120 + 180 + 60) / 60 / 2)  # 3.0 min
    assert added_rows.compute_per_contour(units + [{"method": "drl", "shape": 3, "wall_s": 1.0, "policy": {}}],
                                          "drl") is None  # a learned unit made before training time was recorded
    assert added_rows.compute_per_contour([{"method": "fixed", "shape": 1, "wall_s": 90.0, "policy": {}}],
                                          "fixed") == pytest.approx(1.5)  # scripted: no training to record
    assert added_rows.compute_per_contour(units, "mdrl") is None
