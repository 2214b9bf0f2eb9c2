"""Executors: keyed, idempotent jobs on a local process pool or a Ray cluster; results come back as data.

A :class:`Job` is a module-level function and its (picklable) arguments, named by a
key that identifies its result: the same job run twice, anywhere, returns the same
result (every job seeds itself from its arguments). Executors only *run* jobs; the
driver (the runner) writes every file, so a worker never touches a results folder.

``local`` (the default) is a fork process pool of ``--workers N`` (in-process when N is 1);
``ray`` starts a local Ray instance, or joins a cluster with ``--ray-address ADDR`` /
``RAY_ADDRESS``. Ray repeats a job whose worker died (``max_retries``); a job that raises
comes back as an :class:`Outcome` with its error and the other jobs go on.

One thread per worker: the networks are tiny (32 x 32) and the sheets small, so a job
gains nothing from torch's intra-op threads or numba/OpenMP threading, and N workers with
N threads each oversubscribe the cores (measured slower on 2 cores); one thread per job
also keeps a job's floating-point reductions in one order, so a repeated job gives
bit-identical weights. Every worker therefore sets ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``
and ``NUMBA_NUM_THREADS`` to 1 (Ray: through the runtime environment, before anything is
imported) and calls ``torch.set_num_threads(1)``.
"""

from __future__ import annotations

import multiprocessing
import os
import socket
import sys
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Protocol

from tqdm import tqdm

from benchmark.core.errors import BenchmarkError, InvalidInput

EXECUTORS = ("local", "ray")
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
RAY_RETRIES = 3  # a job whose worker process died is run again elsewhere, this many times at most


@dataclass(frozen=True)
class Job:
    """``fn(*args)``, named by ``key`` (what its result depends on); ``label`` is for messages."""

    key: str
    fn: Callable
    args: tuple = ()
    label: str = ""


@dataclass
class Outcome:
    """A job's result, or its error (``user_error``: a BenchmarkError, one line; else a traceback)."""

    key: str
    value: object = None
    error: str | None = None
    user_error: bool = False

    @property
    def ok(self) -> bool:
        return self.error is None


def one_thread() -> None:
    """Make this process a one-thread worker (see the module docstring for why)."""
    os.environ.update(THREAD_ENV)
    if "torch" in sys.modules:  # the training jobs import torch themselves and seed_everything sets it again
        sys.modules["torch"].set_num_threads(1)


def call(job: Job) -> Outcome:
    """Run ``job`` in this process; its errors become data."""
    one_thread()
    try:
        return Outcome(job.key, job.fn(*job.args))
    except BenchmarkError as err:
        return Outcome(job.key, error=str(err), user_error=True)
    except Exception:  # noqa: BLE001 - reported by the driver with the traceback
        return Outcome(job.key, error=traceback.format_exc())


class Executor(Protocol):
    name: str

    @property
    def slots(self) -> int: ...  # jobs that run at once

    def run(self, jobs: list[Job]) -> Iterator[tuple[int, Outcome]]: ...  # (index in jobs, outcome) as they finish

    def close(self) -> None: ...


class LocalExecutor:
    """Today's process pool: fork workers, or this process when ``workers`` is 1."""

    name = "local"

    def __init__(self, workers: int = 1):
        if not isinstance(workers, int) or workers < 1:
            raise InvalidInput(f"invalid --workers {workers!r}; valid choices: integers >= 1")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    @property
    def slots(self) -> int:
        return self.workers

    def run(self, jobs: list[Job]) -> Iterator[tuple[int, Outcome]]:
        if self.workers <= 1 or len(jobs) <= 1:
            for i, job in enumerate(jobs):
                yield i, call(job)
            return
        if self._pool is None:  # one pool for the executor's life: the runner's phases reuse its workers
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("fork"),
                                             initializer=one_thread)
        futures = {self._pool.submit(call, job): i for i, job in enumerate(jobs)}
        for future in as_completed(futures):
            i = futures[future]
            try:
                yield i, future.result()
            except Exception as err:  # noqa: BLE001 - a worker that died (BrokenProcessPool)
                yield i, Outcome(jobs[i].key, error=f"worker lost: {type(err).__name__}: {err}")

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def _ray_call(job: Job) -> Outcome:
    return call(job)


def check_reachable(address: str, timeout: float = 3.0) -> None:
    """InvalidInput unless ``address`` (HOST:PORT, ray://HOST:PORT or auto) answers a TCP connection."""
    if address in ("auto", "local"):
        return
    host_port = address.split("://", 1)[-1]
    host, _, port = host_port.rpartition(":")
    if not host or not port.isdigit():
        raise InvalidInput(f"invalid --ray-address {address!r}; valid: HOST:PORT of a Ray head (e.g. 10.0.0.1:6379), "
                           "ray://HOST:10001 or auto")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as err:
        raise InvalidInput(f"cannot reach the Ray cluster at --ray-address {address!r} ({err.strerror or err}); "
                           "valid: the address `ray start --head` printed, with the head running") from None


class RayExecutor:
    """Jobs as Ray tasks (one CPU each, retried on a lost worker); a local instance unless ``address``."""

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None, max_retries: int = RAY_RETRIES):
        try:
            import ray
        except ImportError:
            raise InvalidInput("--executor ray needs Ray; valid: pip install -e \".[ray]\" (or --executor local)") \
                from None
        self.ray, self.max_retries, self._started = ray, max_retries, False
        address = address or os.environ.get("RAY_ADDRESS") or None
        if address:
            check_reachable(address)
        if not ray.is_initialized():
            options = {"address": address} if address else {"num_cpus": num_cpus, "include_dashboard": False}
            try:
                ray.init(**options, runtime_env={"env_vars": dict(THREAD_ENV)}, log_to_driver=False,
                         configure_logging=False)
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise InvalidInput(f"cannot start or join Ray ({str(err).splitlines()[0][:200]}); valid: "
                                   "--ray-address of a running head, or none for a local instance") from None
            self._started = True
        self._remote = ray.remote(num_cpus=1, max_retries=max_retries)(_ray_call)

    @property
    def slots(self) -> int:
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def run(self, jobs: list[Job]) -> Iterator[tuple[int, Outcome]]:
        refs = {self._remote.remote(job): i for i, job in enumerate(jobs)}
        pending = list(refs)
        while pending:
            ready, pending = self.ray.wait(pending, num_returns=1)
            i = refs[ready[0]]
            try:
                yield i, self.ray.get(ready[0])
            except Exception as err:  # noqa: BLE001 - the worker died more often than max_retries
                yield i, Outcome(jobs[i].key, error=f"worker lost: {type(err).__name__}: {str(err)[:300]}")

    def close(self) -> None:
        if self._started:
            self.ray.shutdown()
            self._started = False


def make_executor(name: str = "local", workers: int = 1, ray_address: str | None = None) -> Executor:
    """The executor of the command line's ``--executor``, ``--workers`` and ``--ray-address``."""
    if name not in EXECUTORS:
        raise InvalidInput(f"invalid --executor {name!r}; valid choices: {', '.join(EXECUTORS)}")
    if not isinstance(workers, int) or workers < 1:
        raise InvalidInput(f"invalid --workers {workers!r}; valid choices: integers >= 1")
    if name == "local":
        if ray_address:
            raise InvalidInput("--ray-address needs --executor ray; valid: --executor ray --ray-address ADDR")
        return LocalExecutor(workers)
    return RayExecutor(ray_address)


@dataclass
class Progress:
    """One bar over jobs: finished / running / failed, on every executor."""

    total: int = 0
    slots: int = 1
    enabled: bool = True
    finished: int = 0
    failed: int = 0
    _bar: tqdm | None = field(default=None, repr=False)

    def __post_init__(self):
        self._bar = tqdm(total=self.total, desc="jobs", unit="job", disable=not self.enabled)

    def add(self, n: int, done: int = 0) -> None:
        """``n`` more jobs, ``done`` of them already finished (loaded from an earlier run)."""
        self.total += n
        self.finished += done
        self._bar.total = self.total
        self._bar.update(done)
        self._show()

    def report(self, ok: bool, what: str = "") -> None:
        if ok:
            self.finished += 1
        else:
            self.failed += 1
        self._bar.update(1)
        self._show(what)

    def _show(self, what: str = "") -> None:
        running = max(0, min(self.slots, self.total - self.finished - self.failed))
        self._bar.set_postfix_str(f"finished {self.finished}, running {running}, failed {self.failed}"
                                  + (f" ({what})" if what else ""))

    def close(self) -> None:
        self._bar.close()
