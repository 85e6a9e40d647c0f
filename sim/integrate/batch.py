"""Many kinematic closed-loop runs at once, with one outcome per run.

System (4) under u = -alpha w - G (`sim.integrate.kinematic`) is integrated for a batch of initial
states (n, 6) by a vectorised Runge-Kutta method in which every trajectory has its own
time, step size and error control, so a trajectory in a violent transient near a wall
takes small steps without holding back the others, and one that has finished (settled,
left D(V), failed) drops out of the batch.

Why an additive (IMEX) method. The closed loop is stiff: w' = u = -alpha w - G(p, q) with
alpha = 100 in Scenario 2, and G itself stiffens near a wall and at a trap (its barrier
terms grow like 1 / W^3), so an explicit method is held to steps of about 3 / alpha or
less whatever the accuracy asked, for the whole 40 s. Splitting, over each step from x_n,

    x' = f_I(x) + f_E(x),   f_I(x) = M (x - x_n),   f_E(x) = x' - f_I(x),

with M the loop's Jacobian in simplified form (`_Split`: the damping, q' = w, p' = J w
and the curvature of G, frozen at x_n), the stiff linear part is taken implicitly and
the rest explicitly by Kennedy & Carpenter's ARK3(2)4L[2]SA (Appl. Numer. Math. 44 (2003)
139-181). M is block triangular, so an implicit stage costs one 2 x 2 solve per
trajectory, and the curvature two extra evaluations per step. f_E is the full
right-hand side (the control law of `controller`) minus f_I, so the split changes nothing
of the system, only which part the method treats implicitly; any M keeps the method's
order. Measured against the LSODA reference (rtol 1e-10) this was, per trajectory, the
fastest of the methods tried at matching outcomes (explicit Dormand-Prince 5(4) in the
same framework: stability-bound steps; one stacked solve_ivp BDF with a block-diagonal
jac_sparsity: one step size for all): `sim.studies.sweep.bench_sweep`.

Outcome of a run (`OUTCOMES`), from its state at t_final:

- reached: within `reach_tolerance` of the target and at rest;
- trapped: at rest elsewhere: by a local minimum of the potential that is not the target;
- moving: neither;
- left_domain: some W_i fell below `sim.integrate.kinematic.DOMAIN_EDGE` (the run stops there);
- failed: the step size fell below `h_min` or the run took more than `max_steps` steps.

How a run ends is judged from its last state (`_judge`). It is slow when |w_j| <
rest_speed for both joints. Slow is not yet stopped: the overdamped loop creeps at
w = -G / alpha with u close to 0 (so neither small w nor small u proves rest), and
Scenario 1 is still 0.023 m from its target at t = 40 s with |w| < 5e-4. So the curvature
H = dG/dq along the motion (the potential's Hessian in the joint angles, by forward
differences) and the Newton step dq = H^-1 G to the critical point nearby say where a
slow state is heading: `reached` if it is within the tolerance, slow, H is positive
definite and the point it settles at, p - J dq, is within the tolerance too; `trapped` if
it is outside, slow, H positive definite and |dq| < rest_angle (it has stopped by a local
minimum that is not the target); `moving` otherwise, which includes a slow state by a
saddle (H indefinite): it is leaving, however slowly.

Settling early (`settle`). V is nonincreasing and V >= F + 1/2 |w|^2 with F = 1/2 |p - p*|^2,
so once V < V_settle = 1/2 min(reach_tolerance, rest_speed)^2 the distance stays below the
tolerance and |w| below rest_speed for ever. A run that gets there at rest is `reached`
and stops: its summary is its state then, t_end < t_final. Without `settle` every run
goes on to t_final (the tests compare those final states with LSODA's).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller import (
    ArmGeometry,
    LyapunovController,
    end_effector_jacobian,
    forward_kinematics,
)
from sim.errors import SimError
from sim.integrate.kinematic import DOMAIN_EDGE

Array = NDArray[np.float64]
Index = NDArray[np.intp]
Mask = NDArray[np.bool_]

OUTCOMES = ("reached", "trapped", "moving", "left_domain", "failed")
REACHED, TRAPPED, MOVING, LEFT_DOMAIN, FAILED = range(len(OUTCOMES))
_RUNNING = -1


@dataclass(frozen=True)
class Tableau:
    """An additive Runge-Kutta pair: explicit part, diagonally implicit part, embedding.

    Over a step h from x_n, stage i solves
    Z_i = x_n + h sum_{j<i} (AE_ij f_E(Z_j) + AI_ij f_I(Z_j)) + h AI_ii f_I(Z_i), and
    x_{n+1} = x_n + h sum_j b_j x'(Z_j) (`_Split` gives f_I). With AI = 0 it is an explicit
    method and the step makes no split.

    Attributes:
        name: Key in `METHODS`.
        AE: Explicit coefficients (s, s), strictly lower triangular.
        AI: Implicit coefficients (s, s), lower triangular, AI_00 = 0.
        b: Weights of the solution (s,), shared by both parts.
        b_hat: Weights of the embedded solution (s,).
        embedded_order: Order of the embedding; the step size goes with its error.
        fsal: The last stage is the solution (explicit first-same-as-last pairs).
    """

    name: str
    AE: Array
    AI: Array
    b: Array
    b_hat: Array
    embedded_order: int
    fsal: bool = False

    @property
    def stages(self) -> int:
        """Number of stages s."""
        return len(self.b)

    @property
    def implicit(self) -> bool:
        """Whether the damping is taken implicitly."""
        return bool(np.any(self.AI))


def _ark324() -> Tableau:
    g = 1767732205903 / 4055673282236  # gamma, the diagonal of the implicit part
    AE = np.zeros((4, 4))
    AE[1, 0] = 1767732205903 / 2027836641118
    AE[2, :2] = (5535828885825 / 10492691773637, 788022342437 / 10882634858940)
    AE[3, :3] = (
        6485989280629 / 16251701735622,
        -4246266847089 / 9704473918619,
        10755448449292 / 10357097424841,
    )
    b = np.array(
        (
            1471266399579 / 7840856788654,
            -4482444167858 / 7529755066697,
            11266239266428 / 11593286722821,
            g,
        )
    )
    AI = np.zeros((4, 4))
    AI[1, :2] = (g, g)
    AI[2, :3] = (2746238789719 / 10658868560708, -640167445237 / 6845629431997, g)
    AI[3, :] = b
    b_hat = np.array(
        (
            2756255671327 / 12835298489170,
            -10771552573575 / 22201958757719,
            9247589265047 / 10645013368117,
            2193209047091 / 5459859503100,
        )
    )
    return Tableau("ark324", AE, AI, b, b_hat, embedded_order=2)


def _dopri5() -> Tableau:
    AE = np.zeros((7, 7))
    AE[1, :1] = (1 / 5,)
    AE[2, :2] = (3 / 40, 9 / 40)
    AE[3, :3] = (44 / 45, -56 / 15, 32 / 9)
    AE[4, :4] = (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729)
    AE[5, :5] = (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656)
    AE[6, :6] = (35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
    b = AE[6].copy()
    b_hat = np.array(
        (5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40)
    )
    return Tableau("dopri5", AE, np.zeros((7, 7)), b, b_hat, embedded_order=4, fsal=True)


METHODS: dict[str, Tableau] = {t.name: t for t in (_ark324(), _dopri5())}


@dataclass(frozen=True)
class BatchOptions:
    """How a batch is integrated and judged.

    Attributes:
        t_final: End time [s].
        rtol: Relative tolerance of the per-trajectory error control.
        atol: Absolute tolerance [units of each state].
        method: Key of `METHODS`: "ark324" (stiff part implicit) or "dopri5" (explicit).
        output_step: Step of the output grid on which the distance is sampled [s].
        reach_tolerance: Distance to the target that counts as reached [m].
        rest_speed: Joint rates below which a state can be at rest [rad/s].
        rest_angle: Newton step to the nearby minimum of the potential below which a slow
            state away from the target is trapped [rad].
        settle: Stop a run once V < V_settle at rest (see the module docstring).
        keep_trajectories: Also return every state on the output grid (memory n x grid).
        batch_size: Trajectories stepped together; large enough to amortise NumPy's
            per-call cost, small enough to stay in cache.
        h_max: Largest step [s].
        h_min: A step below this is a failure [s].
        max_steps: Most accepted and rejected steps of one trajectory.
    """

    t_final: float = 40.0
    rtol: float = 1e-5
    atol: float = 1e-7
    method: str = "ark324"
    output_step: float = 0.05
    reach_tolerance: float = 0.01
    rest_speed: float = 1e-3
    rest_angle: float = 1e-3
    settle: bool = True
    keep_trajectories: bool = False
    batch_size: int = 2048
    h_max: float = 1.0
    h_min: float = 1e-12
    max_steps: int = 200_000

    def __post_init__(self) -> None:
        for name in ("t_final", "rtol", "atol", "output_step", "reach_tolerance"):
            _require_positive(name, getattr(self, name))
        for name in ("rest_speed", "rest_angle", "h_max", "h_min"):
            _require_positive(name, getattr(self, name))
        if self.method not in METHODS:
            raise SimError(f"method '{self.method}' unknown; allowed: {', '.join(METHODS)}")
        if self.output_step > self.t_final:
            raise SimError(f"output_step {self.output_step} exceeds t_final {self.t_final}")
        for name in ("batch_size", "max_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise SimError(f"{name} must be an integer >= 1, got {value!r}")

    @property
    def V_settle(self) -> float:
        """V below which distance < reach_tolerance and |w| < rest_speed for ever."""
        return 0.5 * min(self.reach_tolerance, self.rest_speed) ** 2

    def grid(self) -> Array:
        """The output grid, 0 .. t_final in steps of about `output_step` [s]."""
        n = math.ceil(self.t_final / self.output_step - 1e-9)
        return np.linspace(0.0, self.t_final, n + 1)


def _require_positive(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SimError(f"{name} must be a number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise SimError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class BatchResult:
    """Per-trajectory summaries of a batch (n trajectories, k avoidance functions).

    Attributes:
        outcome: Index into `OUTCOMES` (n,).
        time_to_reach: First output-grid time after which the distance stays within
            the tolerance; NaN unless reached [s] (n,).
        t_end: Time the run stopped: t_final, or earlier when settled, left D(V) or
            failed [s] (n,).
        final: State at t_end (n, 6).
        distance: End-effector distance to the target at t_end [m] (n,).
        min_W: Smallest value of each W_i at the start and the ends of accepted steps
            (n, k).
        steps: Accepted steps (n,).
        rejected: Rejected steps (n,).
        settled: Stopped early by the V criterion (n,).
        names: Avoidance function names, the columns of `min_W`.
        options: What the batch was integrated with.
        times: The output grid [s].
        trajectories: States on the output grid, NaN after t_end (n, len(times), 6),
            when asked for.
    """

    outcome: NDArray[np.int8]
    time_to_reach: Array
    t_end: Array
    final: Array
    distance: Array
    min_W: Array
    steps: NDArray[np.int64]
    rejected: NDArray[np.int64]
    settled: NDArray[np.bool_]
    names: tuple[str, ...]
    options: BatchOptions
    times: Array
    trajectories: Array | None = None

    def counts(self) -> dict[str, int]:
        """Number of trajectories per outcome, every outcome listed."""
        return {name: int(np.sum(self.outcome == i)) for i, name in enumerate(OUTCOMES)}

    def outcome_names(self) -> list[str]:
        """The outcome of each trajectory by name."""
        return [OUTCOMES[i] for i in self.outcome]


def states_at_rest(geometry: ArmGeometry, q: Array) -> Array:
    """Initial states (n, 6) at rest at joint angles q (n, 2): x = (FK(q), q, 0, 0)."""
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    return np.concatenate((forward_kinematics(geometry, q), q, np.zeros_like(q)), axis=1)


class _Eval(NamedTuple):
    """The closed loop at a batch of states."""

    xdot: Array  # (n, 6)
    W: Array  # (n, k)
    V: Array  # (n,)
    G: Array  # (n, 2)


def _evaluate(controller: LyapunovController, x: Array) -> _Eval:
    """x' of system (4), as `kinematic.closed_loop_rhs`, with the W, V and G it yields."""
    p, q, w = x[:, 0:2], x[:, 2:4], x[:, 4:6]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = controller.evaluate(p, q, w)
        J = end_effector_jacobian(controller.geometry, p, q)
        p_dot = (J * w[:, None, :]).sum(axis=-1)
    return _Eval(np.concatenate((p_dot, w, out.u), axis=1), out.W, out.V, out.G)


def _min_W(W: Array) -> Array:
    """Smallest W per trajectory; +inf when there are no avoidance functions."""
    return W.min(axis=1) if W.shape[1] else np.full(W.shape[0], np.inf)


class _Step(NamedTuple):
    x1: Array
    error: Array  # scaled RMS error per trajectory; inf where the step is invalid
    crossed: Mask  # some W_i <= 0 at a stage or at x1
    end: _Eval  # the loop at x1


class _Split:
    """The implicit part f_I(x) = M (x - x_n) of the loop over one step from x_n.

    M is the loop's Jacobian without what makes it awkward, frozen at x_n:

        M (dp, dq, dw) = (J_n dw,  dw,  -alpha dw - H_n dq),

    with J_n = J(p_n, q_n) of system (4) and H_n the stiffness of G along the motion,
    H = dG/dp J + dG/dq (p' = J w moves p with q), by forward differences, its
    symmetric part with negative curvature dropped (a saddle's unstable direction is
    not stiff and is better taken explicitly). Any M gives an additive method its order;
    M only decides what is damped implicitly. (I - c M) Y = R solves by substitution and
    one 2 x 2 system per trajectory: ((1 + c alpha) I + c^2 H) Y_w = R_w - c H R_q, then
    Y_q = R_q + c Y_w and Y_p = R_p + c J_n Y_w.
    """

    def __init__(self, controller: LyapunovController, x0: Array, G0: Array, alpha: Array) -> None:
        p, q = x0[:, 0:2], x0[:, 2:4]
        self.J = end_effector_jacobian(controller.geometry, p, q)
        self.alpha = alpha
        self.H = _stiffness(controller, p, q, self.J, G0)

    def apply(self, Y: Array) -> Array:
        """M Y (n, 6) for Y = x - x_n."""
        dq, dw = Y[:, 2:4], Y[:, 4:6]
        dp_dot = (self.J * dw[:, None, :]).sum(axis=-1)
        dw_dot = -self.alpha * dw - (self.H * dq[:, None, :]).sum(axis=-1)
        return np.concatenate((dp_dot, dw, dw_dot), axis=1)

    def solve(self, R: Array, c: Array) -> Array:
        """Y with (I - c M) Y = R, for per-trajectory c (n, 1)."""
        rp, rq, rw = R[:, 0:2], R[:, 2:4], R[:, 4:6]
        A = (c * c)[:, :, None] * self.H
        A[:, 0, 0] += 1.0 + c[:, 0] * self.alpha[0]
        A[:, 1, 1] += 1.0 + c[:, 0] * self.alpha[1]
        b = rw - c * (self.H * rq[:, None, :]).sum(axis=-1)
        det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
        w0 = (A[:, 1, 1] * b[:, 0] - A[:, 0, 1] * b[:, 1]) / det
        w1 = (A[:, 0, 0] * b[:, 1] - A[:, 1, 0] * b[:, 0]) / det
        dw = np.stack((w0, w1), axis=1)
        dp = rp + c * (self.J * dw[:, None, :]).sum(axis=-1)
        return np.concatenate((dp, rq + c * dw, dw), axis=1)


# Forward-difference step for H [rad]: about sqrt(machine epsilon) of angles of order 1.
_FD_STEP = 1e-7


def _curvature(controller: LyapunovController, p: Array, q: Array, J: Array, G0: Array) -> Array:
    """H = dG/dp J + dG/dq (n, 2, 2) by forward differences, symmetrised; NaN where unknown.

    G is the gradient of the potential F (1 + S) as system (4) sees it (p' = J w moves p
    with q), so H is its Hessian in the joint angles: positive definite at a local minimum.
    """
    n = len(q)
    H = np.empty((n, 2, 2))
    zero_w = np.zeros((n, 2))  # G does not depend on w
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(2):
            dq = np.zeros((n, 2))
            dq[:, k] = _FD_STEP
            G = controller.evaluate(p + J[:, :, k] * _FD_STEP, q + dq, zero_w).G
            H[:, :, k] = (G - G0) / _FD_STEP
    return 0.5 * (H + H.transpose(0, 2, 1))


def _eigen(H: Array) -> tuple[Array, Array, Array]:
    """Closed-form eigen-decomposition of symmetric 2 x 2 matrices (n, 2, 2).

    Returns:
        Eigenvalues (n, 2), larger first, and their unit eigenvectors v, u (n, 2).
    """
    a, b, d = H[:, 0, 0], H[:, 0, 1], H[:, 1, 1]
    mean, radius = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
    theta = 0.5 * np.arctan2(2 * b, a - d)
    v = np.stack((np.cos(theta), np.sin(theta)), axis=1)
    u = np.stack((-v[:, 1], v[:, 0]), axis=1)
    return np.stack((mean + radius, mean - radius), axis=1), v, u


def _stiffness(controller: LyapunovController, p: Array, q: Array, J: Array, G0: Array) -> Array:
    """`_curvature` with negative curvature dropped, 0 where unknown (n, 2, 2)."""
    lam, v, u = _eigen(_curvature(controller, p, q, J, G0))
    lam = np.maximum(lam, 0.0)
    H = lam[:, 0, None, None] * v[:, :, None] * v[:, None, :]
    H += lam[:, 1, None, None] * u[:, :, None] * u[:, None, :]
    return np.where(np.isfinite(H), H, 0.0)


def _step(
    controller: LyapunovController,
    tableau: Tableau,
    alpha: Array,
    x0: Array,
    f0: Array,
    G0: Array,
    h: Array,
    options: BatchOptions,
) -> _Step:
    """One step of the pair from x0 (n, 6) with per-trajectory steps h (n,)."""
    hh = h[:, None]
    split = _Split(controller, x0, G0, alpha) if tableau.implicit else None
    stage_f = [f0]  # x' at each stage
    stage_I = [np.zeros_like(x0)]  # f_I at each stage; f_I(x_n) = 0
    crossed = np.zeros(len(h), dtype=bool)
    s = tableau.stages
    last = s - 1 if tableau.fsal else s
    for i in range(1, last):
        R = np.zeros_like(x0)
        for j in range(i):
            aE, aI = tableau.AE[i, j], tableau.AI[i, j]
            if aE != 0.0:
                R += (hh * aE) * (stage_f[j] - stage_I[j])
            if aI != 0.0:
                R += (hh * aI) * stage_I[j]
        Y = split.solve(R, hh * tableau.AI[i, i]) if split else R
        ev = _evaluate(controller, x0 + Y)
        crossed |= ~(_min_W(ev.W) > 0.0)
        stage_f.append(ev.xdot)
        stage_I.append(split.apply(Y) if split else stage_I[0])
    x1 = x0.copy()
    x1_hat = x0.copy()
    for j in range(last):
        x1 += (hh * tableau.b[j]) * stage_f[j]
        x1_hat += (hh * tableau.b_hat[j]) * stage_f[j]
    end = _evaluate(controller, x1)
    if tableau.fsal:
        x1_hat += (hh * tableau.b_hat[s - 1]) * end.xdot
    # The barrier terms make x' undefined beyond W = 0: a stage there is no estimate of
    # anything, so such a step is rejected whatever its error says.
    crossed |= ~(_min_W(end.W) > 0.0)
    valid = ~crossed & np.all(np.isfinite(end.xdot), axis=1)
    difference = x1 - x1_hat
    scale = options.atol + options.rtol * np.maximum(np.abs(x0), np.abs(x1))
    # An error dw in a rate is damped away at the rate alpha and so moves the joint by
    # about dw / alpha: the rates are held to alpha times the tolerance of the angles.
    scale[:, 4:6] *= np.maximum(alpha, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        error = np.sqrt(np.mean((difference / scale) ** 2, axis=1))
    error = np.where(valid & np.isfinite(error), error, np.inf)
    return _Step(x1, error, crossed, end)


def _hermite(x0: Array, f0: Array, x1: Array, f1: Array, h: Array, s: Array) -> Array:
    """Cubic Hermite interpolant on a step, at fractions s in [0, 1] of it (n, 6)."""
    s = s[:, None]
    hh = h[:, None]
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s * s * (3 - 2 * s)
    h11 = s * s * (s - 1)
    return h00 * x0 + h10 * hh * f0 + h01 * x1 + h11 * hh * f1


def _judge(
    controller: LyapunovController, x: Array, ev: _Eval, opts: BatchOptions
) -> NDArray[np.int8]:
    """REACHED, TRAPPED or MOVING for states (n, 6) at their end: the module docstring's tests.

    Slow: |w_j| < rest_speed. Then H, the Newton step dq = H^-1 G to the critical point of
    the potential nearby, and where it puts the end-effector, p - J dq. Reached: within the
    tolerance, slow, H positive definite and the point it settles at within the tolerance
    too. Trapped: outside it, slow, H positive definite and |dq| < rest_angle. Only slow
    states pay for H (two more evaluations).
    """
    judged = np.full(len(x), MOVING, dtype=np.int8)
    slow = np.flatnonzero(np.all(np.abs(x[:, 4:6]) < opts.rest_speed, axis=1))
    if slow.size == 0:
        return judged
    p, q, G = x[slow, 0:2], x[slow, 2:4], ev.G[slow]
    J = end_effector_jacobian(controller.geometry, p, q)
    H = _curvature(controller, p, q, J, G)
    minimum = _eigen(H)[0][:, 1] > 0.0
    det = H[:, 0, 0] * H[:, 1, 1] - H[:, 0, 1] * H[:, 1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        dq = np.stack(
            (
                (H[:, 1, 1] * G[:, 0] - H[:, 0, 1] * G[:, 1]) / det,
                (H[:, 0, 0] * G[:, 1] - H[:, 1, 0] * G[:, 0]) / det,
            ),
            axis=1,
        )
        settles_at = p - (J * dq[:, None, :]).sum(axis=-1)
        target = (controller.target.x, controller.target.y)
        tol = opts.reach_tolerance
        near = np.hypot(*(p - target).T) < tol
        reached = near & minimum & (np.hypot(*(settles_at - target).T) < tol)
        trapped = ~near & minimum & (np.hypot(*dq.T) < opts.rest_angle)
    judged[slow[reached]] = REACHED
    judged[slow[trapped]] = TRAPPED
    return judged


class _State:
    """Mutable per-trajectory bookkeeping of one batch (n trajectories)."""

    def __init__(self, x0: Array, k: int, grid: Array, keep: bool) -> None:
        n = len(x0)
        self.x = x0.copy()
        self.f = np.zeros_like(x0)
        self.G = np.zeros((n, 2))
        self.V = np.zeros(n)
        self.t = np.zeros(n)
        self.h = np.zeros(n)
        self.status = np.full(n, _RUNNING, dtype=np.int8)
        self.started = np.zeros(n, dtype=bool)
        self.last_outside = np.full(n, -1, dtype=np.int64)  # grid index, -1: never
        self.min_W = np.full((n, k), np.inf)
        self.steps = np.zeros(n, dtype=np.int64)
        self.rejected = np.zeros(n, dtype=np.int64)
        self.settled = np.zeros(n, dtype=bool)
        self.samples = np.full((n, len(grid), 6), np.nan) if keep else None


def integrate_batch(
    controller: LyapunovController,
    x0: Array,
    options: BatchOptions | None = None,
    progress: Callable[[int], object] | None = None,
) -> BatchResult:
    """Integrate the kinematic closed loop from each initial state and classify the runs.

    Args:
        controller: The control law, shared by all runs.
        x0: Initial states (n, 6): (x1, x2, theta1, theta2, omega1, omega2).
        options: Tolerances, thresholds and output; defaults when None.
        progress: Called with the number of runs that have just finished.

    Returns:
        Per-trajectory summaries (and the sampled trajectories when asked for).

    Raises:
        SimError: An initial state is not a finite (n, 6) array inside D(V).
    """
    opts = options or BatchOptions()
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 2 or x0.shape[1] != 6 or not np.all(np.isfinite(x0)):
        raise SimError(f"initial states must be a finite (n, 6) array, got shape {x0.shape}")
    n, k = len(x0), len(controller.names)
    W0 = _evaluate(controller, x0).W if n else np.zeros((0, k))
    if n and not np.all(_min_W(W0) > DOMAIN_EDGE):
        bad = int(np.flatnonzero(~(_min_W(W0) > DOMAIN_EDGE))[0])
        raise SimError(f"initial state {bad} lies outside D(V): some W_i <= {DOMAIN_EDGE}")
    tableau = METHODS[opts.method]
    alpha = np.array((controller.gains.alpha1, controller.gains.alpha2))
    grid = opts.grid()
    st = _State(x0, k, grid, opts.keep_trajectories)
    target = np.array((controller.target.x, controller.target.y))
    while True:
        done = _start_more(controller, st, opts, grid, target)
        run = np.flatnonzero(st.started & (st.status == _RUNNING))
        if run.size:
            done += _advance(controller, tableau, st, run, opts, grid, target, alpha)
        if progress is not None and done:
            progress(done)
        if run.size == 0 and st.started.all():
            break
    return _result(controller, st, opts, grid, target)


def _start_more(
    controller: LyapunovController,
    st: _State,
    opts: BatchOptions,
    grid: Array,
    target: Array,
) -> int:
    """Start waiting runs when fewer than half a batch are running; returns how many of
    them are finished at once (already settled)."""
    running = int(np.count_nonzero(st.started & (st.status == _RUNNING)))
    if running > opts.batch_size // 2 or st.started.all():
        return 0
    new = np.flatnonzero(~st.started)[: opts.batch_size - running]
    st.started[new] = True
    x = st.x[new]
    ev = _evaluate(controller, x)
    st.f[new], st.G[new], st.V[new] = ev.xdot, ev.G, ev.V
    st.min_W[new] = ev.W
    outside = np.hypot(*(x[:, 0:2] - target).T) > opts.reach_tolerance
    st.last_outside[new] = np.where(outside, 0, -1)
    if st.samples is not None:
        st.samples[new, 0] = x
    # Initial step from the size of the state and of its rate (Hairer, Norsett & Wanner,
    # II.4): a hundredth of the time the rate takes to change the state by its own scale.
    scale = opts.atol + opts.rtol * np.abs(x)
    d0 = np.sqrt(np.mean((x / scale) ** 2, axis=1))
    d1 = np.sqrt(np.mean((ev.xdot / scale) ** 2, axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        h0 = np.where((d0 > 1e-5) & (d1 > 1e-5), 0.01 * d0 / d1, 1e-6)
    st.h[new] = np.clip(h0, 1e-6, opts.h_max)
    _settle(controller, st, new, ev, x, opts)
    return int(np.count_nonzero(st.status[new] != _RUNNING))


def _settle(
    controller: LyapunovController, st: _State, idx: Index, ev: _Eval, x: Array, opts: BatchOptions
) -> None:
    """Mark runs that are at rest with V < V_settle as settled (`reached`, stopped)."""
    if not opts.settle:
        return
    low = np.flatnonzero(ev.V < opts.V_settle)
    if low.size == 0:
        return
    sub = _Eval(ev.xdot[low], ev.W[low], ev.V[low], ev.G[low])
    settle = low[_judge(controller, x[low], sub, opts) == REACHED]
    st.settled[idx[settle]] = True
    st.status[idx[settle]] = REACHED


def _advance(
    controller: LyapunovController,
    tableau: Tableau,
    st: _State,
    run: Index,
    opts: BatchOptions,
    grid: Array,
    target: Array,
    alpha: Array,
) -> int:
    """One step attempt of every running trajectory; returns how many finished."""
    t0, x0, f0, G0 = st.t[run], st.x[run], st.f[run], st.G[run]
    h = np.minimum(st.h[run], opts.t_final - t0)
    # The last step lands on t_final exactly, not on a sum of rounded steps.
    last = st.h[run] >= opts.t_final - t0
    step = _step(controller, tableau, alpha, x0, f0, G0, h, opts)
    ok = step.error <= 1.0
    acc = run[ok]
    t1 = np.where(last, opts.t_final, t0 + h)[ok]
    if acc.size:
        _sample(
            st,
            acc,
            t0[ok],
            x0[ok],
            f0[ok],
            step.x1[ok],
            step.end.xdot[ok],
            h[ok],
            t1,
            grid,
            target,
            opts,
        )
        st.x[acc], st.f[acc], st.t[acc] = step.x1[ok], step.end.xdot[ok], t1
        st.G[acc], st.V[acc] = step.end.G[ok], step.end.V[ok]
        st.min_W[acc] = np.minimum(st.min_W[acc], step.end.W[ok])
        st.steps[acc] += 1
        end = _Eval(step.end.xdot[ok], step.end.W[ok], step.end.V[ok], step.end.G[ok])
        _settle(controller, st, acc, end, step.x1[ok], opts)
        left = _min_W(end.W) < DOMAIN_EDGE
        st.status[acc[left]] = LEFT_DOMAIN
        finished = (st.status[acc] == _RUNNING) & (t1 >= opts.t_final)
        _classify(controller, st, acc[finished], end, finished, target, opts)
    st.rejected[run[~ok]] += 1
    # Step size: the usual 0.9 (1 / err)^(1 / (q + 1)) within [0.2, 5], no growth after a
    # rejection, a quarter where the step left D(V) or gave no finite estimate.
    with np.errstate(divide="ignore"):
        factor = 0.9 * step.error ** (-1.0 / (tableau.embedded_order + 1))
    factor = np.clip(factor, 0.2, 5.0)
    factor = np.where(ok, factor, np.minimum(factor, 0.9))
    factor = np.where(np.isinf(step.error), 0.25, factor)
    st.h[run] = np.minimum(h * factor, opts.h_max)
    still = st.status[run] == _RUNNING
    tiny = still & (st.h[run] < opts.h_min)
    # A step of h_min that still crosses W = 0 puts the state on the wall to within what
    # the solver can resolve: the run has left D(V). Any other collapse is a failure.
    st.status[run[tiny & step.crossed]] = LEFT_DOMAIN
    st.status[run[tiny & ~step.crossed]] = FAILED
    too_long = (st.status[run] == _RUNNING) & (st.steps[run] + st.rejected[run] >= opts.max_steps)
    st.status[run[too_long]] = FAILED
    return int(np.count_nonzero(st.status[run] != _RUNNING))


def _sample(
    st: _State,
    acc: Index,
    t0: Array,
    x0: Array,
    f0: Array,
    x1: Array,
    f1: Array,
    h: Array,
    t1: Array,
    grid: Array,
    target: Array,
    opts: BatchOptions,
) -> None:
    """Record, at each output-grid time inside accepted steps, whether it was outside."""
    lo = np.searchsorted(grid, t0, side="right")
    hi = np.searchsorted(grid, t1, side="right")
    count = hi - lo
    if not count.any():
        return
    owner = np.repeat(np.arange(len(acc)), count)
    index = lo[owner] + (np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count))
    s = np.clip((grid[index] - t0[owner]) / h[owner], 0.0, 1.0)
    x = _hermite(x0[owner], f0[owner], x1[owner], f1[owner], h[owner], s)
    outside = np.hypot(*(x[:, 0:2] - target).T) > opts.reach_tolerance
    if outside.any():
        np.maximum.at(st.last_outside, acc[owner[outside]], index[outside])
    if st.samples is not None:
        st.samples[acc[owner], index] = x


def _classify(
    controller: LyapunovController,
    st: _State,
    idx: Index,
    ev: _Eval,
    mask: Mask,
    target: Array,
    opts: BatchOptions,
) -> None:
    """Outcome of runs that got to t_final: reached, trapped or moving."""
    if idx.size == 0:
        return
    x = st.x[idx]
    sub = _Eval(ev.xdot[mask], ev.W[mask], ev.V[mask], ev.G[mask])
    st.status[idx] = _judge(controller, x, sub, opts)


def _result(
    controller: LyapunovController,
    st: _State,
    opts: BatchOptions,
    grid: Array,
    target: Array,
) -> BatchResult:
    reached = st.status == REACHED
    first_inside = np.minimum(st.last_outside + 1, len(grid) - 1)
    time_to_reach = np.where(reached, grid[first_inside], np.nan)
    return BatchResult(
        outcome=st.status.astype(np.int8),
        time_to_reach=time_to_reach,
        t_end=st.t.copy(),
        final=st.x.copy(),
        distance=np.hypot(*(st.x[:, 0:2] - target).T),
        min_W=st.min_W,
        steps=st.steps,
        rejected=st.rejected,
        settled=st.settled,
        names=controller.names,
        options=opts,
        times=grid,
        trajectories=st.samples,
    )


def integrate_reference(
    controller: LyapunovController,
    x0: Array,
    options: BatchOptions | None = None,
    progress: Callable[[int], object] | None = None,
) -> BatchResult:
    """The same summaries from one `simulate_kinematic` (LSODA, rtol 1e-10) run per state.

    The reference the batched integrator is measured against: a loop of single-trajectory
    solve_ivp calls with a terminal event at W_i = DOMAIN_EDGE, sampled on the same output
    grid and judged by the same thresholds, run to t_final (no early settling).

    Args:
        controller: The control law.
        x0: Initial states (n, 6).
        options: Thresholds and output grid (tolerances and method are LSODA's own).
        progress: Called with 1 after each run.

    Returns:
        Per-trajectory summaries; steps and rejected are 0 (LSODA does not report them).
    """
    from sim.integrate.kinematic import simulate_kinematic

    opts = options or BatchOptions()
    x0 = np.asarray(x0, dtype=float).reshape(-1, 6)
    grid = opts.grid()
    st = _State(x0, len(controller.names), grid, opts.keep_trajectories)
    target = np.array((controller.target.x, controller.target.y))
    st.started[:] = True
    for i, x in enumerate(x0):
        tr = simulate_kinematic(controller, x, opts.t_final, opts.t_final / (len(grid) - 1))
        xs = np.concatenate((tr.p, tr.q, tr.w), axis=1)
        st.x[i], st.t[i] = xs[-1], float(tr.t[-1]) if tr.stop is None else tr.stop.time
        st.min_W[i] = tr.W.min(axis=0)
        outside = np.flatnonzero(tr.distance((target[0], target[1])) > opts.reach_tolerance)
        st.last_outside[i] = outside[-1] if outside.size else -1
        if st.samples is not None:
            st.samples[i, : len(xs)] = xs
        if tr.stop is not None:
            st.status[i] = LEFT_DOMAIN if tr.stop.left_domain else FAILED
        else:
            ev = _evaluate(controller, xs[-1:])
            _classify(controller, st, np.array([i]), ev, np.array([True]), target, opts)
        if progress is not None:
            progress(1)
    return _result(controller, st, opts, grid, target)
