"""Batched kinematic integration, outcome classification, and the `sweep` command."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from controller import AvoidanceTerm
from helpers import BlindRoof
from sim import Scenario
from sim.cli import main
from sim.errors import SimError
from sim.integrate.batch import integrate_batch, states_at_rest
from sim.integrate.kinematic import ATOL, RTOL, closed_loop_rhs, simulate_kinematic
from sim.integrate.options import BatchOptions
from sim.integrate.per_start import integrate_each
from sim.integrate.tableau import ARK324
from sim.json_document import json_object, json_value
from sim.outcome import CROSSED, FAILED, KINEMATIC_OUTCOMES, MOVING, REACHED, TRAPPED
from sim.studies.sweep.claims import trend
from sim.studies.sweep.domain import (
    in_domain,
    initial_state,
    random_configurations,
    target_configurations,
)
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.params import check_parameters, with_parameter
from sim.studies.sweep.plan import map_plan
from sim.studies.sweep.roa import roa_map, roa_summary

# The known trap: Scenario 2's clearance margins with the paper's betas (no retuning)
# stop the arm against the right wall, about 3.81 m from the target.
TRAP_Q = (1.43664, -1.96012)
TRAP_DISTANCE = 3.8114


@pytest.fixture(scope="module")
def trap_scenario(scenario2: Scenario) -> Scenario:
    return replace(scenario2.with_variant("clearance"), clearance_beta=())


def _starts(scenario: Scenario) -> np.ndarray:
    """The scenario's own start and four configurations at rest spread over D(V)."""
    q = random_configurations(scenario, scenario.controller(), 4, seed=3)
    return np.concatenate((initial_state(scenario)[None], states_at_rest(scenario.geometry, q)))


def test_the_additive_pair_satisfies_its_third_order_conditions() -> None:
    """ARK3(2)4L[2]SA: both parts, and their coupling, of order 3; the embedding of order 2."""
    t = ARK324
    c = t.AE.sum(axis=1)
    np.testing.assert_allclose(t.AI.sum(axis=1), c, atol=1e-15)
    for A in (t.AE, t.AI):
        for B in (t.AE, t.AI):
            assert t.b @ A @ B.sum(axis=1) == pytest.approx(1 / 6, abs=1e-14)
        assert (t.b.sum(), t.b @ c, t.b @ c**2) == pytest.approx((1, 1 / 2, 1 / 3), abs=1e-14)
    assert (t.b_hat.sum(), t.b_hat @ c) == pytest.approx((1, 1 / 2), abs=1e-14)


def test_the_batched_right_hand_side_is_the_kinematic_closed_loop(scenario2: Scenario) -> None:
    """The batch integrates exactly `closed_loop_rhs`, and reports the controller's W,
    G and V: its compiled closed loop at each of five states, from Python."""
    from sim.integrate.avoidance_tape import new_tape
    from sim.integrate.closed_loop import closed_loop, law_of, scratch

    c = scenario2.controller()
    x = _starts(scenario2)
    law, tape, s = law_of(c), new_tape(0, 1, 2, len(c.names)), scratch(2, len(c.names), 0)
    xdot = np.empty_like(x)
    W, out, V = np.empty((len(x), len(c.names))), np.empty((len(x), 4)), np.empty(len(x))
    for i in range(len(x)):
        assert closed_loop(law, tape, 0, s, x[i], 0.0, xdot[i])
        W[i], out[i], V[i] = s.W, s.out, s.V[0]
    np.testing.assert_allclose(xdot, closed_loop_rhs(c, x), rtol=1e-14, atol=1e-14)
    expected = c.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6])
    np.testing.assert_array_equal(W, expected.W)
    np.testing.assert_array_equal(out[:, 2:], expected.G)
    np.testing.assert_array_equal(V, expected.V)


def test_batched_final_states_agree_with_single_trajectory_integration(
    scenario2: Scenario,
) -> None:
    """Through Scenario 2's violent first second, final states match LSODA's to 1e-6.

    The kept trajectories, interpolated onto the 0.05 s output grid, match to 1e-5.
    """
    c = scenario2.controller()
    x0 = _starts(scenario2)
    options = BatchOptions(
        t_final=1.0, rtol=1e-9, atol=1e-11, settle=False, keep_trajectories=True
    )
    result = integrate_batch(c, x0, options)
    assert result.trajectories is not None
    for x, final, sampled in zip(x0, result.final, result.trajectories, strict=True):
        tr = simulate_kinematic(c, x, 1.0, output_step=0.05)
        reference = np.concatenate((tr.p, tr.q, tr.w), axis=1)
        np.testing.assert_allclose(final, reference[-1], atol=1e-6, rtol=0)
        np.testing.assert_allclose(sampled, reference, atol=1e-5, rtol=0)
    assert np.all(result.t_end == 1.0)


def test_batched_outcomes_and_times_agree_with_the_per_trajectory_reference(
    trap_scenario: Scenario,
) -> None:
    """Reached and trapped runs, at the sweep's tolerances, match the LSODA loop's."""
    c = trap_scenario.controller()
    x0 = _starts(trap_scenario)
    options = SweepOptions().batch_options(trap_scenario)
    batched = integrate_batch(c, x0, options)
    reference = integrate_each(c, x0, options, tolerances=(RTOL, ATOL))
    np.testing.assert_array_equal(batched.outcome, reference.outcome)
    assert {REACHED, TRAPPED} <= set(reference.outcome.tolist())
    np.testing.assert_allclose(batched.time_to_reach, reference.time_to_reach, atol=0.051)


def test_a_state_at_rest_at_the_target_is_reached_at_once(scenario2: Scenario) -> None:
    """Both inverse-kinematics solutions of the target, at rest: reached, time 0."""
    c = scenario2.controller()
    x0 = states_at_rest(scenario2.geometry, target_configurations(scenario2))
    for settle in (True, False):
        result = integrate_batch(c, x0, BatchOptions(t_final=1.0, settle=settle))
        assert result.outcome_names() == ["reached", "reached"]
        np.testing.assert_array_equal(result.time_to_reach, [0.0, 0.0])
        assert np.all(result.distance < 1e-12)
        assert bool(result.settled.all()) is settle


def test_the_clearance_variant_with_the_paper_betas_is_trapped_at_the_right_wall(
    trap_scenario: Scenario,
) -> None:
    """The known local minimum: at rest 3.81 m from the target, elbow by the right wall."""
    c = trap_scenario.controller()
    result = integrate_batch(c, initial_state(trap_scenario)[None], BatchOptions(t_final=10.0))
    assert result.outcome_names() == ["trapped"]
    np.testing.assert_allclose(result.final[0, 2:4], TRAP_Q, atol=1e-4)
    assert result.distance[0] == pytest.approx(TRAP_DISTANCE, abs=1e-3)
    assert np.all(np.abs(result.final[0, 4:6]) < 1e-6)
    assert math.isnan(result.time_to_reach[0])
    final_W = c.avoidance_values(result.final[0, 0:2], result.final[0, 2:4])
    W = dict(zip(c.names, final_W, strict=True))
    assert result.final[0, 0] == pytest.approx(3.0, abs=1e-3)  # end-effector x
    assert W["ee_right_wall"] == pytest.approx(0.175, abs=1e-3)  # 0.2 from the wall, less margin


def test_a_run_through_a_wall_it_cannot_feel_leaves_the_domain_and_stops(
    scenario2: Scenario,
) -> None:
    """The run is frozen where W blind_roof reaches 0, not integrated through it."""
    terms = (*scenario2.controller().terms, AvoidanceTerm(BlindRoof(), 1.0))
    c = replace(scenario2.controller(), terms=terms)
    x0 = initial_state(scenario2)[None]
    result = integrate_batch(c, x0, BatchOptions(t_final=20.0))
    assert result.outcome_names() == ["crossed"]
    assert result.t_end[0] < 20.0
    assert 0.0 < result.min_W[0, -1] < 1e-6
    assert result.final[0, 1] < 5.0
    reference = integrate_each(c, x0, BatchOptions(t_final=20.0), tolerances=(RTOL, ATOL))
    assert reference.outcome[0] == CROSSED
    assert result.t_end[0] == pytest.approx(reference.t_end[0], abs=1e-3)


def test_a_run_still_under_way_at_t_final_is_moving(scenario2: Scenario) -> None:
    """Half a second into Scenario 2 the arm is neither at rest nor at the target."""
    result = integrate_batch(
        scenario2.controller(), initial_state(scenario2)[None], BatchOptions(t_final=0.5)
    )
    assert result.outcome[0] == MOVING


def test_a_run_that_exhausts_its_steps_has_failed(scenario2: Scenario) -> None:
    """A step budget too small for the run is a failure, not an outcome of the loop."""
    options = BatchOptions(t_final=5.0, max_steps=3)
    result = integrate_batch(scenario2.controller(), initial_state(scenario2)[None], options)
    assert result.outcome[0] == FAILED
    assert result.counts() == dict.fromkeys(KINEMATIC_OUTCOMES, 0) | {"failed": 1}


def test_an_initial_state_outside_the_domain_is_refused(scenario2: Scenario) -> None:
    """theta2 = 0 is singular (W1 = 0): no run starts there."""
    x0 = states_at_rest(scenario2.geometry, np.array([[1.0, 0.0]]))
    with pytest.raises(SimError, match=r"outside D\(V\)"):
        integrate_batch(scenario2.controller(), x0)


def test_random_configurations_are_seeded_and_inside_the_domain(scenario2: Scenario) -> None:
    """The same seed gives the same states, another seed others, all inside D(V)."""
    c = scenario2.controller()
    a = random_configurations(scenario2, c, 20, seed=5)
    np.testing.assert_array_equal(a, random_configurations(scenario2, c, 20, seed=5))
    assert not np.array_equal(a, random_configurations(scenario2, c, 20, seed=6))
    assert in_domain(scenario2, c, a).all()
    assert 0 < np.sum(a[:, 1] < 0) < 20  # both elbow branches


def test_the_map_covers_both_branches_inside_the_domain_and_repeats_exactly(
    scenario2: Scenario,
) -> None:
    """Cells are inside D(V) and the rectangle, on both sides of theta2 = 0; reruns match."""
    options = SweepOptions(grid=8, t_final=2.0)
    m = roa_map(map_plan(scenario2, options))
    q = m.plan.starts
    assert in_domain(scenario2, scenario2.controller(), q).all()
    assert (q[:, 1] < 0).any() and (q[:, 1] > 0).any()
    assert 0 < m.plan.inside.sum() < 64
    assert (m.outcome_grid() >= 0).sum() == m.plan.inside.sum()
    first = json.dumps(json_value(roa_summary(m)))
    assert first == json.dumps(json_value(roa_summary(roa_map(map_plan(scenario2, options)))))
    assert len(roa_summary(m).outcome_grid.cells) == 8


def test_a_swept_beta_changes_only_that_term_of_the_variant_in_use(scenario2: Scenario) -> None:
    """In the clearance variant a retuned beta is swept where it is used, the rest stays."""
    s = scenario2.with_variant("clearance")
    for name in ("ee_right_wall", "ee_floor"):
        betas = {t.function.name: t.beta for t in with_parameter(s, name, 7.0).controller().terms}
        assert betas == s.betas() | {name: 7.0}
    gains = with_parameter(s, "alpha2", 3.0).gains
    assert gains.alpha == (s.gains.alpha[0], 3.0)
    with pytest.raises(SimError, match=r"unknown parameter 'beta9'.*allowed: alpha1, alpha2"):
        check_parameters(s, ("beta9",))


def test_a_trend_ignores_changes_below_one_percent_and_below_the_output_grid() -> None:
    """Flat under 1 % of the measure; a dip of one 0.05 s grid step keeps it increasing."""
    x = np.logspace(-1, 1, 5)
    assert trend(x, np.array([1.0, 1.001, 0.999, 1.002, 1.0])).trend == "flat"
    times = np.array([6.05, 6.0, 6.8, 9.15, np.inf])  # inf: not reached by t_final
    assert trend(x, times, resolution=0.05).trend == "increasing"
    assert trend(x, times).trend == "mixed"
    assert trend(x, np.array([3.0, 2.0, np.nan, 1.0, 0.5])).trend == "decreasing"
    assert trend(x, np.full(5, np.inf)).trend == "undetermined"


SMALL = ["--grid", "6", "--t-final", "0.5", "--values", "2", "--samples", "1", "--param", "alpha1"]


def test_the_sweep_command_writes_both_sweeps_and_repeats_exactly(tmp_path: Path) -> None:
    """PNG and JSON of the map and of the sweeps, named with the options that changed them;
    the same inputs give the same files."""
    outputs = {}
    for run in ("a", "b"):
        out = tmp_path / run
        out.mkdir()
        assert main(["sweep", "scenario2", *SMALL, "--out", str(out)]) == 0
        outputs[run] = {p.name: p.read_bytes() for p in sorted(out.iterdir())}
    params_stem = "scenario2-paper-lyapunov-params-t0.5s-alpha1-values2-samples1"
    roa_stem = "scenario2-paper-lyapunov-roa-grid6-t0.5s"
    assert sorted(outputs["a"]) == [
        f"{params_stem}.json",
        f"{params_stem}.png",
        f"{roa_stem}.json",
        f"{roa_stem}.png",
    ]
    assert outputs["a"] == outputs["b"]
    params = json.loads(outputs["a"][f"{params_stem}.json"])
    assert list(params["parameters"]) == ["alpha1"]
    assert params["starts"]["seed"] == 0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--grid", "0"], "--grid: expected a whole number >= 1, got '0'"),
        (["--seed", "-1"], "--seed: expected a whole number >= 0, got '-1'"),
        (["--param", "nope"], "unknown parameter 'nope'"),
        (["--out", "missing/folder"], "does not exist"),
        (["--axes", "theta3,theta1"], "scenario2's arm has 2 joints; allowed: theta1 .. theta2"),
        (["--axes", "theta2,theta2"], "the same joint twice"),
        (["--axes", "theta2"], "expected two joints theta_i,theta_j"),
        (["--axes", "theta0,theta1"], "expected two joints theta_i,theta_j"),
        (["--axes", "q1,q2"], "expected two joints theta_i,theta_j"),
        (["--axes", "theta2,theta1", "--only", "params"], "--axes: for the map"),
        (["--axes", "theta2,theta1", "--sample", "5"], "--axes cannot be given with it"),
    ],
)
def test_bad_sweep_input_is_one_line_exit_2_and_nothing_written(
    arguments: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad grid size, seed, parameter, output folder or map plane (a joint the arm
    lacks, one joint twice, malformed, or given where no grid map is made) stops the sweep
    before it runs."""
    argv = ["sweep", "scenario2", "--out", str(tmp_path), *arguments]
    if arguments[0] == "--out":
        argv = ["sweep", "scenario2", "--out", str(tmp_path / arguments[1])]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_a_map_in_chunks_on_worker_processes_is_the_map_in_one_batch(
    scenario2: Scenario,
) -> None:
    """Chunks on 2 processes give the one-batch map's JSON exactly, also after this
    process ran numba's OpenMP threads (a forked worker then aborts on its first large
    batch: "fork() called from a process already using GNU OpenMP"; they start by
    forkserver instead)."""
    import json

    import numba

    from controller import forward_kinematics
    from sim.studies.sweep import starts

    options = SweepOptions(grid=75, t_final=1.0)  # about 1,100 starts: chunks over 512
    one = roa_map(map_plan(scenario2, options))
    q = np.tile(np.radians([[60.0, -120.0]]), (1000, 1))  # a batch of 1000: threads start
    c = scenario2.controller()
    c.evaluate(forward_kinematics(c.geometry, q), q, np.zeros_like(q))
    assert numba.threading_layer() in ("omp", "tbb", "workqueue")
    original = starts.CHUNK
    starts.CHUNK = 600  # two chunks, each batch large enough for the law's parallel kernel
    try:
        chunked = roa_map(map_plan(scenario2, options), workers=2)
    finally:
        starts.CHUNK = original
    assert json.dumps(json_value(roa_summary(chunked))) == json.dumps(json_value(roa_summary(one)))


def test_a_chunk_that_raises_is_reported_with_its_starts_and_the_others_kept(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One chunk's integration raises (on a Dask cluster of threads, which sees the
    patch): its 8 starts are `failed` and listed with the error; every other start has
    the outcome of a map where nothing failed."""
    import distributed

    from sim.integrate import batch
    from sim.studies.parallel import FREE_PORTS
    from sim.studies.sweep import starts

    options = SweepOptions(grid=10, t_final=2.0)
    whole = roa_map(map_plan(scenario2, options))
    q = whole.plan.starts
    assert len(q) > 16
    real = batch.integrate_batch

    def fail_on_second_chunk(controller, x0, *rest):  # type: ignore[no-untyped-def]
        if np.any(np.all(x0[:, 2:4] == q[8], axis=1)):
            raise FloatingPointError("overflow encountered in multiply")
        return real(controller, x0, *rest)

    monkeypatch.setattr(batch, "integrate_batch", fail_on_second_chunk)
    monkeypatch.setattr(starts, "CHUNK", 8)
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, **FREE_PORTS
    ) as cluster:
        m = roa_map(map_plan(scenario2, options), scheduler=cluster.scheduler_address)
    summary = roa_summary(m)
    assert json_value(summary.failed_chunks) == [
        {
            "starts": [8, 15],
            "theta_deg": np.degrees(q[[8, 15]]).round(4).tolist(),
            "error": "FloatingPointError: overflow encountered in multiply",
        }
    ]
    failed = m.result.outcome == FAILED
    assert np.flatnonzero(failed).tolist() == list(range(8, 16))
    assert np.array_equal(m.result.outcome[~failed], whole.result.outcome[~failed])
    assert summary.counts["failed"] == 8 and "failed_chunks" not in json_object(roa_summary(whole))


def test_parameter_sweeps_on_worker_processes_are_the_sweeps_in_one_process(
    scenario2: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """--workers 2 sends each (parameter, value) batch to a process: the same JSON. (The
    figure, drawn from the same sweeps, is not drawn here: the sweep command's own test
    checks it.)"""
    import matplotlib.pyplot as plt

    monkeypatch.setattr("sim.outputs.figure.save_figure", lambda fig, _path: plt.close(fig))
    argv = ["sweep", "scenario2", "--only", "params", "--param", "alpha1", "--param"]
    argv += ["ee_right_wall", "--values", "3", "--samples", "2", "--t-final", "0.5"]
    for name, extra in (("one", []), ("two", ["--workers", "2"])):
        (tmp_path / name).mkdir()
        assert main([*argv, *extra, "--out", str(tmp_path / name)]) == 0
    name = "scenario2-paper-lyapunov-params-t0.5s-alpha1+ee_right_wall-values3-samples2.json"
    one, two = (tmp_path / n / name for n in ("one", "two"))
    assert one.read_bytes() == two.read_bytes()


def test_a_parameter_value_whose_batch_raises_is_failed_and_listed(
    scenario2: Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One alpha1 value's batch raises: its runs are `failed`, the summary lists it under
    failed_values, and the other values ran."""
    from sim.integrate import batch
    from sim.studies.sweep.claims import params_summary
    from sim.studies.sweep.params import parameter_sweeps, sweep_starts

    options = SweepOptions(values=3, samples=2, t_final=1.0)
    real = batch.integrate_batch

    def fail_at_the_largest_alpha(controller, x0, *rest):  # type: ignore[no-untyped-def]
        if controller.gains.alpha[0] > 500.0:  # the last of 10, 100, 1000
            raise MemoryError("out of memory")
        return real(controller, x0, *rest)

    monkeypatch.setattr(batch, "integrate_batch", fail_at_the_largest_alpha)
    starts = sweep_starts(scenario2, options)
    (sweep,) = parameter_sweeps(scenario2, ("alpha1",), starts, options)
    assert [e.error for e in sweep.errors] == ["MemoryError: out of memory"]
    assert np.all(sweep.runs[-1].outcome == FAILED)
    assert not np.any(sweep.runs[0].outcome == FAILED)
    summary = params_summary(scenario2, [sweep], starts, options)
    assert json_value(summary.failed_values) == [
        {
            "parameter": "alpha1",
            "value": float(sweep.values[-1]),
            "error": "MemoryError: out of memory",
        }
    ]
