"""Gauze tensioning benchmark: reproducible physics, tasks, metrics and runners
for autonomous tensioning in robotic surgical pattern cutting."""

__version__ = "0.1.0"
