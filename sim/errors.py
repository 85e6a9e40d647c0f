"""The project's exceptions, under one root: one line for the user, never a traceback.

Every `SimError` is bad input (the command line exits with code 2) except `RunFailed`, a
run that could not reach its end (exit code 1). Callers tell the kinds apart by class,
not by message text. `controller.ParameterError` is the controller's own (it knows
nothing of `sim`); the command line treats it as bad input too.
"""


class SimError(Exception):
    """Bad input: the message is one self-contained line; the CLI exits with code 2."""


class ScenarioError(SimError):
    """A scenario file or document is malformed or inconsistent."""


class OutsideDomain(ScenarioError):
    """A state or target lies outside D(V), where some W_i <= 0."""


class InitialContact(ScenarioError):
    """The thick arm starts inside an obstacle: a dynamic run cannot begin there.

    Attributes:
        geom1: Arm geom.
        geom2: Obstacle geom.
        depth: How deep [m].
    """

    def __init__(self, message: str, geom1: str, geom2: str, depth: float) -> None:
        super().__init__(message)
        self.geom1, self.geom2, self.depth = geom1, geom2, depth


class ModelError(SimError):
    """An arm MJCF that MuJoCo rejects or that lacks what the code relies on."""


class OptionError(SimError):
    """A setting or flag outside what is allowed."""


class OutputError(SimError):
    """An output path that cannot be written."""


class BackendError(SimError):
    """A rendering or encoding backend (OpenGL, ffmpeg, Dask) that cannot start."""


class RunFailed(SimError):
    """A run could not reach its end (left D(V), solver failure); the CLI exits with 1."""


class ServeError(SimError):
    """The browser viewer's server cannot listen where asked, or listens elsewhere too."""
