"""The validated scenario: what its file says (`sim.scenario.spec`) and what is built
from it, each in a module of its own: the arm model (`arm_files`), the avoidance
functions and the Lyapunov controller (`avoidance`), the law's set-up (`law_setup`);
and the checks that need them (`checks`).

A `Scenario` checks itself on construction, so that one made by `dataclasses.replace`
(the sweeps, `with_variant`) is as valid as one read from a file.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from controller import ControlLaw, LyapunovController, Margins
from controller.avoidance import AvoidanceFunction
from sim.arm_mjcf import ModelFiles
from sim.laws import LawSetup
from sim.scenario.arm_files import arm_spec, model_files
from sim.scenario.avoidance import avoidance_functions, betas, lyapunov_controller, margins
from sim.scenario.checks import check_scene
from sim.scenario.law_setup import control_law, law_setup
from sim.scenario.spec import ScenarioSpec


@dataclass(frozen=True)
class Scenario(ScenarioSpec):
    """A validated scenario: its file's fields (`ScenarioSpec`) and what is built from
    them."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_scene(self, f"scenario {self.source}")

    def arm_spec(self) -> mujoco.MjSpec:
        """The arm alone as an editable spec: its MJCF, or the arm generated from `arm`."""
        return arm_spec(self)

    def model_files(self) -> ModelFiles:
        """The arm MJCF and its includes as read now (a generated arm's text)."""
        return model_files(self)

    def margins(self) -> Margins:
        """Margins of the selected variant (`sim.scenario.avoidance.margins`)."""
        return margins(self)

    def avoidance_functions(self, margins: Margins | None = None) -> dict[str, AvoidanceFunction]:
        """Every avoidance function of the scene by name, with `margins` (none: the
        paper's literal ones)."""
        return avoidance_functions(self, margins)

    def betas(self) -> dict[str, float]:
        """Beta per avoidance function name for the selected variant."""
        return betas(self)

    def controller(self) -> LyapunovController:
        """The Lyapunov controller this scenario describes."""
        return lyapunov_controller(self)

    def law_setup(self) -> LawSetup:
        """The scenario as a law sees it (`sim.laws.LawSetup`)."""
        return law_setup(self)

    def control_law(self) -> ControlLaw:
        """The law the scenario runs, built by its entry."""
        return control_law(self)
