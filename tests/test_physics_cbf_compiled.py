"""The CBF filter inside the compiled physics loop: the same run, to the bit, as the
filter evaluated by Python at each step (the loop's path for a law it cannot compile),
whatever the stress, the obstacles or the loop's way of running."""

from __future__ import annotations

import numpy as np
import pytest
from test_physics_compiled import count_calls

import sim.physics.loop as loop
from controller.laws.base import Command, TorqueBounds
from controller.laws.cbf import CbfFilter
from sim import Scenario, load_scenario
from sim.choices import Array, Integrator
from sim.physics import capi, compiled
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.physics.stress import Stress
from sim.trajectory import Trajectory

FIELDS = ("t", "p", "q", "w", "V", "W", "tau", "clearance", "mocap_positions")


def assert_same_run(fast: Trajectory, slow: Trajectory) -> None:
    """Every sampled number, the stop, the notes, the contacts and the extremes equal."""
    assert str(fast.stop) == str(slow.stop) and fast.law_notes == slow.law_notes
    assert fast.saturated_steps == slow.saturated_steps and fast.contacts == slow.contacts
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.min_W == slow.min_W and fast.min_clearance == slow.min_clearance


def both_ways(
    s: Scenario,
    t_final: float,
    stress: Stress,
    monkeypatch: pytest.MonkeyPatch,
    integrator: Integrator = "euler",
) -> tuple[Trajectory, Trajectory, dict[int, int]]:
    """The filter's run compiled (and how often the loop handed back, by code), then
    with the filter evaluated in Python at each step."""
    law = s.control_law()
    options = DynamicOptions(stress=stress, integrator=integrator)
    codes = count_calls(monkeypatch)
    fast = simulate_dynamic(s, law, t_final, options)
    handed = dict(codes)
    with monkeypatch.context() as m:
        m.setattr(loop, "COMPILED", False)
        slow = simulate_dynamic(s, law, t_final, options)
    return fast, slow, handed


@pytest.mark.parametrize(
    ("variant", "stress", "integrator"),
    [
        ("clearance", Stress(), "euler"),
        ("clearance", Stress(torque_limit=(500.0, 500.0)), "euler"),
        ("paper", Stress(torque_limit=(500.0, 500.0)), "euler"),
        (
            "clearance",
            Stress(torque_limit=(300.0, 300.0), noise=(1e-4, 1e-3), seed=3, control_every=2),
            "euler",
        ),
        ("clearance", Stress(noise=(1e-4, 1e-3), seed=5), "rk4"),
    ],
    ids=["ideal", "500-N-m", "paper-in-contact", "noise-held-limited", "rk4-noise"],
)
def test_the_compiled_filter_runs_the_filter_in_python_to_the_bit(
    scenario2: Scenario,
    variant: str,
    stress: Stress,
    integrator: Integrator,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """1 s of Scenario 2, ideal, under a limit (M and b from mj_inverse and mj_fullM in
    the loop), in the paper variant's contacts, with noise and held control, and with
    noise on RK4: every number equal, and no control update handed to Python (its QP
    solved with every row)."""
    s = scenario2.with_variant(variant).with_law("cbf")
    fast, slow, handed = both_ways(s, 1.0, stress, monkeypatch, integrator)
    assert_same_run(fast, slow)
    assert compiled.COMMAND not in handed and fast.stop is None
    assert bool(fast.contacts) == (variant == "paper")


def test_an_update_whose_qp_drops_its_torque_rows_is_handed_to_python_for_its_note(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Motors of 1 mN m: once the arm moves, no u keeps them and the floor's barrier, so
    those updates' QPs are solved without their torque rows; the loop hands each such
    update, and only those, to Python, which names the rows that contradict."""
    s = scenario2.with_variant("clearance").with_law("cbf")
    fast, slow, handed = both_ways(s, 0.05, Stress(torque_limit=(1e-3, 1e-3)), monkeypatch)
    assert_same_run(fast, slow)
    ((note, (count, first)),) = fast.law_notes.items()
    rows = "ee_floor, tau1 <= 0.001, tau2 <= 0.001"
    assert note == f"relaxed: {rows} contradict, torque rows dropped"
    assert count == handed[compiled.COMMAND] > 10 and 0 < first < 0.05


def test_the_compiled_filter_sees_moving_discs_where_they_are(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The open space of a fixed, a drifting and an orbiting disc, 1 s under a limit: the
    disc rows' time terms at each step's time, to the bit."""
    s = load_scenario("models/examples/open-space-discs.toml").with_law("cbf")
    fast, slow, handed = both_ways(s, 1.0, Stress(torque_limit=(500.0, 500.0)), monkeypatch)
    assert_same_run(fast, slow)
    assert len(fast.mocap_names) == 2 and compiled.COMMAND not in handed


def test_the_filter_stops_at_the_step_it_crosses_as_in_python(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A controller model 20 % heavier than the arm: the filter's u is not what the arm
    does, and it crosses the right wall's barrier; the same step and the same line."""
    s = scenario2.with_variant("clearance").with_law("cbf")
    fast, slow, handed = both_ways(s, 1.0, Stress(mass_scale=1.2), monkeypatch)
    assert_same_run(fast, slow)
    assert fast.stop is not None and "ee_right_wall" in str(fast.stop)
    assert handed[compiled.STOP] == 1 and compiled.COMMAND not in handed


def test_an_observer_sees_every_step_of_the_compiled_filter(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A renderer's observer: the loop hands back at every step, the filter still
    evaluated inside it (no COMMAND), and the run is the one without the observer."""
    s = scenario2.with_variant("clearance").with_law("cbf")
    law = s.control_law()
    seen: list[float] = []
    codes = count_calls(monkeypatch)
    watched = simulate_dynamic(
        s, law, 0.2, DynamicOptions(), observer=lambda m, d, contacts: seen.append(d.time)
    )
    assert len(seen) == 201 and compiled.COMMAND not in codes
    assert_same_run(watched, simulate_dynamic(s, law, 0.2, DynamicOptions()))


def test_a_subclass_of_the_filter_runs_on_the_loops_python_path(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A subclass may change `solve`: it has no compiled table, so the loop hands each
    update to Python, which calls the subclass's own `command`."""
    s = scenario2.with_variant("clearance").with_law("cbf")
    law = s.control_law()
    assert isinstance(law, CbfFilter)

    class Counted(CbfFilter):
        calls = 0

        def command(
            self, p: Array, q: Array, w: Array, torque: TorqueBounds | None, t: float = 0.0
        ) -> Command:
            Counted.calls += 1
            return super().command(p, q, w, torque, t)

    own = Counted(law.geometry, law.target, law.gains, law.barriers)
    assert own.compiled_table() is None and law.compiled_table() is not None
    codes = count_calls(monkeypatch)
    tr = simulate_dynamic(s, own, 0.05, DynamicOptions())
    assert Counted.calls == codes[compiled.COMMAND] == 51 and tr.stop is None


def test_on_another_mujoco_the_interpreted_loop_runs_the_same_filter(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The loop's code interpreted, MuJoCo through the bindings (mj_fullM included): the
    compiled loop's numbers under a limit."""
    s = scenario2.with_variant("clearance").with_law("cbf")
    options = DynamicOptions(stress=Stress(torque_limit=(500.0, 500.0)))
    fast = simulate_dynamic(s, s.control_law(), 0.2, options)
    monkeypatch.setattr(capi, "available", lambda: False)
    monkeypatch.setattr(loop, "_notice_once", lambda line: None)
    slow = simulate_dynamic(s, s.control_law(), 0.2, options)
    assert_same_run(fast, slow)
