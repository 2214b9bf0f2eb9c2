"""The task layer: the episode rules between a contour, a backend and a policy.

``episode`` (the schedule, observation and episode loop), ``segment_order`` (the
no-tension permutation search) and ``candidates`` (where a pinch may grab).
"""
