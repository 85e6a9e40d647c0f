"""The validated scenario: what its file says (`sim.scenario.spec`) and what is built
from it, the arm model, the avoidance functions of the scene, the Lyapunov controller
and the law's set-up; and the checks that need them (`check_scene`: the discs against
the arm, the betas' names, an initial state and a target inside D(V)).

A `Scenario` checks itself on construction, so that one made by `dataclasses.replace`
(the sweeps, `with_variant`) is as valid as one read from a file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from controller import (
    AvoidanceTerm,
    ControlLaw,
    LyapunovController,
    Margins,
    ParameterError,
    forward_kinematics,
    inverse_kinematics,
    paper_avoidance_functions,
)
from controller.avoidance import AvoidanceFunction
from controller.kinematics import link_ends
from controller.obstacles import DiscAvoidance, disc_avoidance_functions
from sim.arm_mjcf import ModelFiles, load_arm_spec, read_model_files
from sim.arm_model import ArmDesign
from sim.common import check_keys
from sim.errors import OutsideDomain, ScenarioError
from sim.laws import LawSetup
from sim.scenario.obstacles import check_discs, check_target_clear, overlap_line
from sim.scenario.spec import ScenarioSpec

DEFAULT_BETA = 1.0  # the beta of an avoidance function that [beta] does not name


@dataclass(frozen=True)
class Scenario(ScenarioSpec):
    """A validated scenario: its file's fields (`ScenarioSpec`) and what is built from
    them."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_scene(self, f"scenario {self.source}")

    def arm_spec(self) -> mujoco.MjSpec:
        """The arm alone as an editable spec: its MJCF, or the arm generated from `arm`."""
        if self.model_path is None:
            return ArmDesign.of(self.arm).spec()
        return load_arm_spec(self.model_path)

    def model_files(self) -> ModelFiles:
        """The arm MJCF and its includes as read now (a generated arm's text)."""
        if self.model_path is None:
            return ArmDesign.of(self.arm).files()
        return read_model_files(self.model_path)

    def margins(self) -> Margins:
        """Margins of the selected variant: zero for "paper", from the MJCF for "clearance"."""
        if self.variant == "paper":
            return Margins()
        gap = self.arm.link_radius + self.safety_margin
        return Margins(
            end_effector=gap,
            elbow=gap,
            link1_angle=math.asin(min(1.0, gap / self.arm.link1_start)),
        )

    def avoidance_functions(self, margins: Margins | None = None) -> dict[str, AvoidanceFunction]:
        """Every avoidance function of the scene by name: the paper's set of the arm and
        the rectangle, then each disc's against every link (`controller.obstacles`),
        with `margins` (none: the paper's literal ones)."""
        m = margins or Margins()
        return {
            **paper_avoidance_functions(self.geometry, self.rectangle, m),
            **disc_avoidance_functions(self.geometry, self.obstacles, m.end_effector),
        }

    def betas(self) -> dict[str, float]:
        """Beta per avoidance function name for the selected variant: those of [beta] in
        its order, then every other function of the scene at `DEFAULT_BETA`; the
        clearance variant's own betas replace either; those `without` names left out."""
        names = self.avoidance_functions()
        betas = dict(self.beta) | {n: DEFAULT_BETA for n in names if n not in dict(self.beta)}
        if self.variant == "clearance":
            betas.update(self.clearance_beta)
        return {n: b for n, b in betas.items() if n not in self.without}

    def controller(self) -> LyapunovController:
        """The Lyapunov controller this scenario describes."""
        functions = self.avoidance_functions(self.margins())
        # The discs' terms after the paper's, whatever [beta]'s order: the compiled table
        # takes them so (`LyapunovController.compiled_table`).
        discs = frozenset(disc_avoidance_functions(self.geometry, self.obstacles))
        betas = sorted(self.betas().items(), key=lambda nb: nb[0] in discs)
        terms = tuple(AvoidanceTerm(functions[name], b) for name, b in betas)
        return LyapunovController(self.geometry, self.target, self.gains, terms)

    def law_setup(self) -> LawSetup:
        """The scenario as a law sees it (`sim.laws.LawSetup`)."""
        terms = self.controller().terms
        return LawSetup(
            geometry=self.geometry,
            target=self.target,
            theta0=self.theta0,
            omega0=self.omega0,
            rectangle=self.rectangle,
            alpha=self.gains,
            avoidance=tuple(t.function for t in terms),
            betas=tuple(t.beta for t in terms),
            params=self.entry.setup_params(dict(self.law_params), self.geometry.joints),
        )

    def control_law(self) -> ControlLaw:
        """The law the scenario runs, built by its entry."""
        return self.entry.build(self.law_setup())


def check_scene(s: Scenario, src: str) -> None:
    """What the scene built from a scenario must satisfy: discs that fit the arm, betas
    and `without` that name its avoidance functions, and an initial state and a target
    inside D(V) of the chosen variant."""
    # Before the discs' functions are keyed by name, where two of one name would be one.
    check_discs(s.obstacles, s.arm_spec, s.model_label, src)
    available = dict.fromkeys(s.avoidance_functions())
    check_keys(dict(s.beta), available, "beta.", src)
    check_keys(dict(s.clearance_beta), available, "avoidance.clearance_beta.", src)
    check_keys(dict.fromkeys(s.without), available, "avoidance.without: ", src)
    _check_domain(s, src)


# How far a scenario's printed initial (x1, x2) may sit from FK of its angles [m]:
# Table V rounds FK(7 pi/18, -2 pi/3) = (2.9544, 0.5209) to two decimals.
EE_TOLERANCE = 0.01


def _check_domain(s: Scenario, src: str) -> None:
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
        controller = s.controller()
    except ParameterError as err:
        raise ScenarioError(f"{src}: {err}") from None
    # Both starts must be inside: the printed (x1, x2) and FK(theta), where dynamic runs,
    # comparisons and sweeps begin.
    for start, ee in (("initial.ee", s.initial_ee(fk_start=False)), ("FK(theta)", fk)):
        W0 = controller.avoidance_values(ee, q0)
        for term, value in zip(controller.terms, W0, strict=True):
            if not value > 0:
                raise OutsideDomain(
                    f"{src}: {overlap_line(term.function, value, s.variant)}"
                    if isinstance(term.function, DiscAvoidance)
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
        s.entry.check_start(s.law_setup, fk, np.array(s.theta0), np.array(s.omega0))
    except ScenarioError as err:  # of its class: a start outside the domain stays one
        raise type(err)(f"{src}: {err}") from None
    _check_target(s, controller, src)


def _check_target(s: Scenario, controller: LyapunovController, src: str) -> None:
    """Some inverse-kinematics solution of the target must lie inside D(V)."""
    g, p = s.geometry, np.array((s.target.x, s.target.y))
    r = float(np.hypot(*p))
    if not g.inner_reach < r < g.reach:
        raise ScenarioError(
            f"{src}: target ({p[0]}, {p[1]}) is {r:.4f} m from the shoulder; reachable "
            f"without a singular configuration: {g.inner_reach} < distance < {g.reach}"
        )
    check_target_clear(s.obstacles, p, s.t_final, s.margins(), s.variant, src)
    if g.joints > 2:  # a redundant arm has no finite set of postures to check: the point
        _check_target_point(s, p, src)
        return
    # Where a moving disc is at t = 0 says nothing of the posture the arm ends in;
    # `check_target_clear` has checked its path against the target itself.
    kept = [not t.function.moving for t in controller.terms]
    W = [controller.avoidance_values(p, q)[kept] for q in inverse_kinematics(g, p)]
    if not max(np.min(w, initial=np.inf) for w in W) > 0:
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) lies outside D(V) of the {s.variant} variant "
            "for both elbow branches (inside an obstacle or its margin)"
        )


def _check_target_point(s: Scenario, p: np.ndarray, src: str) -> None:
    """The target of a redundant arm must lie inside the rectangle by the end-effector's
    margin (its avoidance functions depend on the point alone)."""
    if s.rectangle is None:
        return
    m, a, b = s.margins().end_effector, s.rectangle.a, s.rectangle.b
    if not (m < p[0] < a - m and m < p[1] < b - m):
        raise OutsideDomain(
            f"{src}: target ({p[0]}, {p[1]}) is not inside the rectangle 0 < x < {a}, "
            f"0 < y < {b} by the end-effector's margin {m:g} m ({s.variant} variant)"
        )
