"""MDRL: per-segment candidates (Eq. 4 and pruning), the fixed/DRL plan, a tiny end-to-end prepare."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from baselines.mdrl import MDRL, segment_candidates
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.seeds import selection_seeds
from benchmark.physics import make_backend
from benchmark.tasks.candidates import band_width
from benchmark.tasks.episode import Episode
from benchmark.tasks.segment_order import ordered_task

TINY = {"iterations": 1, "n_steps": 60}


@pytest.fixture(scope="module")
def bean():
    task = ordered_task(BUILTIN_CONTOURS[8])  # 4 segments
    return task


def test_segment_candidates_follow_eq4_and_pruning(bean):
    cfg = bean.config
    rng = np.random.default_rng(0)
    k = bean.order[0]
    points = segment_candidates(bean, k, 10, rng)
    assert 1 <= len(points) <= 10
    to_contour = cKDTree(bean.trajectory.dense).query(points)[0]
    to_segment = cKDTree(bean.trajectory.segments[k].points).query(points)[0]
    assert np.all(to_contour > band_width(cfg))  # the pinch never grabs the line to cut
    assert np.all(to_segment <= band_width(cfg) + 50.0)  # Eq. 4 with more than 2 segments
    gaps = cKDTree(points).query(points, k=2)[0][:, 1]
    assert np.all(gaps > cfg.spacing_x * 1.5)  # no two candidates are grid neighbours


def test_tiny_mdrl_prepares_a_plan_and_resumes(tmp_path):
    task = ordered_task(BUILTIN_CONTOURS[5])  # 2 segments
    backend = make_backend("spring")
    policy = MDRL(n_candidates=2, seed=0, overrides=TINY, max_combinations=4)
    policy.run_dir = tmp_path
    policy.prepare(task, backend)
    record = policy.describe()
    assert record["combinations_tried"] == 4 and len(record["pinch_points"]) == 2
    episode = Episode(task, backend)
    replay = [episode.run(policy, seed=s).score for s in selection_seeds(0, 3)]
    assert np.mean(replay) == record["selection_score"]  # the chosen plan's selection episodes, replayed
    result = episode.run(policy, seed=0)
    assert [p[0] for p in result.pinch_points] == [0, 1]  # one pinch per segment
    checkpoints = sorted(tmp_path.rglob("*.zip"))
    assert len(checkpoints) == 2
    stamps = [p.stat().st_mtime_ns for p in checkpoints]
    again = MDRL(n_candidates=2, seed=0, overrides=TINY, max_combinations=4)
    again.run_dir = tmp_path
    again.prepare(task, backend)
    assert [p.stat().st_mtime_ns for p in checkpoints] == stamps  # loaded, not retrained
    assert again.describe()["selection_score"] == record["selection_score"]
