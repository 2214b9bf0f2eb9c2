"""Whose results a folder holds: a run replaces a folder's top-level files only when they are its own.

A results folder's ``config.json`` lists the settings keys of the units that made
its tables (each hashes every setting a unit's numbers depend on). A run of the
same settings is the same study and may replace the files (a rerun, a resumed
run, newer code); a run with other settings refuses, naming the folder and the
files, unless ``--overwrite`` is given. A folder whose result files have no
readable ``config.json`` is never replaced without ``--overwrite``.
"""

from __future__ import annotations

import json
import time
from datetime import datetime, timezone
from pathlib import Path

from benchmark.core.errors import InvalidInput

MAX_CONFIG_BYTES = 64 * 2**20  # a config.json larger than this is not one of ours


def stored_unit_keys(out: Path) -> list[str] | None:
    """The sorted settings keys of the units recorded in ``out/config.json`` (``key`` in folders written
    before keys hashed the code), or None when there is no readable one."""
    path = out / "config.json"
    try:
        if path.stat().st_size > MAX_CONFIG_BYTES:
            return None
        units = json.loads(path.read_text())["units"]
        return sorted(str(u.get("settings_key", u["key"])) for u in units)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def claim(out: Path, files: list[str], unit_keys: list[str], overwrite: bool = False) -> None:
    """Raise InvalidInput when ``out`` holds any of ``files`` made by units other than ``unit_keys``."""
    existing = [name for name in files if (out / name).exists()]
    if not existing or overwrite:
        return
    if stored_unit_keys(out) != sorted(unit_keys):
        raise InvalidInput(f"{str(out)!r} holds results made with other settings ({', '.join(existing)}); "
                           "valid: another --out, or --overwrite to replace them")


class Invocation:
    """One invocation of a study over ``pairs`` (unit spec, the folder its unit files live in): its wall time,
    and the folder's invocation history for ``config.json``.

    Made before the units run. An invocation that finds none of its units stored and none of its learned
    units' checkpoint folders starts from scratch and starts the history afresh; a resumed one appends to the
    history in ``out/config.json`` when that records these settings (an invocation killed before it wrote
    its config.json is not in it). ``wall_s_from_scratch`` is the sum over a history that starts from scratch.
    """

    def __init__(self, out: Path, pairs: list) -> None:
        from .runner import LEARNED_METHODS  # noqa: PLC0415 - the runner builds on this module's neighbours

        self.out, self.keys = out, sorted(spec.settings_key() for spec, _ in pairs)
        # a unit file is named by its key: its presence is enough (the runner reads and checks it)
        self.reused = sum(spec.path(folder).is_file() for spec, folder in pairs)
        self.checkpoints = sum(spec.policy_dir().is_dir() for spec, _ in pairs
                               if spec.method in LEARNED_METHODS and spec.run_dir)
        self.started = datetime.now(timezone.utc).isoformat(timespec="seconds")
        self.began = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.began

    def _previous(self) -> list[dict]:
        if stored_unit_keys(self.out) != self.keys:
            return []
        try:
            history = json.loads((self.out / "config.json").read_text()).get("invocations")
        except (OSError, ValueError, AttributeError):
            return []
        ok = isinstance(history, list) and all(isinstance(h, dict) and isinstance(h.get("wall_s"), int | float)
                                               for h in history)
        return history if ok else []

    def fields(self, commit: str | None) -> dict:
        """The config.json fields: ``invocations``, ``wall_s_this_invocation``, ``wall_s_from_scratch``."""
        entry = {"started_utc": self.started, "wall_s": round(self.elapsed(), 2), "units": len(self.keys),
                 "units_reused": self.reused, "checkpoint_folders_found": self.checkpoints, "git_commit": commit}
        history = ([] if self.reused == 0 and self.checkpoints == 0 else self._previous()) + [entry]
        first = history[0]
        scratch = first.get("units_reused") == 0 and first.get("checkpoint_folders_found") == 0
        return {"invocations": history, "wall_s_this_invocation": entry["wall_s"],
                "wall_s_from_scratch": round(sum(h["wall_s"] for h in history), 2) if scratch else None}
