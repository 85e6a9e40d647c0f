"""Boxes, the second obstacle kind, through every layer: the scenario file (read, written
back, refused), the MuJoCo scene (a box geom where the footprint is, turned as it
spins), each law on both models, and the examples of `models/examples/`."""

from __future__ import annotations

import math
import pathlib
import subprocess
import sys
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import mujoco
import numpy as np
import pytest

from controller import link_ends
from controller.obstacles import Box, Disc, Field, register, segment_distance
from controller.obstacles.kind import kind_index
from controller.params import ParameterError
from controller.paths import Drift, Fixed
from sim import Scenario, load_scenario, run
from sim.cli import main
from sim.errors import OutsideDomain, ScenarioError
from sim.folders import MODELS_DIR, RENDERS
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import parse_scenario
from sim.trajectory import Contact

# Beside Scenario 2's start, 0.3 m from link 2, as the pillar of the disc tests.
SHELF = {"kind": "box", "name": "shelf", "centre": [1.6, 3.2], "size": [0.4, 0.1]}


def box(**changes: Any) -> dict[str, Any]:
    """`SHELF` with keys changed, and those changed to None left out."""
    return {k: v for k, v in {**SHELF, **changes}.items() if v is not None}


def with_obstacles(scenario: Scenario, *tables: dict[str, Any]) -> Scenario:
    return parse_scenario({**scenario.resolved(), "obstacle": list(tables)}, scenario.source)


def example(name: str) -> Scenario:
    return load_scenario(str(MODELS_DIR / "examples" / f"{name}.toml"))


@pytest.mark.parametrize(
    "table",
    [SHELF, box(angle=30.0), box(velocity=[0.01, 0.0], spin=-12.5), box(angle=-400.0)],
    ids=["fixed", "turned", "drifting-and-spinning", "past-a-turn"],
)
def test_a_box_reads_back_equal_from_the_resolved_scenario(
    scenario2: Scenario, table: dict[str, Any]
) -> None:
    scenario = with_obstacles(scenario2, table)
    (shelf,) = scenario.obstacles
    assert isinstance(shelf, Box) and shelf.size == (0.4, 0.1)
    assert shelf.angle == table.get("angle", 0.0) and shelf.spin == table.get("spin", 0.0)
    again = parse_scenario(scenario.resolved(), scenario2.source)
    assert again == scenario and again.obstacles == scenario.obstacles


@pytest.mark.parametrize(
    ("tables", "message"),
    [
        ([box(size=[0.0, 0.1])], r"obstacle\[0\]\.size\[0\] must be > 0, got 0.0"),
        ([box(size=[0.4, -0.1])], r"obstacle\[0\]\.size\[1\] must be > 0, got -0.1"),
        ([box(size=[0.4])], r"obstacle\[0\]\.size must be a list of 2 numbers \(its width"),
        ([box(size=[0.4, math.nan])], r"obstacle\[0\]\.size\[1\] must be finite, got nan"),
        ([box(size=None)], r"missing field 'obstacle\[0\]\.size'"),
        ([box(angle=math.inf)], r"obstacle\[0\]\.angle must be finite, got inf"),
        ([box(angle="flat")], r"obstacle\[0\]\.angle must be a number, got 'flat'"),
        ([box(spin=math.nan)], r"obstacle\[0\]\.spin must be finite, got nan"),
        ([box(radius=0.2)], r"unknown key 'obstacle\[0\]\.radius'"),
        ([box(), box(centre=[0.5, 5.0])], r"two obstacles are named shelf"),
        (
            [box(), {"kind": "disc", "name": "shelf", "centre": [0.5, 5.0], "radius": 0.1}],
            r"two obstacles are named shelf",
        ),
        ([box(kind="cone")], r"kind must be one of box, disc \(the registered kinds\)"),
        ([box(size=[1e-7, 0.1])], r"obstacle\[0\]: size of shelf must be at least 1e-06 m each"),
        # Beyond where u^8 overflows, which the law's check of the start would otherwise
        # report as the start's fault; and a box far larger than any room.
        (
            [box(centre=[1e39, 0.0], size=[1.0, 1.0])],
            r"obstacle shelf reaches up to 1e\+39 m from the base at t = 0; allowed: at most "
            r"1000 m",
        ),
        ([box(centre=[0.0, 100.0], size=[1e300, 0.1])], r"obstacle shelf reaches up to 5e\+299 m"),
    ],
)
def test_a_bad_box_table_is_one_line_naming_the_field_and_what_is_allowed(
    scenario2: Scenario, tables: list[dict[str, Any]], message: str
) -> None:
    with pytest.raises(ScenarioError, match=message) as err:
        with_obstacles(scenario2, *tables)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (box(centre=[2.2, 5.2]), r"obstacle shelf covers the target \(2.2, 5.2\)"),
        (box(centre=[0.1, 0.1], size=[0.4, 0.4]), r"overlaps link 1 at t = 0"),
        (
            box(centre=[2.0, 0.0], size=[0.4, 0.4], velocity=[-0.2, 0.0]),
            r"obstacle shelf covers the base \(the shoulder housing\) at t = 6\.025",
        ),
        (box(centre=[2.0, 1.55], size=[0.3, 0.3], angle=45.0), r"overlaps link 2 at t = 0"),
    ],
    ids=["target", "start", "base-later", "start-turned"],
)
def test_a_box_over_the_target_the_start_or_the_base_is_outside_the_domain(
    scenario2: Scenario, table: dict[str, Any], message: str
) -> None:
    with pytest.raises(OutsideDomain, match=message) as err:
        with_obstacles(scenario2, table)
    assert "\n" not in str(err.value)


def test_a_target_beside_a_box_but_inside_its_rounded_outline_is_refused() -> None:
    """5 cm over the table's top: off the box, but inside the superellipse its W keeps
    (W < 0 there); the three-link arm has no finite set of postures to check, so the
    target check itself must see it."""
    table = example("scenario3-table")
    document = {**table.resolved(), "target": {"x": 2.0, "y": 1.25}}
    with pytest.raises(OutsideDomain, match=r"beyond its margin 0 m but inside the rounded"):
        parse_scenario(document, table.source)


def test_the_command_line_refuses_a_bad_box_in_one_line_and_writes_nothing(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = '[[obstacle]]\nkind = "box"\nname = "shelf"\ncentre = [1.6, 3.2]\nsize = [0.0, 0.1]\n'
    path = tmp_path / "bad.toml"
    path.write_text((MODELS_DIR / "scenario2.toml").read_text() + bad)
    report = tmp_path / "report.json"
    assert main(["run", str(path), "--json", str(report)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "size[0] must be > 0" in err and "Traceback" not in err
    assert not report.exists()


def test_mujoco_holds_a_spinning_box_where_its_footprint_is_at_every_step(
    scenario2: Scenario,
) -> None:
    """A crate drifting and turning near link 2 for 2 s: after every mj_step1 the geom
    is at the footprint's centre, turned to its angle about z, of the footprint's size;
    the distance sensor's clearance is the footprint's distance from link 2's axis less
    the link's radius, to 1e-9 m."""
    crate = Box("crate", (0.4, 0.3), Drift((2.0, 3.6), (0.05, 0.0)), angle=10.0, spin=40.0)
    scenario = replace(scenario2, obstacles=(crate,))
    seen: list[tuple[float, np.ndarray, np.ndarray]] = []

    def observe(model: mujoco.MjModel, data: mujoco.MjData, _: list[Contact]) -> None:
        geom = data.geom("crate")
        seen.append((data.time, geom.xpos[:2].copy(), geom.xmat.reshape(3, 3).copy()))

    tr = simulate_dynamic(scenario, scenario.controller(), 2.0, DynamicOptions(), observe)
    assert len(seen) == 2001 and tr.clearance is not None
    for t, xy, R in seen:
        shape = crate.footprint(t)
        np.testing.assert_allclose(xy, shape.centre, rtol=0, atol=1e-12)
        turn = float(shape.angle)
        np.testing.assert_allclose(R[:2, 0], (math.cos(turn), math.sin(turn)), atol=1e-12)
    column = tr.clearance_names.index("link2|crate")
    for j in range(0, len(tr.t), 50):
        ends = link_ends(scenario.geometry, tr.q[j])
        axis = segment_distance(crate.footprint(float(tr.t[j])), ends[0], ends[1])
        assert tr.clearance[j, column] == pytest.approx(axis - scenario.arm.link_radius, abs=1e-9)


@pytest.mark.parametrize("law", ["lyapunov", "cbf", "apf"])
def test_every_law_takes_the_arm_over_the_table_without_contact(law: str) -> None:
    """The table example on MuJoCo with the clearance margins: every law reaches within
    0.01 m with no contact and the table at least 0.1 m from every link."""
    scenario = example("scenario3-table").with_variant("clearance").with_law(law)
    summary = run(scenario, "dynamic").report.summary
    assert summary.physics is not None and summary.physics.contact_count == 0
    assert summary.time_to_reach["0.01"] is not None
    assert summary.physics.min_clearance_by_obstacle["table"] > 0.1


@pytest.mark.parametrize("law", ["lyapunov", "cbf", "apf", "lyapunov at beta 1"])
def test_every_law_stops_under_the_shelf(law: str) -> None:
    """On the kinematic model, every law comes to rest under the shelf (y < 2.95 m, by
    the right wall), more than 2 m from the target, every W positive: trapped; the
    paper's law at the default beta 1 as at the example's 0.01."""
    scenario = example("scenario2-shelf").with_law(law.split()[0])
    if law.endswith("beta 1"):
        document = scenario.resolved()
        document["beta"] = {**document["beta"], "shelf_link1": 1.0, "shelf_link2": 1.0}
        scenario = parse_scenario(document, scenario.source)
    summary = run(scenario, "kinematic").report.summary
    assert summary.verdict.outcome == "trapped" and summary.stop is None
    assert summary.final.distance > 2.0 and min(summary.min_W.values()) > 0
    x, y = summary.final.ee
    assert x > 2.4 and y < 2.95


def test_the_crate_drops_past_the_papers_law_without_contact() -> None:
    """The crate example on MuJoCo with the clearance margins: the paper's law reaches,
    no contact, the turning crate at least 0.2 m from the arm at its closest."""
    scenario = example("scenario2-crate").with_variant("clearance")
    summary = run(scenario, "dynamic").report.summary
    assert summary.physics is not None and summary.physics.contact_count == 0
    assert summary.time_to_reach["0.01"] is not None
    assert summary.physics.min_clearance_by_obstacle["crate"] > 0.2


def test_the_table_examples_committed_report_is_what_its_run_writes_today(
    tmp_path: pathlib.Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`make laws`'s report of the paper's law over the table (kinematic), byte for byte:
    a change to the box's code that leaves the committed box reports behind fails here."""
    report = tmp_path / "run.json"
    argv = ["run", str(MODELS_DIR / "examples" / "scenario3-table.toml"), "--mode", "kinematic"]
    assert main([*argv, "--json", str(report)]) == 0
    capsys.readouterr()
    committed = RENDERS / "scenario3-table-paper-lyapunov-kinematic.json"
    assert report.read_bytes() == committed.read_bytes()


def test_each_box_example_holds_the_box_its_header_describes() -> None:
    (shelf,) = example("scenario2-shelf").obstacles
    assert shelf == Box("shelf", (0.6, 0.1), Fixed((2.9, 3.0)))
    (table,) = example("scenario3-table").obstacles
    assert table == Box("table", (1.8, 1.2), Fixed((1.8, 0.6)))
    (crate,) = example("scenario2-crate").obstacles
    assert isinstance(crate, Box) and crate.spin == 45.0 and crate.moving
    # Level with the target (y = 5.2) at t = 2.6 s, 0.55 m to its right.
    assert crate.footprint(2.6).centre == pytest.approx([2.75, 5.2])


def test_a_disc_and_a_box_mix_in_one_scenario_each_by_its_kind(scenario2: Scenario) -> None:
    document = {**scenario2.resolved()}
    document["obstacle"] = [
        box(),
        {"kind": "disc", "name": "post", "centre": [0.5, 5.0], "radius": 0.1},
    ]
    scenario = parse_scenario(document, scenario2.source)
    assert [type(o) for o in scenario.obstacles] == [Box, Disc]
    names = scenario.controller().names
    assert {"shelf_link1", "shelf_link2", "post_link1", "post_link2"} <= set(names)


HALO = """
from dataclasses import dataclass
from typing import ClassVar

import numba

from controller.obstacles import CircleFootprint, Field, Obstacle, register
from controller.obstacles.disc import disc_curvature, disc_value
from controller.paths import Path


@numba.njit(cache=False)
def halo_value(row, lengths, ends, t, gq, rate):
    W = disc_value(row, lengths, ends, t, gq, rate)
    for m in range(gq.shape[0]):
        gq[m] *= 2.0
    rate[0] *= 2.0
    return 2.0 * W


@numba.njit(cache=False)
def halo_curvature(row, lengths, q, w, t, trig, ends):
    return 2.0 * disc_curvature(row, lengths, q, w, t, trig, ends)


@register
@dataclass(frozen=True)
class Halo(Obstacle):
    kind: ClassVar[str] = "halo"
    fields: ClassVar[tuple[Field, ...]] = (Field("radius", "its radius [m]", positive=True),)
    unit: ClassVar[str] = "m^2"
    value = halo_value
    curvature = halo_curvature

    name: str
    radius: float
    path: Path

    def parameters(self, margin):
        return (self.radius + margin, *self.path.coefficients)

    def footprint(self, t):
        return CircleFootprint(self.path.position(t), self.radius)

    def level(self, margin, clearance):
        R = self.radius + margin
        return (R + clearance) ** 2 - R**2

    def describe(self):
        return f"R = {self.radius:g} m, W doubled"
"""

RUN_HALO = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import halo  # registers the kind
from sim import load_scenario, run
from sim.scenario import parse_scenario

base = load_scenario("models/examples/scenario2-pillar.toml")
document = base.resolved()
twins = {}
for kind in ("disc", "halo"):
    document["obstacle"] = [dict(document["obstacle"][0], kind=kind)]
    twins[kind] = parse_scenario(document, base.source)
p, q = np.array([2.9, 0.6]), np.array([1.2, -2.0])
W = {k: s.controller().avoidance_values(p, q)[-2:] for k, s in twins.items()}
assert np.allclose(W["halo"], 2.0 * W["disc"], rtol=1e-15), W
table = twins["halo"].controller().compiled_table()
assert table is not None and table.Ob.shape == (2, 16)
for law in ("lyapunov", "cbf", "apf"):
    summary = run(twins["halo"].with_law(law), "dynamic", t_final=2.0).report.summary
    assert summary.stop is None, (law, summary.stop)
print("halo", [n for n in twins["halo"].controller().names if n.startswith("pillar")])
"""


def test_a_kind_of_ones_own_is_one_module_and_one_register_and_runs_every_law(
    tmp_path: pathlib.Path,
) -> None:
    """A user's kind, a disc whose W is doubled, in a module of its own outside the
    package: its `register` makes `kind = "halo"` a scenario table's, its W twice the
    disc's, its rows compiled in the paper's law's table, and 2 s on MuJoCo of every law
    run through it (in a process of its own, which the registration does not outlive)."""
    (tmp_path / "halo.py").write_text(HALO)
    done = subprocess.run(
        [sys.executable, "-c", RUN_HALO, str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=pathlib.Path(__file__).resolve().parent.parent,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "halo ['pillar_link1', 'pillar_link2']"


PICKLED = """
import pickle, sys
import numpy as np
filter_ = pickle.loads(sys.stdin.buffer.read())
q, w = np.array([1.2, -2.0]), np.zeros(2)
p = np.array([3.0 * np.cos(1.2) + 3.0 * np.cos(-0.8), 3.0 * np.sin(1.2) + 3.0 * np.sin(-0.8)])
print(np.array2string(filter_.solve(p, q, w).u, precision=12))
"""


def test_a_pickled_cbf_filter_solves_in_another_process_at_that_processs_addresses(
    scenario2: Scenario,
) -> None:
    """Its table holds the obstacle kinds' compiled addresses of the process that built
    it: a copy unpickled elsewhere (cloudpickle, as Dask sends objects) builds its own,
    and solves as the original does; with the old addresses it would crash there."""
    import cloudpickle  # as Dask pickles: the standard pickle refuses the law's closures

    law = with_obstacles(scenario2, SHELF).with_law("cbf").control_law()
    q, w = np.array([1.2, -2.0]), np.zeros(2)
    p = np.array([3.0 * np.cos(1.2) + 3.0 * np.cos(-0.8), 3.0 * np.sin(1.2) + 3.0 * np.sin(-0.8)])
    done = subprocess.run(
        [sys.executable, "-c", PICKLED], input=cloudpickle.dumps(law), capture_output=True
    )
    assert done.returncode == 0, done.stderr.decode()
    expected = np.array2string(law.solve(p, q, w).u, precision=12)  # type: ignore[attr-defined]
    assert done.stdout.decode().strip() == expected


def test_a_kind_that_takes_a_shared_key_or_a_subclass_not_registered_is_refused() -> None:
    @dataclass(frozen=True)
    class Beta(Disc):
        kind: ClassVar[str] = "beta_disc"
        fields: ClassVar[tuple[Field, ...]] = (Field("beta", "its beta"),)

    with pytest.raises(ParameterError, match="field 'beta' must be one of its dataclass"):
        register(Beta)

    @dataclass(frozen=True)
    class Unregistered(Disc):
        pass

    with pytest.raises(ParameterError, match="Unregistered is not registered"):
        kind_index(Unregistered)


def test_a_table_gets_the_compiled_code_of_the_kinds_it_holds_and_no_other(
    scenario2: Scenario,
) -> None:
    """A run without boxes compiles no box code: a disc's table has the disc's two
    addresses and zeros for the box, which compiled code refuses to call."""
    from controller.obstacles import addresses

    law = with_obstacles(scenario2, SHELF).controller()
    table = law.compiled_table()
    assert table is not None
    held = addresses(table.Ob)
    assert np.all(held[kind_index(Box)] != 0.0)
    disc = parse_scenario(
        {
            **scenario2.resolved(),
            "obstacle": [{"kind": "disc", "name": "post", "centre": [1.6, 3.2], "radius": 0.1}],
        },
        scenario2.source,
    ).controller()
    disc_table = disc.compiled_table()
    assert disc_table is not None
    only = addresses(disc_table.Ob)
    assert np.all(only[kind_index(Box)] == 0.0) and np.all(only[kind_index(Disc)] != 0.0)
    assert np.all(addresses(np.zeros((0, 16))) == 0.0)
