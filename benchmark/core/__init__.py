"""The core layer: configuration, contours and their files, trajectories, geometry and metrics.

Pure functions and dataclasses over numpy arrays, in the sheet frame (sim units):
nothing here knows a physics backend, a policy or a results folder.
"""
