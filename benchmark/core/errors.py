"""User-facing errors of the suite.

Every error a user can cause (bad shape, backend, method, contour file, action)
is a :class:`BenchmarkError`; command-line entry points print its message as a
single line and exit non-zero, without a traceback.
"""


class BenchmarkError(Exception):
    """Base of every error that is the user's input, not a bug."""


class InvalidInput(BenchmarkError, ValueError):
    """A value the user gave is not valid; the message names it and the valid choices."""


class NothingToPinch(InvalidInput):
    """A pinch point over no material (cut away, removed or off the sheet's current extent): nothing grabbed."""


class WriteFailed(BenchmarkError, OSError):
    """A result file could not be written (full disk, no permission); nothing was replaced."""


class SimulationUnstable(BenchmarkError, RuntimeError):
    """The physics produced non-finite or exploding state; the episode is void."""


def unknown_choice(kind: str, value, choices) -> InvalidInput:
    """Build the standard 'unknown X' error naming the bad value and the valid choices."""
    valid = ", ".join(str(c) for c in choices)
    return InvalidInput(f"unknown {kind} {value!r}; valid choices: {valid}")
