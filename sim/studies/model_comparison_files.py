"""Kinematic against dynamic: the same scenario, the same physical start, both modes;
the runs and their numbers are `sim.studies.model_comparison`'s, the figures, the markdown
summary and the files this module's.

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
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from sim.errors import RunFailed, SimError
from sim.limits import MAX_T_FINAL
from sim.outputs.figure import draw_workspace, save_figure
from sim.outputs.files import write_json, write_text
from sim.outputs.names import end_time, output_stem
from sim.outputs.report import joint_values
from sim.scenario import Scenario
from sim.studies.model_comparison import (
    LADDER,
    LADDER_T_FINAL,
    SETTLE,
    Comparison,
    ConvergenceRow,
    Pair,
    comparison_report,
    convergence,
    ee_deviation,
    run_pair,
)
from sim.trajectory import Trajectory
from sim.value_checks import require_at_most

# What the torque plot calls the first joints; a later joint is just its number.
JOINT_ROLES = ("shoulder", "elbow")


def compare_stem(scenario: Scenario, t_final: float | None = None, ladder: bool = True) -> str:
    """File name stem of a comparison's outputs (`sim.outputs.names`):
    NAME-VARIANT-LAW-compare, then `tTs` for another end time than the scenario's and
    `noladder` without the dt ladder; its figures add their kind after `compare`."""
    return output_stem(
        scenario, "compare", end_time(scenario, t_final), "" if ladder else "noladder"
    )


def output_paths(
    scenario: Scenario, out: Path, t_final: float | None = None, ladder: bool = True
) -> list[Path]:
    """Every file a comparison of `scenario` writes into `out`."""
    stem = compare_stem(scenario, t_final, ladder)
    figures = ("paths", "deviation", "joints", "lyapunov", "margins", "convergence")
    return [out / f"{stem}.json", out / f"{stem}.md", *(out / f"{stem}-{f}.png" for f in figures)]


def plot_comparison(scenario: Scenario, pair: Pair, out: Path, name: str) -> list[Path]:
    """The comparison figures, as PNGs in `out`; returns their paths."""
    kin, dyn, same = pair.kinematic, pair.dynamic, pair.same_scheme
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

    joints = kin.q.shape[1]
    fig, axes = plt.subplots(
        2, joints, figsize=(4.5 * joints, 6), sharex=True, layout="constrained", squeeze=False
    )
    for k in range(joints):
        for row, (quantity, series, unit) in enumerate(
            (("theta", (kin.q, dyn.q), "rad"), ("omega", (kin.w, dyn.w), "rad/s"))
        ):
            ax = axes[row, k]
            ax.plot(kin.t, series[0][:, k], color="tab:blue", lw=2.5, alpha=0.6, label="kinematic")
            ax.plot(dyn.t, series[1][:, k], "--", color="tab:red", lw=1.2, label="dynamic")
            ax.set_ylabel(f"{quantity}{k + 1} [{unit}]")
            ax.grid(alpha=0.3)
        axes[1, k].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{scenario.name}: joint angles and rates")
    paths.append(out / f"{name}-joints.png")
    save_figure(fig, paths[-1])

    alpha = np.array(scenario.gains.alpha)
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
    identity = "-" + " - ".join(f"a{k} w{k}^2" for k in range(1, len(alpha) + 1))
    ax2.plot(mid, -np.sum(alpha * w_mid**2, axis=1), ":", color="k", label=identity)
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
    for k in range(dyn.tau.shape[1]):
        role = f" ({JOINT_ROLES[k]})" if k < len(JOINT_ROLES) else ""
        ax1.plot(dyn.t[:-1], dyn.tau[:-1, k], label=f"tau{k + 1}{role}")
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
    final, torque = r.final_distance, r.max_abs_torque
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
        (
            "peak torques",
            "none applied" if torque is None else f"{joint_values(torque, '.4g')} N m",
        ),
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
    """Run both modes, write the figures, `NAME-VARIANT-LAW-compare.json` and `.md`.

    `dynamic` is a MuJoCo run of the scenario the caller has made already (see
    `run_pair`); `make demo` hands over the one it has just reported on.

    Raises:
        RunFailed: A run stopped early (left D(V), solver failure, MuJoCo warning).
    """
    stem = compare_stem(scenario, t_final, with_convergence)
    t_final = scenario.t_final if t_final is None else t_final
    if not t_final > SETTLE:
        raise SimError(f"compare needs t_final > {SETTLE} s (the settling time), got {t_final}")
    require_at_most("t_final", t_final, MAX_T_FINAL, "s")
    pair = run_pair(scenario, t_final, scenario.dt, dynamic=dynamic)
    report = comparison_report(scenario, pair, scenario.dt)
    figures = plot_comparison(scenario, pair, out, stem)
    if with_convergence:
        ladder_t_final = min(t_final, LADDER_T_FINAL)
        table = convergence(scenario, t_final=ladder_t_final)
        report = replace(report, convergence=table, convergence_t_final=ladder_t_final)
        figures.append(out / f"{stem}-convergence.png")
        plot_convergence(scenario, table, figures[-1])
    report = replace(report, figures=tuple(p.name for p in figures))
    write_json(out / f"{stem}.json", report)
    write_text(out / f"{stem}.md", markdown_summary(report))
    if not math.isfinite(report.max_ee_deviation):
        raise RunFailed(f"{scenario.name}: the comparison produced a non-finite deviation")
    return report
