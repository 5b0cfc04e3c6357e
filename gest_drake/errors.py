"""Errors a user can fix: bad input, a missing or corrupt file. The CLI prints them as one line.

Anything else that goes wrong is a bug and keeps its traceback.
"""

from __future__ import annotations


class GestDrakeError(Exception):
    """A mistake the user can fix (bad argument, missing or corrupt file, conflicting output folder)."""


class InvalidArgument(GestDrakeError, ValueError):
    """A bad value for one argument, named by its Python parameter name (e.g. ``per_gesture``).

    The CLI rewrites the name in its own spelling (``--per-gesture``), so one validation serves the
    Python API and the command line alike.

    Attributes:
        argument: the parameter's Python name.
        problem: what is wrong with the value, phrased to follow the name ("must be at least 1, not -1").
    """

    def __init__(self, argument: str, problem: str):
        # Both go into args so that the exception survives pickling (worker processes send it back).
        super().__init__(argument, problem)
        self.argument = argument
        self.problem = problem

    def __str__(self) -> str:
        return f"{self.argument} {self.problem}"
