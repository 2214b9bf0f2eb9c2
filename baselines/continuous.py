"""Tensioning in arbitrary directions: the learned methods with a continuous action (beyond the seed paper).

The seed paper's conclusion names the fixed set of tensioning directions (none, +/-x, +/-y, +/-z,
one unit) as its main limitation. These rows keep everything of ``drl`` and ``mdrl`` (candidates,
budgets, selection, evaluation) but the action: a diagonal Gaussian policy over a move of at most
one unit in any direction (:data:`ACTION`, the planar variant ``continuous``; ``continuous-3d``
adds the vertical component), rolled out by sampling as the discrete ones are. The ``-ppo`` rows
train the same policies with PPO instead of TRPO (:mod:`baselines.ppo`), so that a reader sees
whether a difference comes from the algorithm or from the action space.

Action scaling and clipping (:func:`benchmark.envs.suite.cutting.action_to_move`): the policy's
action is a vector in [-1, 1]^d (a sample is clipped to the box as sb3 clips it), then scaled to
sim units (1 unit per component) and its length clipped to one unit: a move never exceeds the
2017 step of one unit, only its direction is free.
"""

from __future__ import annotations

from .drl import DRL
from .mdrl import MDRL

ACTION = "continuous"  # planar moves; "continuous-3d" is the variant with the vertical component


class DRLContinuous(DRL):
    name = "drl-continuous"

    def __init__(self, action: str = ACTION, **kwargs):
        super().__init__(action=action, **kwargs)


class MDRLContinuous(MDRL):
    name = "mdrl-continuous"

    def __init__(self, action: str = ACTION, **kwargs):
        super().__init__(action=action, **kwargs)


class DRLContinuousPPO(DRL):
    name = "drl-continuous-ppo"

    def __init__(self, action: str = ACTION, algorithm: str = "ppo", **kwargs):
        super().__init__(action=action, algorithm=algorithm, **kwargs)


class MDRLContinuousPPO(MDRL):
    name = "mdrl-continuous-ppo"

    def __init__(self, action: str = ACTION, algorithm: str = "ppo", **kwargs):
        super().__init__(action=action, algorithm=algorithm, **kwargs)
