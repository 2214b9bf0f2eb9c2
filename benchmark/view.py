"""`python -m benchmark.view FILE.rrd`: open an episode recording in the Rerun viewer.

With a display, starts the viewer that ships with rerun-sdk (``rerun FILE.rrd``)
and returns at once (``--wait`` waits for it to close). Without a display, it
says what the file holds and how to view it: ``rerun FILE.rrd`` on a machine
with a display, or ``rerun --serve-web FILE.rrd`` to serve it to a browser.
``--summary`` only prints the contents. Errors are one line, exit status 2.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from pathlib import Path

from benchmark.core.errors import BenchmarkError
from benchmark.experiments.cli import exit_on_user_error
from benchmark.media.recording import read_recording


def has_display() -> bool:
    """Whether a window can be opened: always on macOS and Windows, on Linux when X11 or Wayland is set."""
    if sys.platform == "darwin" or sys.platform.startswith("win"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def viewer_command(path: Path, *extra: str) -> list[str]:
    """The Rerun viewer of this environment (the ``rerun`` binary of rerun-sdk) on ``path``."""
    return [sys.executable, "-m", "rerun_cli", *extra, str(path)]


def describe(path: Path) -> str:
    """A few lines on what a recording holds (raises InvalidInput when it is not a readable .rrd)."""
    info = read_recording(path)
    steps = info.steps
    span = f"{len(steps)} steps ({steps[0]}..{steps[-1]})" if len(steps) else "no steps"
    scalars = ", ".join(f"{k.split('/')[-1]}={v:g}" for k, v in sorted(info.scalars.items()))
    groups: dict[str, list[str]] = {}
    for entity in sorted(info.entities):
        head, _, rest = entity.partition("/")
        groups.setdefault(head, []).append(rest or "(root)")
    lines = [f"{path}: recording {info.recording_id!r} of {info.application_id}, {span}"]
    lines += [f"  {head}/: {', '.join(parts)}" for head, parts in groups.items()]
    if scalars:
        lines.append(f"  at the last step: {scalars}")
    return "\n".join(lines)


def how_to_view(path: Path) -> str:
    quoted = shlex.quote(str(path))
    return (f"no display here (DISPLAY / WAYLAND_DISPLAY unset). To view it, run `rerun {quoted}` on a machine "
            f"with a display (pip install rerun-sdk==0.41.0), or `rerun --serve-web {quoted}` here and open "
            "http://localhost:9090 in a browser.")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmark.view", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", help="an .rrd recording written with --record")
    parser.add_argument("--summary", action="store_true", help="only print what the recording holds")
    parser.add_argument("--wait", action="store_true", help="wait until the viewer is closed")
    args = parser.parse_args(argv)
    path = Path(args.file)
    with exit_on_user_error():
        summary = describe(path)
        if args.summary:
            print(summary)
            return 0
        if not has_display():
            print(summary)
            print(how_to_view(path))
            return 0
        try:
            process = subprocess.Popen(viewer_command(path))
        except OSError as err:
            raise BenchmarkError(f"cannot start the Rerun viewer ({err.strerror}); valid: `rerun {path}`") from None
        print(f"opened {path} in the Rerun viewer (pid {process.pid})")
        if args.wait:
            return process.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
