"""Transfer between the backends: methods prepared on one physics, tested on the other.

For a direction ``A:B`` every method is prepared on backend A (fixed and analytic choose their pinch
point on A's selection episodes, DRL and MDRL are trained and chosen on A) and tested twice on the same
test seeds: on A (its own physics) and on B (the other physics), each improvement paired with the
no-tension episodes of the backend it is tested on. A reader then sees whether a method's gain, and
its rank among the methods, survives a change of physics. The units are those of the runner
(:class:`benchmark.experiments.runner.UnitSpec` with ``prepare_backend``): resumable, keyed by code
and settings; ``--policies-from`` copies trained candidates (e.g. from ``results/table1``).

Writes ``results.csv`` (one row per episode, with ``prepared_on``), ``transfer.md`` and ``config.json``.
The command line over it is ``python -m benchmark.transfer``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from benchmark.core.atomic_io import csv_bytes, json_bytes, write_files_atomic
from benchmark.core.config import SheetConfig
from benchmark.core.errors import BenchmarkError, InvalidInput
from benchmark.core.provenance import git_commit, versions
from benchmark.core.seeds import selection_seeds, test_seeds
from benchmark.physics import BACKENDS
from benchmark.tasks.episode import TaskConfig

from . import statistics
from .cli import StudyArgs
from .results_folder import Invocation, claim
from .runner import UnitSpec
from .table1 import RESULT_COLUMNS, build_units, run_recording_failures

TRANSFER_FILES = ["results.csv", "transfer.md", "config.json"]
DEFAULT_DIRECTIONS = "spring:mujoco,mujoco:spring"


def parse_directions(text: str) -> list[tuple[str, str]]:
    """``A:B[,C:D]`` -> [(A, B), ...]; InvalidInput names the bad item and the valid choices."""
    out = []
    for item in [t.strip() for t in str(text).split(",")]:
        parts = item.split(":")
        if len(parts) != 2 or parts[0] not in BACKENDS or parts[1] not in BACKENDS or parts[0] == parts[1]:
            pairs = ", ".join(f"{a}:{b}" for a in BACKENDS for b in BACKENDS if a != b)
            raise InvalidInput(f"invalid --directions item {item!r}; valid: a comma list of {pairs}")
        if tuple(parts) not in out:
            out.append(tuple(parts))
    return out


def build_transfer_units(directions: list[tuple[str, str]], study: StudyArgs, episodes: int, seed: int,
                         sheet: SheetConfig, candidates: int, out: Path) -> list[UnitSpec]:
    """Per direction A:B: every unit prepared and tested on A, the same prepared on A and tested on B,
    and no-tension on B. Units shared by two directions (no-tension on a backend) appear once."""
    specs: dict[str, UnitSpec] = {}
    for source, target in directions:
        for spec in build_units(source, study, episodes, seed, sheet, TaskConfig(), candidates, out):
            moved = dataclasses.replace(spec, backend=target,
                                        prepare_backend="" if spec.method == "no-tension" else source)
            for s in (spec, moved):
                specs.setdefault(s.key(), s)
    return list(specs.values())


def _runs(rows: list[dict], prepared: str, tested: str, shape: int, method: str) -> np.ndarray:
    """Improvements of ``method`` prepared on ``prepared`` and tested on ``tested``, paired with the
    no-tension episodes on ``tested``."""
    mine = [r for r in rows if r["backend"] == tested and (r["method"] == "no-tension" or r["prepared_on"] == prepared)]
    return statistics.run_improvements(mine, shape, method)


def _mean(runs: list[np.ndarray]) -> statistics.Interval:
    """Mean over the contours that have runs, with its stratified bootstrap CI."""
    defined = [r for r in runs if len(r)]
    return statistics.bootstrap(defined, statistics.mean_of_means) if defined else statistics.NAN


def _ranks(means: dict[str, float]) -> dict[str, str]:
    defined = sorted((m for m in means if np.isfinite(means[m])), key=lambda m: -means[m])
    return {m: str(defined.index(m) + 1) if m in defined else "n/a" for m in means}


def transfer_markdown(rows: list[dict], directions: list[tuple[str, str]], shapes: list[int], methods: list[str],
                      command: str) -> str:
    lines = ["# Transfer between the backends", "", f"Produced by: `{command}`", "",
             "Each method is prepared (pinch point chosen, policy trained and chosen) on the first backend of a "
             "direction and tested on both, on the same test seeds; improvements are paired with the no-tension "
             "episodes of the backend tested on. Mean improvement over contours in % with 95 % stratified "
             "bootstrap CIs; the change is tested-on-other minus tested-on-own, with its CI; ranks by the mean.",
             ""]
    scored = [m for m in methods if m != "no-tension"]
    for source, target in directions:
        lines += [f"## Prepared on `{source}`, tested on `{source}` and on `{target}`", "",
                  f"| method | on {source} (own physics) | on {target} (other physics) | change (points) | "
                  f"rank on {source} | rank on {target} |", "|---|---|---|---|---|---|"]
        own = {m: [_runs(rows, source, source, s, m) for s in shapes] for m in scored}
        other = {m: [_runs(rows, source, target, s, m) for s in shapes] for m in scored}
        mean_own = {m: _mean(own[m]) for m in scored}
        mean_other = {m: _mean(other[m]) for m in scored}
        rank_own = _ranks({m: mean_own[m].value for m in scored})
        rank_other = _ranks({m: mean_other[m].value for m in scored})
        for m in scored:
            change = statistics.stratified_difference(list(zip(other[m], own[m])))
            lines.append(f"| {m} | {mean_own[m].text()} | {mean_other[m].text()} | {change.text()} | "
                         f"{rank_own[m]} | {rank_other[m]} |")
        same = all(rank_own[m] == rank_other[m] for m in scored)
        lines += ["", f"The ranking of the methods {'survives' if same else 'changes with'} the change of physics "
                      f"(prepared on {source}).", ""]
    return "\n".join(lines) + "\n"


def run_transfer(directions: list[tuple[str, str]], study: StudyArgs, *, episodes: int, seed: int, candidates: int,
                 sheet: SheetConfig, out: Path, workers: int, progress: bool, command: str, args: dict,
                 overwrite: bool = False, executor=None, policies_from: Path | None = None) -> str:
    """Run the transfer units of ``directions`` and write the folder's files; returns transfer.md."""
    specs = build_transfer_units(directions, study, episodes, seed, sheet, candidates, out)
    claim(out, TRANSFER_FILES, [s.settings_key() for s in specs], overwrite)
    commit = git_commit()  # read before any result file is rewritten
    invocation = Invocation(out, [(s, out) for s in specs])
    units, failure = run_recording_failures(specs, out, workers=workers, progress=progress, executor=executor,
                                            policies_from=policies_from)
    rows = [{**row, "prepared_on": spec.source().backend} for spec, unit in zip(specs, units) for row in unit["rows"]]
    text = transfer_markdown(rows, directions, study.shapes, study.methods, command)
    write_files_atomic({
        out / "results.csv": csv_bytes(rows, ["prepared_on"] + RESULT_COLUMNS),
        out / "transfer.md": text.encode("utf-8"),
        out / "config.json": json_bytes({
            "command": command, "args": args, "directions": [list(d) for d in directions],
            "sheet": dataclasses.asdict(sheet), "shapes": study.shapes, "methods": study.methods,
            "seeds": {"test": test_seeds(seed, episodes), "selection": selection_seeds(seed, study.selection_episodes),
                      "train": list(range(study.train_seeds))},
            "units": [{"backend": s.backend, "prepared_on": s.source().backend, "shape": u["shape"],
                       "method": u["method"], "train_seed": u.get("train_seed", 0), "key": u["key"],
                       "settings_key": u["settings_key"], "git_commit": u.get("git_commit"), "policy": u["policy"],
                       "wall_s": u["wall_s"]} for s, u in zip(specs, units)],
            "versions": versions(), "git_commit": commit, **invocation.fields(commit)}),
    })
    if failure is not None:
        raise BenchmarkError(f"{failure}; the other units were written, the failed ones as n/a")
    return text

