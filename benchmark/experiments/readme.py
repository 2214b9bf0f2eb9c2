"""The study's report, ``results/README.md``, written from the results folders and nothing else.

Every figure in the report is read from a folder's ``results.csv``, ``summary.csv`` and
``config.json`` (each written by the command it names) or computed from them here (aggregates,
claims); nothing is typed in. The command line over it is ``python -m benchmark.report``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from baselines.registry import LEARNED_METHODS
from benchmark.core.atomic_io import write_bytes_atomic
from benchmark.core.errors import InvalidInput
from benchmark.core.provenance import git_commit

from . import added_rows, claims, report, variants
from .curves import CURVES_FILE, LEGACY_CURVES_FILE

MAX_BYTES = 64 * 2**20  # a results file larger than this is not one of ours
TABLE1_FOLDERS = [("table1", "Table 1, `spring` backend"), ("mujoco", "Table 1, `mujoco` backend"),
                  ("spring-1-candidate", "Table 1, `spring` backend, with the `mujoco` table's training budget"),
                  ("spring", "The default run (README command 1), `spring` backend")]
STUDY_FOLDERS = [("robustness/noise", "Robustness to process noise (the seed paper's Fig. 5)"),
                 ("robustness/gravity", "Robustness to gravity (the seed paper's Fig. 6)"),
                 ("robustness/resolution", "Robustness to mesh resolution"),
                 ("robustness-mujoco/noise", "Robustness to process noise, `mujoco` backend"),
                 ("robustness-mujoco/gravity", "Robustness to gravity, `mujoco` backend"),
                 ("robustness-mujoco/resolution", "Robustness to mesh resolution, `mujoco` backend")]
BUDGETS = {"table1": 2 * 3600}  # seconds: the protocol's budget for a spring Table 1 on 2 cores
NUMERIC = {"shape": int, "seed": int, "train_seed": int, "episode": int, "score": float, "symdiff": float,
           "value": float}


def _text(path: Path) -> str:
    if path.stat().st_size > MAX_BYTES:
        raise InvalidInput(f"{str(path)!r} is larger than {MAX_BYTES} bytes; valid: a results file of this suite")
    return path.read_text(encoding="utf-8")


def read_rows(path: Path) -> list[dict]:
    """The episode rows of a ``results.csv``, numbers parsed (nan where empty)."""
    rows = []
    for row in csv.DictReader(io.StringIO(_text(path))):
        for key, kind in NUMERIC.items():
            if key in row:
                try:
                    row[key] = kind(row[key]) if row[key] != "" else (0 if kind is int else math.nan)
                except ValueError:
                    raise InvalidInput(f"{str(path)!r}: column {key} holds {row[key]!r}; valid: numbers") from None
        rows.append(row)
    return rows


def read_config(folder: Path) -> dict:
    try:
        config = json.loads(_text(folder / "config.json"))
    except (OSError, ValueError) as err:
        raise InvalidInput(f"cannot read {str(folder / 'config.json')!r} ({type(err).__name__}); valid: a results "
                           "folder written by benchmark.run, benchmark.study or benchmark.compare") from None
    if not isinstance(config, dict):
        raise InvalidInput(f"{str(folder / 'config.json')!r} is not a JSON object; valid: a results folder")
    return config


def wall_time(config: dict) -> str:
    """The folder's wall time as a sentence: from scratch (summed over its invocations) where its recorded
    history starts from an empty folder, else only the last invocation's."""
    history = config.get("invocations") if isinstance(config.get("invocations"), list) else []
    scratch = config.get("wall_s_from_scratch")
    parts = " + ".join(f"{float(h['wall_s']) / 60:.1f}" for h in history)  # minutes per recorded invocation
    if scratch is not None and history:
        resumed = "" if len(history) == 1 else f" over {len(history)} invocations ({parts} min)"
        return (f"Wall time from scratch: **{float(scratch) / 60:.1f} min**{resumed}, started "
                f"{history[0].get('started_utc', '?')}")
    wall = config.get("wall_s_this_invocation")
    if wall is None:
        return "Wall time: not recorded"
    recorded = f"; its recorded invocations: {parts} min" if len(history) > 1 else ""
    return (f"Wall time of its last invocation: {float(wall) / 60:.1f} min (a resumed run counts only what it "
            f"computed; no from-scratch time is recorded for this folder{recorded})")


def provenance(config: dict) -> str:
    """Command, wall time, commit and the main package versions of a folder, as one markdown paragraph."""
    versions = config.get("versions") or {}
    names = ("python", "numpy", "numba", "mujoco", "torch", "stable_baselines3", "sb3_contrib")
    shown = ", ".join(f"{n} {versions[n]}" for n in names if versions.get(n))
    units = config.get("units") or []
    compute = sum(float(u.get("wall_s", 0.0)) + report.unit_train_s(u) for u in units) / 60
    untimed = sum(1 for u in units if u.get("method") in LEARNED_METHODS and "train_s" not in (u.get("policy") or {}))
    commits = sorted({u.get("git_commit") for u in units if u.get("git_commit")})
    wall_text = wall_time(config)
    args = config.get("args") or {}
    budget = "" if args.get("learned_candidates") is None else (
        f" Training budget: **{args['learned_candidates']} candidate pinch point(s)** per learned unit and training "
        f"seed (`--learned-candidates`; the paper's 30, which the scripted fixed keeps: {args.get('candidates')}).")
    stale = "" if "seeds" in config else (
        " **Made before the evaluation protocol** (no test, selection or training seeds recorded: its episodes "
        "predate the seeded run-to-run variation and its choices were made on its test episodes); rerun its "
        "command to regenerate it.")
    return (f"Command: `{config.get('command', '?')}`. {wall_text} "
            f"(workers: {config.get('args', {}).get('workers', '?')}); "
            f"compute summed over its {len(units)} units (preparation, test episodes and the training time "
            f"each candidate's checkpoint records, also a checkpoint copied with --policies-from): {compute:.1f} min"
            + (f" ({untimed} learned units were computed before their trainings' time was recorded: those trainings "
               "are not in this sum)" if untimed else "")
            + f". Written at commit `{config.get('git_commit')}`; units computed at "
            f"{', '.join(f'`{c}`' for c in commits) or 'n/a'}. Versions: {shown}.{budget}{stale}")


def aggregate_table(rows: list[dict], shapes: list[int], methods: list[str]) -> list[str]:
    """Per method: mean and IQM with stratified bootstrap CIs, std across shapes, contours improved / worse."""
    agg = report.aggregates(rows, shapes, methods)
    lines = ["| method | mean improvement (%, 95 % CI) | IQM (%, 95 % CI) | std across shapes (%) | "
             "contours improved / worse (CI) | runs |", "|---|---|---|---|---|---|"]
    for m in methods:
        if m == "no-tension":
            continue
        a = agg[("improvement", m)]
        lines.append(f"| {m} | {a.mean.text()} | {a.iqm.text()} | {report.pct(a.std)} | "
                     f"{a.improved} / {a.worse} of {a.contours} | {a.runs} |")
    return lines


def _claim_rows(verdicts: list[claims.Verdict]) -> list[str]:
    lines = ["| claim | source | verdict | figures |", "|---|---|---|---|"]
    lines += [f"| {v.claim} | {v.source} | **{v.verdict}** | {v.figures} |" for v in verdicts]
    return lines


def claims_for(table1: tuple[list[dict], list[int], list[str]] | None, noise: list[dict] | None,
               gravity: list[dict] | None) -> list[claims.Verdict]:
    """The seed paper's and the 2017 study's claims against the spring Table 1 and robustness studies."""
    seed, study2017 = "seed paper (MDRL, 2019)", "2017 study (Thananjeyan et al.)"
    out: list[claims.Verdict] = []
    rows, shapes, methods = table1 if table1 else ([], [], [])
    have = set(methods)
    if {"drl", "mdrl"} <= have:
        out.append(claims.beats(rows, shapes, "mdrl", "drl", "MDRL beats DRL on average", seed))
        out.append(claims.smaller_spread(rows, shapes, "mdrl", "drl", "MDRL has the smaller std across shapes", seed))
    else:
        out += [claims.Verdict(c, seed, claims.MISSING, "drl or mdrl not in Table 1")
                for c in ("MDRL beats DRL on average", "MDRL has the smaller std across shapes")]
    others = [m for m in ("fixed", "drl", "mdrl") if m in have]
    out.append(claims.worst(rows, shapes, "analytic", others, "analytic is the worst method", seed)
               if "analytic" in have else claims.Verdict("analytic is the worst method", seed, claims.MISSING, ""))
    for name, study in (("noise", noise), ("gravity", gravity)):
        text = f"MDRL is the most robust to {name}"
        if study and "mdrl" in {r["method"] for r in study}:
            rivals = sorted({r["method"] for r in study} - {"mdrl", "no-tension"})
            out.append(claims.most_robust(study, "mdrl", rivals, name, text, seed))
        else:
            out.append(claims.Verdict(text, seed, claims.MISSING, f"no {name} study with mdrl"))
    for method, level in (("fixed", 0.30), ("analytic", 0.10), ("drl", 0.43)):
        out.append(claims.level(rows, shapes, method, level, f"{method} improves about {100 * level:.0f} % over "
                                "no-tension", study2017))
    return out


def added_section(results: Path, name: str, config: dict, rows: list[dict]) -> tuple[list[dict], list[str], list[str]]:
    """The rows of ``added_rows.ADDED_FOLDERS[name]`` joined to the table ``name`` (:mod:`benchmark.experiments.added_rows`): the
    table's rows and methods with the added ones, and the report lines that say where they came from, what
    they cost per contour and whether they fit the Table 1 budget; the table alone when the protocols differ."""
    added = added_rows.ADDED_FOLDERS[name]
    added_config = read_config(results / added)
    merged = added_rows.merge((config, rows), (added_config, read_rows(results / added / "results.csv")))
    head = f"**Rows added from `{added}/`**"
    if merged.refused:
        return rows, merged.methods, [f"{head}: not joined to this table, because {merged.refused}.", ""]
    lines = [f"{head} ({', '.join(merged.added)}), computed later by a command of their own with this table's "
             "protocol (every setting equal, and the no-tension episodes identical, contour by contour and seed by "
             "seed; their improvements are paired with the same no-tension runs as the rows above). "
             + provenance(added_config), ""]
    units = (config.get("units") or []) + (added_config.get("units") or [])
    costs, counterparts = [], {v: c for v, c, _ in variants.PAIRS}
    for m in merged.added:
        mine = added_rows.compute_per_contour(units, m)
        counterpart = counterparts.get(m)
        costs.append(f"{m} {mine:.1f} min" if mine is not None else f"{m} not recorded")
        if counterpart in merged.methods:
            theirs = added_rows.compute_per_contour(units, counterpart)
            costs[-1] += (f" ({counterpart}: {theirs:.1f} min)" if theirs is not None else
                          f" ({counterpart}: not recorded, its units predate the training-time record)")
    scratch, budget_s = added_config.get("wall_s_from_scratch"), BUDGETS.get(name)
    if scratch is None:
        budget = " No from-scratch wall time is recorded for the added rows."
    else:
        budget = (f" The added rows took **{float(scratch) / 60:.1f} min** of wall time from scratch on "
                  f"{(added_config.get('args') or {}).get('workers', '?')} workers")
        if budget_s is not None:
            over = float(scratch) - budget_s
            budget += (": " + ("within" if over <= 0 else f"over by {over / 60:.1f} min")
                       + f" the {budget_s / 3600:.0f}-hour budget of a Table 1")
            both = config.get("wall_s_from_scratch")
            if both is not None:
                budget += (f"; with the table's own rows ({float(both) / 60:.1f} min), all of them take "
                           f"{(float(both) + float(scratch)) / 60:.1f} min")
        budget += "."
    lines += [f"Compute per contour, units and their candidates' trainings: {'; '.join(costs)}.{budget}", ""]
    return merged.rows, merged.methods, lines


ACTION_FOLDERS = ("continuous-action/continuous", "continuous-action/continuous-3d")


def action_choice(results: Path) -> list[str]:
    """The measurement behind the continuous rows' action: the same method trained with planar and with
    3-D moves (two folders of benchmark.run, same contours and seeds), compared by
    :func:`benchmark.experiments.variants.compare`; empty when either folder is missing."""
    folders = [results / name for name in ACTION_FOLDERS]
    if not all((f / "results.csv").is_file() for f in folders):
        return []
    rows, shapes, method = [], None, None
    for folder, name in zip(folders, ACTION_FOLDERS):
        config = read_config(folder)
        learned = [m for m in config.get("methods", []) if m != "no-tension"]
        if len(learned) != 1 or (method is not None and learned != [method]):
            return [f"(`{name}`: expected one learned method, the same in both folders; not compared)", ""]
        method, shapes = learned[0], shapes or config.get("shapes", [])
        action = name.rsplit("/", 1)[1]
        for row in read_rows(folder / "results.csv"):
            if row["method"] == "no-tension":
                if name == ACTION_FOLDERS[0]:
                    rows.append(row)
            else:
                rows.append({**row, "method": action})
    result = variants.compare(rows, shapes, "continuous-3d", "continuous", "the vertical component")
    lines = [f"## The continuous action: planar or 3-D moves (`{ACTION_FOLDERS[0]}/`, `{ACTION_FOLDERS[1]}/`)", ""]
    for folder in folders:
        lines += [provenance(read_config(folder)), ""]
    lines += [f"`{method}` with 3-D moves (dx, dy, dz) against planar moves (dx, dy), on contours "
              f"{', '.join(str(s) for s in shapes)}, the same test seeds: {result.verdict} "
              f"({result.difference.text()} points of improvement; better on {result.better} and worse on "
              f"{result.worse} of {result.contours} contours beyond their CIs).", ""]
    return lines


def build(results: Path, figures: dict[str, bytes] | None = None) -> str:
    """The report's markdown for the folders found under ``results``; the figures it links that it draws
    itself go into ``figures`` (file name under ``results`` -> PNG bytes) when given."""
    commit = git_commit()
    lines = ["# Results: the report of this suite's study", "",
             "Written by `python -m benchmark.report` from the results folders below (every number is read from "
             "their result files or computed from them here); report written at commit "
             f"`{commit}`. Each folder's `table.md` has the full per-contour tables; `config.json` every setting, "
             "the seeds, the versions and the commit of each unit. How a number is made: `docs/metrics.md` "
             "(improvement, confidence intervals), `docs/methods.md` (the methods and what they choose on "
             "selection episodes).", ""]
    table1 = None
    by_folder: dict[str, tuple] = {}  # folder -> (rows, shapes, methods), for the claims at the mujoco budget
    studies: dict[str, list[dict]] = {}
    for name, title in TABLE1_FOLDERS:
        folder = results / name
        if not (folder / "results.csv").is_file():
            continue
        config, rows = read_config(folder), read_rows(folder / "results.csv")
        shapes, methods = config.get("shapes", []), config.get("methods", [])
        added_lines, added_folder = [], added_rows.ADDED_FOLDERS.get(name)
        if added_folder and (results / added_folder / "results.csv").is_file():
            rows, methods, added_lines = added_section(results, name, config, rows)
        by_folder[name] = (rows, shapes, methods)
        if name == "table1":
            table1 = (rows, shapes, methods)
        lines += [f"## {title} (`{name}/`)", "", provenance(config), "", *added_lines,
                  *aggregate_table(rows, shapes, methods), "",
                  f"Per contour: [`{name}/table.md`]({name}/table.md). Improvement per contour with 95 % CIs, the "
                  "last group the mean over contours:", "", f"![improvement]({name}/improvement.png)", ""]
        if added_lines:
            lines += [f"The added rows per contour: [`{added_folder}/table.md`]({added_folder}/table.md).", "",
                      f"![improvement]({added_folder}/improvement.png)", ""]
        variant_lines = variants.section(rows, shapes, methods)
        if variant_lines:
            lines += ["### Beyond the paper: arbitrary-direction tensioning and a second algorithm", "",
                      "Each variant against its counterpart on the same contours and test seeds "
                      "(`benchmark/experiments/variants.py`):", "", *variant_lines, ""]
        if (folder / "learning_curves.png").is_file():
            data = next((f for f in (CURVES_FILE, LEGACY_CURVES_FILE) if (folder / f).is_file()), CURVES_FILE)
            lines += ["Learning curves of the chosen policies (every trained candidate's curve: "
                      f"[`{name}/{data}`]({name}/{data})):", "",
                      f"![learning curves]({name}/learning_curves.png)", ""]
    for name, title in STUDY_FOLDERS:
        folder = results / name
        if not (folder / "results.csv").is_file():
            continue
        config, rows = read_config(folder), read_rows(folder / "results.csv")
        studies[name] = rows
        lines += [f"## {title} (`{name}/`)", "", provenance(config), "",
                  f"Table: [`{name}/table.md`]({name}/table.md).", "", f"![{name}]({name}/robustness.png)", ""]
    noise, gravity = studies.get("robustness/noise"), studies.get("robustness/gravity")  # spring: the main claims
    if (results / "compare" / "compare.md").is_file():
        config = read_config(results / "compare")
        lines += ["## The two backends compared (`compare/`)", "", provenance(config), "",
                  "Side by side, rank agreement and the static deformation check: "
                  "[`compare/compare.md`](compare/compare.md).", ""]
    lines += action_choice(results)
    if (results / "transfer" / "transfer.md").is_file():
        config = read_config(results / "transfer")
        text = (results / "transfer" / "transfer.md").read_text()
        tables = "## " + text.split("\n## ", 1)[1] if "\n## " in text else ""
        lines += ["## Transfer between the backends (`transfer/`)", "", provenance(config), "",
                  "Prepared on one backend, tested on both: [`transfer/transfer.md`](transfer/transfer.md).", "",
                  *[("#" + t if t.startswith("## ") else t) for t in tables.splitlines()], ""]
    lines += ["## Claims", "", "Each claim of the seed paper and of the 2017 study against this suite's numbers "
              "(`spring` Table 1 and robustness studies). A comparison holds when the 95 % CI of the difference "
              "lies on the claimed side of zero and does not hold when it lies on the other side; a claimed level "
              f"holds when the CI of the mean meets the claim +/- {100 * claims.LEVEL_BAND:.0f} points. The 2017 "
              "figures were measured on the 2017 contours, this suite's on its own 17.", "",
              *_claim_rows(claims_for(table1, noise, gravity)), ""]
    lines += budget_claims(by_folder, studies)
    question, figure = variants.open_question(by_folder, dict(TABLE1_FOLDERS))
    lines += question
    if figure is not None and figures is not None:
        figures[variants.FIGURE] = figure
    return "\n".join(lines)


def budget_claims(tables: dict[str, tuple], studies: dict[str, list[dict]]) -> list[str]:
    """The claims again on the two tables of the same training budget (``spring-1-candidate/`` and ``mujoco/``,
    the mujoco robustness studies beside the latter): does a verdict survive the change of physics?"""
    if not {"spring-1-candidate", "mujoco"} <= set(tables):
        return []
    spring = claims_for(tables["spring-1-candidate"], None, None)
    mujoco = claims_for(tables["mujoco"], studies.get("robustness-mujoco/noise"),
                        studies.get("robustness-mujoco/gravity"))
    lines = ["### The same claims at the `mujoco` table's training budget, on both backends", "",
             "`spring-1-candidate/` and `mujoco/` train the learned methods with the same budget; the robustness "
             "claims on `mujoco` use `robustness-mujoco/` (no spring robustness study at this budget). A verdict "
             "that differs between the columns depends on the physics.", "",
             "| claim | `spring`, same budget | `mujoco` |", "|---|---|---|"]
    for a, b in zip(spring, mujoco):
        lines.append(f"| {a.claim} | **{a.verdict}**: {a.figures} | **{b.verdict}**: {b.figures} |")
    return lines + [""]


def write_report(results: Path) -> Path:
    path = results / "README.md"
    figures: dict[str, bytes] = {}
    text = build(results, figures)
    for name, data in figures.items():
        write_bytes_atomic(results / name, data)
    write_bytes_atomic(path, text.encode("utf-8"))
    return path
