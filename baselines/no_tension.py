"""No tensioning: the sheet hangs from its clips while it is cut (the study's baseline)."""

from __future__ import annotations

from .base import ScriptedPolicy


class NoTension(ScriptedPolicy):
    name = "no-tension"
