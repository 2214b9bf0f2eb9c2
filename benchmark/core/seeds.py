"""The seed sets of a study: test episodes, selection episodes and training seeds, disjoint by construction.

A unit with run seed ``s`` reports its test episodes ``s + e`` (e < episodes <= MAX_EPISODES). Every
choice a method makes (the fixed candidate, the DRL checkpoint, the MDRL combination) is made on
selection episodes ``s + MAX_EPISODES + k``: never a test seed, as in the RL literature's held-out
evaluation. Learned methods are trained with ``train_seed`` 0, 1, 2, ...: the training seed picks the
candidates' sampling and the TRPO seeds, not the episodes they are judged on. Training episodes
draw their seeds from a fixed set of *training levels* (as Procgen's training levels), seeds
``2**32 + k``: never a selection or test seed, and their settled sheets are computed once per
process (``Backend.settle`` caches them).
"""

from __future__ import annotations

MAX_EPISODES = 100_000  # test episodes per unit; selection seeds start past them
MAX_SELECTION_EPISODES = 1_000
DEFAULT_SELECTION_EPISODES = 3
DEFAULT_TRAIN_SEEDS = 3
TRAINING_LEVEL_BASE = 2**32  # past every test and selection seed of any run seed (run seeds are < 2**31)


def test_seeds(seed: int, episodes: int) -> list[int]:
    """Episode seeds of the ``episodes`` test episodes of a unit with run seed ``seed``."""
    return [seed + e for e in range(episodes)]


def selection_seeds(seed: int, episodes: int) -> list[int]:
    """Episode seeds of the selection episodes (disjoint from every unit's test seeds of the same run seed)."""
    return [seed + MAX_EPISODES + k for k in range(episodes)]


def training_levels(levels: int) -> list[int]:
    """The episode seeds that training episodes are drawn from (disjoint from every test and selection seed)."""
    return [TRAINING_LEVEL_BASE + k for k in range(levels)]
