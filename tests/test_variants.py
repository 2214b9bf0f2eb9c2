"""Variant against counterpart (the continuous rows against the discrete ones): differences by hand."""

import math

import pytest

from benchmark.experiments import variants


def _rows(scores: dict[str, dict[int, list[float]]]) -> list[dict]:
    """Episode rows: per method, per shape, the score of test seeds 0, 1, ..."""
    return [{"shape": shape, "method": method, "seed": seed, "status": "ok", "score": value}
            for method, per_shape in scores.items() for shape, values in per_shape.items()
            for seed, value in enumerate(values)]


NO_TENSION = {1: [-100.0, -100.0, -100.0, -100.0], 2: [-200.0, -200.0, -200.0, -200.0]}


def test_a_uniformly_better_variant_is_better_by_the_hand_computed_amount():
    # improvement = (score - no-tension) / |mean no-tension|: drl 0.30 and 0.25, continuous 0.40 and 0.35
    rows = _rows({"no-tension": NO_TENSION,
                  "drl": {1: [-70.0, -71.0, -69.0, -70.0], 2: [-150.0, -151.0, -149.0, -150.0]},
                  "drl-continuous": {1: [-60.0, -61.0, -59.0, -60.0], 2: [-130.0, -131.0, -129.0, -130.0]}})
    result = variants.compare(rows, [1, 2], "drl-continuous", "drl")
    # shape 1: 0.40 - 0.30 = 0.10; shape 2: 0.35 - 0.25 = 0.10 -> mean 0.10
    assert result.difference.value == pytest.approx(0.10)
    assert result.difference.low > 0 and result.verdict == "better"
    assert (result.better, result.worse, result.contours) == (2, 0, 2)


def test_overlapping_runs_show_no_difference_and_count_no_contour():
    same = {1: [-70.0, -50.0, -90.0, -70.0], 2: [-140.0, -100.0, -180.0, -140.0]}
    rows = _rows({"no-tension": NO_TENSION, "mdrl": same,
                  "mdrl-continuous": {1: [-50.0, -90.0, -70.0, -70.0], 2: [-100.0, -180.0, -140.0, -140.0]}})
    result = variants.compare(rows, [1, 2], "mdrl-continuous", "mdrl")
    assert result.difference.value == pytest.approx(0.0, abs=1e-12)  # the same runs in another order
    assert result.verdict == "no difference shown" and (result.better, result.worse) == (0, 0)


def test_a_contour_where_one_method_did_not_run_is_left_out():
    rows = _rows({"no-tension": NO_TENSION, "drl": {1: [-70.0, -71.0, -69.0, -70.0]},
                  "drl-continuous": {1: [-80.0, -81.0, -79.0, -80.0], 2: [-100.0] * 4}})
    result = variants.compare(rows, [1, 2], "drl-continuous", "drl")
    assert result.contours == 1 and result.difference.value == pytest.approx(-0.10)
    assert result.verdict == "worse" and result.worse == 1


def test_the_section_lists_only_pairs_present_and_answers_the_open_question():
    assert variants.section([], [1], ["no-tension", "drl", "mdrl"]) == []
    rows = _rows({"no-tension": NO_TENSION, "drl": {1: [-70.0, -71.0, -69.0, -70.0]},
                  "drl-continuous": {1: [-60.0, -61.0, -59.0, -60.0]}})
    lines = variants.section(rows, [1], ["no-tension", "drl", "drl-continuous"])
    assert sum(line.startswith("| drl-continuous |") for line in lines) == 1
    assert "better on 1 and worse on 0 of 1 contours" in lines[-1]
    missing = variants.compare(rows, [1], "mdrl-continuous", "mdrl")
    assert math.isnan(missing.difference.value) and missing.contours == 0


def test_the_report_compares_planar_and_3d_moves_from_their_two_folders(tmp_path):
    import csv
    import json

    from benchmark.experiments.readme import ACTION_FOLDERS, action_choice

    # no-tension -100 on both contours; planar improves 30 %, 3-D 40 % (scores -70 and -60, +-1 spread)
    per_folder = {ACTION_FOLDERS[0]: [-70.0, -71.0, -69.0], ACTION_FOLDERS[1]: [-60.0, -61.0, -59.0]}
    for name, scores in per_folder.items():
        folder = tmp_path / name
        folder.mkdir(parents=True)
        rows = [{"shape": s, "method": m, "seed": k, "status": "ok", "score": v, "symdiff": 1.0}
                for s in (1, 2) for m, values in (("no-tension", [-100.0] * 3), ("drl-continuous", scores))
                for k, v in enumerate(values)]
        with open(folder / "results.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        (folder / "config.json").write_text(json.dumps({"command": f"python -m benchmark.run {name}", "args": {},
                                                        "methods": ["no-tension", "drl-continuous"],
                                                        "shapes": [1, 2], "units": []}))
    text = "\n".join(action_choice(tmp_path))
    assert "3-D moves (dx, dy, dz) against planar moves" in text and ": better (+10.0 [" in text
    assert "better on 2 and worse on 0 of 2 contours" in text
    assert action_choice(tmp_path / "nowhere") == []


def test_the_summary_counts_verdicts_and_contours_over_the_tables():
    better = _rows({"no-tension": NO_TENSION,
                    "drl": {1: [-70.0, -71.0, -69.0, -70.0], 2: [-150.0, -151.0, -149.0, -150.0]},
                    "drl-continuous": {1: [-60.0, -61.0, -59.0, -60.0], 2: [-130.0, -131.0, -129.0, -130.0]}})
    same = {1: [-70.0, -50.0, -90.0, -70.0], 2: [-140.0, -100.0, -180.0, -140.0]}
    shuffled = {1: [-50.0, -90.0, -70.0, -70.0], 2: [-100.0, -180.0, -140.0, -140.0]}
    no_difference = _rows({"no-tension": NO_TENSION, "drl": same, "drl-continuous": shuffled})
    methods = ["no-tension", "drl", "drl-continuous"]
    lines, figure = variants.open_question({"a": (better, [1, 2], methods), "b": (no_difference, [1, 2], methods)},
                                           {})
    # table a: +10 points on both contours (first test); table b: the same runs reordered, 0 points
    sentence = next(line for line in lines if line.startswith("- drl-continuous against drl"))
    assert "better in 1, no difference shown in 1 of 2 table(s)" in sentence
    assert "mean difference +0.0 to +10.0 points" in sentence
    assert "better on 2 and worse on 0 of 4 contour results" in sentence
    assert not any(line.startswith("- mdrl-continuous") for line in lines)  # a pair no table holds
    assert figure[:8] == b"\x89PNG\r\n\x1a\n"
