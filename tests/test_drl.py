"""The DRL baseline: tiny TRPO trainings, checkpoints (save, load, resume), determinism, the runner, errors."""

from __future__ import annotations

import csv
import gzip
import json
import zipfile

import numpy as np
import pytest
import torch

from baselines import trpo
from baselines.checkpoints import load_checkpoint
from baselines.drl import DRL
from baselines.registry import make_policy
from baselines.trpo import load_hyperparams
from benchmark.core.config import SheetConfig
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import BenchmarkError, InvalidInput
from benchmark.core.seeds import selection_seeds
from benchmark.envs.suite.cutting import DISCRETE_MOVES
from benchmark.experiments.runner import UnitSpec, run_units
from benchmark.physics import make_backend
from benchmark.tasks.episode import CuttingTask, Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

TINY = {"n_steps": 100, "iterations": 2}  # about 2 x 100 steps: a smoke training, not a useful policy
SHAPE = 11  # the shortest episode (50 steps)


def _task(shape: int = SHAPE, seed: int = 0) -> CuttingTask:
    return ordered_task(BUILTIN_CONTOURS[shape], seed=seed)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A 2-candidate tiny training with checkpoints under a run dir."""
    run_dir = tmp_path_factory.mktemp("drl")
    policy = DRL(n_candidates=2, seed=0, overrides=TINY)
    policy.run_dir = run_dir
    task, backend = _task(), make_backend("spring")
    policy.prepare(task, backend)
    return policy, task, backend, run_dir


def test_default_hyperparams_are_the_2017_runs():
    params = load_hyperparams("cut_1_circle")
    assert params["net_arch"] == [32, 32] and params["n_steps"] == 500 and params["iterations"] == 20
    assert params["target_kl"] == 0.01 and params["gamma"] == 1.0
    assert params["baseline"] == "zero" and params["gae_lambda"] == 1.0  # rllab's ZeroBaseline: advantages = returns
    assert DRL().greedy is False  # rllab rolled its policies out stochastically


@pytest.mark.parametrize("episode_steps, layout", [(50, (10, 50)), (76, (7, 76)), (7, (14, 35)), (600, (1, 600))])
def test_batch_is_whole_episodes_of_about_n_steps(episode_steps, layout):
    params = load_hyperparams("cut_1_circle")
    assert trpo.batch_layout(params, episode_steps) == layout
    n_envs, per_env = layout
    assert per_env % episode_steps == 0 and n_envs <= trpo.MAX_ENVS
    assert trpo.batch_layout({**params, "n_envs": 5}, episode_steps) == (5, 100)


def test_training_writes_checkpoints_and_config(trained):
    policy, _, _, run_dir = trained
    assert sorted(p.name for p in (run_dir / "candidates").iterdir()) == ["00.zip", "01.zip"]
    config = json.loads((run_dir / "config.json").read_text())
    assert config["args"]["n_candidates"] == 2 and config["args"]["overrides"] == TINY
    assert config["hyperparams"]["iterations"] == 2 and "command" in config
    scores = [c["score"] for c in config["candidates"]]
    assert len(scores) == 2 and config["best"]["score"] == max(scores)
    described = policy.describe()
    assert described["selection_score"] == max(scores) and described["resumed"] == 0
    assert described["selection_seeds"] == selection_seeds(0, 3)  # judged on 3 episodes that no test episode uses
    assert (described["pinch_x"], described["pinch_y"]) == policy.point
    assert torch.get_num_threads() == 1


def test_trained_policy_acts_through_the_policy_interface(trained):
    policy, task, backend, _ = trained
    episode = Episode(task, backend)
    obs = episode.reset(0, pinch_point=policy.pinch_point)
    move = policy.act(obs)
    assert move.shape == (3,) and any(np.array_equal(move, m) for m in DISCRETE_MOVES)
    # the same seeds replay the selection episodes: their mean is the chosen candidate's selection score
    replay = [episode.run(policy, seed=s).score for s in selection_seeds(0, 3)]
    assert np.mean(replay) == policy.describe()["selection_score"]


def test_checkpoint_loads_and_acts_identically(trained):
    policy, task, backend, run_dir = trained
    loaded = DRL.load(run_dir / "best.zip")
    loaded.prepare(task, backend)
    assert loaded.point == policy.point
    assert Episode(task, backend).run(loaded, seed=0).score == Episode(task, backend).run(policy, seed=0).score


def test_rerun_resumes_from_checkpoints(trained):
    policy, task, backend, run_dir = trained
    before = {p.name: p.stat().st_mtime_ns for p in (run_dir / "candidates").iterdir()}
    again = DRL(n_candidates=2, seed=0, overrides=TINY)
    again.run_dir = run_dir
    again.prepare(task, backend)
    assert again.describe()["resumed"] == 2 and again.point == policy.point
    assert before == {p.name: p.stat().st_mtime_ns for p in (run_dir / "candidates").iterdir()}
    changed = DRL(n_candidates=1, seed=0, overrides={**TINY, "iterations": 1})  # other settings: trained again
    changed.run_dir = run_dir
    changed.prepare(task, backend)
    assert changed.describe()["resumed"] == 0
    critic = DRL(n_candidates=1, seed=0, overrides={**TINY, "baseline": "critic"})  # the other baseline: trained again
    critic.run_dir = run_dir
    critic.prepare(task, backend)
    assert critic.describe()["resumed"] == 0


def test_same_seed_same_policy():
    task, backend = _task(), make_backend("spring")
    params = load_hyperparams("cut_11_diagonal", overrides=TINY)
    weights = [trpo.train(task, backend, (450.0, 450.0), params, seed=3)[0].policy.state_dict() for _ in range(2)]
    for key in weights[0]:
        assert torch.equal(weights[0][key], weights[1][key])


def test_continuous_variant_trains_and_moves_planar():
    task, backend = _task(), make_backend("spring")
    policy = DRL(n_candidates=1, action="continuous", overrides=TINY)
    policy.prepare(task, backend)
    obs = Episode(task, backend).reset(0, pinch_point=policy.pinch_point)
    move = policy.act(obs)
    assert move[2] == 0.0 and np.hypot(move[0], move[1]) <= 1.0 + 1e-12


def test_loaded_policy_refuses_another_task(trained):
    _, _, backend, run_dir = trained
    loaded = DRL.load(run_dir / "best.zip")
    with pytest.raises(InvalidInput, match="trained on contour 11"):
        loaded.prepare(_task(shape=12), backend)


def test_missing_or_corrupt_checkpoint_is_one_clear_error(tmp_path, trained):
    _, _, _, run_dir = trained
    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(b"not a zip at all")
    foreign = tmp_path / "foreign.zip"
    with zipfile.ZipFile(foreign, "w") as archive:
        archive.writestr("data", "{}")
    truncated = tmp_path / "truncated.zip"
    truncated.write_bytes((run_dir / "best.zip").read_bytes()[:500])
    for path, message in ((tmp_path / "nope.zip", "not found"), (corrupt, "unreadable"), (foreign, "unreadable"),
                          (truncated, "unreadable")):
        with pytest.raises(BenchmarkError) as err:
            DRL.load(path)
        text = str(err.value)
        assert message in text and str(path) in text and "\n" not in text
    with pytest.raises(BenchmarkError):
        load_checkpoint(tmp_path, _task(), make_backend("spring"))


@pytest.mark.parametrize("overrides, message", [
    ({"learning_rat": 1e-3}, "unknown TRPO hyperparameter 'learning_rat'"),
    ({"n_envs": 3}, "invalid n_steps 500 / n_envs 3"),
    ({"iterations": 0}, "invalid iterations 0"),
    ({"activation": "gelu"}, "unknown activation 'gelu'"),
    ({"baseline": "linear"}, "unknown baseline 'linear'"),
])
def test_bad_hyperparams_are_one_clear_error(overrides, message):
    with pytest.raises(InvalidInput) as err:
        load_hyperparams("cut_1_circle", overrides=overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_bad_hyperparameter_file(tmp_path):
    path = tmp_path / "trpo.yml"
    path.write_text("cut_1_circle: {gamma: 0.9}\n")
    with pytest.raises(InvalidInput, match="no `default` entry"):
        load_hyperparams("cut_1_circle", path)
    with pytest.raises(InvalidInput, match="cannot read hyperparameter file"):
        load_hyperparams("cut_1_circle", tmp_path / "missing.yml")


def test_registry_builds_drl():
    policy = make_policy("drl", seed=4, n_candidates=3)
    assert isinstance(policy, DRL) and policy.n_candidates == 3 and policy.seed == 4
    assert hasattr(policy, "run_dir")
    with pytest.raises(InvalidInput, match="invalid n_candidates 0"):
        make_policy("drl", n_candidates=0)
    with pytest.raises(InvalidInput, match="invalid greedy 'yes'"):
        make_policy("drl", greedy="yes")


def test_greedy_policy_is_evaluated_and_tested_greedily(tmp_path):
    task, backend = _task(), make_backend("spring")
    policy = DRL(n_candidates=1, seed=0, overrides=TINY, greedy=True)
    policy.run_dir = tmp_path
    policy.prepare(task, backend)
    calls, predict = [], policy.model.predict

    def recording(obs, deterministic=False):
        calls.append(deterministic)
        return predict(obs, deterministic=deterministic)

    policy.model.predict = recording
    seeds = selection_seeds(0, 3)
    assert np.mean([Episode(task, backend).run(policy, seed=s).score for s in seeds]) == \
        policy.describe()["selection_score"]
    assert len(calls) == 3 * 50 and all(calls)  # every step: the deterministic (argmax) action
    loaded = DRL.load(tmp_path / "best.zip", task, backend, greedy=True)
    assert loaded.greedy and np.mean([Episode(task, backend).run(loaded, seed=s).score for s in seeds]) == \
        policy.describe()["selection_score"]


@pytest.mark.parametrize("backend", ["spring", "mujoco"])
def test_runner_trains_and_tests_drl(backend, tmp_path):
    spec = UnitSpec(backend, BUILTIN_CONTOURS[SHAPE], "drl", 2, 0, SheetConfig(), TaskConfig(),
                    {"n_candidates": 1, "overrides": {"n_steps": 50, "iterations": 1}}, str(tmp_path))
    [unit] = run_units([spec], tmp_path, progress=False)
    assert [row["status"] for row in unit["rows"]] == ["ok", "ok"]
    assert unit["policy"]["n_candidates"] == 1
    policy_dir = tmp_path / "policies" / f"{SHAPE:02d}-drl-r0-{spec.train_key()}"
    assert (policy_dir / "best.zip").is_file() and (policy_dir / "candidates" / "00.zip").is_file()
    assert DRL.load(policy_dir / "best.zip").point == (unit["policy"]["pinch_x"], unit["policy"]["pinch_y"])


def test_study_cli_runs_drl_with_the_default_hyperparams(tmp_path):
    from benchmark.run import main

    args = ["--backend", "spring", "--shapes", str(SHAPE), "--methods", "drl", "--episodes", "2", "--candidates", "1",
            "--train-seeds", "1", "--no-progress", "--out", str(tmp_path)]
    (tmp_path / "learning_curves.csv").write_text("shape\n")  # as an earlier version wrote the curves
    assert main(args + ["--overwrite"]) == 0
    assert not (tmp_path / "learning_curves.csv").exists()  # replaced by the compressed file below
    config = json.loads((tmp_path / "config.json").read_text())
    [unit] = [u for u in config["units"] if u["method"] == "drl"]
    assert unit["policy"]["n_candidates"] == 1 and unit["policy"]["checkpoint"].endswith("best.zip")
    [policy_config] = (tmp_path / "policies").glob("*-drl-*/config.json")
    saved = json.loads(policy_config.read_text())
    assert saved["hyperparams"]["iterations"] == 20 and saved["command"].startswith("python ")  # this process
    assert "drl" in (tmp_path / "table.md").read_text()
    with gzip.open(tmp_path / "learning_curves.csv.gz", "rt") as handle:  # one row per TRPO iteration of the one candidate
        curve = list(csv.DictReader(handle))
    assert [int(r["iteration"]) for r in curve] == list(range(1, 21)) and {r["chosen"] for r in curve} == {"1"}
    assert (tmp_path / "learning_curves.png").stat().st_size > 0
