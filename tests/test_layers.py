"""The layering of the package: `lint-imports` holds the contract and fails when a layer imports upwards;
importing a pure function pulls in nothing heavy."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))


def _lint(tree: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run([LINT, "--no-cache"], cwd=tree, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of the sources and the contract, to break on purpose."""
    tmp = tmp_path_factory.mktemp("layers")
    for package in ("benchmark", "baselines"):
        shutil.copytree(ROOT / package, tmp / package, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp / "pyproject.toml")
    return tmp


def test_the_contract_holds(tree):
    out = _lint(tree)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 broken" in out.stdout


@pytest.mark.parametrize("module, bad_import", [
    ("benchmark/core/metrics.py", "from benchmark.experiments import runner"),  # core -> experiments
    ("benchmark/tasks/episode.py", "import baselines.fixed"),  # tasks -> baselines
    ("benchmark/physics/spring.py", "from benchmark.tasks import episode"),  # physics -> tasks
    ("benchmark/core/geometry.py", "import mujoco"),  # the pure core never imports the engine
])
def test_an_upward_import_breaks_the_contract(tree, module, bad_import):
    path = tree / module
    original = path.read_text()
    try:
        path.write_text(original + f"\n{bad_import}  # noqa\n")
        out = _lint(tree)
    finally:
        path.write_text(original)
    assert out.returncode != 0
    assert "BROKEN" in out.stdout


def test_a_pure_module_pulls_in_no_runner_renderer_or_progress_bar():
    code = ("import sys\n"
            "from benchmark.experiments.axes import AXES, sheet_for\n"
            "from benchmark.core.metrics import grid_score\n"
            "from benchmark.tasks.episode import Episode\n"
            "heavy = ('OpenGL', 'tqdm', 'mujoco', 'torch', 'rerun', 'benchmark.experiments.runner', 'benchmark.media')\n"
            "print(sorted(m for m in sys.modules if m.startswith(heavy)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]"


def test_the_commit_is_dirty_for_changed_code_not_for_rewritten_results(tmp_path):
    from benchmark.core.provenance import git_commit

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "table.md").write_text("old\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "c")
    head = git_commit(tmp_path)
    assert head and len(head) == 40
    (tmp_path / "results" / "table.md").write_text("new\n")  # an earlier run rewrote a result
    assert git_commit(tmp_path) == head
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_commit(tmp_path) == head + "-dirty"
