"""Atomic file writes: a reader (or a crash, or a full disk) never sees a half-written result.

Every writer stages its bytes in a temporary file beside the target, fsyncs it and
renames it over the target. A target that exists and is not a regular file (a
device, a FIFO, a directory, a symlink) is refused, never replaced. A results
folder's files are written as one set (:func:`write_files_atomic`): every file is
staged before the first rename, so a failed write (ENOSPC) leaves the old set.
A failed write is one :class:`~benchmark.core.errors.WriteFailed` line.
"""

from __future__ import annotations

import csv
import io
import json
import os
import stat
import tempfile
from pathlib import Path

from .errors import InvalidInput, WriteFailed


def check_replaceable(path: str | Path) -> Path:
    """``path`` if it is absent or a regular file; InvalidInput for anything else (never replaced)."""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return path
    except OSError as err:
        raise WriteFailed(f"cannot write {str(path)!r} ({err.strerror})") from None
    if not stat.S_ISREG(mode):
        kind = "directory" if stat.S_ISDIR(mode) else "symlink" if stat.S_ISLNK(mode) else "special file"
        raise InvalidInput(f"{str(path)!r} exists and is a {kind}, not a regular file; valid: a new path or a "
                           "regular file to replace")
    return path


def _stage(path: Path, data: bytes) -> str:
    """Write ``data`` to a fsynced temporary file beside ``path``; returns its name."""
    check_replaceable(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
        return tmp
    except BaseException as err:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(err, OSError):
            raise WriteFailed(f"cannot write {str(path)!r} ({err.strerror or err}); nothing was replaced") from None
        raise


def write_files_atomic(files: dict[str | Path, bytes]) -> None:
    """Write several files as one set: all are staged first, then renamed; a failure replaces none."""
    staged: list[tuple[str, Path]] = []
    try:
        for path, data in files.items():
            staged.append((_stage(Path(path), data), Path(path)))
    except BaseException:
        for tmp, _ in staged:
            os.unlink(tmp)
        raise
    for tmp, path in staged:
        os.replace(tmp, path)


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    write_files_atomic({path: data})


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def json_bytes(obj) -> bytes:
    """``obj`` as indented, key-sorted JSON (numpy arrays and paths allowed), UTF-8."""
    return (json.dumps(obj, indent=2, sort_keys=True, default=_jsonable) + "\n").encode("utf-8")


def csv_bytes(rows: list[dict], columns: list[str]) -> bytes:
    """Rows as CSV with a header of ``columns`` (other keys dropped), UTF-8."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue().encode("utf-8")


def figure_bytes(figure, dpi: int = 100) -> bytes:
    """A matplotlib ``figure`` as PNG bytes; the figure is closed."""
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi)
    plt.close(figure)
    return buffer.getvalue()


def write_text_atomic(path: str | Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def write_json_atomic(path: str | Path, obj) -> None:
    write_bytes_atomic(path, json_bytes(obj))


def check_writable_dir(path: str | Path) -> Path:
    """Create ``path`` if needed and prove it is writable, else raise InvalidInput."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=path, prefix=".probe.")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise InvalidInput(f"output directory {str(path)!r} is not writable ({err.strerror}); "
                           "valid: a directory you can write to") from None
    return path


def _jsonable(value):
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
