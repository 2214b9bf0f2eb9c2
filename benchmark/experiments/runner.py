"""The study runner: (shape, method) work units over processes, resumable, atomic.

A unit prepares one method on one contour (fixed: choose its pinch point; DRL:
train) and runs its test episodes. Each finished unit is stored at once as
``DIR/units/<shape>-<method>-<key>.json``, where ``key`` hashes everything the
unit's result depends on; a rerun with the same settings skips finished units,
a changed setting gets new units and never overwrites old ones.
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from baselines.registry import LEARNED_METHODS, LEARNED_PACKAGES, make_policy, method_entry, method_sources
from benchmark.core.config import SheetConfig
from benchmark.core.contours import Contour
from benchmark.core.errors import BenchmarkError, SimulationUnstable
from benchmark.core.provenance import git_commit, package_version, source_fingerprint
from benchmark.core.seeds import test_seeds
from benchmark.media.observers import MediaOptions, episode_name
from benchmark.physics import make_backend
from benchmark.tasks.episode import CuttingTask, Episode, TaskConfig
from benchmark.tasks.segment_order import ordered_task

from .executor import Executor, LocalExecutor, Progress

# The code every unit's numbers depend on, beside its backend's files and its method's own files
# (baselines.registry.method_sources and method_entry), relative to the package root.
SHARED_CODE = ("core", "tasks", "envs", "physics/__init__.py", "physics/base.py", "experiments/runner.py",
               "experiments/phases.py")
SPRING_CODE = ("physics/spring.py", "physics/spring_kernel.py")
# a mujoco unit also cuts the segment order searched on the spring reference, so it depends on both
BACKEND_CODE = {"spring": SPRING_CODE,
                "mujoco": SPRING_CODE + ("physics/mujoco_backend.py", "physics/mujoco_calibration.py",
                                         "physics/mujoco_layout.py", "physics/mujoco_model.py", "../models/gauze")}
NUMERIC_PACKAGES = ("numpy", "numba", "scipy", "shapely", "mujoco")


def _files(root: Path, parts) -> list[Path]:
    return [p for part in parts for p in (sorted(q for q in (root / part).rglob("*") if q.is_file() and
                                                 q.suffix in (".py", ".json", ".xml")) if (root / part).is_dir()
                                          else [root / part])]


@functools.cache
def code_fingerprint(method: str, backend: str) -> str:
    """Fingerprint of the sources (and numerical package versions) that compute a unit of ``method`` on ``backend``.

    The benchmark's shared layers, the backend's own files (for mujoco: its model folder, calibration
    included), the method's baseline files and registry entry; the versions of numpy, numba, scipy,
    shapely, mujoco, and for a learned method torch and sb3. Paths are hashed relative to the checkout,
    so a moved or fresh clone keys the same code the same way. Read once per process: the code does not
    change while a study runs.
    """
    root = Path(__file__).resolve().parents[1]
    files = _files(root, SHARED_CODE + BACKEND_CODE.get(backend, ("physics", "../models/gauze")))
    files += method_sources(method)
    packages = NUMERIC_PACKAGES + (LEARNED_PACKAGES if method in LEARNED_METHODS else ())
    return source_fingerprint(files, relative_to=root.parent) + "-" + hashlib.sha256(json.dumps(
        {"packages": {p: package_version(p) for p in packages}, "entry": method_entry(method)},
        sort_keys=True).encode()).hexdigest()[:8]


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
    train_seed: int = 0  # a learned method's training seed (benchmark.core.seeds); scripted methods have one
    prepare_backend: str = ""  # prepare (choose, train) on this backend, test on ``backend`` (transfer); "": the same
    media: MediaOptions | None = None  # recordings / videos of the test episodes; not part of the key

    def _hash(self, **fields) -> str:
        blob = json.dumps({
            "backend": self.backend, "shape": self.contour.id, "closed": self.contour.closed,
            "points": self.contour.points.round(9).tolist(), "method": self.method, "seed": self.seed,
            "train_seed": self.train_seed, "prepared_on": self._elsewhere() or None,
            "task": asdict(self.task), "kwargs": self.method_kwargs, **fields,
        }, sort_keys=True, default=str)  # fmt: skip
        return hashlib.sha256(blob.encode()).hexdigest()[:12]

    def settings_key(self) -> str:
        """Hash of every setting the unit's results depend on (the study a results folder holds)."""
        return self._hash(episodes=self.episodes, sheet=asdict(self.sheet),
                          train_sheet=asdict(self.train_sheet) if self.train_sheet else None)

    def key(self) -> str:
        """Hash of the settings and of the code that computes the unit: other code never reuses a unit."""
        code = code_fingerprint(self.method, self.backend)
        if self._elsewhere():
            code += "+" + code_fingerprint(self.method, self.prepare_backend)
        return self._hash(settings=self.settings_key(), code=code)

    def _elsewhere(self) -> str:
        """``prepare_backend`` when it names another backend than ``backend``, else ""."""
        return self.prepare_backend if self.prepare_backend not in ("", self.backend) else ""

    def source(self) -> UnitSpec:
        """The unit of the backend the method is prepared on (itself unless ``prepare_backend`` names another)."""
        return replace(self, backend=self.prepare_backend, prepare_backend="") if self._elsewhere() else self

    def train_key(self) -> str:
        """Hash of what the prepared policy depends on (code included): units tested on other sheets, or on
        another backend than the one they are prepared on, share it with the unit they are prepared as."""
        source = self.source()
        return source._hash(train_sheet=asdict(source.train_sheet or source.sheet),
                            code=code_fingerprint(source.method, source.backend))

    def policy_dir(self) -> Path:
        """Where a learned method's checkpoints and config live (under ``run_dir``)."""
        return Path(self.run_dir) / "policies" / f"{self.name()}-{self.train_key()}"

    def name(self) -> str:
        """``<shape>-<method>``, and ``-r<train seed>`` for a learned method."""
        run = f"-r{self.train_seed}" if self.method in LEARNED_METHODS else ""
        return f"{self.contour.id:02d}-{self.method}{run}"

    def path(self, out: Path) -> Path:
        return out / "units" / f"{self.name()}-{self.key()}.json"

    def policy_kwargs(self) -> dict:
        """The keyword arguments of the unit's policy (a learned method also gets its training seed)."""
        if self.method == "no-tension":
            return {}
        extra = {"train_seed": self.train_seed} if self.method in LEARNED_METHODS else {}
        return {"seed": self.seed, **extra, **self.method_kwargs}


def _episode_row(spec: UnitSpec, episode: int, seed: int) -> dict:
    return {"backend": spec.backend, "shape": spec.contour.id, "name": spec.contour.name, "method": spec.method,
            "train_seed": spec.train_seed, "episode": episode, "seed": seed}


def run_unit(spec: UnitSpec) -> dict:
    """Prepare the method on the contour and run its episodes; never raises for a physics failure."""
    start = time.perf_counter()
    # The policy is prepared on the nominal sheet and tested on ``spec.sheet`` (robustness studies);
    # both cut the nominal task's segment order.
    # A transfer unit (``prepare_backend``) is prepared on one backend and tested on another.
    train_sheet = spec.train_sheet or spec.sheet
    source = spec.source()
    train_backend = make_backend(source.backend, train_sheet)
    policy = make_policy(spec.method, **spec.policy_kwargs())
    rules = spec.task.for_method(learned=policy.learned)  # the 2017 schedule: scripted methods cut every point
    train_task = ordered_task(spec.contour, train_sheet, rules, seed=spec.seed)
    same_sheet = train_sheet == spec.sheet
    same = same_sheet and source is spec
    backend = train_backend if same else make_backend(spec.backend, spec.sheet)
    task = train_task if same_sheet else CuttingTask(spec.contour, spec.sheet, rules, seed=spec.seed,
                                                     order=train_task.order)
    if hasattr(policy, "run_dir") and spec.run_dir:
        policy.run_dir = spec.policy_dir()
    if hasattr(policy, "outbox"):
        policy.outbox = {}  # the policy's files come back with the record: the driver writes them
    rows, prepare_error = [], None
    try:
        policy.prepare(train_task, train_backend)
    except SimulationUnstable as err:
        prepare_error = f"failed: {err}"
    prepare_s = time.perf_counter() - start
    episode = Episode(task, backend)
    media_errors: list[str] = []
    seeds = test_seeds(spec.seed, spec.episodes)
    for e, seed in enumerate(seeds):
        row = _episode_row(spec, e, seed)
        began = time.perf_counter()
        if prepare_error:
            row.update(status=prepare_error, score=float("nan"), symdiff=float("nan"))
        else:
            observer = spec.media.observer(episode_name(spec.backend, spec.contour.id, spec.method, e,
                                                        seed), spec.sheet) if spec.media else None
            try:
                result = episode.run(policy, seed=seed, observer=observer)
                row.update(status="leak" if result.leak else "ok", score=result.score, symdiff=result.symdiff,
                           steps=result.steps, updates=result.updates, refused_moves=result.refused_moves,
                           missed_pinches=result.missed_pinches,
                           pinch_points=json.dumps(result.pinch_points))
            except SimulationUnstable as err:
                row.update(status=f"failed: {err}", score=float("nan"), symdiff=float("nan"))
            finally:
                if observer is not None:
                    media_errors += [m for m in observer.close() if m not in media_errors]
        row["wall_s"] = round(time.perf_counter() - began, 4)
        rows.append(row)
    describe = policy.describe() if hasattr(policy, "describe") else {}
    curves = policy.learning_curves() if hasattr(policy, "learning_curves") and not prepare_error else []
    return {"key": spec.key(), "settings_key": spec.settings_key(), "git_commit": git_commit(),
            "shape": spec.contour.id, "method": spec.method, "train_seed": spec.train_seed,
            "prepared_on": source.backend, "test_seeds": seeds, "order": list(task.order), "curves": curves,
            "prepare_s": round(prepare_s, 3), "wall_s": round(time.perf_counter() - start, 3),
            "policy": describe, "rows": rows, "media_errors": media_errors,
            "files": dict(getattr(policy, "outbox", None) or {})}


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


def run_units(specs: list[UnitSpec], out: Path, workers: int = 1, progress: bool = True,
              executor: Executor | None = None, policies_from: Path | None = None) -> list[dict]:
    """Run (or load, when already finished) every unit; returns the unit records in ``specs`` order.

    The jobs go through ``executor`` (default: a local pool of ``workers``); a learned unit is
    split into candidate trainings (:mod:`benchmark.experiments.phases`) so that they spread over
    the workers; ``policies_from`` names a results folder whose matching trained candidates are copied. Only this process writes files. A failed job does not stop the others: the
    finished units are stored, then the first failure is raised (BenchmarkError: one line).
    """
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
    from . import phases  # noqa: PLC0415 - phases builds on this module

    own = executor is None
    executor = LocalExecutor(workers) if own else executor
    if isinstance(executor, LocalExecutor) and executor.workers > max(len(todo), 2) \
            and not any(phases.splits(specs[i]) for i in todo):  # more processes than jobs would only fork idle ones
        print(f"note: --workers {executor.workers} capped at {len(todo)}, the number of units to run", file=sys.stderr)
        executor.workers = max(len(todo), 1)
    bar = Progress(slots=executor.slots, enabled=progress)
    bar.add(len(specs), done=len(done))
    try:
        failures = phases.run(executor, [specs[i] for i in todo], out, bar,
                              lambda j, record: done.__setitem__(todo[j], record), policies_from)
    finally:
        bar.close()
        if own:
            executor.close()
    if failures:
        for what, outcome in failures[1:]:
            first = outcome.error.strip().splitlines()[-1] if outcome.error else ""
            print(f"error: {what} failed: {first}", file=sys.stderr)
        what, outcome = failures[0]
        if outcome.user_error:
            raise BenchmarkError(outcome.error)
        raise RuntimeError(f"{what} crashed:\n{outcome.error}")
    return [done[i] for i in range(len(specs))]
