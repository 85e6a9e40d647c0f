"""Obstacles in the scenario file: `[[obstacle]]` read, checked and written back."""

from __future__ import annotations

import json
import math
import pathlib
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest

from controller.kinematics import link_ends
from controller.obstacles import Disc
from controller.paths import PATHS, Drift, Fixed, Orbit, Path
from sim import Scenario, run
from sim.cli import main
from sim.errors import OutsideDomain, ScenarioError
from sim.folders import MODELS_DIR
from sim.physics.scene import wall_boxes
from sim.scenario import parse_scenario
from sim.scenario.obstacle_checks import WALL_NAMES
from sim.scenario.obstacles import PATH_FORMATS

# Scenario 2's start leaves this pillar 0.3 m from link 2, and the target 2.3 m away.
PILLAR = {"kind": "disc", "name": "pillar", "centre": [1.6, 3.0], "radius": 0.25}
# The circle through the pillar's centre, which it starts at the top of.
ORBIT = {"centre": [1.6, 2.5], "radius": 0.5, "period": 60.0}


def with_obstacles(scenario: Scenario, *tables: dict[str, Any], **top: Any) -> Scenario:
    """The scenario's resolved document with these `[[obstacle]]` tables, read again."""
    return parse_scenario(
        {**scenario.resolved(), "obstacle": list(tables), **top}, scenario.source
    )


def pillar(**changes: Any) -> dict[str, Any]:
    """`PILLAR` with keys changed, and those changed to None left out."""
    return {k: v for k, v in {**PILLAR, **changes}.items() if v is not None}


@pytest.mark.parametrize(
    ("table", "path"),
    [(PILLAR, Fixed), (pillar(velocity=[0.01, -0.02]), Drift), (pillar(orbit=ORBIT), Orbit)],
    ids=["fixed", "drifting", "orbiting"],
)
def test_a_disc_reads_back_equal_from_the_resolved_scenario(
    scenario2: Scenario, table: dict[str, Any], path: type[Path]
) -> None:
    """A fixed, a drifting and an orbiting disc: the resolved document gives the same
    scenario, the disc on a path of the kind its table names."""
    scenario = with_obstacles(scenario2, table)
    again = parse_scenario(scenario.resolved(), scenario2.source)
    assert again == scenario and again.obstacles == scenario.obstacles
    assert type(again.obstacles[0].path) is path


def test_an_orbit_reads_back_to_the_bit_because_its_table_is_written_with_the_phase(
    scenario2: Scenario,
) -> None:
    """From (2.8, 1.8) about (2.2, 1.0) the start recomputed from the circle gives an
    orbit 1e-16 m off; the resolved table's phase gives the orbit itself."""
    table = pillar(
        centre=[2.8, 1.8], radius=0.1, orbit={**ORBIT, "centre": [2.2, 1.0], "radius": 1.0}
    )
    scenario = with_obstacles(scenario2, table)
    path = scenario.obstacles[0].path
    assert isinstance(path, Orbit)
    start = tuple(float(v) for v in path.position(0.0))
    assert Orbit.through((start[0], start[1]), path.centre, path.period) != path
    written = scenario.resolved()["obstacle"][0]
    assert written["orbit"]["phase"] == path.phase
    assert parse_scenario(scenario.resolved(), scenario2.source).obstacles[0].path == path


def test_an_obstacles_beta_is_that_of_each_of_its_functions_unless_beta_names_one(
    scenario2: Scenario,
) -> None:
    """`beta = 0.1` on the table sets pillar_link1 and pillar_link2; `[beta]`'s
    pillar_link2 = 3 wins; a disc without `beta` runs at beta 1."""
    document = {
        **scenario2.resolved(),
        "beta": {**scenario2.resolved()["beta"], "pillar_link2": 3.0},
    }
    document["obstacle"] = [pillar(beta=0.1), pillar(name="post", centre=[0.5, 5.0], radius=0.1)]
    betas = parse_scenario(document, scenario2.source).betas()
    assert (betas["pillar_link1"], betas["pillar_link2"]) == (0.1, 3.0)
    assert (betas["post_link1"], betas["post_link2"]) == (1.0, 1.0)


@pytest.mark.parametrize(
    ("obstacle", "message"),
    [
        (3, r"'obstacle' must be an array of tables \(\[\[obstacle\]\]\), got 3"),
        ([3], r"obstacle\[0\] must be a table \(\[\[obstacle\]\]\), got 3"),
        (
            [pillar(kind="cone")],
            r"obstacle\[0\]\.kind must be one of box, disc \(the registered kinds\), got 'cone'",
        ),
        ([pillar(kind=None)], r"missing field 'obstacle\[0\]\.kind'"),
        ([pillar(name=3)], r"obstacle\[0\]\.name must be a string, got 3"),
        ([pillar(name="2nd")], r"obstacle\[0\]: obstacle name '2nd' must be a letter, then"),
        (
            [pillar(centre=[1.6])],
            r"obstacle\[0\]\.centre must be a list of 2 numbers \(x, y at t = 0",
        ),
        ([pillar(centre=[1.6, math.nan])], r"obstacle\[0\]\.centre\[1\] must be finite, got nan"),
        ([pillar(radius=0.0)], r"obstacle\[0\]\.radius must be > 0, got 0.0"),
        ([pillar(radius=True)], r"obstacle\[0\]\.radius must be a number, got True"),
        ([pillar(radius=None)], r"missing field 'obstacle\[0\]\.radius'"),
        ([pillar(beta=-1.0)], r"obstacle\[0\]\.beta must be > 0, got -1.0"),
        ([pillar(beta=2e6)], r"obstacle\[0\]\.beta: 2e\+06; allowed: at most 1e\+06"),
        ([pillar(radious=0.2)], r"unknown key 'obstacle\[0\]\.radious'; did you mean 'radius'\?"),
        ([pillar(velocity=[0.1])], r"obstacle\[0\]\.velocity must be a list of 2 numbers \(its"),
        (
            [pillar(velocity=[0.1, 0.0], orbit=ORBIT)],
            r"obstacle\[0\] gives velocity and orbit; allowed: at most one of velocity, orbit",
        ),
        ([pillar(orbit=[1, 2])], r"obstacle\[0\]\.orbit must be a table \{centre = \[x, y\]"),
        (
            [pillar(orbit={**ORBIT, "perid": 5.0})],
            r"unknown key 'obstacle\[0\]\.orbit\.perid'; did you mean 'period'\?",
        ),
        ([pillar(orbit={**ORBIT, "period": 0.0})], r"obstacle\[0\]\.orbit\.period must be > 0"),
        (
            [pillar(orbit={**ORBIT, "radius": 0.500002})],
            r"obstacle\[0\]\.centre is 0.5 m from obstacle\[0\]\.orbit\.centre, but "
            r"obstacle\[0\]\.orbit\.radius is 0.500002 m; allowed: a centre on the orbit, "
            r"within 1e-06 m",
        ),
        (
            [pillar(orbit={**ORBIT, "phase": 0.1})],
            r"obstacle\[0\]\.centre \[1.6, 3.0\] is 0.671 m from where obstacle\[0\]\.orbit\."
            r"phase puts the obstacle at t = 0",
        ),
        (
            [pillar(orbit={**ORBIT, "period": 1e-3})],
            r"obstacle pillar travels up to 1.26e\+05 m in t_final = 40 s; allowed: at most "
            r"1000 m \(the target check samples its path every 0.001 m\)",
        ),
        (
            [pillar(centre=[999.95, 0.0])],
            r"obstacle pillar reaches up to 1000.2 m from the base at t = 0; allowed: at most "
            r"1000 m",
        ),
        ([PILLAR] * 101, r"101 obstacles; allowed: at most 100"),
    ],
)
def test_a_bad_obstacle_table_is_one_line_naming_the_field_and_what_is_allowed(
    scenario2: Scenario, obstacle: object, message: str
) -> None:
    document = {**scenario2.resolved(), "obstacle": obstacle}
    with pytest.raises(ScenarioError, match=message) as caught:
        parse_scenario(document, scenario2.source)
    assert "\n" not in str(caught.value)


def test_an_orbit_table_with_its_phase_places_the_disc_at_that_angle(scenario2: Scenario) -> None:
    """The pillar at the top of its circle: phase pi/2 agrees with its centre."""
    scenario = with_obstacles(scenario2, pillar(orbit={**ORBIT, "phase": math.pi / 2}))
    np.testing.assert_allclose(scenario.obstacles[0].path.position(0.0), [1.6, 3.0], atol=1e-12)


@pytest.mark.parametrize(
    ("name", "owner"),
    [
        ("floor", "a wall of the scene"),
        ("link2", "a body or geom of model .*arm.xml"),
        ("backdrop", "a body or geom of model"),
        ("forearm", "a body or geom of model"),
        ("world", "a body or geom of model"),
    ],
)
def test_an_obstacle_may_not_take_a_name_the_scene_has(
    scenario1: Scenario, name: str, owner: str
) -> None:
    """A wall's name even without a rectangle (Scenario 1), an arm geom's, a body's, a
    visual geom's: the scene makes a body and a geom of the disc's name."""
    with pytest.raises(ScenarioError, match=f"obstacle name {name} is taken by {owner}"):
        with_obstacles(scenario1, pillar(name=name))


def test_two_obstacles_of_one_name_are_refused_even_when_made_by_replace(
    scenario2: Scenario,
) -> None:
    disc = Disc.fixed("pillar", (1.6, 3.0), 0.25)
    with pytest.raises(ScenarioError, match="two obstacles are named pillar"):
        replace(scenario2, obstacles=(disc, disc))


def test_the_reserved_wall_names_are_the_walls_the_scene_builds() -> None:
    """sim/scenario may not import the scene: its copy of the names is checked here."""
    assert WALL_NAMES == tuple(wall_boxes(3.2, 5.5))


@dataclass(frozen=True)
class Still(Fixed):
    """A path of a contributor's that no table can state yet."""


def test_every_registered_path_has_a_table_and_a_path_without_one_is_refused(
    scenario2: Scenario,
) -> None:
    assert set(PATH_FORMATS) == set(PATHS)
    with pytest.raises(ScenarioError, match=r"follows a Still, which a scenario file cannot"):
        replace(scenario2, obstacles=(Disc("pillar", 0.25, Still((1.6, 3.0))),))


def _off_link2(scenario: Scenario, gap: float, radius: float = 0.1) -> Disc:
    """A disc beside the middle of link 2 at the start, `gap` [m] from its axis."""
    elbow, end = link_ends(scenario.geometry, np.array(scenario.theta0))
    along = (end - elbow) / np.hypot(*(end - elbow))
    centre = (elbow + end) / 2 + (radius + gap) * np.array((-along[1], along[0]))
    return Disc.fixed("pillar", (float(centre[0]), float(centre[1])), radius)


def test_a_disc_across_a_link_at_the_start_is_outside_the_domain_naming_both(
    scenario2: Scenario,
) -> None:
    with pytest.raises(
        OutsideDomain,
        match=r"obstacle pillar overlaps link 2 at t = 0 \(paper variant\): 0.05 m inside it;",
    ):
        replace(scenario2, obstacles=(_off_link2(scenario2, -0.05),))


def test_a_disc_inside_the_clearance_margin_of_a_link_is_refused_in_that_variant_only(
    scenario2: Scenario,
) -> None:
    """0.01 m from link 2's axis: clear of the paper's line, 0.015 m inside the margin of
    0.025 m (radius 0.02 m + safety 0.005 m) of the clearance variant."""
    paper = replace(scenario2, obstacles=(_off_link2(scenario2, 0.01),))
    with pytest.raises(
        OutsideDomain,
        match=r"overlaps link 2 at t = 0 \(clearance variant\): 0.015 m inside its margin "
        r"\(0.025 m\)",
    ):
        paper.with_variant("clearance")


@pytest.mark.parametrize(
    ("table", "when"),
    [
        (pillar(centre=[0.2, 5.2], radius=0.2, velocity=[0.1, 0.0]), r" at t = 18\.0[01]0 s"),
        (
            pillar(
                centre=[3.2, 4.2],
                radius=0.1,
                orbit={**ORBIT, "centre": [2.2, 4.2], "radius": 1.0, "period": 40.0},
            ),
            r" at t = 9\.36[34] s",
        ),
        (pillar(centre=[2.2, 5.1], radius=0.2), ""),
    ],
    ids=["drifting", "orbiting", "fixed"],
)
def test_a_disc_that_covers_the_target_during_the_run_is_refused_with_the_first_time(
    scenario2: Scenario, table: dict[str, Any], when: str
) -> None:
    """A drift that reaches the target at t = 18 s, an orbit at 9.363 s (the sampled
    times a mm of path apart come at most one step later), a fixed disc at any time."""
    with pytest.raises(
        OutsideDomain, match=f"obstacle pillar covers the target \\(2.2, 5.2\\){when} \\(paper"
    ):
        with_obstacles(scenario2, table)


def test_a_disc_that_reaches_the_target_after_t_final_is_accepted(scenario2: Scenario) -> None:
    drift = pillar(centre=[0.2, 5.2], radius=0.2, velocity=[0.1, 0.0])
    assert with_obstacles(scenario2, drift, t_final=17.0).obstacles[0].moving


def test_a_run_longer_than_the_scenario_is_checked_for_the_time_it_adds(
    scenario2: Scenario,
) -> None:
    """The drift above covers the target at 18 s: a run to 20 s is refused before it
    starts, though the scenario's own 17 s are clear."""
    drift = pillar(centre=[0.2, 5.2], radius=0.2, velocity=[0.1, 0.0])
    s = with_obstacles(scenario2, drift, t_final=17.0)
    with pytest.raises(OutsideDomain, match=r"covers the target \(2.2, 5.2\) at t = 18"):
        run(s, "kinematic", t_final=20.0)


def test_a_moving_disc_where_the_arm_will_end_does_not_refuse_the_target_a_fixed_one_does(
    scenario2: Scenario,
) -> None:
    """0.5 m below the target, radius 0.3 m: across link 2 of both elbow branches there,
    but clear of the target point; drifting right it never covers the target."""
    fixed = pillar(centre=[2.005, 4.74], radius=0.3)
    with pytest.raises(OutsideDomain, match=r"for both elbow branches"):
        with_obstacles(scenario2, fixed)
    assert with_obstacles(scenario2, {**fixed, "velocity": [0.05, 0.0]}).obstacles


MOVING = """
[[obstacle]]
kind = "disc"
name = "drone"
centre = [0.5, 4.5]
radius = 0.2
velocity = [0.15, -0.05]

[[obstacle]]
kind = "disc"
name = "orb"
centre = [2.7, 3.2]
radius = 0.1
beta = 0.5
orbit = {centre = [2.2, 3.2], radius = 0.5, period = 7.0}
"""


def test_a_scenario_with_moving_discs_reruns_from_its_report_exactly(
    tmp_path: pathlib.Path,
) -> None:
    """Scenario 2 with a drifting and an orbiting disc, a dynamic run of 0.5 s: the rerun
    from the report alone writes the same report, byte for byte."""
    text = (MODELS_DIR / "scenario2.toml").read_text().replace("t_final = 40.0", "t_final = 0.5")
    (tmp_path / "moving.toml").write_text(text + MOVING)
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    argv = ["run", str(tmp_path / "moving.toml"), "--mode", "dynamic", "--json", str(first)]
    assert main(argv) == 0
    assert [d["name"] for d in json.loads(first.read_text())["scenario_resolved"]["obstacle"]] == [
        "drone",
        "orb",
    ]
    assert main(["run", "--from-report", str(first), "--json", str(second)]) == 0
    assert first.read_bytes() == second.read_bytes()
