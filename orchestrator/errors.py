"""The one exception type users see: a clear, one-line message, no traceback."""


class DanyError(Exception):
    """Bad input or a failed run. str(err) is the whole user-facing message, one line,
    naming the file, the key or line, and what was expected."""

    exit_code = 2


class SimulationError(DanyError):
    """An FMU failed during a run (the results written so far stay on disk)."""

    exit_code = 3
