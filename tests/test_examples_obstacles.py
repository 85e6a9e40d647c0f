"""The obstacle examples of `models/examples/` (`docs/obstacles.md`): each holds the
discs its header describes and does what the page says, and a run report gives each
obstacle its smallest clearance and its contact records."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from controller.obstacles import Disc
from controller.paths import Drift, Fixed, Orbit
from sim import load_scenario, run
from sim.folders import MODELS_DIR
from sim.json_document import json_object
from sim.studies.demo import demo_outputs

EXAMPLES = MODELS_DIR / "examples"


def example(name: str) -> str:
    return str(EXAMPLES / f"{name}.toml")


def test_a_report_gives_each_obstacle_the_smallest_clearance_of_its_pairs() -> None:
    """The paper variant's link 1 presses into the left wall at t = 1.18 s while link 2
    passes the pillar: per obstacle, the smallest clearance over its pairs and its
    contact records, in the summary and in the JSON."""
    result = run(load_scenario(example("scenario2-pillar")), "dynamic", t_final=2.0)
    physics = result.report.summary.physics
    assert physics is not None
    pairs = physics.min_clearance
    by_obstacle = physics.min_clearance_by_obstacle
    assert by_obstacle["pillar"] == min(pairs["link1|pillar"], pairs["link2|pillar"]) > 0
    assert by_obstacle["left_wall"] == min(pairs["link1|left_wall"], pairs["link2|left_wall"])
    assert by_obstacle["left_wall"] < 0
    assert set(by_obstacle) == {pair.split("|")[1] for pair in pairs}
    assert physics.contact_count_by_obstacle == {"left_wall": physics.contact_count}
    assert physics.contact_count > 0
    written = json_object(result.report)
    assert written["min_clearance_by_obstacle"] == by_obstacle
    assert written["contact_count_by_obstacle"] == {"left_wall": physics.contact_count}


def test_each_obstacle_example_holds_the_discs_its_header_describes() -> None:
    pillar = load_scenario(example("scenario2-pillar"))
    crossing = load_scenario(example("scenario2-crossing"))
    open_space = load_scenario(example("open-space-discs"))
    assert [(d.name, d.path, d.radius) for d in pillar.obstacles] == [
        ("pillar", Fixed((2.95, 4.6)), 0.12)
    ]
    assert dict(pillar.beta)["pillar_link1"] == dict(pillar.beta)["pillar_link2"] == 0.01
    trapped = load_scenario(example("scenario2-pillar-trapped"))
    assert trapped.obstacles == pillar.obstacles
    assert dict(trapped.beta)["pillar_link2"] == 1.0
    assert crossing.obstacles[0] == pillar.obstacles[0]
    drone = crossing.obstacles[1]
    assert isinstance(drone.path, Drift) and drone.path.speed == pytest.approx(0.5)
    # Level with the target (y = 5.2) at t = 2.6 s, 0.35 m to its right.
    assert drone.path.position(2.6) == pytest.approx([2.55, 5.2])
    assert open_space.rectangle is None
    assert [type(d.path) for d in open_space.obstacles] == [Fixed, Drift, Orbit]


def test_the_pillars_beta_decides_whether_the_papers_law_passes_it() -> None:
    """At beta 0.01 the tip passes between the pillar and the elbow's reach; at beta 1
    the arm comes to rest in front of it, every W positive: a local minimum of V."""
    passes = run(load_scenario(example("scenario2-pillar")), "kinematic")
    trapped = run(load_scenario(example("scenario2-pillar-trapped")), "kinematic")
    assert passes.report.summary.time_to_reach["0.01"] is not None
    end = trapped.report.summary
    assert end.stop is None and end.final.distance > 1.0
    assert np.abs(end.final.omega).max() < 1e-9
    assert min(end.min_W.values()) > 0
    x, y = end.final.ee  # below the pillar (2.95, 4.6), by the right wall
    assert x > 2.9 and y < 4.6 - 0.12


def test_the_drone_passes_the_papers_law_and_pushes_the_cbf_laws_arm_off_the_target() -> None:
    """On MuJoCo with the clearance margins: the paper's law reaches with the drone 18 cm
    from link 2 at its closest; the CBF law's arm, still on its way when the drone comes
    down, is pushed more than a metre off the target by t = 6 s, with no contact."""
    crossing = load_scenario(example("scenario2-crossing")).with_variant("clearance")
    lyapunov = run(crossing, "dynamic").report.summary
    cbf = run(crossing.with_law("cbf"), "dynamic", t_final=6.0).report.summary
    assert lyapunov.physics is not None and cbf.physics is not None
    assert lyapunov.time_to_reach["0.01"] is not None
    assert lyapunov.physics.contact_count == 0
    assert lyapunov.physics.min_clearance_by_obstacle["drone"] > 0.15
    assert cbf.stop is None and cbf.physics.contact_count == 0
    assert cbf.final.distance > 1.0
    assert cbf.physics.min_clearance_by_obstacle["drone"] > 0


def test_in_the_open_space_v_rises_because_the_discs_move() -> None:
    """The paper's law from the same start: with the drone and the satellite moving V
    rises between samples (dV/dt gains the discs' term at fixed q); with every disc held
    where it starts V never rises, and the arm reaches either way."""
    moving = load_scenario(example("open-space-discs"))
    held = replace(
        moving,
        obstacles=tuple(
            Disc.fixed(d.name, tuple(d.path.position(0.0).tolist()), d.radius)
            for d in moving.obstacles
        ),
    )
    rising = run(moving, "kinematic").report.summary
    steady = run(held, "kinematic").report.summary
    assert not rising.V.monotone and rising.V.largest_increase > 0.01
    assert steady.V.monotone
    for summary in (rising, steady):
        assert summary.time_to_reach["0.01"] is not None
        assert min(summary.min_W.values()) > 0


def test_the_demo_writes_the_pillar_examples_run_and_the_crossings_two_laws(
    tmp_path: Path,
) -> None:
    """`make demo` checks every file it writes before it starts: the pillar example's
    reports, figure, video, still and preview (no comparison: Scenario 2's room has
    them), and the crossing's side-by-side video with its preview."""
    names = {p.name for p in demo_outputs(tmp_path)}
    for what in ("kinematic.json", "dynamic.json", "figure.png", "demo.mp4", "demo-preview.gif"):
        assert f"scenario2-pillar-paper-lyapunov-{what}" in names
    assert "scenario2-pillar-clearance-lyapunov-dynamic.json" in names
    assert not any(n.startswith("scenario2-pillar") and "compare" in n for n in names)
    assert "scenario2-crossing-clearance-lyapunov+cbf-demo.mp4" in names
    assert "scenario2-crossing-clearance-lyapunov+cbf-demo-preview.gif" in names
    assert "scenario2-paper-lyapunov-compare.json" in names
