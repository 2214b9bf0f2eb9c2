"""The study runner: (shape, method) work units over processes, resumable, atomic.

A unit prepares one method on one contour (fixed: choose its pinch point; DRL:
train) and runs its test episodes. Each finished unit is stored at once as
``DIR/units/<shape>-<method>-<key>.json``, where ``key`` hashes everything the
unit's result depends on; a rerun with the same settings skips finished units,
a changed setting gets new units and never overwrites old ones.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

from tqdm import tqdm

from baselines.registry import make_policy
from benchmark.core.atomic_io import write_json_atomic
from benchmark.core.config import SheetConfig
from benchmark.core.contours import Contour
from benchmark.core.errors import BenchmarkError, SimulationUnstable
from benchmark.media.observers import MediaOptions, episode_name
from benchmark.physics import make_backend
from benchmark.tasks.episode import CuttingTask, Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task


@dataclass(frozen=True)
class UnitSpec:
    """Everything one (shape, method) unit needs; picklable for worker processes."""

    backend: str
    contour: Contour
    method: str
    episodes: int
    seed: int
    sheet: SheetConfig
    task: TaskConfig
    method_kwargs: dict = field(default_factory=dict)
    run_dir: str = ""
    train_sheet: SheetConfig | None = None  # prepare/train under this sheet (default: ``sheet``)
    media: MediaOptions | None = None  # recordings / videos of the test episodes; not part of the key

    def _hash(self, **fields) -> str:
        blob = json.dumps({
            "backend": self.backend, "shape": self.contour.id, "closed": self.contour.closed,
            "points": self.contour.points.round(9).tolist(), "method": self.method, "seed": self.seed,
            "task": asdict(self.task), "kwargs": self.method_kwargs, **fields,
        }, sort_keys=True, default=str)  # fmt: skip
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    def key(self) -> str:
        """Hash of everything the unit's results depend on."""
        return self._hash(episodes=self.episodes, sheet=asdict(self.sheet),
                          train_sheet=asdict(self.train_sheet) if self.train_sheet else None)

    def train_key(self) -> str:
        """Hash of what the prepared policy depends on: units tested on other sheets share it."""
        return self._hash(train_sheet=asdict(self.train_sheet or self.sheet))

    def path(self, out: Path) -> Path:
        return out / "units" / f"{self.contour.id:02d}-{self.method}-{self.key()}.json"


def _episode_row(spec: UnitSpec, episode: int, seed: int) -> dict:
    return {"backend": spec.backend, "shape": spec.contour.id, "name": spec.contour.name, "method": spec.method,
            "episode": episode, "seed": seed}


def run_unit(spec: UnitSpec) -> dict:
    """Prepare the method on the contour and run its episodes; never raises for a physics failure."""
    start = time.perf_counter()
    # The policy is prepared on the nominal sheet and tested on ``spec.sheet`` (robustness studies);
    # both cut the nominal task's segment order.
    train_sheet = spec.train_sheet or spec.sheet
    train_backend = make_backend(spec.backend, train_sheet)
    policy = make_policy(spec.method, seed=spec.seed, **spec.method_kwargs) if spec.method != "no-tension" \
        else make_policy(spec.method)
    rules = spec.task.for_method(learned=policy.learned)  # the 2017 schedule: scripted methods cut every point
    train_task = ordered_task(spec.contour, train_sheet, rules, seed=spec.seed)
    same = train_sheet == spec.sheet
    backend = train_backend if same else make_backend(spec.backend, spec.sheet)
    task = train_task if same else CuttingTask(spec.contour, spec.sheet, rules, seed=spec.seed,
                                               order=train_task.order)
    if hasattr(policy, "run_dir") and spec.run_dir:
        policy.run_dir = Path(spec.run_dir) / "policies" / f"{spec.contour.id:02d}-{spec.method}-{spec.train_key()}"
    rows, prepare_error = [], None
    try:
        policy.prepare(train_task, train_backend)
    except SimulationUnstable as err:
        prepare_error = f"failed: {err}"
    prepare_s = time.perf_counter() - start
    episode = Episode(task, backend)
    media_errors: list[str] = []
    for e in range(spec.episodes):
        row = _episode_row(spec, e, spec.seed + e)
        began = time.perf_counter()
        if prepare_error:
            row.update(status=prepare_error, score=float("nan"), symdiff=float("nan"))
        else:
            observer = spec.media.observer(episode_name(spec.backend, spec.contour.id, spec.method, e,
                                                        spec.seed + e), spec.sheet) if spec.media else None
            try:
                result = episode.run(policy, seed=spec.seed + e, observer=observer)
                row.update(status="leak" if result.leak else "ok", score=result.score, symdiff=result.symdiff,
                           steps=result.steps, updates=result.updates, refused_moves=result.refused_moves,
                           pinch_points=json.dumps(result.pinch_points))
            except SimulationUnstable as err:
                row.update(status=f"failed: {err}", score=float("nan"), symdiff=float("nan"))
            finally:
                if observer is not None:
                    media_errors += [m for m in observer.close() if m not in media_errors]
        row["wall_s"] = round(time.perf_counter() - began, 4)
        rows.append(row)
    describe = policy.describe() if hasattr(policy, "describe") else {}
    return {"key": spec.key(), "shape": spec.contour.id, "method": spec.method, "order": list(task.order),
            "prepare_s": round(prepare_s, 3), "wall_s": round(time.perf_counter() - start, 3),
            "policy": describe, "rows": rows, "media_errors": media_errors}


def _guarded(spec: UnitSpec) -> dict:
    """run_unit in a worker: user errors travel back as data, bugs with their traceback."""
    try:
        return run_unit(spec)
    except BenchmarkError as err:
        return {"error": str(err), "user_error": True}
    except Exception:  # noqa: BLE001 - reported in the parent with the traceback
        return {"error": traceback.format_exc(), "user_error": False}


MAX_UNIT_BYTES = 64 * 2**20  # a unit file larger than this is not one of ours
ROW_KEYS = ("episode", "seed", "status", "score", "symdiff")


def load_unit(spec: UnitSpec, out: Path) -> tuple[dict | None, str | None]:
    """The finished unit stored for ``spec`` under ``out``, or (None, why it cannot be used).

    (None, None) when there is no file. A file that is not one complete unit of this spec
    (unreadable, truncated, another key, a row missing, rows of the wrong shape) is not used.
    """
    path = spec.path(out)
    try:
        if path.stat().st_size > MAX_UNIT_BYTES:
            return None, "unit file too large"
        record = json.loads(path.read_text())
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError) as err:
        return None, f"unreadable unit file ({type(err).__name__})"
    rows = record.get("rows") if isinstance(record, dict) else None
    if not isinstance(rows, list) or record.get("key") != spec.key():
        return None, "not a unit record of these settings"
    if len(rows) != spec.episodes or not all(isinstance(r, dict) and all(k in r for k in ROW_KEYS) for r in rows):
        return None, f"incomplete unit record ({len(rows)} rows, {spec.episodes} expected)"
    if [r["episode"] for r in rows] != list(range(spec.episodes)):
        return None, "unit record rows out of order"
    for row in rows:  # the name is not part of the key: show the contour's current name
        row["name"] = spec.contour.name
    return record, None


def run_units(specs: list[UnitSpec], out: Path, workers: int = 1, progress: bool = True) -> list[dict]:
    """Run (or load, when already finished) every unit; returns the unit records in ``specs`` order."""
    done: dict[int, dict] = {}
    todo = []
    for i, spec in enumerate(specs):
        record, problem = load_unit(spec, out)
        if record is not None:
            done[i] = record
            continue
        if problem is not None:
            print(f"warning: {spec.path(out)}: {problem}; the unit is computed again", file=sys.stderr)
        todo.append(i)
    if workers > max(len(todo), 2):  # more processes than units would only fork idle workers
        print(f"note: --workers {workers} capped at {len(todo)}, the number of units to run", file=sys.stderr)
        workers = max(len(todo), 1)
    bar = tqdm(total=len(specs), initial=len(done), desc="units", unit="unit", disable=not progress)

    failures: list[tuple[int, dict]] = []

    def store(i: int, record: dict) -> None:
        if "error" in record:
            failures.append((i, record))
            return
        write_json_atomic(specs[i].path(out), record)
        done[i] = record
        bar.set_postfix_str(f"shape {specs[i].contour.id} {specs[i].method}")
        bar.update(1)

    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            store(i, _guarded(specs[i]))
            if failures:
                break
    else:
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures = {pool.submit(_guarded, specs[i]): i for i in todo}
            for future in as_completed(futures):
                if future.cancelled():
                    continue
                store(futures[future], future.result())
                if failures:  # stop starting units; those already running finish and are kept
                    for pending in futures:
                        pending.cancel()
    if failures:
        bar.close()
        i, record = failures[0]
        if record.get("user_error"):
            raise BenchmarkError(record["error"])
        raise RuntimeError(f"unit shape {specs[i].contour.id} / {specs[i].method} crashed:\n{record['error']}")
    bar.close()
    return [done[i] for i in range(len(specs))]
