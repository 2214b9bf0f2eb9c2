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
