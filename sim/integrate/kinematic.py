"""The paper's kinematic closed loop, system (4) with u from the controller, by SciPy.

State x = (p, q, w) of 2 + 2 n values for an arm of n joints: the end-effector position
p = (x1, x2), the joint angles q = (theta_1..theta_n) and the rates w = (omega_1..
omega_n); for two links the paper's (x1, ..., x6). The paper integrates the end-effector
position as a state of its own, p' = J(p, q) w (x1' = -x2 w1 - l2 sin(theta1 + theta2) w2
and so on for two links), q' = w, w' = u.
"""

from __future__ import annotations

import numpy as np

from controller import ArmGeometry, end_effector_jacobian, forward_kinematics
from controller.laws.base import ControlLaw
from sim.choices import Array
from sim.integrate.options import MAX_STEPS_PER_RUN
from sim.limits import MAX_SAMPLES, OUTPUT_STEP
from sim.stop import Stop
from sim.trajectory import Trajectory
from sim.value_checks import require_at_most

# LSODA switches to a stiff (BDF) method when it must: the barrier terms make the loop
# stiff near a wall, as do alphas of 100 and more. At these tolerances V never rises
# between output samples, and Scenario 2 takes about a second (Radau: about six).
METHOD = "LSODA"
# A W_i below this counts as 0. The right-hand side has a pole at W_i = 0, where any
# solver's steps shrink without end, so the event fires just before it.
DOMAIN_EDGE = 1e-9
RTOL = 1e-10
ATOL = 1e-12


def state_width(joints: int) -> int:
    """Number of values of a state of system (4) for an arm of `joints` joints, 2 + 2 n."""
    return 2 + 2 * joints


def split_state(x: Array) -> tuple[Array, Array, Array]:
    """The parts (p (..., 2), q (..., n), w (..., n)) of states x (..., 2 + 2 n), as views."""
    n = (x.shape[-1] - 2) // 2
    return x[..., 0:2], x[..., 2 : 2 + n], x[..., 2 + n : 2 + 2 * n]


def closed_loop_rhs(controller: ControlLaw, x: Array, t: float = 0.0) -> Array:
    """x' of system (4) under the law's u (-alpha w - G for the paper's), states
    (..., 2 + 2 n) at time t [s]."""
    p, q, w = split_state(x)
    u = controller.evaluate(p, q, w, t).u
    p_dot = np.einsum("...ij,...j->...i", end_effector_jacobian(controller.geometry, p, q), w)
    return np.concatenate((p_dot, w, u), axis=-1)


def simulate_kinematic(
    controller: ControlLaw,
    x0: Array,
    t_final: float,
    output_step: float = OUTPUT_STEP,
    rtol: float = RTOL,
    atol: float = ATOL,
    max_steps: int = MAX_STEPS_PER_RUN,
) -> Trajectory:
    """Integrate the kinematic closed loop from x0, stopping if any W_i reaches 0, or as
    failed after `max_steps` steps.

    Args:
        controller: The control law.
        x0: Initial state (2 + 2 n,).
        t_final: End time [s].
        output_step: Sampling step of the returned trajectory [s].
        rtol: LSODA's relative tolerance (the project's runs use RTOL).
        atol: LSODA's absolute tolerance.
        max_steps: LSODA's steps before the run counts as failed (`BudgetedLSODA`).

    Returns:
        The trajectory; `stop` says which W_i reached 0 and when, or why the solver
        failed, if it did.
    """
    # SciPy on first use: a run on MuJoCo alone does not pay its import (a third of a second).
    from scipy.integrate import solve_ivp

    from sim.integrate.lsoda import BudgetedLSODA

    require_at_most("t_final / output step", t_final / output_step, MAX_SAMPLES, "samples")
    names = controller.names

    def rhs(t: float, x: Array) -> Array:
        return closed_loop_rhs(controller, x, t)

    def leaves_domain(t: float, x: Array) -> float:
        if not names:
            return 1.0
        # What the law watches at this state and time (a user's barriers may use both).
        W = controller.watch(*split_state(x), t).W
        return float(np.min(W)) - DOMAIN_EDGE

    leaves_domain.terminal = True  # type: ignore[attr-defined]
    leaves_domain.direction = -1  # type: ignore[attr-defined]

    n = round(t_final / output_step)
    t_eval = np.linspace(0.0, n * output_step, n + 1)
    solution = solve_ivp(
        rhs,
        (0.0, t_eval[-1]),
        x0,
        method=BudgetedLSODA,
        t_eval=t_eval,
        events=leaves_domain,
        rtol=rtol,
        atol=atol,
        max_steps=max_steps,
    )
    stop = None
    if solution.status == -1:
        t_fail = float(solution.t[-1])
        message = f"the solver failed at t = {t_fail:.6f} s: {solution.message}"
        stop = Stop(kind="solver", time=t_fail, message=message)
    elif solution.status == 1:
        t_hit = float(solution.t_events[0][0])
        x_hit = solution.y_events[0][0]
        W_hit = controller.watch(*split_state(x_hit), t_hit).W
        name = names[int(np.argmin(W_hit))]
        message = f"W {name} reached 0 at t = {t_hit:.6f} s: state left D(V)"
        stop = Stop(kind="crossed", time=t_hit, function=name, message=message)
    p, q, w = split_state(solution.y.T)
    out = controller.evaluate(p, q, w, solution.t)
    return Trajectory(
        t=solution.t,
        p=p,
        q=q,
        w=w,
        V=out.V,
        W=out.W,
        names=names,
        stop=stop,
        min_W={name: float(np.min(out.W[:, i])) for i, name in enumerate(names)},
    )


def fk_residual(trajectory: Trajectory, geometry: ArmGeometry) -> Array:
    """|(x1, x2) - FK(theta)| at each sample [m]."""
    fk = forward_kinematics(geometry, trajectory.q)
    return np.hypot(*(trajectory.p - fk).T)


def simulate_semi_implicit_euler(
    controller: ControlLaw,
    q0: Array,
    w0: Array,
    dt: float,
    t_final: float,
    output_step: float = OUTPUT_STEP,
) -> Trajectory:
    """The kinematic model stepped as MuJoCo's Euler integrator steps the arm.

    With the control held over each step and p = FK(q):

        w_{k+1} = w_k + dt u(FK(q_k), q_k, w_k),    q_{k+1} = q_k + dt w_{k+1}.

    No physics: this is the discrete-time scheme a dynamic run with exact inverse
    dynamics and no contact must follow, so comparing the two isolates the physics.

    Args:
        controller: The control law.
        q0: Initial angles (n,) [rad].
        w0: Initial rates (n,) [rad/s].
        dt: Step [s].
        t_final: End time [s].
        output_step: Sampling step [s]; every round(output_step / dt) steps.

    Returns:
        The sampled trajectory (no `stop` check: it is a reference, not a run).
    """
    n = round(t_final / dt)
    stride = max(1, round(output_step / dt))
    q, w = np.array(q0, dtype=float), np.array(w0, dtype=float)
    t, qs, ws = [], [], []
    for k in range(n + 1):
        if k % stride == 0 or k == n:
            t.append(k * dt)
            qs.append(q)
            ws.append(w)
        if k == n:
            break
        u = controller.evaluate(forward_kinematics(controller.geometry, q), q, w, k * dt).u
        w = w + dt * u
        q = q + dt * w
    q_s, w_s = np.array(qs), np.array(ws)
    p_s = forward_kinematics(controller.geometry, q_s)
    out = controller.evaluate(p_s, q_s, w_s, np.array(t))
    return Trajectory(
        t=np.array(t),
        p=p_s,
        q=q_s,
        w=w_s,
        V=out.V,
        W=out.W,
        names=controller.names,
        min_W={name: float(np.min(out.W[:, i])) for i, name in enumerate(controller.names)},
    )
