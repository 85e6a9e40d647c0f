"""What the scene built from a scenario must satisfy (`check_scene`): obstacles that fit the
arm, betas and `without` that name its avoidance functions, and an initial state and a
target inside D(V) of the chosen variant."""

from __future__ import annotations

from functools import partial

import numpy as np

from controller import LyapunovController, ParameterError, forward_kinematics, inverse_kinematics
from controller.kinematics import link_ends
from controller.obstacles import ObstacleAvoidance
from sim.errors import OutsideDomain, ScenarioError
from sim.scenario.arm_files import arm_spec
from sim.scenario.avoidance import avoidance_functions, lyapunov_controller, margins
from sim.scenario.law_setup import law_setup
from sim.scenario.obstacle_checks import check_obstacles, check_points_clear, overlap_line
from sim.scenario.spec import ScenarioSpec
from sim.value_checks import check_keys


def check_scene(s: ScenarioSpec, src: str) -> None:
    """What the scene built from a scenario must satisfy: obstacles that fit the arm, betas
    and `without` that name its avoidance functions, and an initial state and a target
    inside D(V) of the chosen variant."""
    # Before the obstacles' functions are keyed by name, where two of one name would be one.
    check_obstacles(s.obstacles, partial(arm_spec, s), s.model_label, src)
    available = dict.fromkeys(avoidance_functions(s))
    check_keys(dict(s.beta), available, "beta.", src)
    check_keys(dict(s.clearance_beta), available, "avoidance.clearance_beta.", src)
    check_keys(dict.fromkeys(s.without), available, "avoidance.without: ", src)
    _check_domain(s, src)


# How far a scenario's printed initial (x1, x2) may sit from FK of its angles [m]:
# Table V rounds FK(7 pi/18, -2 pi/3) = (2.9544, 0.5209) to two decimals.
EE_TOLERANCE = 0.01


def _check_domain(s: ScenarioSpec, src: str) -> None:
    """The initial state and the target must lie inside D(V) of the chosen variant."""
    geometry, q0 = s.geometry, np.array(s.theta0)
    fk = forward_kinematics(geometry, q0)
    if s.ee0 is not None and np.hypot(*(np.array(s.ee0) - fk)) > EE_TOLERANCE:
        raise ScenarioError(
            f"{src}: initial.ee {list(s.ee0)} is {np.hypot(*(np.array(s.ee0) - fk)):.4f} m "
            f"from FK(theta_deg) = [{fk[0]:.4f}, {fk[1]:.4f}]; allowed: {EE_TOLERANCE} m"
        )
    if s.rectangle is not None:
        a, b = s.rectangle.a, s.rectangle.b
        ends = link_ends(geometry, q0)
        labels = (
            ["elbow", "end-effector"]
            if geometry.joints == 2
            else [f"far end of link {k}" for k in range(1, geometry.joints)] + ["end-effector"]
        )
        for label, point in zip(labels, ends, strict=True):
            if not (0 < point[0] < a and 0 < point[1] < b):
                raise OutsideDomain(
                    f"{src}: initial {label} ({point[0]:.4f}, {point[1]:.4f}) is outside "
                    f"the rectangle 0 < x < {a}, 0 < y < {b}"
                )
    try:
        controller = lyapunov_controller(s)
    except ParameterError as err:
        raise ScenarioError(f"{src}: {err}") from None
    # Both starts must be inside: the printed (x1, x2) and FK(theta), where dynamic runs,
    # comparisons and sweeps begin.
    for start, ee in (("initial.ee", s.initial_ee(fk_start=False)), ("FK(theta)", fk)):
        W0 = controller.avoidance_values(ee, q0)
        for term, value in zip(controller.terms, W0, strict=True):
            if not value > 0:
                raise OutsideDomain(
                    f"{src}: {overlap_line(term.function, q0, value, s.variant)}"
                    if isinstance(term.function, ObstacleAvoidance)
                    else f"{src}: initial state at {start} outside D(V) ({s.variant} variant): "
                    f"W {term.function.name} = {value:.4g}, must be > 0"
                )
        out = controller.evaluate(ee, q0, np.array(s.omega0))
        if not (np.all(np.isfinite(out.u)) and np.isfinite(out.V)):
            raise OutsideDomain(
                f"{src}: the law at the initial state at {start} is not finite "
                f"(u = {out.u.tolist()}, V = {float(out.V)}); allowed: a start where it is"
            )
    try:  # the law's own domain, where it has one (a law from a file)
        s.entry.check_start(partial(law_setup, s), fk, np.array(s.theta0), np.array(s.omega0))
    except ScenarioError as err:  # of its class: a start outside the domain stays one
        raise type(err)(f"{src}: {err}") from None
    _check_target(s, controller, src)


def _check_target(s: ScenarioSpec, controller: LyapunovController, src: str) -> None:
    """Some inverse-kinematics solution of the target must lie inside D(V)."""
    g, p = s.geometry, np.array((s.target.x, s.target.y))
    r = float(np.hypot(*p))
    if not g.inner_reach < r < g.reach:
        raise ScenarioError(
            f"{src}: target ({p[0]}, {p[1]}) is {r:.4f} m from the shoulder; reachable "
            f"without a singular configuration: {g.inner_reach} < distance < {g.reach}"
        )
    target = ("the target", f"({p[0]}, {p[1]})", p, margins(s).end_effector)
    base = ("the base", "(the shoulder housing)", np.zeros(2), s.arm.housing_radius)
    check_points_clear(s.obstacles, (target, base), s.t_final, s.variant, src)
    if g.joints > 2:  # a redundant arm has no finite set of postures to check: the point
        _check_target_point(s, p, src)
        return
    # Where a moving obstacle is at t = 0 says nothing of the posture the arm ends in;
    # `check_points_clear` has checked its path against the target itself.
    kept = [not t.function.moving for t in controller.terms]
    W = [controller.avoidance_values(p, q)[kept] for q in inverse_kinematics(g, p)]
    if not max(np.min(w, initial=np.inf) for w in W) > 0:
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) lies outside D(V) of the {s.variant} variant "
            "for both elbow branches (inside an obstacle or its margin)"
        )


def _check_target_point(s: ScenarioSpec, p: np.ndarray, src: str) -> None:
    """The target of a redundant arm must lie inside the rectangle by the end-effector's
    margin (its avoidance functions depend on the point alone)."""
    if s.rectangle is None:
        return
    m, a, b = margins(s).end_effector, s.rectangle.a, s.rectangle.b
    if not (m < p[0] < a - m and m < p[1] < b - m):
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) is not inside the rectangle 0 < x < {a}, "
            f"0 < y < {b} by the end-effector's margin {m:g} m ({s.variant} variant)"
        )
