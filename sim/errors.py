"""The project's own error type: one line for the user, exit code 2 from the CLI."""


class SimError(Exception):
    """Bad input or a run that cannot go on; the message is one self-contained line."""
