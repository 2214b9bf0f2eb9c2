"""The Ray executor on a local Ray instance (2 CPUs): same results as local, lost workers, resumed reruns."""

import os
import signal
import threading
import time

import pytest

from benchmark.experiments.executor import LocalExecutor
from benchmark.experiments.runner import run_units
from benchmark.run import main

from .test_executor import results, rows, specs, study

ray = pytest.importorskip("ray", reason="ray is not installed (pip install -e '.[ray]'); the Ray tests need it")


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, configure_logging=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_local_and_ray_give_identical_results(tmp_path):
    assert main(study(tmp_path, tmp_path / "local", "--executor", "local", "--workers", "2")) == 0
    assert main(study(tmp_path, tmp_path / "ray", "--executor", "ray")) == 0
    assert results(tmp_path / "local") == results(tmp_path / "ray")


def _kill_one_worker(killed: list) -> None:
    import psutil
    deadline = time.time() + 120
    while time.time() < deadline and not killed:
        for proc in psutil.process_iter(["cmdline"]):
            if "ray::_ray_call" in " ".join(proc.info["cmdline"] or []):
                os.kill(proc.pid, signal.SIGKILL)
                killed.append(proc.pid)
                return
        time.sleep(0.05)


def test_a_killed_ray_worker_repeats_its_job(tmp_path):
    from benchmark.experiments.executor import RayExecutor

    reference = run_units(specs(tmp_path / "ref"), tmp_path / "ref", workers=2, progress=False)
    killed: list = []
    killer = threading.Thread(target=_kill_one_worker, args=(killed,))
    killer.start()
    units = run_units(specs(tmp_path / "ray"), tmp_path / "ray", progress=False, executor=RayExecutor())
    killer.join()
    assert killed and rows(units) == rows(reference)


def test_a_lost_job_is_reported_and_a_rerun_finishes_only_it(tmp_path):
    from benchmark.experiments.executor import RayExecutor

    out = tmp_path / "ray"
    killed: list = []
    killer = threading.Thread(target=_kill_one_worker, args=(killed,))
    killer.start()
    with pytest.raises(RuntimeError, match="worker lost"):  # no retries: the killed job fails, the rest go on
        run_units(specs(out), out, progress=False, executor=RayExecutor(max_retries=0))
    killer.join()
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    assert killed and any(p.parent.name == "units" for p in before)
    units = run_units(specs(out), out, progress=False, executor=LocalExecutor(1))
    after = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    assert all(after[p] == t for p, t in before.items() if p.parent.name in ("units", "candidates"))
    assert len([p for p in after if p.parent.name == "units"]) == 4
    assert rows(units) == rows(run_units(specs(tmp_path / "ref"), tmp_path / "ref", workers=2, progress=False))
