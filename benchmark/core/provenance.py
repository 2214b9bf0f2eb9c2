"""Provenance of a result: the command line, the git commit of the code and the package versions.

Every results folder's ``config.json`` and every trained policy's ``config.json``
records these, so that a number can be traced to the code and settings that made it.
"""

from __future__ import annotations

import hashlib
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

PACKAGES = ("numpy", "numba", "scipy", "shapely", "mujoco", "dm_control", "gymnasium", "torch",
            "stable_baselines3", "sb3_contrib", "rerun-sdk", "gauze-tensioning-benchmark")


def package_version(package: str) -> str | None:
    """The installed version of ``package``, or None when it is not installed."""
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def versions(packages=PACKAGES) -> dict[str, str | None]:
    """Python's version and each package's (None: not installed)."""
    return {"python": platform.python_version(), **{name: package_version(name) for name in packages}}


def git_commit(where: str | Path | None = None) -> str | None:
    """HEAD of the checkout holding this code, ``-dirty`` when files outside ``results/`` changed; None outside git."""
    here = Path(where) if where is not None else Path(__file__).resolve().parent  # default: this code's checkout
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5, check=False,
                              cwd=here)
        # Result files rewritten by an earlier run do not make the code dirty: only changes outside results/ do.
        dirty = subprocess.run(["git", "status", "--porcelain", "--", ":/", ":(exclude,top)results"],
                               capture_output=True, text=True, timeout=5, check=False, cwd=here).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("-dirty" if dirty else "") if head.returncode == 0 else None


def command_line(prog: str | None = None, argv: list[str] | None = None) -> str:
    """The command as typed: ``prog`` (e.g. ``python -m benchmark.run``) and its arguments.

    Without ``prog``, this process's own ``sys.argv``, with a main module's path shown as ``-m``.
    """
    if prog is not None:
        return f"{prog} {shlex.join(sys.argv[1:] if argv is None else argv)}".rstrip()
    args = list(sys.argv)
    if args and args[0].endswith((".py",)) and "benchmark" in Path(args[0]).parts:
        module = ".".join(Path(args[0]).with_suffix("").parts[-2:])
        args[0:1] = ["-m", module]
    return shlex.join(["python", *args])


def source_fingerprint(paths, relative_to: str | Path | None = None) -> str:
    """sha256 (16 hex digits) of the named files' contents, in a sorted order; a missing file counts as absent.

    With ``relative_to``, each file is named by its path relative to that folder (a checkout's location
    does not change the fingerprint); else by its path as given.
    """
    digest = hashlib.sha256()
    base = None if relative_to is None else Path(relative_to).resolve()
    for path in sorted(Path(p).resolve() if base else Path(p) for p in paths):
        name = path.relative_to(base).as_posix() if base and path.is_relative_to(base) else path.as_posix()
        digest.update(name.encode() + b"\0")
        digest.update(path.read_bytes() if path.is_file() else b"<absent>")
        digest.update(b"\0")
    return digest.hexdigest()[:16]
