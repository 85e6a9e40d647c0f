"""The project's own error types: one line for the user, never a traceback."""


class SimError(Exception):
    """Bad input: the message is one self-contained line; the CLI exits with code 2."""


class RunFailed(SimError):
    """A run could not reach its end (left D(V), solver failure); the CLI exits with 1."""
