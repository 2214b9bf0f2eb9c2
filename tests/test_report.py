"""`python -m benchmark.report`: the study's report is written from the results folders alone."""

from __future__ import annotations

import json

import pytest

from benchmark.report import main as report_main
from benchmark.run import main as run_main


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("results")
    assert run_main(["--backend", "spring", "--shapes", "11,12", "--methods", "no-tension,fixed,analytic",
                     "--episodes", "3", "--candidates", "2", "--rows", "10", "--cols", "10", "--workers", "1",
                     "--no-progress", "--out", str(root / "table1")]) == 0
    return root


def test_the_report_reads_every_figure_from_the_folders(results):
    assert report_main(["--results", str(results)]) == 0
    text = (results / "README.md").read_text()
    config = json.loads((results / "table1" / "config.json").read_text())
    assert config["command"] in text and config["git_commit"] in text  # the folder's command and commit
    assert "![improvement](table1/improvement.png)" in text
    assert "| fixed |" in text and "| analytic |" in text  # the aggregate rows
    assert "## Claims" in text and "analytic is the worst method" in text
    assert "**not measured** | drl or mdrl not in Table 1" in text  # no learned method in this folder
    assert "Made before the evaluation protocol" not in text


def test_a_missing_results_folder_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        report_main(["--results", str(tmp_path / "nowhere")])
    assert err.value.code == 2
    message = capsys.readouterr().err.strip()
    assert "nowhere" in message and "\n" not in message


def test_a_folder_made_before_the_protocol_is_labelled(results, tmp_path):
    import shutil

    old = tmp_path / "results"
    shutil.copytree(results / "table1", old / "mujoco")
    config = json.loads((old / "mujoco" / "config.json").read_text())
    del config["seeds"]  # as a folder written before the held-out protocol
    (old / "mujoco" / "config.json").write_text(json.dumps(config))
    assert report_main(["--results", str(old)]) == 0
    assert "**Made before the evaluation protocol**" in (old / "README.md").read_text()


def test_the_claims_are_held_again_on_both_backends_at_the_mujoco_budget(results, tmp_path):
    """Two folders of the same rows give the same verdict in both columns (the check reads nothing else)."""
    import shutil

    root = tmp_path / "results"
    for name in ("table1", "spring-1-candidate", "mujoco"):
        shutil.copytree(results / "table1", root / name)
    (root / "transfer").mkdir()  # a transfer section before the claims must not hide them
    shutil.copy(results / "table1" / "config.json", root / "transfer" / "config.json")
    (root / "transfer" / "transfer.md").write_text("# Transfer\n\n## Prepared on `spring`\n\n| method |\n")
    assert report_main(["--results", str(root)]) == 0
    text = (root / "README.md").read_text()
    section = text.split("### The same claims at the `mujoco` table's training budget", 1)[1]
    row = next(line for line in section.splitlines() if line.startswith("| analytic is the worst method |"))
    spring_cell, mujoco_cell = row.split(" | ")[1:3]
    assert spring_cell == mujoco_cell.rstrip(" |")
    assert "not measured" in section  # no robustness study beside these folders


def test_the_open_question_table_shows_no_difference_between_identical_rows(results, tmp_path):
    """A continuous row that is a copy of its discrete counterpart differs from it by exactly 0 points on
    average (each method's runs are resampled on their own, so the CI has a width but must hold 0)."""
    import csv
    import shutil

    root = tmp_path / "results"
    shutil.copytree(results / "table1", root / "spring-1-candidate")
    path = root / "spring-1-candidate" / "results.csv"
    with path.open() as f:
        rows = list(csv.DictReader(f))
    copies = [{**r, "method": name} for r in rows if r["method"] == "fixed" for name in ("drl", "drl-continuous")]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows + copies)
    config = json.loads((root / "spring-1-candidate" / "config.json").read_text())
    config["methods"] += ["drl", "drl-continuous"]
    (root / "spring-1-candidate" / "config.json").write_text(json.dumps(config))
    assert report_main(["--results", str(root)]) == 0
    section = (root / "README.md").read_text().split("## The seed paper's open question", 1)[1]
    row = next(line for line in section.splitlines() if "| drl-continuous | drl |" in line)
    cells = [c.strip() for c in row.split("|")]
    assert cells[5].startswith("+0.0 [") and cells[6:8] == ["0 / 0 of 2", "**no difference shown**"]
    assert (root / "open_question.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the figure it links


def test_a_resumed_folders_wall_time_lists_its_recorded_invocations():
    from benchmark.experiments.readme import wall_time

    config = {"invocations": [{"wall_s": 60.0}, {"wall_s": 120.0}], "wall_s_this_invocation": 120.0}
    assert wall_time(config).startswith("Wall time of its last invocation: 2.0 min")
    assert "its recorded invocations: 1.0 + 2.0 min" in wall_time(config)  # 60 s and 120 s
    assert "recorded invocations" not in wall_time({**config, "invocations": config["invocations"][1:]})
