"""Arms of more than two links on MuJoCo: the scenarios the project ships for them."""

from __future__ import annotations

import numpy as np
import pytest

from sim.folders import MODELS_DIR
from sim.scenario import load_scenario
from sim.studies.judged_runs import run_cell


def test_scenario3_with_clearance_margins_reaches_its_target_without_a_contact() -> None:
    """Three links of 2 m reach (2.0, 1.5) within 0.01 m on the generated arm, every link
    off every wall; by t = 12 s (it is within 0.05 m at 6.7 s)."""
    s = load_scenario(str(MODELS_DIR / "scenario3.toml")).with_variant("clearance")
    run = run_cell(s, 12.0, 0.01)
    assert run.outcome == "reached" and run.first_contact is None
    assert run.final_distance is not None and run.final_distance < 0.01


def test_scenario3s_target_is_out_of_the_paper_arms_reach_inside_the_rectangle() -> None:
    """What the scenario claims: both elbow positions of a 3 + 3 m arm with its hand at
    the target lie outside the rectangle (the three-link arm reaches it: above)."""
    s = load_scenario(str(MODELS_DIR / "scenario3.toml"))
    assert s.rectangle is not None
    p = np.array((s.target.x, s.target.y))
    r = float(np.hypot(*p))
    assert r < 6.0  # within the 3 + 3 m arm's reach: its elbows exist
    along, across = p / 2, np.sqrt(9.0 - (r / 2) ** 2) * np.array((-p[1], p[0])) / r
    for elbow in (along + across, along - across):
        assert not (0 < elbow[0] < s.rectangle.a and 0 < elbow[1] < s.rectangle.b)


def test_five_links_reach_scenario_2s_target_on_mujoco() -> None:
    """The five-link example: reached within 0.05 m by t = 14 s (11.0 s kinematically),
    no contact, its clearance to every wall positive throughout."""
    s = load_scenario(str(MODELS_DIR / "examples" / "scenario2-five-links.toml"))
    run = run_cell(s.with_variant("clearance"), 14.0, 0.05)
    assert s.geometry.joints == 5
    assert run.outcome == "reached" and run.first_contact is None and run.contact_count == 0
    assert run.min_clearance is not None and run.min_clearance > 0


@pytest.mark.parametrize("law", ["cbf", "apf"])
def test_the_other_laws_take_three_links_with_their_default_gains_per_joint(law: str) -> None:
    """A scenario without [law.cbf] or [law.apf] gets the two-link defaults with the last
    joint's value repeated: both reach scenario3's target on MuJoCo, no contact (within
    0.01 m by 4.4 s and 3.1 s)."""
    s = load_scenario(str(MODELS_DIR / "scenario3.toml")).with_variant("clearance")
    run = run_cell(s.with_law(law), 6.0, 0.01)
    assert len(s.params_of(law).kp) == 3
    assert run.outcome == "reached" and run.first_contact is None
