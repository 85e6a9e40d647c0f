"""The closed loop (`compiled.advance`): the same physics as a plain loop through the
bindings, whether the law is evaluated compiled or in Python, compiled or interpreted;
the same contact records, read by the compiled loop from MjData's memory."""

from __future__ import annotations

import functools
from collections import Counter
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

import sim.physics.loop as loop
import sim.physics.loop_arguments as loop_arguments
from controller import AvoidanceTerm, LyapunovController, forward_kinematics
from helpers import BlindRoof
from sim import Scenario
from sim.cli import main
from sim.physics import capi, compiled, contacts
from sim.physics.inverse import InverseDynamics
from sim.physics.loop import DynamicOptions, prepare, simulate_dynamic
from sim.physics.scene import obstacle_names
from sim.physics.stress import Stress
from sim.trajectory import Contact


def listed_contacts(model: mujoco.MjModel, data: mujoco.MjData, s: Scenario) -> list[Contact]:
    """MjData.contact through the bindings, one by one: each active contact (dist below
    includemargin) of an arm geom with an obstacle or another link, the arm's first."""
    arm = {model.geom(g).id for g in s.arm.link_geoms}
    others = arm | {model.geom(g).id for g in obstacle_names(s)}
    found = []
    for c in data.contact[: data.ncon]:
        g1, g2 = (c.geom2, c.geom1) if c.geom2 in arm else (c.geom1, c.geom2)
        if g1 in arm and g2 in others and c.dist < c.includemargin:
            found.append(Contact(data.time, model.geom(g1).name, model.geom(g2).name, -c.dist))
    return found


def count_calls(monkeypatch: pytest.MonkeyPatch) -> Counter[int]:
    """How often each code comes back from `compiled.advance` from now on."""
    codes: Counter[int] = Counter()
    advance = compiled.advance

    def counted(*args: object) -> int:
        code = int(advance(*args))
        codes[code] += 1
        return code

    monkeypatch.setattr(compiled, "advance", counted)
    return codes


def plain_loop(scenario: Scenario, t_final: float) -> tuple[np.ndarray, list[Contact]]:
    """mj_step1, the law, mj_inverse, ctrl, mj_step2: states every 10 steps, contacts."""
    model, data = prepare(scenario, DynamicOptions())
    inverse = InverseDynamics(model)
    controller = scenario.controller()
    n = round(t_final / scenario.dt)
    states, contacts = [], []
    for k in range(n + 1):
        mujoco.mj_step1(model, data)
        contacts += listed_contacts(model, data, scenario)
        q, w = data.qpos.copy(), data.qvel.copy()
        u = controller.evaluate(forward_kinematics(controller.geometry, q), q, w).u
        if k % 10 == 0:
            states.append(np.concatenate((q, w)))
        if k == n:
            break
        data.ctrl[:] = inverse.torques(q, w, u)
        mujoco.mj_step2(model, data)
    return np.array(states), contacts


@pytest.fixture
def compiled_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if a run evaluates the law in Python or interprets the loop."""

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("the law or the loop ran in Python")

    assert capi.available()
    monkeypatch.setattr(LyapunovController, "watch", refuse)
    monkeypatch.setattr(compiled, "interpreted", refuse)


@pytest.mark.parametrize("variant", ["clearance", "paper"])
def test_the_compiled_loop_is_the_plain_python_loop(
    scenario2: Scenario, variant: str, compiled_only: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Over 2 s of Scenario 2: the same states to 1e-12 and the same contact records,
    every one of the paper variant's 341 (link 1 on the left wall, t = 1.182..1.522 s)
    read by the compiled loop itself, which comes back once, done."""
    s = scenario2.with_variant(variant)
    states, listed = plain_loop(s, 2.0)
    codes = count_calls(monkeypatch)
    tr = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions())
    assert codes == {compiled.DONE: 1}
    np.testing.assert_allclose(np.hstack((tr.q, tr.w)), states, rtol=0, atol=1e-12)
    assert tr.contacts == listed
    assert len(listed) == (341 if variant == "paper" else 0)
    if variant == "paper":
        assert {(c.geom1, c.geom2) for c in listed} == {("link1", "left_wall")}
        assert (listed[0].t, listed[-1].t) == pytest.approx((1.182, 1.522), abs=1e-9)
        assert 0.8e-3 < max(c.depth for c in listed) < 0.9e-3


def test_the_contact_layout_agrees_with_the_bindings_on_this_mujoco() -> None:
    """MuJoCo 4.0.1's mjData and mjContact are where `contacts` reads them (the check
    run once per process, on a scene of four contacts)."""
    assert mujoco.__version__ == contacts.LAYOUT_MUJOCO
    assert contacts.layout_agrees()


def test_where_the_contact_layout_disagrees_python_reads_the_same_records_and_says_so(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The time read 8 bytes off (mjData's energy): the check fails, one line says so,
    and the loop hands each step near the wall to Python, which records the same 341
    contacts through the bindings."""
    s = scenario2.with_variant("paper")
    fast = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions())
    monkeypatch.setattr(contacts, "MJDATA_TIME", contacts.MJDATA_TIME + 8)
    fresh = functools.cache(contacts.layout_agrees.__wrapped__)
    monkeypatch.setattr(contacts, "layout_agrees", fresh)
    monkeypatch.setattr(loop, "_NOTICES", set())
    codes = count_calls(monkeypatch)
    slow = [simulate_dynamic(s, s.controller(), 2.0, DynamicOptions()) for _ in range(2)]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not where the compiled loop reads them" in err, err
    assert codes[compiled.PAUSE] > 341 * 2
    assert slow[0].contacts == slow[1].contacts == fast.contacts
    assert len(fast.contacts) == 341


def test_contact_records_that_fill_up_are_made_room_for_and_none_is_lost(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Room for one record at first: at each step that finds the records full, Python
    makes room (twice as much) and records that step; the same 341 records, and 9
    hand-backs to do it (1 to 2, 4, ..., 512)."""
    s = scenario2.with_variant("paper")
    fast = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions())
    monkeypatch.setattr(loop_arguments, "CONTACT_RECORDS", 1)
    codes = count_calls(monkeypatch)
    slow = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions())
    assert codes == {compiled.PAUSE: 9, compiled.DONE: 1}
    assert slow.contacts == fast.contacts and len(fast.contacts) == 341


def test_an_observer_is_given_each_steps_contacts_at_that_step(scenario2: Scenario) -> None:
    """An observer at every step of the paper variant gets that step's contacts, at its
    time, read through the bindings; together they are the run's 341 records."""
    s = scenario2.with_variant("paper")
    given: list[Contact] = []
    steps = 0

    def observe(model: mujoco.MjModel, data: mujoco.MjData, now: list[Contact]) -> None:
        nonlocal steps
        steps += 1
        assert now == listed_contacts(model, data, s)
        given.extend(now)

    tr = simulate_dynamic(s, s.controller(), 2.0, DynamicOptions(), observer=observe)
    assert steps == 2001 and given == tr.contacts and len(given) == 341


def test_the_law_evaluated_in_python_gives_the_compiled_laws_run_bit_for_bit_under_stress(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Noise, held control and a torque limit: the law compiled in the loop and the law
    handed to Python at each step, the same numbers and stop."""
    s = scenario2.with_variant("clearance")
    options = DynamicOptions(
        stress=Stress(torque_limit=(8000.0, 8000.0), noise=(1e-4, 1e-3), seed=3, control_every=2)
    )
    fast = simulate_dynamic(s, s.controller(), 2.0, options)
    monkeypatch.setattr(loop, "COMPILED", False)
    slow = simulate_dynamic(s, s.controller(), 2.0, options)
    assert fast.stop is not None and str(fast.stop) == str(slow.stop)
    assert fast.saturated_steps == slow.saturated_steps > 0
    for name in ("t", "p", "q", "w", "V", "W", "tau", "clearance"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
    assert fast.min_W == slow.min_W and fast.min_clearance == slow.min_clearance


def test_a_users_own_avoidance_function_is_evaluated_in_python(scenario2: Scenario) -> None:
    """A non-affine W cannot be compiled: the loop hands each step's law to Python."""
    s = scenario2.with_variant("clearance")
    controller = s.controller()
    roof = replace(controller, terms=(*controller.terms, AvoidanceTerm(BlindRoof(), 1e-3)))
    assert roof.compiled_table() is None
    tr = simulate_dynamic(s, roof, 0.5, DynamicOptions())
    assert tr.stop is None and "blind_roof" in tr.min_W


def test_a_mujoco_error_is_one_line_before_the_compiled_loop_runs(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """An mju_error would end the process inside compiled code: the rehearsal catches it."""

    def fail(*_args: object) -> None:
        raise mujoco.FatalError("mj_stackAlloc: out of memory\nmore detail")

    monkeypatch.setattr(loop.mujoco, "mj_step", fail)
    out = tmp_path / "r.json"
    code = main(["run", "scenario2", "--mode", "dynamic", "--t-final", "0.1", "--json", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "MuJoCo failed" in err, err
    assert not out.exists()


def test_on_another_mujoco_the_loop_is_interpreted_and_says_so_once(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """An undeclared MuJoCo version: one line of notice, then the loop's own code run by
    the interpreter through the bindings: the same numbers, slower."""
    s = scenario2.with_variant("clearance")
    fast = simulate_dynamic(s, s.controller(), 0.5, DynamicOptions())
    monkeypatch.setattr(capi, "available", lambda: False)
    monkeypatch.setattr(loop, "_NOTICES", set())
    slow = [simulate_dynamic(s, s.controller(), 0.5, DynamicOptions()) for _ in range(2)]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "declared for MuJoCo 4.0.1" in err, err
    for name in ("q", "w", "V", "W", "tau", "clearance"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow[0], name), err_msg=name)


def test_a_run_longer_than_one_compiled_call_loses_no_step(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past STEPS_PER_CALL steps the compiled loop hands back and resumes: no step lost."""
    monkeypatch.setattr(compiled, "STEPS_PER_CALL", 1000)
    s = scenario2.with_variant("clearance")
    t_final = (compiled.STEPS_PER_CALL + 500) * s.dt
    fast = simulate_dynamic(s, s.controller(), t_final, DynamicOptions())
    monkeypatch.setattr(loop, "COMPILED", False)
    slow = simulate_dynamic(s, s.controller(), t_final, DynamicOptions())
    assert fast.stop is None and len(fast.t) == round(t_final / 0.01) + 1
    for name in ("t", "q", "w", "V", "W", "tau", "clearance"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)
