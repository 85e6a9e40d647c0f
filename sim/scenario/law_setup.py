"""The law a scenario runs: the scenario as a law sees it (`sim.laws.LawSetup`), and the
law its entry builds from that."""

from __future__ import annotations

from controller import ControlLaw
from sim.laws import LawSetup
from sim.scenario.avoidance import lyapunov_controller
from sim.scenario.spec import ScenarioSpec


def law_setup(s: ScenarioSpec) -> LawSetup:
    """The scenario as a law sees it: its arm, target, start, room, gains, and the
    avoidance functions with their betas in the controller's order."""
    terms = lyapunov_controller(s).terms
    return LawSetup(
        geometry=s.geometry,
        target=s.target,
        theta0=s.theta0,
        omega0=s.omega0,
        rectangle=s.rectangle,
        alpha=s.gains,
        avoidance=tuple(t.function for t in terms),
        betas=tuple(t.beta for t in terms),
        params=s.entry.setup_params(dict(s.law_params), s.geometry.joints),
    )


def control_law(s: ScenarioSpec) -> ControlLaw:
    """The law the scenario runs, built by its entry."""
    return s.entry.build(law_setup(s))
