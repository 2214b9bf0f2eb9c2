"""DRL checkpoints, saved and loaded without unpickling anything.

A results folder may come from someone else, so a checkpoint is a ``.zip`` of
``drl_meta.json`` (plain JSON: what the policy was trained for) and ``policy.pth``
(the policy's weights, read with ``torch.load(..., weights_only=True)``). The
metadata is read and checked first (against the task, and on a resume against
everything the candidate would be trained with); only then is a fresh model of its
algorithm (TRPO, or the ``algorithm`` its metadata names) built from the task's environment and the
stored settings (``make_model`` of :mod:`baselines.trpo` / :mod:`baselines.ppo`, as training builds it)
and the weights loaded
into it, strictly. Members are read with size caps. The sb3 zips of earlier runs
(format ``baselines.drl/1``) load the same way: their pickled ``data`` and other
members are never read. Checkpoints written before the ``baseline`` setting existed
were trained with a fitted critic and are read as ``baseline: critic``.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import torch
from sb3_contrib import TRPO
from stable_baselines3.common.vec_env import DummyVecEnv

from benchmark.core.atomic_io import write_bytes_atomic
from benchmark.core.errors import InvalidInput
from benchmark.envs import suite
from benchmark.envs.suite.cutting import ACTIONS
from benchmark.tasks.episode import CuttingTask

from . import algorithms
from .training import env_factory

META_NAME = "drl_meta.json"  # checkpoint member: what the policy was trained for (JSON)
WEIGHTS_NAME = "policy.pth"  # checkpoint member: the policy's state_dict (torch.save, tensors only)
FORMAT = "baselines.drl/2"  # drl_meta.json + policy.pth
FORMATS = ("baselines.drl/1", FORMAT)  # /1: the full sb3 zip of earlier runs; only its two members above are read
META_KEYS = ("task", "contour_id", "pinch_point", "action", "hyperparams", "seed", "fiducial_ids", "backend")
META_OPTIONAL = ("format", "train_s", "segment", "curve", "algorithm")  # segment: MDRL's locally trained candidates
MAX_CURVE = 10_000  # learning-curve points stored with a checkpoint (one per TRPO iteration)
UNCHECKED = ("format", "train_s", "curve")  # what training produced, not what it was asked to do
MAX_FILE_BYTES = 256 * 2**20  # a checkpoint file (ours: about 30 KB with the 32 x 32 nets)
MAX_MEMBERS = 64  # zip entries of a checkpoint (the old sb3 zips have 7)
MAX_META_BYTES = 2**20
MAX_WEIGHTS_BYTES = 128 * 2**20  # policy.pth, and the sum of its own (stored, uncompressed) records


def save_checkpoint(model: TRPO, path: str | Path, meta: dict) -> None:
    """Write ``path`` (.zip: drl_meta.json with ``meta``, policy.pth with the policy's weights), atomically."""
    write_bytes_atomic(path, checkpoint_bytes(model, meta))


def checkpoint_bytes(model: TRPO, meta: dict) -> bytes:
    """The bytes of the checkpoint :func:`save_checkpoint` writes (a worker returns them; the driver writes)."""
    weights, buffer = io.BytesIO(), io.BytesIO()
    torch.save(model.policy.state_dict(), weights)
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr(META_NAME, json.dumps({**meta, "format": FORMAT}, sort_keys=True))
        archive.writestr(WEIGHTS_NAME, weights.getvalue())
    return buffer.getvalue()


def matches(path: str | Path, expect: dict) -> bool:
    """Whether ``path`` is a readable checkpoint whose metadata has ``expect``'s values (JSON only is read)."""
    try:
        meta = read_meta(path)
    except InvalidInput:
        return False
    wanted = json.loads(json.dumps(expect))
    return all(meta.get(key) == value for key, value in wanted.items())


def _refuse(path: Path, what: str, valid: str = f"a .zip checkpoint written by baselines.drl ({META_NAME} + "
            f"{WEIGHTS_NAME})") -> InvalidInput:
    return InvalidInput(f"DRL checkpoint {str(path)!r} {what}; valid: {valid}")


def _reason(err: Exception) -> str:
    return f"{type(err).__name__}: {err}".splitlines()[0][:200]


def _read_member(path: Path, name: str, cap: int) -> bytes:
    """The bytes of member ``name`` of the zip at ``path``, at most ``cap`` of them (else ValueError)."""
    if path.stat().st_size > MAX_FILE_BYTES:
        raise ValueError(f"file is over {MAX_FILE_BYTES} bytes")
    with zipfile.ZipFile(path) as archive:
        if len(archive.infolist()) > MAX_MEMBERS:
            raise ValueError(f"more than {MAX_MEMBERS} members")
        info = archive.getinfo(name)  # KeyError names the missing member
        if info.file_size > cap:
            raise ValueError(f"member {name} is {info.file_size} bytes, over the {cap}-byte cap")
        with archive.open(info) as member:
            data = member.read(cap + 1)  # the declared size may lie: never inflate more than the cap
    if len(data) > cap:
        raise ValueError(f"member {name} is over the {cap}-byte cap")
    return data


def _check_meta(meta) -> None:
    """ValueError, TypeError or InvalidInput naming what is wrong with a checkpoint's metadata."""
    if not isinstance(meta, dict):
        raise TypeError(f"{META_NAME} is not a JSON object")
    if meta.get("format") not in FORMATS:
        raise ValueError(f"format {meta.get('format')!r}, not one of {', '.join(FORMATS)}")
    missing = [k for k in META_KEYS if k not in meta]
    unknown = [k for k in meta if k not in META_KEYS + META_OPTIONAL]
    if missing or unknown:
        raise ValueError(f"keys missing: {missing}, unknown: {unknown}")

    def integer(v, low=-(2**63), high=2**63):
        return isinstance(v, int) and not isinstance(v, bool) and low <= v < high

    point = meta["pinch_point"]
    checks = {
        "task": isinstance(meta["task"], str), "backend": isinstance(meta["backend"], str),
        "contour_id": integer(meta["contour_id"]), "seed": integer(meta["seed"], 0, 2**32),
        "fiducial_ids": isinstance(meta["fiducial_ids"], list) and all(integer(i) for i in meta["fiducial_ids"]),
        "pinch_point": isinstance(point, list) and len(point) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in point),
        "action": meta["action"] in ACTIONS, "segment": integer(meta.get("segment", 0)),
        "hyperparams": isinstance(meta["hyperparams"], dict),
        "curve": isinstance(meta.get("curve", []), list) and len(meta.get("curve", [])) <= MAX_CURVE and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in meta.get("curve", [])),
    }  # fmt: skip
    bad = [key for key, ok in checks.items() if not ok]
    if bad:
        raise ValueError(f"invalid {', '.join(bad)}")
    algorithm = meta.get("algorithm", algorithms.DEFAULT)
    if algorithm not in algorithms.ALGORITHMS:
        raise ValueError(f"invalid algorithm {algorithm!r}")
    algorithms.get(algorithm).check_hyperparams(meta["hyperparams"], "stored hyperparameters", "a complete set")


def _upgrade(meta):
    """Metadata of earlier checkpoints in today's terms: no ``baseline`` setting means a fitted critic (it was)."""
    if isinstance(meta, dict) and isinstance(meta.get("hyperparams"), dict) and \
            meta.get("algorithm", algorithms.DEFAULT) == "trpo":
        meta["hyperparams"].setdefault("baseline", "critic")
    return meta


def read_meta(path: str | Path) -> dict:
    """The checked ``drl_meta.json`` of a checkpoint (plain JSON, nothing else is read); InvalidInput (one line)."""
    path = Path(path)
    if not path.is_file():
        raise _refuse(path, "not found")
    try:
        meta = _upgrade(json.loads(_read_member(path, META_NAME, MAX_META_BYTES)))
        _check_meta(meta)
    except Exception as err:  # noqa: BLE001 - any failure to read a user's file is that file's fault
        raise _refuse(path, f"is unreadable ({_reason(err)})") from None
    return meta


def check_task(path: str | Path, meta: dict, task: CuttingTask, expect: dict | None = None) -> None:
    """InvalidInput unless ``meta`` was trained for ``task`` (contour, fiducials) and matches ``expect``.

    ``expect``: the metadata the caller would train with (pinch point, action, hyperparameters, seed, ...);
    every key but :data:`UNCHECKED` (``format``, ``train_s``, ``curve``) must be equal.
    """
    want = (meta["contour_id"], meta["fiducial_ids"], meta["task"])
    have = (task.contour.id, task.fiducial_ids.tolist(), suite.task_name_of(task.contour))
    if want != have:
        raise _refuse(Path(path), f"was trained on contour {want[0]} ({want[2]}) with fiducials {want[1]}, this "
                      f"task is contour {have[0]} ({have[2]}) with fiducials {have[1]}",
                      "a checkpoint of the same task and task seed")
    if expect is not None:
        expect = json.loads(json.dumps(expect))
        stored, wanted = _flat(meta), _flat(expect)
        for key in sorted((set(stored) | set(wanted)) - set(UNCHECKED)):
            if stored.get(key) != wanted.get(key):
                raise _refuse(Path(path), f"was trained with {key} {stored.get(key)!r}, not the expected "
                              f"{wanted.get(key)!r}", "a checkpoint of the same settings")


def _flat(meta: dict) -> dict:
    """``meta`` with its hyperparameters as keys of their own (``hyperparams.baseline``): refusals name the setting."""
    params = meta.get("hyperparams")
    flat = {k: v for k, v in meta.items() if k != "hyperparams" or not isinstance(params, dict)}
    return {**flat, **({f"hyperparams.{k}": v for k, v in params.items()} if isinstance(params, dict) else {})}


def read_weights(path: str | Path) -> dict[str, torch.Tensor]:
    """The policy's state_dict (name -> float tensor, CPU) from ``policy.pth``, loaded with weights_only=True."""
    path = Path(path)
    try:
        raw = _read_member(path, WEIGHTS_NAME, MAX_WEIGHTS_BYTES)
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:  # torch's own zip format: its records must be stored
            records = inner.infolist()
            if any(r.compress_type != zipfile.ZIP_STORED for r in records) or \
                    sum(r.file_size for r in records) > MAX_WEIGHTS_BYTES:
                raise ValueError(f"{WEIGHTS_NAME} has compressed or oversized records")
        state = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
        if not (isinstance(state, dict) and state and all(
                isinstance(k, str) and isinstance(v, torch.Tensor) and v.is_floating_point() for k, v in state.items())):
            raise ValueError(f"{WEIGHTS_NAME} is not a state_dict of float tensors")
        if not all(bool(torch.isfinite(v).all()) for v in state.values()):
            raise ValueError(f"{WEIGHTS_NAME} has non-finite weights")
    except Exception as err:  # noqa: BLE001
        raise _refuse(path, f"has unreadable weights ({_reason(err)})") from None
    return state


def load_checkpoint(path: str | Path, task: CuttingTask, backend, expect: dict | None = None) -> tuple[TRPO, dict]:
    """(model, meta) of the checkpoint at ``path`` for ``task`` on ``backend``, without unpickling anything.

    Order: the metadata is read and checked (:func:`read_meta`, :func:`check_task` with ``expect``), then the
    weights are read (:func:`read_weights`), then a fresh model is built on one environment of ``task`` with the
    stored settings (:func:`make_model`) and the weights are loaded into its policy (strict: same names and shapes).
    InvalidInput (one line naming the file) at the first thing wrong.
    """
    path = Path(path)
    meta = read_meta(path)
    check_task(path, meta, task, expect)
    state = read_weights(path)
    point = tuple(float(v) for v in meta["pinch_point"])
    try:
        env = DummyVecEnv([env_factory(task, backend, point, meta["action"], meta["seed"],
                                       meta["hyperparams"]["levels"])])
        algorithm = algorithms.get(meta.get("algorithm", algorithms.DEFAULT))
        model = algorithm.make_model(env, len(task.schedule()), meta["hyperparams"], meta["seed"])
        model.policy.load_state_dict(state, strict=True)
        if meta["hyperparams"].get("baseline") == "zero" and any(p.any() for p in model.policy.value_net.parameters()):
            raise ValueError("a zero baseline with a non-zero value head")
    except Exception as err:  # noqa: BLE001
        raise _refuse(path, f"does not fit its settings ({_reason(err)})") from None
    return model, meta
