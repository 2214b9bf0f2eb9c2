"""Offscreen rendering in every test process: EGL unless the user chose a backend."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
