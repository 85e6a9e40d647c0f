"""Kinematic against dynamic: the same scenario, the same physical start, both modes.

Where the trajectories differ, and why. With MuJoCo's Euler integrator and the control
held over each step, a dynamic run with exact inverse dynamics and no contact is the
semi-implicit Euler discretisation of the kinematic closed loop; so

- the kinematic model stepped by that scheme at the same dt (`same scheme`) agrees with
  MuJoCo to rounding, until a contact (if any) pushes the arm: that proves the inverse
  dynamics exact with gravity and real masses in the loop;
- the rest of the difference to the continuous solution is discretisation error, which
  shrinks like dt (order 1 for a control held over the step, whatever the integrator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sim.common import (
    INTEGRATORS,
    MAX_T_FINAL,
    OUTPUT_STEP,
    Array,
    Integrator,
    require_at_most,
)
from sim.errors import OptionError, RunFailed, SimError
from sim.integrate.kinematic import simulate_kinematic, simulate_semi_implicit_euler
from sim.outputs.figure import draw_workspace, save_figure
from sim.outputs.files import write_json, write_text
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


def output_stem(scenario: Scenario) -> str:
    """File name stem of a comparison's outputs: compare-NAME-VARIANT[-LAW] (the paper's
    law has no suffix)."""
    law = "" if scenario.law == "lyapunov" else f"-{scenario.law_label}"
    return f"compare-{scenario.name}-{scenario.variant}{law}"


def output_paths(scenario: Scenario, out: Path) -> list[Path]:
    """Every file a comparison of `scenario` writes into `out`."""
    stem = output_stem(scenario)
    figures = ("paths", "deviation", "joints", "lyapunov", "margins", "convergence")
    return [out / f"{stem}.json", out / f"{stem}.md", *(out / f"{stem}-{f}.png" for f in figures)]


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

    def to_json(self) -> dict[str, Any]:
        return {
            "dt": list(self.dt),
            "max_ee_deviation": self.max_ee_deviation,
            "stops": [None if s is None else s.to_json() for s in self.stops],
            "order": self.order,
        }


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


@dataclass(frozen=True)
class Comparison:
    """The numbers of a comparison, all computed from the runs (lengths [m], times [s]).

    Attributes:
        scenario: Scenario name.
        avoidance: The avoidance variant.
        law: The law's description.
        t_final: End of the dynamic run.
        dt: Physics timestep.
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
        final_distance: To the target at the end, per mode.
        time_to_reach: Per mode, per tolerance.
        contact_count: Contact records of the dynamic run.
        min_clearance: The smallest clearance of the dynamic run.
        min_clearance_pair: Its pair.
        max_abs_torque: Largest |tau| per motor [N m].
        convergence: Per integrator, the deviation down the ladder of dt, if run.
        convergence_t_final: The ladder's run length, if run.
        figures: The figures written, by file name.
    """

    scenario: str
    avoidance: str
    law: dict[str, Any]
    t_final: float
    dt: float
    initial_ee: list[float]
    max_ee_deviation: float
    max_ee_deviation_after_settle: float
    settle_time: float
    rms_ee_deviation: float
    max_joint_deviation: float
    same_scheme_max_deviation: float
    same_scheme_max_deviation_before_contact: float | None
    first_contact_t: float | None
    final_distance: dict[str, float]
    time_to_reach: dict[str, dict[str, float | None]]
    contact_count: int
    min_clearance: float
    min_clearance_pair: str
    max_abs_torque: list[float] | None
    convergence: dict[str, ConvergenceRow] | None = None
    convergence_t_final: float | None = None
    figures: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The report `compare` writes (`compare-NAME-VARIANT[-LAW].json`)."""
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "avoidance": self.avoidance,
            "law": self.law,
            "t_final": self.t_final,
            "dt": self.dt,
            "integrator": "euler",
        }
        for name in (
            "initial_ee",
            "max_ee_deviation",
            "max_ee_deviation_after_settle",
            "settle_time",
            "rms_ee_deviation",
            "max_joint_deviation",
            "same_scheme_max_deviation",
            "same_scheme_max_deviation_before_contact",
            "first_contact_t",
            "final_distance",
            "time_to_reach",
            "contact_count",
            "min_clearance",
            "min_clearance_pair",
            "max_abs_torque",
        ):
            out[name] = getattr(self, name)
        out["versions"] = versions()
        if self.convergence is not None:
            out["convergence"] = {i: row.to_json() for i, row in self.convergence.items()}
            out["convergence_t_final"] = self.convergence_t_final
        return out | {"figures": list(self.figures)}


def comparison_report(scenario: Scenario, pair: Pair, dt: float) -> Comparison:
    """The numbers of a comparison, all computed from the runs."""
    target = (scenario.target.x, scenario.target.y)
    kin, dyn = pair.kinematic, pair.dynamic
    deviation = ee_deviation(kin, dyn)
    same = ee_deviation(pair.same_scheme, dyn)
    index = np.searchsorted(kin.t, dyn.t - 1e-9)
    kin_s, dyn_s = Summary.of(kin, target), Summary.of(dyn, target)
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
        final_distance={"kinematic": kin_s.final.distance, "dynamic": dyn_s.final.distance},
        time_to_reach={"kinematic": kin_s.time_to_reach, "dynamic": dyn_s.time_to_reach},
        contact_count=dyn_s.physics.contact_count,
        min_clearance=min(clearance.values()),
        min_clearance_pair=min(clearance, key=clearance.__getitem__),
        max_abs_torque=dyn_s.physics.max_abs_torque,
    )


def plot_comparison(scenario: Scenario, pair: Pair, out: Path) -> list[Path]:
    """The comparison figures, as PNGs in `out`; returns their paths."""
    kin, dyn, same = pair.kinematic, pair.dynamic, pair.same_scheme
    name = output_stem(scenario)
    paths = []

    fig, ax = plt.subplots(figsize=(6.4, 6.4), layout="constrained")
    draw_workspace(ax, scenario)
    ax.plot(kin.p[:, 0], kin.p[:, 1], color="tab:blue", lw=2.5, alpha=0.6, label="kinematic")
    ax.plot(dyn.p[:, 0], dyn.p[:, 1], "--", color="tab:red", lw=1.3, label="dynamic (MuJoCo)")
    ax.plot(*dyn.p[0], "o", color="k", ms=5, label="start")
    ax.set_title(f"{scenario.name}: end-effector paths ({scenario.variant} avoidance)")
    ax.legend(fontsize=8)
    paths.append(out / f"{name}-paths.png")
    save_figure(fig, paths[-1])

    fig, ax = plt.subplots(figsize=(7.5, 4.2), layout="constrained")
    ax.semilogy(dyn.t, np.maximum(ee_deviation(kin, dyn), 1e-18), label="dynamic - continuous")
    ax.semilogy(dyn.t, np.maximum(ee_deviation(same, dyn), 1e-18), label="dynamic - same scheme")
    for contact in dyn.contacts[:1]:
        ax.axvline(
            contact.t, color="tab:red", ls=":", label=f"first contact t = {contact.t:.3f} s"
        )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|p_dyn - p| [m]")
    ax.set_title(f"{scenario.name}: end-effector deviation")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    paths.append(out / f"{name}-deviation.png")
    save_figure(fig, paths[-1])

    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True, layout="constrained")
    for ax, (label, i, unit) in zip(
        axes.flat,
        (
            ("theta1", 0, "rad"),
            ("theta2", 1, "rad"),
            ("omega1", 0, "rad/s"),
            ("omega2", 1, "rad/s"),
        ),
        strict=True,
    ):
        series = (kin.q, dyn.q) if label.startswith("theta") else (kin.w, dyn.w)
        ax.plot(kin.t, series[0][:, i], color="tab:blue", lw=2.5, alpha=0.6, label="kinematic")
        ax.plot(dyn.t, series[1][:, i], "--", color="tab:red", lw=1.2, label="dynamic")
        ax.set_ylabel(f"{label} [{unit}]")
        ax.grid(alpha=0.3)
    axes[1, 0].set_xlabel("t [s]")
    axes[1, 1].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{scenario.name}: joint angles and rates")
    paths.append(out / f"{name}-joints.png")
    save_figure(fig, paths[-1])

    alpha = np.array((scenario.gains.alpha1, scenario.gains.alpha2))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.2), layout="constrained")
    ax1.semilogy(kin.t, kin.V, color="tab:blue", lw=2.5, alpha=0.6, label="kinematic")
    ax1.semilogy(dyn.t, dyn.V, "--", color="tab:red", lw=1.2, label="dynamic")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("V")
    ax1.set_title("Lyapunov function")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3, which="both")
    mid = 0.5 * (dyn.t[1:] + dyn.t[:-1])
    ax2.plot(
        mid, np.diff(dyn.V) / np.diff(dyn.t), color="tab:red", lw=1.2, label="dV/dt (dynamic)"
    )
    w_mid = 0.5 * (dyn.w[1:] + dyn.w[:-1])
    ax2.plot(mid, -np.sum(alpha * w_mid**2, axis=1), ":", color="k", label="-a1 w1^2 - a2 w2^2")
    ax2.set_xlim(0, min(5.0, dyn.t[-1]))
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("dV/dt [1/s]")
    ax2.set_title("dV/dt against the Lyapunov identity")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    paths.append(out / f"{name}-lyapunov.png")
    save_figure(fig, paths[-1])

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    assert dyn.tau is not None and dyn.clearance is not None
    ax1.plot(dyn.t[:-1], dyn.tau[:-1, 0], label="tau1 (shoulder)")
    ax1.plot(dyn.t[:-1], dyn.tau[:-1, 1], label="tau2 (elbow)")
    ax1.set_yscale("symlog", linthresh=10.0)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("torque [N m]")
    ax1.set_title("joint torques of the dynamic run")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    for i, pair_name in enumerate(dyn.clearance_names):
        ax2.plot(dyn.t, dyn.clearance[:, i], lw=1, label=f"clearance {pair_name} [m]")
    for i, w_name in enumerate(dyn.names):
        ax2.plot(dyn.t, dyn.W[:, i], ":", lw=1, label=f"W {w_name}")
    ax2.set_yscale("log")
    ax2.set_ylim(1e-4, None)
    ax2.set_xlabel("t [s]")
    ax2.set_title("clearances and avoidance margins (log; <= 0 not shown)")
    ax2.legend(fontsize=6, ncol=2)
    ax2.grid(alpha=0.3, which="both")
    paths.append(out / f"{name}-margins.png")
    save_figure(fig, paths[-1])
    return paths


def plot_convergence(scenario: Scenario, table: dict[str, ConvergenceRow], path: Path) -> None:
    """Deviation from the continuous solution against dt, per integrator, log-log."""
    fig, ax = plt.subplots(figsize=(6, 4.2), layout="constrained")
    for integrator, row in table.items():
        kept = [(dt, d) for dt, d in zip(row.dt, row.max_ee_deviation, strict=True) if d]
        order = "n/a" if row.order is None else f"{row.order:.2f}"
        if kept:  # every dt of the ladder may have left D(V)
            ax.loglog(*zip(*kept, strict=True), "o-", label=f"{integrator} (order {order})")
    dts = np.array(LADDER)
    kept_all = [d for row in table.values() for d in row.max_ee_deviation[::-1] if d]
    if kept_all:  # a slope-1 guide through the finest deviation measured
        ax.loglog(dts, kept_all[0] * dts / dts[-1], "k:", label="slope 1")
    ax.set_xlabel("dt [s]")
    ax.set_ylabel(f"max |p_dyn - p_kin| for t >= {SETTLE} s [m]")
    ax.set_title(f"{scenario.name}: convergence to the continuous solution")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    save_figure(fig, path)


def _metres(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g} m"


def _seconds(value: float | None) -> str:
    return "none" if value is None else f"{value:.3f} s"


def markdown_summary(r: Comparison) -> str:
    """A short human summary of a comparison."""
    final, torque = r.final_distance, r.max_abs_torque or [math.nan, math.nan]
    rows = [
        ("max end-effector deviation", f"{r.max_ee_deviation:.3g} m"),
        (
            f"max deviation after t = {r.settle_time} s",
            f"{r.max_ee_deviation_after_settle:.3g} m",
        ),
        ("RMS deviation", f"{r.rms_ee_deviation:.3g} m"),
        ("max joint-angle deviation", f"{r.max_joint_deviation:.3g} rad"),
        (
            "same-scheme deviation (MuJoCo - semi-implicit Euler)",
            f"{r.same_scheme_max_deviation:.3g} m",
        ),
        (
            "same-scheme deviation before the first contact",
            _metres(r.same_scheme_max_deviation_before_contact),
        ),
        ("first contact", _seconds(r.first_contact_t)),
        ("contacts", str(r.contact_count)),
        ("smallest clearance", f"{r.min_clearance:.4g} m ({r.min_clearance_pair})"),
        ("peak torques", f"{torque[0]:.4g}, {torque[1]:.4g} N m"),
        (
            "final distance kinematic / dynamic",
            f"{final['kinematic']:.3g} / {final['dynamic']:.3g} m",
        ),
    ]
    for mode in ("kinematic", "dynamic"):
        reach = r.time_to_reach[mode]
        text = ", ".join(f"{k} m: {'-' if v is None else f'{v:g} s'}" for k, v in reach.items())
        rows.append((f"time to reach ({mode})", text))
    lines = [
        f"# {r.scenario}: kinematic against dynamic ({r.avoidance} avoidance)",
        "",
        f"Both runs start at x1, x2 = FK(theta0) = {[round(v, 4) for v in r.initial_ee]}; "
        f"dynamic: MuJoCo Euler, dt = {r.dt} s, t = 0..{r.t_final:g} s.",
        "",
        "| measure | value |",
        "| --- | --- |",
        *(f"| {name} | {value} |" for name, value in rows),
    ]
    if r.convergence is not None:
        lines += ["", f"Deviation from the continuous solution for t >= {r.settle_time} s:", ""]
        lines += ["| integrator | " + " | ".join(f"dt = {dt:g}" for dt in LADDER) + " | order |"]
        lines += ["| --- " * (len(LADDER) + 2) + "|"]
        for integrator, row in r.convergence.items():
            cells = " | ".join(
                "left D(V)" if v is None else f"{v:.3g}" for v in row.max_ee_deviation
            )
            order = "-" if row.order is None else f"{row.order:.2f}"
            lines.append(f"| {integrator} | {cells} | {order} |")
    return "\n".join(lines) + "\n"


def compare(
    scenario: Scenario,
    out: Path,
    t_final: float | None = None,
    with_convergence: bool = True,
    dynamic: Trajectory | None = None,
) -> Comparison:
    """Run both modes, write the figures, `compare-NAME-VARIANT.json` and `.md`.

    `dynamic` is a MuJoCo run of the scenario the caller has made already (see
    `run_pair`); `make demo` hands over the one it has just reported on.

    Raises:
        RunFailed: A run stopped early (left D(V), solver failure, MuJoCo warning).
    """
    t_final = scenario.t_final if t_final is None else t_final
    if not t_final > SETTLE:
        raise SimError(f"compare needs t_final > {SETTLE} s (the settling time), got {t_final}")
    require_at_most("t_final", t_final, MAX_T_FINAL, "s")
    pair = run_pair(scenario, t_final, scenario.dt, dynamic=dynamic)
    report = comparison_report(scenario, pair, scenario.dt)
    figures = plot_comparison(scenario, pair, out)
    if with_convergence:
        ladder_t_final = min(t_final, LADDER_T_FINAL)
        table = convergence(scenario, t_final=ladder_t_final)
        report = replace(report, convergence=table, convergence_t_final=ladder_t_final)
        figures.append(out / f"{output_stem(scenario)}-convergence.png")
        plot_convergence(scenario, table, figures[-1])
    report = replace(report, figures=tuple(p.name for p in figures))
    write_json(out / f"{output_stem(scenario)}.json", report.to_json())
    write_text(out / f"{output_stem(scenario)}.md", markdown_summary(report))
    if not math.isfinite(report.max_ee_deviation):
        raise RunFailed(f"{scenario.name}: the comparison produced a non-finite deviation")
    return report
