"""The errors analyser raises on bad input.

Every message names the problem and the file or argument it comes from, so that
the command line can print it as one line and exit with code 2.
"""

__all__ = ["AnalyserError", "RobotError", "InputError", "counted"]


class AnalyserError(Exception):
    """Base of the errors that the command line reports without a traceback."""


class RobotError(AnalyserError, ValueError):
    """A robot declaration (a file in robots/ or a `Robot(...)` call) is malformed."""


class InputError(AnalyserError, ValueError):
    """A numerical argument (a joint vector, a pose, an option) is malformed."""


def counted(k: int, noun: str) -> str:
    """``k`` and ``noun`` in its number, for messages and summaries: "1 solution", "2 solutions"."""
    return f"{k} {noun}{'' if k == 1 else 's'}"
