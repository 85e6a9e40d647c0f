"""The compiled batch integrator: on a committed map (which the NumPy integrator it
replaced wrote), with a user's own avoidance functions, which it evaluates through a
tape, and with a moving disc, which makes the law depend on each trajectory's time."""

from __future__ import annotations

import json
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from controller import AvoidanceTerm, LyapunovController
from controller.avoidance import AffineAvoidance
from controller.obstacles import Disc
from controller.paths import Drift
from sim import Scenario
from sim.integrate.batch import integrate_batch, states_at_rest
from sim.integrate.options import BatchOptions
from sim.integrate.per_start import integrate_each
from sim.outcome import OUTCOMES
from sim.scenario import load_scenario
from sim.studies.sweep.domain import initial_state, random_configurations
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.plan import map_plan

ROOT = Path(__file__).resolve().parent.parent
# A committed map with both kinds of end: 1464 starts reached, 296 trapped at the wall.
TRAPPED_MAP = ROOT / "renders" / "scenario2-trapped-clearance-lyapunov-roa.json"


class OwnAffine(AffineAvoidance):
    """An affine function as a user's own subclass: the law cannot compile it."""


def _own(controller: LyapunovController) -> LyapunovController:
    """The controller with each avoidance function an `OwnAffine` of the same fields."""
    terms = []
    for term in controller.terms:
        values = {f.name: getattr(term.function, f.name) for f in fields(term.function)}
        terms.append(AvoidanceTerm(OwnAffine(**values), term.beta))
    return replace(controller, terms=tuple(terms))


def _committed_map() -> tuple[dict, Scenario, np.ndarray, BatchOptions]:
    """The committed map's summary, scenario, starts at rest and batch options."""
    committed = json.loads(TRAPPED_MAP.read_text())
    scenario = load_scenario(committed["source"]).with_variant(committed["avoidance"])
    options = SweepOptions(grid=committed["grid"]["cells"][0])
    q = map_plan(scenario, options).starts
    return (
        committed,
        scenario,
        states_at_rest(scenario.geometry, q),
        options.batch_options(scenario),
    )


def test_the_compiled_integrator_gives_the_committed_map() -> None:
    """All 1760 cells of the committed trapped map, 40 s, have the committed outcomes,
    counts and smallest and largest times to reach, as the NumPy integrator gave them
    (before it was removed, its end states and these equal to the last bit)."""
    committed, scenario, x0, options = _committed_map()
    result = integrate_batch(scenario.controller(), x0, options)
    grid = committed["outcome_grid"]  # rows of letters, "." outside D(V)
    letters = "".join(grid["cells"]).replace(".", "")
    outcomes = np.array([OUTCOMES.index(grid["legend"][c]) for c in letters], dtype=np.int8)
    np.testing.assert_array_equal(result.outcome, outcomes)
    assert result.counts() == committed["counts"]
    reached = result.time_to_reach[np.isfinite(result.time_to_reach)]
    times = committed["time_to_reach"]
    assert (reached.min(), reached.max()) == pytest.approx((times["min"], times["max"]))


def test_a_users_own_avoidance_functions_run_through_the_tape_to_the_same_runs(
    scenario2: Scenario,
) -> None:
    """The paper variant's functions as a user's subclass (no compiled table): their
    NumPy code gives the integrator its values at the points it asks for, so the runs
    are the compiled runs, in chunks of a few starts (several tapes) as in one."""
    controller = scenario2.controller()
    own = _own(controller)
    assert own.compiled_table() is None
    q = random_configurations(scenario2, controller, 12, seed=7)
    x0 = states_at_rest(scenario2.geometry, q)
    options = BatchOptions(t_final=20.0)
    compiled = integrate_batch(controller, x0, options)
    taped = integrate_batch(own, x0, replace(options, batch_size=5))
    assert taped.outcome_names() == compiled.outcome_names()
    np.testing.assert_allclose(taped.final, compiled.final, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(taped.steps, compiled.steps)
    np.testing.assert_array_equal(taped.time_to_reach, compiled.time_to_reach)


def test_a_moving_disc_is_where_its_path_puts_it_at_each_steps_own_time(
    scenario2: Scenario,
) -> None:
    """A disc drifting across Scenario 2's room at 0.3 m/s, 3 s from the scenario's start
    (link 2 passes within 0.06 m of it): the batch's final state is LSODA's, whose
    right-hand side is given t, to 1e-6, and 0.27 m from the run with the disc held
    where it starts: every stage and judgement sees the disc at its own time."""
    moving = replace(scenario2, obstacles=(Disc("drone", 0.25, Drift((0.5, 4.5), (0.3, 0.0))),))
    held = replace(scenario2, obstacles=(Disc.fixed("drone", (0.5, 4.5), 0.25),))
    x0 = initial_state(scenario2)[None]
    options = BatchOptions(t_final=3.0, rtol=1e-9, atol=1e-11, settle=False)
    result = integrate_batch(moving.controller(), x0, options)
    reference = integrate_each(moving.controller(), x0, options, tolerances=(1e-10, 1e-12))
    np.testing.assert_allclose(result.final, reference.final, rtol=0, atol=1e-6)
    still = integrate_batch(held.controller(), x0, options)
    assert np.abs(result.final - still.final).max() > 0.1
