"""Property-based checks (hypothesis): generated contour files and argument values meet the validators with
a clean InvalidInput or a valid run, never a traceback; no grid score is ever positive."""

from __future__ import annotations

import argparse
import json

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmark.core.config import SheetConfig
from benchmark.core.contour_files import load_contours
from benchmark.core.errors import InvalidInput
from benchmark.core.metrics import grid_score_parts
from benchmark.experiments.cli import resolve_study_args, sheet_config_from_args
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

SMALL = SheetConfig(rows=8, cols=8)
finite = st.floats(-0.2, 1.2, allow_nan=False)
anything = st.one_of(st.none(), st.booleans(), st.integers(-3, 40), st.floats(allow_nan=True), st.text(max_size=4))
point = st.one_of(st.tuples(finite, finite).map(list), st.lists(anything, max_size=3))
entry = st.fixed_dictionaries(
    {"id": st.one_of(st.integers(-2, 30), anything), "name": st.one_of(st.text(max_size=8), anything),
     "closed": st.one_of(st.booleans(), anything), "points": st.one_of(st.lists(point, max_size=12), anything)})
contour_file = st.one_of(st.fixed_dictionaries({"contours": st.lists(entry, max_size=3)}),
                         st.dictionaries(st.text(max_size=8), anything, max_size=2),
                         st.lists(anything, max_size=3), anything)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=contour_file)
def test_a_generated_contour_file_loads_or_is_one_clean_line_and_never_scores_above_0(tmp_path, data):
    path = tmp_path / "contours.json"
    path.write_text(json.dumps(data))
    try:
        contours = load_contours(path)
    except InvalidInput as err:
        assert "\n" not in str(err) and "valid" in str(err)
        return
    for contour in contours.values():
        try:
            task = ordered_task(contour, SMALL, TaskConfig(max_points=40))
        except InvalidInput as err:  # e.g. too many segments for the order search
            assert "\n" not in str(err)
            continue
        result = Episode(task, make_backend("spring", SMALL), track_cut_path=False).run(None)
        assert result.score <= 0


@settings(max_examples=200, deadline=None)
@given(rows=st.integers(3, 12), cols=st.integers(3, 12), data=st.data())
def test_the_grid_score_is_never_positive(rows, cols, data):
    """Whatever was cut and wherever the contour runs: a positive -score needs the fills to meet (a leak),
    and a leak scores the 2017 penalty instead."""
    n = rows * cols
    removed = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=bool)
    trajectory = np.array(data.draw(st.lists(st.tuples(st.floats(-1, cols), st.floats(-1, rows)), min_size=1,
                                             max_size=30)), dtype=float)
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    rest = np.stack([j.ravel(), i.ravel()], axis=1).astype(float)
    parts = grid_score_parts(rest, removed, rows, cols, trajectory, radius=0.75)
    assert parts.reported <= 0
    assert parts.leak or parts.raw <= 0


args_strategy = st.fixed_dictionaries({
    "rows": st.integers(-5, 300), "cols": st.integers(-5, 300), "noise": st.floats(allow_nan=True),
    "gravity": st.floats(allow_nan=True), "clip": st.sampled_from(["edges", "corners", "", "x"]),
    "episodes": st.integers(-3, 50), "workers": st.integers(-3, 2000), "candidates": st.integers(-3, 100),
    "seed": st.integers(-(2**70), 2**70), "methods": st.text(max_size=30),
    "shapes": st.one_of(st.text(max_size=12), st.just("1-17")), "contours": st.none(),
    "out": st.one_of(st.none(), st.text(max_size=5))})


@settings(max_examples=300, deadline=None)
@given(values=args_strategy)
def test_generated_arguments_are_accepted_or_refused_in_one_line(values):
    args = argparse.Namespace(**values)
    try:
        study = resolve_study_args(args)
        sheet = sheet_config_from_args(args)
    except InvalidInput as err:
        assert "\n" not in str(err) and "valid" in str(err)
        return
    assert study.methods[0] == "no-tension" and len(set(study.methods)) == len(study.methods)
    assert 3 <= sheet.rows <= 64 and 3 <= sheet.cols <= 64 and args.episodes >= 1 and 0 <= args.seed < 2**31
