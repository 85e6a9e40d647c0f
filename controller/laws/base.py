"""What the simulations need of a control law: the abstract base every law subclasses.

A law maps states (p, q, w) to joint accelerations u and reports the avoidance values it
watches (the W_i, or the barriers h_i), which the loops use to stop a run that crosses
one: `LyapunovController` (the paper's law), `CbfFilter` (the CBF-QP safety filter),
`PotentialFieldLaw` and a user's law from a file (`sim.laws.from_file.FileLaw`) are
`ControlLaw`s. A law that `uses_dynamics` takes the arm's M(q), b(q, w) and torque limits
at each control update (`command`); the caller (MuJoCo, in `sim`) computes them. A law
with a `kernel` (`controller.kernel`) is called by the compiled physics loop through it;
`compiled_table` gives the compiled kinematic integrator the arrays of a law it knows.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

from controller.kernel import Kernel
from controller.laws.cbf_table import CbfTable
from controller.params import ArmGeometry, Target
from controller.types import Array


@dataclass(frozen=True)
class ControlOutput:
    """Everything the controller computed at a batch of states.

    Attributes:
        u: Commanded joint accelerations (..., n) [rad/s^2].
        G: The gradient term (..., n), u = -alpha * w - G.
        V: Lyapunov function (...,).
        W: Avoidance function values (..., k), in the controller's term order.
    """

    u: Array
    G: Array
    V: Array
    W: Array


@dataclass(frozen=True)
class TorqueBounds:
    """The arm's dynamics at one state, for a law that respects torque limits.

    Attributes:
        M: Joint-space inertia in motor units (n, n): tau = M u + b [N m per rad/s^2].
        b: Bias forces, Coriolis, centrifugal and gravity, in motor units (n,) [N m].
        limit: Largest |tau_j| of each motor (n,) [N m].
    """

    M: Array
    b: Array
    limit: Array


@dataclass(frozen=True)
class Command:
    """A law's answer at one control update.

    Attributes:
        u: Joint accelerations (n,) [rad/s^2].
        note: None, or what the law had to give up to answer (for the run's report).
    """

    u: Array
    note: str | None = None


@dataclass(frozen=True)
class LawTable:
    """The paper's law as arrays for compiled code (`controller.laws.lyapunov_compiled`,
    its kernel `controller.laws.lyapunov_kernel`, the batched integrator), when every
    avoidance function is compiled.

    Attributes:
        A: Coefficients of the affine functions, first in term order (ka, 4n).
        c: Their offsets (ka,).
        Ob: Rows of the obstacles' functions, after them (ko, 16)
            (`controller.obstacles.rows`).
        beta: Control parameters (ka + ko,).
        gains: (target x [m], target y [m], alpha_1..alpha_n [1/s], l_1..l_n [m]).
    """

    A: Array
    c: Array
    Ob: Array
    beta: Array
    gains: Array


# The tables of the laws compiled code knows, each by its type: the paper's law's, which
# the batched kinematic integrator takes, and the CBF filter's, which its kernel lays out.
CompiledTable = LawTable | CbfTable


class ControlLaw(ABC):
    """u(p, q, w) and the avoidance values it keeps positive.

    A law gives two methods: `evaluate`, its acceleration u (with G, V and the W_i) at a
    batch of states, and `avoidance_values`, the W_i it keeps positive. The rest is
    concrete here, from those two; a law overrides what it computes otherwise (the CBF
    filter's `command` solves its QP under the torque bounds, a law file's `watch` does
    not ask the user's code for u). `geometry` (the link lengths it computes with) and
    `target` (p*) are attributes of every law.
    """

    geometry: ArmGeometry
    target: Target

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the avoidance values in `ControlOutput.W`, in order (none here)."""
        return ()

    @property
    def uses_dynamics(self) -> bool:
        """Whether `command` wants the arm's dynamics (`TorqueBounds`) under a limit (no)."""
        return False

    @abstractmethod
    def evaluate(self, p: Array, q: Array, w: Array, t: float | Array = 0.0) -> ControlOutput:
        """u, G, V and W at states p (..., 2), q, w (..., n), at time t [s] (one, or one per
        state: where moving obstacles are, and what a user's time-varying law reads)."""

    @abstractmethod
    def avoidance_values(self, p: Array, q: Array, t: float | Array = 0.0) -> Array:
        """The avoidance values at p (..., 2), q (..., n) and time t [s] (..., k)."""

    def watch(self, p: Array, q: Array, w: Array, t: float = 0.0) -> ControlOutput:
        """V and W at one state, what the loop watches: `evaluate`'s, with u (a law that
        `uses_dynamics` gives NaN there: its u comes from `command`)."""
        return self.evaluate(p, q, w, t)

    def command(
        self, p: Array, q: Array, w: Array, torque: TorqueBounds | None = None, t: float = 0.0
    ) -> Command:
        """u at one state (p (2,), q and w (n,)), within the torque bounds if the law
        takes them: `evaluate`'s."""
        return Command(self.evaluate(p, q, w, t).u)

    def compiled_table(self) -> CompiledTable | None:
        """The law as arrays for the compiled kinematic integrator, of a law it knows
        (the paper's, the CBF filter's), or None (here)."""
        return None

    def kernel(self) -> Kernel | None:
        """The law as the compiled physics loop calls it (`controller.kernel`), or None
        (here): the loop evaluates the law in Python."""
        return None
