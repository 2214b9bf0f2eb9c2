"""DRL checkpoints are loaded without unpickling: tampered files never run code, mismatches are refused first.

A checkpoint is a zip of drl_meta.json (JSON) and policy.pth (tensors only). The payloads below are
real exploits: each test first shows (on a control marker) that the crafted bytes do run code when
unpickled the way sb3's ``TRPO.load`` or ``torch.load(weights_only=False)`` would, then that loading
through ``baselines.drl`` leaves the marker unwritten.
"""

from __future__ import annotations

import base64
import io
import json
import pathlib
import pickle
import zipfile

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3.common.save_util import json_to_data

from baselines import checkpoints, trpo
from baselines.checkpoints import load_checkpoint, read_meta, save_checkpoint

META_NAME = "drl_meta.json"
from baselines.drl import DRL
from baselines.trpo import load_hyperparams
from benchmark.core.contours import BUILTIN_CONTOURS
from benchmark.core.errors import InvalidInput
from benchmark.physics import make_backend
from benchmark.tasks.episode import Episode
from benchmark.tasks.segment_order import ordered_task

TINY = {"n_steps": 100, "iterations": 2}
SHAPE = 11  # the shortest episode (50 steps)
ROOT = pathlib.Path(__file__).resolve().parents[1]


class _WriteMarker:
    """Unpickling this writes ``marker``: what a tampered checkpoint would do to whoever loads it."""

    def __init__(self, marker: pathlib.Path):
        self.marker = marker

    def __reduce__(self):
        return pathlib.Path.write_text, (pathlib.Path(self.marker), "code ran")


def _sb3_data_exploit(marker: pathlib.Path) -> str:
    """An sb3 ``data`` member whose cloudpickled entry writes ``marker`` when sb3 loads it."""
    blob = base64.b64encode(pickle.dumps(_WriteMarker(marker))).decode()
    return json.dumps({"observation_space": {":type:": "<class 'gymnasium.spaces.box.Box'>", ":serialized:": blob}})


def _torch_exploit(marker: pathlib.Path) -> bytes:
    """A torch file (the format of policy.pth) whose pickle writes ``marker`` when loaded without weights_only."""
    buffer = io.BytesIO()
    torch.save(_WriteMarker(marker), buffer)
    return buffer.getvalue()


def _rewrite(path: pathlib.Path, replace: dict[str, bytes | str], drop: tuple[str, ...] = (),
             compression: int = zipfile.ZIP_STORED) -> None:
    """Rewrite the zip at ``path`` with members ``replace`` set (added or replaced) and ``drop`` removed."""
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist() if n not in replace and n not in drop}
    with zipfile.ZipFile(path, "w", compression) as archive:
        for name, data in {**members, **replace}.items():
            archive.writestr(name, data)


def _one_line_refusal(err: pytest.ExceptionInfo, path: pathlib.Path, *words: str) -> None:
    text = str(err.value)
    assert isinstance(err.value, InvalidInput) and str(path) in text and "\n" not in text
    for word in words:
        assert word in text


def _observations(n: int = 300) -> np.ndarray:
    """(n, 40) float32 RL states spread over the state's O(1) range."""
    return np.random.default_rng(7).uniform(-2.0, 2.0, size=(n, 40)).astype(np.float32)


@pytest.fixture(scope="module")
def task_backend():
    return ordered_task(BUILTIN_CONTOURS[SHAPE], seed=0), make_backend("spring")


@pytest.fixture(scope="module")
def trained(tmp_path_factory, task_backend):
    """A tiny one-candidate training with its checkpoints under a run dir: (policy, best.zip)."""
    task, backend = task_backend
    policy = DRL(n_candidates=1, seed=0, overrides=TINY)
    policy.run_dir = tmp_path_factory.mktemp("ckpt")
    policy.prepare(task, backend)
    return policy, policy.run_dir / "best.zip"


@pytest.fixture
def checkpoint(trained, tmp_path):
    """A fresh copy of the trained best.zip to tamper with."""
    path = tmp_path / "policy.zip"
    path.write_bytes(trained[1].read_bytes())
    return path


# -- round trip ------------------------------------------------------------------------------------
def test_save_load_round_trip_gives_identical_actions(trained, task_backend):
    policy, path = trained
    task, backend = task_backend
    with zipfile.ZipFile(path) as archive:  # the new format holds nothing pickled besides tensors
        assert sorted(archive.namelist()) == ["drl_meta.json", "policy.pth"]
    loaded = DRL.load(path, task, backend)
    assert loaded.point == policy.point and loaded.action == policy.action
    for key, value in policy.model.policy.state_dict().items():
        assert torch.equal(loaded.model.policy.state_dict()[key], value)
    obs = _observations()
    assert np.array_equal(loaded.model.predict(obs, deterministic=True)[0],
                          policy.model.predict(obs, deterministic=True)[0])
    assert Episode(task, backend).run(loaded, seed=0).score == Episode(task, backend).run(policy, seed=0).score


def test_load_then_prepare_is_the_same_policy(trained, task_backend):
    policy, path = trained
    lazy = DRL.load(path)  # metadata only: no task yet, so no model
    assert lazy.model is None and lazy.point == policy.point
    with pytest.raises(RuntimeError, match="not prepared"):
        lazy.act(Episode(*task_backend).reset(0, pinch_point=lazy.pinch_point))
    lazy.prepare(*task_backend)
    obs = _observations()
    assert np.array_equal(lazy.model.predict(obs, deterministic=True)[0],
                          policy.model.predict(obs, deterministic=True)[0])
    with pytest.raises(InvalidInput, match="both task and backend"):
        DRL.load(path, task_backend[0])


def test_old_sb3_format_loads_weights_only(trained, task_backend, tmp_path):
    """Format /1 (earlier runs): the whole sb3 zip plus drl_meta.json; its pickled members are not read."""
    policy, path = trained
    old = tmp_path / "old.zip"
    policy.model.save(old)
    meta = {**read_meta(path), "format": "baselines.drl/1"}
    _rewrite(old, {"drl_meta.json": json.dumps(meta)})
    marker = tmp_path / "marker"
    _rewrite(old, {"data": _sb3_data_exploit(marker)})
    loaded = DRL.load(old, *task_backend)
    obs = _observations()
    assert np.array_equal(loaded.model.predict(obs, deterministic=True)[0],
                          policy.model.predict(obs, deterministic=True)[0])
    assert not marker.exists()


def test_a_checkpoint_of_an_earlier_release_is_refused_in_one_line(checkpoint, task_backend):
    """Checkpoints trained before training levels existed (their settings lack ``levels``) cannot say which
    episodes trained them: refused, naming the file, never half-loaded."""
    with zipfile.ZipFile(checkpoint) as archive:
        meta = json.loads(archive.read(META_NAME))
    del meta["hyperparams"]["levels"]
    _rewrite(checkpoint, {META_NAME: json.dumps(meta)})
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, *task_backend)
    _one_line_refusal(err, checkpoint, "levels")


# -- tampered files --------------------------------------------------------------------------------
def test_payloads_are_live(tmp_path):
    """Control: the crafted bytes do run code under sb3's and torch's unpicklers."""
    json_to_data(_sb3_data_exploit(tmp_path / "sb3"))
    torch.load(io.BytesIO(_torch_exploit(tmp_path / "torch")), weights_only=False)
    assert (tmp_path / "sb3").exists() and (tmp_path / "torch").exists()


def test_pickled_members_are_never_read(checkpoint, trained, task_backend, tmp_path):
    marker = tmp_path / "marker"
    _rewrite(checkpoint, {"data": _sb3_data_exploit(marker), "extra.pkl": pickle.dumps(_WriteMarker(marker)),
                          "pytorch_variables.pth": _torch_exploit(marker)})
    loaded = DRL.load(checkpoint, *task_backend)  # the intact meta and weights load; nothing else is opened
    obs = _observations()
    assert np.array_equal(loaded.model.predict(obs, deterministic=True)[0],
                          trained[0].model.predict(obs, deterministic=True)[0])
    assert not marker.exists()


@pytest.mark.parametrize("kind", ["torch-pickle", "raw-pickle"])
def test_malicious_policy_pth_is_refused(checkpoint, task_backend, tmp_path, kind):
    marker = tmp_path / "marker"
    payload = _torch_exploit(marker) if kind == "torch-pickle" else pickle.dumps(_WriteMarker(marker))
    _rewrite(checkpoint, {"policy.pth": payload})
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, *task_backend)
    _one_line_refusal(err, checkpoint, "unreadable weights")
    assert not marker.exists()


def test_weights_of_another_network_are_refused(checkpoint, task_backend):
    buffer = io.BytesIO()
    torch.save({"action_net.weight": torch.zeros(7, 16)}, buffer)
    _rewrite(checkpoint, {"policy.pth": buffer.getvalue()})
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, *task_backend)
    _one_line_refusal(err, checkpoint, "does not fit its settings")


def test_resumed_study_never_runs_a_tampered_checkpoint(tmp_path, monkeypatch):
    """benchmark.run twice: between the runs one candidate gets pickled payloads, the other a malicious policy.pth."""
    from benchmark.run import main

    tiny = tmp_path / "trpo.yml"
    tiny.write_text(yaml.safe_dump({"default": load_hyperparams("default", overrides=TINY)}))
    monkeypatch.setattr(trpo, "HYPERPARAMS", tiny)
    out = tmp_path / "out"
    args = ["--backend", "spring", "--shapes", str(SHAPE), "--methods", "drl", "--candidates", "2", "--workers", "1",
            "--train-seeds", "1", "--no-progress", "--out", str(out)]
    assert main([*args, "--episodes", "1"]) == 0
    [policy_dir] = (out / "policies").glob("*-drl-*")
    first = json.loads((policy_dir / "config.json").read_text())["candidates"]
    markers = [tmp_path / "data-marker", tmp_path / "pth-marker"]
    _rewrite(policy_dir / "candidates" / "00.zip", {"data": _sb3_data_exploit(markers[0]),
                                                    "extra.pkl": pickle.dumps(_WriteMarker(markers[0]))})
    _rewrite(policy_dir / "candidates" / "01.zip", {"policy.pth": _torch_exploit(markers[1])})
    assert main([*args, "--episodes", "2", "--overwrite"]) == 0  # new test units, same policies: prepare reloads them
    assert not any(m.exists() for m in markers)
    again = json.loads((policy_dir / "config.json").read_text())["candidates"]
    assert [c["resumed"] for c in again] == [True, False]  # 00: weights only; 01: refused, trained again
    assert [c["score"] for c in again] == [c["score"] for c in first]  # same seeds: the same policies
    with zipfile.ZipFile(policy_dir / "candidates" / "01.zip") as archive:
        assert sorted(archive.namelist()) == ["drl_meta.json", "policy.pth"]  # overwritten by a clean one


# -- metadata --------------------------------------------------------------------------------------
def _untouchable_weights(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("weights read before the metadata was checked")

    monkeypatch.setattr(checkpoints, "read_weights", refuse)
    monkeypatch.setattr(torch, "load", refuse)


def test_checkpoint_of_another_contour_is_refused_before_the_weights(checkpoint, task_backend, monkeypatch,
                                                                     tmp_path):
    marker = tmp_path / "marker"
    _rewrite(checkpoint, {"policy.pth": _torch_exploit(marker)})
    _untouchable_weights(monkeypatch)
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, ordered_task(BUILTIN_CONTOURS[12], seed=0), task_backend[1])
    _one_line_refusal(err, checkpoint, "trained on contour 11", "this task is contour 12")
    with pytest.raises(InvalidInput, match="with fiducials"):  # same contour, another task seed
        DRL.load(checkpoint, ordered_task(BUILTIN_CONTOURS[SHAPE], seed=1), task_backend[1])
    assert not marker.exists()


@pytest.mark.parametrize("key, change", [
    ("pinch_point", lambda m: [m["pinch_point"][0] + 20.0, m["pinch_point"][1]]),
    ("action", lambda m: "continuous"),
    ("hyperparams", lambda m: {**m["hyperparams"], "iterations": 3}),
    ("seed", lambda m: m["seed"] + 1),
])  # fmt: skip
def test_checkpoint_of_other_settings_is_refused_before_the_weights(checkpoint, task_backend, monkeypatch,
                                                                    key, change):
    meta = read_meta(checkpoint)
    expect = {k: v for k, v in meta.items() if k not in ("format", "train_s")}
    expect[key] = change(meta)
    _untouchable_weights(monkeypatch)
    with pytest.raises(InvalidInput) as err:
        load_checkpoint(checkpoint, *task_backend, expect=expect)
    _one_line_refusal(err, checkpoint, f"was trained with {key}")


@pytest.mark.parametrize("edit, words", [
    (lambda m: None, "drl_meta.json"),  # member removed
    (lambda m: "{not json", "JSONDecodeError"),
    (lambda m: json.dumps([m]), "not a JSON object"),
    (lambda m: json.dumps({**m, "format": "baselines.drl/9"}), "format 'baselines.drl/9'"),
    (lambda m: json.dumps({k: v for k, v in m.items() if k != "format"}), "format None"),
    (lambda m: json.dumps({k: v for k, v in m.items() if k != "pinch_point"}), "pinch_point"),
    (lambda m: json.dumps({**m, "pinch_point": ["nan", 1]}), "invalid pinch_point"),
    (lambda m: json.dumps({**m, "policy_class": "os.system"}), "unknown: ['policy_class']"),
    (lambda m: json.dumps({**m, "action": "teleport"}), "invalid action"),
    (lambda m: json.dumps({**m, "hyperparams": {**m["hyperparams"], "net_arch": [10**6]}}), "invalid net_arch"),
    (lambda m: json.dumps({**m, "hyperparams": {**m["hyperparams"], "baseline": "mean"}}), "unknown baseline 'mean'"),
])  # fmt: skip
def test_malformed_metadata_is_one_clear_line(checkpoint, task_backend, edit, words):
    meta = read_meta(checkpoint)
    text = edit(meta)
    if text is None:
        _rewrite(checkpoint, {}, drop=("drl_meta.json",))
    else:
        _rewrite(checkpoint, {"drl_meta.json": text})
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, *task_backend)
    _one_line_refusal(err, checkpoint, "is unreadable", words)


def test_baseline_is_recorded_and_a_resume_refuses_the_other_one(checkpoint, task_backend, monkeypatch):
    meta = read_meta(checkpoint)
    assert meta["hyperparams"]["baseline"] == "zero"  # the default, recorded with the other settings
    expect = {k: v for k, v in meta.items() if k not in ("format", "train_s")}
    old = {**meta, "hyperparams": {k: v for k, v in meta["hyperparams"].items() if k != "baseline"}}
    _rewrite(checkpoint, {"drl_meta.json": json.dumps(old)})  # a checkpoint from before the setting
    assert read_meta(checkpoint)["hyperparams"]["baseline"] == "critic"  # what it was trained with
    _untouchable_weights(monkeypatch)
    with pytest.raises(InvalidInput) as err:
        load_checkpoint(checkpoint, *task_backend, expect=expect)
    _one_line_refusal(err, checkpoint, "was trained with hyperparams.baseline 'critic', not the expected 'zero'")


def test_zero_baseline_with_a_fitted_value_head_is_refused(checkpoint, trained, task_backend):
    state = {k: v.clone() for k, v in trained[0].model.policy.state_dict().items()}
    state["value_net.bias"] += 1.0
    buffer = io.BytesIO()
    torch.save(state, buffer)
    _rewrite(checkpoint, {"policy.pth": buffer.getvalue()})
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, *task_backend)
    _one_line_refusal(err, checkpoint, "does not fit its settings", "non-zero value head")


def test_zip_bombs_and_huge_members_are_refused(checkpoint, task_backend, monkeypatch):
    meta = read_meta(checkpoint)
    bomb = json.dumps(meta) + " " * (checkpoints.MAX_META_BYTES + 1)  # valid JSON, deflates to a few KB
    _rewrite(checkpoint, {"drl_meta.json": bomb}, compression=zipfile.ZIP_DEFLATED)
    with pytest.raises(InvalidInput) as err:
        read_meta(checkpoint)
    _one_line_refusal(err, checkpoint, "over the", "cap")
    _rewrite(checkpoint, {"drl_meta.json": json.dumps(meta)})
    monkeypatch.setattr(checkpoints, "MAX_WEIGHTS_BYTES", 2**20)
    _rewrite(checkpoint, {"policy.pth": bytes(2**20 + 1)}, compression=zipfile.ZIP_DEFLATED)
    with pytest.raises(InvalidInput) as err:
        DRL.load(checkpoint, *task_backend)
    _one_line_refusal(err, checkpoint, "unreadable weights", "over the")
    _rewrite(checkpoint, {f"pad{i}": b"" for i in range(checkpoints.MAX_MEMBERS)})
    with pytest.raises(InvalidInput, match="more than 64 members"):
        read_meta(checkpoint)


def test_save_checkpoint_writes_the_current_format(trained, tmp_path):
    policy, _ = trained
    path = tmp_path / "again.zip"
    save_checkpoint(policy.model, path, {**policy.meta, "format": "baselines.drl/1"})
    assert read_meta(path)["format"] == checkpoints.FORMAT  # the stored format is the writer's, not the caller's
