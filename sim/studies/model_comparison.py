"""Kinematic against dynamic, the numbers: the three runs of a comparison (`run_pair`),
the deviations between them (`comparison_report`, a `Comparison`), and the deviation from
the continuous solution down a ladder of dt (`convergence`). The figures, the markdown
and the files are `sim.studies.model_comparison_files`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim.choices import INTEGRATORS, Array, Integrator
from sim.errors import OptionError, RunFailed, SimError
from sim.integrate.judge import kinematic_end
from sim.integrate.kinematic import simulate_kinematic, simulate_semi_implicit_euler
from sim.integrate.options import BatchOptions
from sim.json_document import OMIT_NONE, JsonObject
from sim.limits import OUTPUT_STEP
from sim.outcome import Outcome, OutcomeFlags
from sim.outputs.report import Summary, versions
from sim.physics.loop import DynamicOptions, simulate_dynamic
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Trajectory

LADDER = (4e-3, 2e-3, 1e-3, 5e-4)  # [s]
LADDER_T_FINAL = 10.0  # [s]: by then both runs have settled on the target
LADDER_OUTPUT_STEP = 0.04  # [s], a multiple of every dt of the ladder
SETTLE = 0.5  # [s]: the first half second of Scenario 2 sees enormous accelerations


@dataclass(frozen=True)
class Pair:
    """The three runs a comparison is made of.

    Attributes:
        kinematic: The continuous solution of system (4) from x1, x2 = FK(theta0).
        dynamic: MuJoCo's rigid-body arm.
        same_scheme: The kinematic model stepped by semi-implicit Euler at dynamic's dt.
    """

    kinematic: Trajectory
    dynamic: Trajectory
    same_scheme: Trajectory


def ee_deviation(a: Trajectory, b: Trajectory) -> Array:
    """|p_a(t) - p_b(t)| on b's sample times, which must be among a's [m]."""
    index = np.searchsorted(a.t, b.t - 1e-9)
    index = np.minimum(index, len(a.t) - 1)
    if not np.allclose(a.t[index], b.t, rtol=0.0, atol=1e-9):
        raise SimError("trajectories to compare have no common sample times")
    return np.hypot(*(a.p[index] - b.p).T)


def run_pair(
    scenario: Scenario,
    t_final: float,
    dt: float,
    output_step: float = OUTPUT_STEP,
    dynamic: Trajectory | None = None,
) -> Pair:
    """Both modes from the same physical state, and the same-scheme reference.

    Args:
        scenario: What to compare.
        t_final: End time [s].
        dt: Physics timestep [s].
        output_step: Sampling step of the three runs [s].
        dynamic: The MuJoCo run of `scenario` at this dt, t_final and output step, if
            the caller has made it already (`run(scenario, "dynamic").trajectory`);
            otherwise it is run here.

    Raises:
        RunFailed: A run stopped early.
        OptionError: `dynamic` is not sampled on this comparison's grid.
    """
    controller = scenario.control_law()
    x0 = scenario.initial_state(fk_start=True)
    kinematic = simulate_kinematic(controller, x0, t_final, output_step)
    if dynamic is None:
        options = DynamicOptions(dt=dt, output_step=output_step)
        dynamic = simulate_dynamic(scenario, controller, t_final, options)
    elif dynamic.stop is None and not np.allclose(dynamic.t, kinematic.t, rtol=0, atol=1e-9):
        raise OptionError(
            f"{scenario.name}: the dynamic run given is not sampled every {output_step} s "
            f"up to {t_final} s"
        )
    same = simulate_semi_implicit_euler(
        controller, np.array(scenario.theta0), np.array(scenario.omega0), dt, t_final, output_step
    )
    for name, tr in (("kinematic", kinematic), ("dynamic", dynamic)):
        if tr.stop is not None:
            raise RunFailed(f"{scenario.name}: the {name} run stopped: {tr.stop}")
    return Pair(kinematic, dynamic, same)


def observed_order(dts: Array, errors: Array) -> float:
    """Slope of log(error) against log(dt), least squares over the ladder."""
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


@dataclass(frozen=True)
class ConvergenceRow:
    """One integrator down the ladder of dt.

    Attributes:
        dt: The ladder [s].
        max_ee_deviation: Max |p_dyn - p_kin| for t >= SETTLE per dt [m]; None where the
            run stopped.
        stops: Why the run at each dt stopped, or None.
        order: The slope of log deviation against log dt, None with fewer than two.
    """

    dt: tuple[float, ...]
    max_ee_deviation: list[float | None]
    stops: list[Stop | None]
    order: float | None


def convergence(
    scenario: Scenario,
    integrators: tuple[Integrator, ...] = INTEGRATORS,
    dts: tuple[float, ...] = LADDER,
    t_final: float = LADDER_T_FINAL,
) -> dict[str, ConvergenceRow]:
    """Max end-effector deviation (t >= SETTLE) from the continuous solution per dt.

    A dt at which the discrete-time run leaves D(V) has no deviation (None) but its
    reason in `stops`; the order is fitted over the others.
    """
    controller = scenario.control_law()
    x0 = scenario.initial_state(fk_start=True)
    reference = simulate_kinematic(controller, x0, t_final, LADDER_OUTPUT_STEP)
    table: dict[str, ConvergenceRow] = {}
    for integrator in integrators:
        deviations: list[float | None] = []
        stops: list[Stop | None] = []
        for dt in dts:
            options = DynamicOptions(dt=dt, integrator=integrator, output_step=LADDER_OUTPUT_STEP)
            dynamic = simulate_dynamic(scenario, controller, t_final, options)
            stops.append(dynamic.stop)
            if dynamic.stop is None:
                deviation = ee_deviation(reference, dynamic)
                deviations.append(float(np.max(deviation[dynamic.t >= SETTLE])))
            else:
                deviations.append(None)
        kept = [(dt, d) for dt, d in zip(dts, deviations, strict=True) if d is not None]
        order = None
        if len(kept) >= 2:
            order = observed_order(np.array([k[0] for k in kept]), np.array([k[1] for k in kept]))
        table[integrator] = ConvergenceRow(dts, deviations, stops, order)
    return table


@dataclass(frozen=True, kw_only=True)
class Comparison:
    """The numbers of a comparison, all computed from the runs, as `compare` writes them
    (`NAME-VARIANT-LAW-compare.json`; lengths [m], times [s]).

    Attributes:
        scenario: Scenario name.
        avoidance: The avoidance variant.
        law: The law's description (`Scenario.law_description`).
        t_final: End of the dynamic run.
        dt: Physics timestep.
        integrator: MuJoCo's integrator of the dynamic run: Euler, the scheme the
            same-scheme run repeats.
        initial_ee: Where both runs start, FK(theta0).
        max_ee_deviation: Max |p_dyn - p_kin| over the run.
        max_ee_deviation_after_settle: The same for t >= `settle_time`.
        settle_time: `SETTLE`.
        rms_ee_deviation: RMS of |p_dyn - p_kin|.
        max_joint_deviation: Max |q_dyn - q_kin| [rad].
        same_scheme_max_deviation: Max |p_dyn - p_euler| (the kinematic model stepped by
            semi-implicit Euler at dt).
        same_scheme_max_deviation_before_contact: The same before the first contact;
            None when the run starts in contact.
        first_contact_t: When the first contact began, None without contact.
        outcome: How each run ended, per mode (`sim.outcome`).
        outcome_flags: What decided it, per mode.
        final_distance: To the target at the end, per mode.
        time_to_reach: Per mode, per tolerance.
        contact_count: Contact records of the dynamic run.
        min_clearance: The smallest clearance of the dynamic run.
        min_clearance_pair: Its pair.
        max_abs_torque: Largest |tau| per motor [N m].
        versions: Versions that decide the numbers.
        convergence: Per integrator, the deviation down the ladder of dt, if run.
        convergence_t_final: The ladder's run length, if run.
        figures: The figures written, by file name.
    """

    scenario: str
    avoidance: str
    law: JsonObject
    t_final: float
    dt: float
    integrator: Integrator = "euler"
    initial_ee: list[float]
    max_ee_deviation: float
    max_ee_deviation_after_settle: float
    settle_time: float
    rms_ee_deviation: float
    max_joint_deviation: float
    same_scheme_max_deviation: float
    same_scheme_max_deviation_before_contact: float | None
    first_contact_t: float | None
    outcome: dict[str, Outcome]
    outcome_flags: dict[str, OutcomeFlags]
    final_distance: dict[str, float]
    time_to_reach: dict[str, dict[str, float | None]]
    contact_count: int
    min_clearance: float
    min_clearance_pair: str
    max_abs_torque: list[float] | None
    versions: dict[str, str] = field(default_factory=versions)
    convergence: dict[str, ConvergenceRow] | None = field(default=None, metadata=OMIT_NONE)
    convergence_t_final: float | None = field(default=None, metadata=OMIT_NONE)
    figures: tuple[str, ...] = ()


def comparison_report(scenario: Scenario, pair: Pair, dt: float) -> Comparison:
    """The numbers of a comparison, all computed from the runs."""
    target = (scenario.target.x, scenario.target.y)
    kin, dyn = pair.kinematic, pair.dynamic
    deviation = ee_deviation(kin, dyn)
    same = ee_deviation(pair.same_scheme, dyn)
    index = np.searchsorted(kin.t, dyn.t - 1e-9)
    end = kinematic_end(scenario.control_law(), kin, BatchOptions())
    kin_s, dyn_s = Summary.of(kin, target, end=end), Summary.of(dyn, target)
    assert dyn_s.physics is not None  # the MuJoCo run
    clearance = dyn_s.physics.min_clearance
    first_contact = dyn.contacts[0].t if dyn.contacts else None
    return Comparison(
        scenario=scenario.name,
        avoidance=scenario.variant,
        law=scenario.law_description(),
        t_final=float(dyn.t[-1]),
        dt=dt,
        initial_ee=dyn.p[0].tolist(),
        max_ee_deviation=float(deviation.max()),
        max_ee_deviation_after_settle=float(deviation[dyn.t >= SETTLE].max()),
        settle_time=SETTLE,
        rms_ee_deviation=float(np.sqrt(np.mean(deviation**2))),
        max_joint_deviation=float(np.max(np.abs(kin.q[index] - dyn.q))),
        same_scheme_max_deviation=float(same.max()),
        same_scheme_max_deviation_before_contact=(
            float(same.max())
            if first_contact is None
            else float(same[dyn.t < first_contact].max())
            if first_contact > 0
            else None
        ),
        first_contact_t=first_contact,
        outcome={"kinematic": kin_s.verdict.outcome, "dynamic": dyn_s.verdict.outcome},
        outcome_flags={"kinematic": kin_s.verdict.flags, "dynamic": dyn_s.verdict.flags},
        final_distance={"kinematic": kin_s.final.distance, "dynamic": dyn_s.final.distance},
        time_to_reach={"kinematic": kin_s.time_to_reach, "dynamic": dyn_s.time_to_reach},
        contact_count=dyn_s.physics.contact_count,
        min_clearance=min(clearance.values()),
        min_clearance_pair=min(clearance, key=clearance.__getitem__),
        max_abs_torque=dyn_s.physics.max_abs_torque,
    )
