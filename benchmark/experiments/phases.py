"""The runner's jobs: units, and learned units split into their candidate trainings.

The unit of parallelism is the candidate training: a learned unit (``drl``, ``mdrl``) runs
in three phases through the executor:

1. plan: the cutting order and the candidate trainings the method would run
   (``candidate_jobs``: per candidate its checkpoint path, metadata and seed);
2. train: every candidate whose checkpoint is not already there is one job; its worker
   returns the checkpoint's bytes and the driver writes them (atomically);
3. finish: the unit itself (:func:`benchmark.experiments.runner.run_unit`), which loads the
   trained candidates from those checkpoints, picks the best and runs the test episodes.

A candidate is seeded by ``candidate_seed(seed, contour, index)`` whichever worker trains
it, so the results equal a unit trained in one process. The other units are one job each.
Workers return data only (a unit's record, a checkpoint's bytes, a policy's files); this
module, in the driver, writes every file. A failed job is reported and the rest go on;
a rerun plans again and trains only the candidates without a matching checkpoint.
"""

from __future__ import annotations

from pathlib import Path

from baselines.registry import LEARNED_METHODS, make_policy
from benchmark.core.atomic_io import write_bytes_atomic, write_json_atomic
from benchmark.physics import make_backend
from benchmark.tasks.episode import CuttingTask
from benchmark.tasks.segment_order import ordered_task

from .executor import Executor, Job, Outcome, Progress
from .runner import UnitSpec, run_unit


def splits(spec: UnitSpec) -> bool:
    """Whether ``spec`` runs as plan / train / finish (a learned method with a folder for its checkpoints)."""
    return spec.method in LEARNED_METHODS and bool(spec.run_dir)


def _train_sheet(spec: UnitSpec):
    return spec.train_sheet or spec.sheet


def plan_job(spec: UnitSpec) -> dict:
    """Phase 1 (worker): the training task's cutting order and the candidate trainings."""
    policy = make_policy(spec.method, **spec.policy_kwargs())
    task = ordered_task(spec.contour, _train_sheet(spec), spec.task.for_method(learned=True), seed=spec.seed)
    return {"order": list(task.order), "jobs": policy.candidate_jobs(task, spec.source().backend)}


def train_job(spec: UnitSpec, order: list[int], job: dict) -> bytes:
    """Phase 2 (worker): train one candidate; the bytes of its checkpoint."""
    from baselines.drl import candidate_checkpoint  # noqa: PLC0415 - torch only where something trains

    sheet = _train_sheet(spec)
    task = CuttingTask(spec.contour, sheet, spec.task.for_method(learned=True), seed=spec.seed, order=tuple(order))
    if job["segment"] is not None:
        task = task.local(job["segment"])
    return candidate_checkpoint(task, make_backend(spec.source().backend, sheet), job["meta"])


def unit_job(spec: UnitSpec) -> dict:
    """A whole unit, or phase 3 of a learned one (worker)."""
    return run_unit(spec)


def _what(spec: UnitSpec) -> str:
    return f"unit shape {spec.contour.id} / {spec.method}"


def run(executor: Executor, specs: list[UnitSpec], out: Path, bar: Progress, store,
        policies_from: Path | None = None) -> list[tuple[str, Outcome]]:
    """Run ``specs`` through ``executor``; ``store(j, record)`` for each finished unit (written already).

    ``policies_from``: another results folder whose trained candidates are copied instead of trained
    again when their metadata matches (same training settings and code: the same training key),
    e.g. a robustness study reusing Table 1's policies. Only the metadata JSON is read to match.
    Returns the failed jobs as (what, outcome), in the order they failed.
    """
    failures: list[tuple[str, Outcome]] = []

    def finish(j: int, outcome: Outcome) -> None:
        if not outcome.ok:
            failures.append((_what(specs[j]), outcome))
            bar.report(False, _what(specs[j]))
            return
        record = outcome.value
        for path, data in record.pop("files", {}).items():
            write_bytes_atomic(path, data)
        write_json_atomic(specs[j].path(out), record)
        store(j, record)
        bar.report(True, f"shape {specs[j].contour.id} {specs[j].method}")

    first = [Job(f"plan-{s.key()}" if splits(s) else s.key(), plan_job if splits(s) else unit_job, (s,),
                 f"plan {_what(s)}" if splits(s) else _what(s)) for s in specs]
    plans: dict[int, dict] = {}
    for j, outcome in executor.run(first):
        if splits(specs[j]):
            if outcome.ok:
                plans[j] = outcome.value
            else:
                failures.append((f"planning {_what(specs[j])}", outcome))
                bar.report(False, first[j].label)
        else:
            finish(j, outcome)
    if not plans:
        return failures

    from baselines.checkpoints import MAX_FILE_BYTES, matches  # noqa: PLC0415 - torch only where something trains

    trainings: list[tuple[int, Path, Job]] = []
    waiting: dict[Path, list[int]] = {}  # a checkpoint queued once, for every unit that needs it
    ready = 0
    for j, plan in plans.items():
        folder = specs[j].policy_dir()
        for job in plan["jobs"]:
            path = folder / job["path"]
            if path in waiting:  # another unit prepared the same way (e.g. a transfer unit and its source)
                waiting[path].append(j)
                continue
            if matches(path, job["meta"]):  # trained by an earlier run: not repeated
                ready += 1
                continue
            donor = None if policies_from is None else Path(policies_from) / "policies" / folder.name / job["path"]
            if donor is not None and matches(donor, job["meta"]) and donor.stat().st_size <= MAX_FILE_BYTES:
                write_bytes_atomic(path, donor.read_bytes())  # this folder keeps its own copy
                ready += 1
                continue
            label = f"candidate {job['path']} of {_what(specs[j])}"
            waiting[path] = [j]
            trainings.append((j, path, Job(f"{specs[j].train_key()}/{job['path']}", train_job,
                                           (specs[j], plan["order"], job), label)))
    bar.add(len(trainings) + ready, done=ready)
    blocked: set[int] = set()
    for k, outcome in executor.run([t[2] for t in trainings]):
        j, path, job = trainings[k]
        if outcome.ok:
            write_bytes_atomic(path, outcome.value)
            bar.report(True, job.label)
        else:
            failures.append((job.label, outcome))
            blocked.update(waiting[path])
            bar.report(False, job.label)
    last = [j for j in plans if j not in blocked]  # a unit with a failed candidate waits for a rerun
    for k, outcome in executor.run([Job(specs[j].key(), unit_job, (specs[j],), _what(specs[j])) for j in last]):
        finish(last[k], outcome)
    return failures
