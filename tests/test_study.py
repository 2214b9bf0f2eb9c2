"""Robustness studies: prepared on the nominal sheet, tested on the perturbed one."""

import csv

import pytest

from benchmark.core.config import SheetConfig
from benchmark.core.errors import InvalidInput
from benchmark.experiments.axes import parse_values, sheet_for
from benchmark.study import main


def test_gravity_study_writes_its_table(tmp_path):
    args = ["gravity", "--values", "0,2500", "--episodes", "1", "--candidates", "2", "--methods", "fixed",
            "--out", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    for name in ("results.csv", "summary.csv", "table.md", "robustness.png", "config.json"):
        assert (tmp_path / name).stat().st_size > 0
    with open(tmp_path / "summary.csv") as handle:
        summary = list(csv.DictReader(handle))
    assert {(r["value"], r["method"]) for r in summary} == {
        (v, m) for v in ("0.0", "2500.0") for m in ("no-tension", "fixed")}
    flat = next(r for r in summary if r["value"] == "0.0" and r["method"] == "no-tension")
    sagging = next(r for r in summary if r["value"] == "2500.0" and r["method"] == "no-tension")
    assert float(flat["symdiff_mean"]) < float(sagging["symdiff_mean"])  # without gravity the cut is on the line


def test_axis_values_map_to_sheets():
    nominal = SheetConfig()
    assert sheet_for("gravity", 3800, nominal).gravity == -3800
    assert sheet_for("noise", 1.5, nominal).noise_sigma == 1.5
    assert sheet_for("resolution", 10, nominal).rows == 10
    with pytest.raises(InvalidInput, match="--values"):
        parse_values("noise", "a,b")


def test_unknown_axis_is_one_line(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["wind", "--out", "/tmp/never-written"])
    assert stop.value.code == 2
    assert "unknown axis 'wind'; valid choices: noise, gravity, resolution" in capsys.readouterr().err
