"""The avoidance functions a scenario's scene has, their margins and betas, and the
Lyapunov controller they make (`controller`): the paper's set of the arm and the
rectangle, then each obstacle's against every link."""

from __future__ import annotations

import math

from controller import AvoidanceTerm, LyapunovController, Margins, paper_avoidance_functions
from controller.avoidance import AvoidanceFunction
from controller.obstacles import obstacle_avoidance_functions
from sim.scenario.spec import ScenarioSpec

DEFAULT_BETA = 1.0  # the beta of an avoidance function that [beta] does not name


def margins(s: ScenarioSpec) -> Margins:
    """Margins of the selected variant: zero for "paper", from the MJCF for "clearance"."""
    if s.variant == "paper":
        return Margins()
    gap = s.arm.link_radius + s.safety_margin
    return Margins(
        end_effector=gap,
        elbow=gap,
        link1_angle=math.asin(min(1.0, gap / s.arm.link1_start)),
    )


def avoidance_functions(
    s: ScenarioSpec, margins: Margins | None = None
) -> dict[str, AvoidanceFunction]:
    """Every avoidance function of the scene by name: the paper's set of the arm and the
    rectangle, then each obstacle's against every link (`controller.obstacles`), with
    `margins` (none: the paper's literal ones)."""
    m = margins or Margins()
    return {
        **paper_avoidance_functions(s.geometry, s.rectangle, m),
        **obstacle_avoidance_functions(s.geometry, s.obstacles, m.end_effector),
    }


def betas(s: ScenarioSpec) -> dict[str, float]:
    """Beta per avoidance function name for the selected variant: those of [beta] in its
    order, then every other function of the scene at `DEFAULT_BETA`; the clearance
    variant's own betas replace either; those `without` names left out."""
    names = avoidance_functions(s)
    betas = dict(s.beta) | {n: DEFAULT_BETA for n in names if n not in dict(s.beta)}
    if s.variant == "clearance":
        betas.update(s.clearance_beta)
    return {n: b for n, b in betas.items() if n not in s.without}


def lyapunov_controller(s: ScenarioSpec) -> LyapunovController:
    """The Lyapunov controller the scenario describes."""
    functions = avoidance_functions(s, margins(s))
    # The obstacles' terms after the paper's, whatever [beta]'s order: the compiled table
    # takes them so (`LyapunovController.compiled_table`).
    own = frozenset(obstacle_avoidance_functions(s.geometry, s.obstacles))
    ordered = sorted(betas(s).items(), key=lambda nb: nb[0] in own)
    terms = tuple(AvoidanceTerm(functions[name], b) for name, b in ordered)
    return LyapunovController(s.geometry, s.target, s.gains, terms)
