"""Environments over the task layer: the dm_control suite (``suite``) and the gymnasium adapter."""
