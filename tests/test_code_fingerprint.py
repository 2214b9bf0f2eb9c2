"""A unit's key hashes the code that computes it: a changed line of a baseline recomputes that method's units
and no others; the folder's ownership follows the settings, so a rerun by newer code may replace its tables."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDY = ["--shapes", "11", "--methods", "no-tension,fixed", "--episodes", "1", "--candidates", "2", "--rows", "10",
         "--cols", "10", "--workers", "1", "--no-progress"]


def _run(tree: Path, out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    return subprocess.run([sys.executable, "-m", "benchmark.run", *STUDY, "--out", str(out)], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=300)


def _units(out: Path) -> dict[str, set[tuple[str, int]]]:
    """method -> {(unit file name, modification time in ns)}."""
    units: dict[str, set] = {}
    for path in (out / "units").glob("*.json"):
        units.setdefault(json.loads(path.read_text())["method"], set()).add((path.name, path.stat().st_mtime_ns))
    return units


def test_a_changed_baseline_recomputes_its_units_and_no_others(tmp_path):
    tree = tmp_path / "tree"
    for part in ("benchmark", "baselines", "models"):
        shutil.copytree(ROOT / part, tree / part, ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path / "out"
    first = _run(tree, out)
    assert first.returncode == 0, first.stderr
    before = _units(out)
    assert set(before) == {"no-tension", "fixed"}
    fixed = tree / "baselines" / "fixed.py"
    fixed.write_text(fixed.read_text() + "\n# a changed line\n")
    second = _run(tree, out)  # the same settings: the folder is this study's, no --overwrite needed
    assert second.returncode == 0, second.stderr
    after = _units(out)
    assert after["no-tension"] == before["no-tension"]  # the same file, not rewritten: its code did not change
    new = after["fixed"] - before["fixed"]
    assert before["fixed"] <= after["fixed"] and len(new) == 1  # recomputed under a new key; the old unit is kept
    [(name, _)] = new
    config = json.loads((out / "config.json").read_text())
    assert [u["key"] for u in config["units"] if u["method"] == "fixed"] == [name.rsplit("-", 1)[1][:-len(".json")]]


def _fingerprints(tree: Path) -> dict[str, str]:
    """(method, backend) -> code fingerprint, computed by the code of ``tree`` in a fresh process."""
    script = ("import json; from benchmark.experiments.runner import code_fingerprint as f; "
              "print(json.dumps({f'{m}/{b}': f(m, b) for m in ('no-tension', 'fixed', 'drl') "
              "for b in ('spring', 'mujoco')}))")
    out = subprocess.run([sys.executable, "-c", script], cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)},
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(out.stdout)


def _copy(tmp_path: Path, name: str) -> Path:
    tree = tmp_path / name
    for part in ("benchmark", "baselines", "models"):
        shutil.copytree(ROOT / part, tree / part, ignore=shutil.ignore_patterns("__pycache__"))
    return tree


def test_the_fingerprint_follows_the_code_not_where_it_lies(tmp_path):
    assert _fingerprints(_copy(tmp_path, "a")) == _fingerprints(_copy(tmp_path, "elsewhere/b"))


def test_a_backend_or_a_new_method_recomputes_only_what_depends_on_it(tmp_path):
    before = _fingerprints(_copy(tmp_path, "before"))
    tree = _copy(tmp_path, "mujoco-changed")
    model = tree / "benchmark" / "physics" / "mujoco_backend.py"
    model.write_text(model.read_text() + "\n# a changed line\n")
    after = _fingerprints(tree)
    assert {k for k in before if before[k] != after[k]} == {"no-tension/mujoco", "fixed/mujoco", "drl/mujoco"}
    tree = _copy(tmp_path, "method-added")
    registry = tree / "baselines" / "registry.py"
    registry.write_text(registry.read_text().replace(
        '"mdrl": ("baselines.mdrl", "MDRL"),', '"mdrl": ("baselines.mdrl", "MDRL"),\n    "extra": ("baselines.mdrl", "MDRL"),'))
    assert '"extra"' in registry.read_text()
    assert _fingerprints(tree) == before  # another method's entry: no unit of these methods changes
