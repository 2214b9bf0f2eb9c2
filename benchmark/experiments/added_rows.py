"""Rows added to a committed table from a folder of their own, held to the table's protocol.

A table that took hours (the spring Table 1) gains a method later: the new rows are computed by
``benchmark.run`` into a second folder (``table1-continuous/`` beside ``table1/``) with the same
settings, so that the table's own rows are neither recomputed nor rewritten. The report shows them
as one table only when both hold:

- the protocol is the same: every setting that changes an episode or a choice (backend, contours,
  sheet, task, seeds of test, selection and training, episodes, candidates, training seeds,
  hyperparameters) is equal in the two ``config.json``;
- the episodes are the same: both folders hold ``no-tension`` and its rows agree exactly, score and
  symmetric difference, on every (contour, test seed). No-tension has no choice to make, so equal rows
  mean the same sheets were cut; improvements stay paired with no-tension by test seed.

Otherwise the report says which of them failed and keeps the folders apart. Nothing is typed in.
"""

from __future__ import annotations

from dataclasses import dataclass

from baselines.registry import LEARNED_METHODS

from . import report

# The settings that change an episode or a choice (``args`` of benchmark.run), and the recorded ones.
PROTOCOL_ARGS = ("backend", "shapes", "episodes", "seed", "candidates", "learned_candidates", "selection_episodes",
                 "train_seeds", "contours", "hyperparams", "order", "rows", "cols", "noise", "gravity", "clip")
PROTOCOL_RECORDS = ("shapes", "seeds", "sheet", "task")
ADDED_FOLDERS = {"table1": "table1-continuous", "mujoco": "mujoco-continuous"}  # table folder -> the folder of rows added to it


@dataclass(frozen=True)
class Merge:
    rows: list[dict]  # the table's rows, then the added methods' rows
    methods: list[str]  # the table's methods, then the added ones
    added: list[str]  # the methods that came from the added folder
    refused: str = ""  # why the folders were not merged ("" when they were)


def protocol_difference(table: dict, added: dict) -> str:
    """The first setting in which two ``config.json`` differ, as ``name: a vs b``; ``""`` when none does."""
    for key in PROTOCOL_ARGS:
        a, b = (table.get("args") or {}).get(key), (added.get("args") or {}).get(key)
        if a != b:
            return f"--{key.replace('_', '-')}: {a!r} vs {b!r}"
    for key in PROTOCOL_RECORDS:
        if table.get(key) != added.get(key):
            return f"recorded {key} differ"
    return ""


def episode_difference(table_rows: list[dict], added_rows: list[dict]) -> str:
    """Where the two folders' no-tension episodes differ; ``""`` when they are the same episodes."""
    def baseline(rows):
        return {(r["shape"], r["seed"]): (r["score"], r["symdiff"]) for r in rows if r["method"] == "no-tension"}

    a, b = baseline(table_rows), baseline(added_rows)
    if not a or not b:
        return "no-tension is missing from one of the folders"
    if a.keys() != b.keys():
        return f"no-tension covers {len(a)} vs {len(b)} (contour, seed) episodes"
    for key in sorted(a):
        if a[key] != b[key]:
            return f"no-tension differs on contour {key[0]}, seed {key[1]}: {a[key]} vs {b[key]}"
    return ""


def merge(table: tuple[dict, list[dict]], added: tuple[dict, list[dict]]) -> Merge:
    """The table's (config, rows) with the added folder's methods, or the table alone and why not."""
    (table_config, table_rows), (added_config, added_rows) = table, added
    methods = list(table_config.get("methods", []))
    new = [m for m in added_config.get("methods", []) if m != "no-tension" and m not in methods]
    refused = (protocol_difference(table_config, added_config) or episode_difference(table_rows, added_rows)
               or ("" if new else "it adds no method"))
    if refused:
        return Merge(table_rows, methods, [], refused)
    return Merge(table_rows + [r for r in added_rows if r["method"] in new], methods + new, new)


def compute_per_contour(units: list[dict], method: str) -> float | None:
    """Minutes of compute per contour for ``method``: its units' wall time and their candidates' recorded
    training time (:func:`report.unit_train_s`) summed, over its contours; None when a unit has no
    training time recorded (a learned unit made before it was) or the method has no unit."""
    mine = [u for u in units if u.get("method") == method]
    if not mine or (method in LEARNED_METHODS and any("train_s" not in (u.get("policy") or {}) for u in mine)):
        return None
    contours = len({u.get("shape") for u in mine})
    return sum(float(u.get("wall_s", 0.0)) + report.unit_train_s(u) for u in mine) / 60 / contours
