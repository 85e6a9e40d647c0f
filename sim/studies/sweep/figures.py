"""The figures of the sweeps: the region-of-attraction map (outcome, time to reach, the
workspace) and the parameter sweeps (time to reach and clearance against each value)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from controller import forward_kinematics, link_ends
from sim.choices import Array
from sim.outcome import OUTCOMES, TRAPPED
from sim.scenario import Scenario
from sim.studies.sweep.domain import axis_name, target_configurations
from sim.studies.sweep.params import ParameterSweep
from sim.studies.sweep.roa import RoaMap

# One colour per outcome on every map, kinematic or physical (red for touching).
COLOURS = {
    "reached": "tab:green",
    "trapped": "tab:red",
    "moving": "tab:orange",
    "contact": "crimson",
    "saturated": "gold",
    "crossed": "tab:purple",
    "failed": "black",
}
OUTCOME_COLOURS = tuple(COLOURS[o] for o in OUTCOMES)
OUTSIDE_COLOUR = "0.92"


def roa_figure(m: RoaMap) -> Any:
    """Outcome and time-to-reach maps over the map's plane, and the workspace view."""
    import matplotlib.pyplot as plt

    from sim.outputs.figure import draw_workspace

    plan = m.plan
    s = plan.scenario
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.6), layout="constrained")
    extent = plane_extent(plan.first, plan.second)
    ax = axes[0]
    outcome_panel(ax, m.outcome_grid(), OUTCOME_COLOURS, OUTCOMES, m.result.counts(), extent, 8)
    ax.set_title(f"outcome at t = {m.result.options.t_final:g} s, from rest")
    ax = axes[1]
    times = np.ma.masked_invalid(m.time_grid())
    ax.imshow(
        np.where(plan.inside, 1.0, np.nan),
        origin="lower",
        extent=extent,
        cmap="Greys",
        vmin=0,
        vmax=4,
        aspect="auto",
        interpolation="nearest",
    )
    image = ax.imshow(
        times,
        origin="lower",
        extent=extent,
        cmap="viridis",
        aspect="auto",
        interpolation="nearest",
    )
    fig.colorbar(
        image, ax=ax, label=f"time to reach within {m.result.options.reach_tolerance:g} m [s]"
    )
    ax.set_title("time to reach (grey: not reached)")
    for ax in axes[:2]:
        plane_panel(ax, s, plan.axes)
    _workspace_panel(axes[2], m)
    draw_workspace(axes[2], s)
    legend = axes[2].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7)
    for handle in legend.legend_handles:
        if hasattr(handle, "set_sizes"):  # the scatter dots, too small to see at size 4
            handle.set_sizes([16.0])
    fig.suptitle(
        f"{s.name} ({s.variant} avoidance): region of attraction, {plan.runs} "
        f"initial configurations at rest"
    )
    return fig


def outcome_panel(
    ax: Any,
    grid: np.ndarray,
    colours: Sequence[str],
    names: Sequence[str],
    counts: dict[str, int],
    extent: tuple[float, ...],
    fontsize: float,
) -> None:
    """Cells coloured by outcome (grid of indices into `names`, -1 outside D(V)), and a
    legend of the outcomes that occur with their counts (a name not counted is absent)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    ax.imshow(
        np.asarray(grid, float) + 1,  # 0 outside, 1 + outcome inside
        origin="lower",
        extent=extent,
        cmap=ListedColormap([OUTSIDE_COLOUR, *colours]),
        vmin=-0.5,
        vmax=len(colours) + 0.5,
        aspect="auto",
        interpolation="nearest",
    )
    handles = [
        Patch(color=c, label=f"{n} ({counts[n]})")
        for n, c in zip(names, colours, strict=True)
        if counts.get(n)
    ]
    handles.append(Patch(color=OUTSIDE_COLOUR, label="outside D(V)"))
    ax.legend(handles=handles, loc="upper right", fontsize=fontsize)


def edges(centres: Array) -> tuple[float, float]:
    half = 0.5 * (centres[1] - centres[0]) if len(centres) > 1 else 0.5
    return float(centres[0] - half), float(centres[-1] + half)


def plane_extent(first: Array, second: Array) -> tuple[float, ...]:
    """imshow's extent of a map [deg]: the second joint across, the first up."""
    return (*np.degrees(edges(second)), *np.degrees(edges(first)))


def plane_panel(ax: Any, s: Scenario, axes: tuple[int, int]) -> None:
    """A map panel's axis labels, its lines of the singular theta_k = 0 (k > 1), the
    scenario's start and, on a two-link arm, the target's two configurations (a
    redundant arm's lie on no plane of the map)."""
    row, column = axes
    q0 = np.degrees(s.theta0)
    ax.plot(q0[column], q0[row], "*", ms=16, mfc="white", mec="k", label="scenario initial state")
    targets = np.degrees(target_configurations(s)) if s.geometry.joints == 2 else np.zeros((0, 2))
    for i, q in enumerate(targets):
        ax.plot(
            q[column],
            q[row],
            "P",
            ms=10,
            mfc="tab:green",
            mec="k",
            label="target configurations" if i == 0 else None,
        )
    if column > 0:
        ax.axvline(0.0, color="k", lw=0.6, ls=":")
    if row > 0:
        ax.axhline(0.0, color="k", lw=0.6, ls=":")
    ax.set_xlabel(_axis_label(column))
    ax.set_ylabel(_axis_label(row))
    others = [k for k in range(s.geometry.joints) if k not in axes]
    if others:  # the plane's place in the start space
        at = ", ".join(f"{axis_name(k)} = {q0[k]:g}" for k in others)
        ax.text(0.01, 0.01, f"at the start: {at} deg", transform=ax.transAxes, fontsize=7)


def _axis_label(joint: int) -> str:
    """theta_k [deg]; theta2's sign says which elbow branch."""
    note = "   (< 0: elbow up, > 0: elbow down)" if joint == 1 else ""
    return f"{axis_name(joint)} [deg]{note}"


def _workspace_panel(ax: Any, m: RoaMap) -> None:
    """Initial end-effector positions by outcome; trapped arms drawn where they stop,
    every link."""
    s, r, q = m.plan.scenario, m.result, m.plan.starts
    ee = forward_kinematics(s.geometry, q)
    for i, (name, colour) in enumerate(zip(OUTCOMES, OUTCOME_COLOURS, strict=True)):
        sel = r.outcome == i
        if sel.any():
            ax.scatter(
                ee[sel, 0],
                ee[sel, 1],
                s=4,
                color=colour,
                alpha=0.5,
                lw=0,
                label=f"start of {name}",
            )
    for k, site in enumerate(m.traps()[:5]):
        ends = link_ends(s.geometry, np.radians(site.theta_deg))
        ax.plot(
            [0, *ends[:, 0]],
            [0, *ends[:, 1]],
            "-o",
            color="darkred",
            lw=2,
            ms=4,
            label=f"trapped here ({site.count})" if k == 0 else None,
        )
    ax.set_title("initial end-effector positions; trapped arms")


def params_figure(scenario: Scenario, sweeps: list[ParameterSweep]) -> Any:
    """Time to reach and smallest clearance against each alpha and each beta.

    Solid: the scenario's own start; dashed: the median over all runs (alpha) or over the
    runs that approach the obstacle (beta), relative clearances to the nominal value;
    crosses: values where the own start is trapped.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5), layout="constrained")
    colours = plt.get_cmap("tab20")
    t_final = sweeps[0].runs[0].options.t_final if sweeps else 0.0
    for k, sw in enumerate(sweeps):
        factor = sw.values / sw.nominal
        style = {"color": colours(k % 20), "marker": "o", "ms": 3.5, "lw": 1.4}
        own, pooled = sw.measure()
        trapped = sw.own_outcome() == TRAPPED
        ttr = _shown(sw.time_to_reach()[:, 0], t_final)
        if sw.column is None:
            axes[0, 0].plot(factor, ttr, label=sw.name, **style)
            axes[0, 0].plot(factor, _shown(pooled, t_final), ls="--", **style)
            _crosses(axes[0, 0], factor[trapped], t_final, style["color"])
            axes[0, 1].plot(factor, sw.min_W()[:, 0], label=sw.name, **style)
            continue
        i = sw.nominal_index
        if sw.approaching()[0]:
            axes[1, 0].plot(factor, own / own[i], label=sw.name, **style)
            _crosses(axes[1, 0], factor[trapped], (own / own[i])[trapped], style["color"])
        if np.isfinite(pooled[i]):
            axes[1, 0].plot(factor, pooled, ls="--", **style)
        axes[1, 1].plot(factor, ttr, label=sw.name, **style)
        _crosses(axes[1, 1], factor[trapped], t_final, style["color"])
    titles = (
        ("time to reach vs alpha_j: larger alpha slower?", "time to reach [s]"),
        ("smallest W_i over the run vs alpha_j (own start)", "smallest W_i [m or rad]"),
        (
            "smallest associated W_i vs beta_i: larger beta more repulsion?",
            "min W_i / min W_i at the nominal beta_i",
        ),
        ("time to reach vs beta_i (own start)", "time to reach [s]"),
    )
    for ax, (title, ylabel) in zip(axes.ravel(), titles, strict=True):
        ax.set_xscale("log")
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.set_xlabel("value / nominal value")
        ax.axvline(1.0, color="0.5", lw=0.8, ls=":")
        ax.grid(alpha=0.3, which="both")
        if any(not line.get_label().startswith("_") for line in ax.lines):
            ax.legend(fontsize=7, ncol=2)
    for ax in (axes[0, 0], axes[1, 1]):
        ax.set_ylim(0.0, 1.08 * t_final)
        ax.axhline(t_final, color="tab:red", lw=0.8, ls=":")
        note = " t_final: not reached by then (x: own start trapped)"
        ax.text(ax.get_xlim()[0], t_final, note, color="tab:red", va="bottom", fontsize=7)
    axes[1, 0].text(
        0.01, 0.99, " x: own start trapped", transform=axes[1, 0].transAxes, va="top", fontsize=7
    )
    axes[0, 1].set_yscale("log")
    axes[1, 0].set_yscale("log")
    fig.suptitle(
        f"{scenario.name} ({scenario.variant} avoidance): parameter sweeps. Solid: own start "
        "(x1, x2 = FK(theta0)); dashed: median over the sampled starts"
    )
    return fig


def _crosses(ax: Any, x: Array, y: Array | float, colour: Any) -> None:
    """Mark values where the own start is trapped."""
    if len(x):
        ax.plot(x, np.broadcast_to(y, x.shape), "x", ms=9, mew=2, color=colour)


def _shown(ttr: Array, t_final: float) -> Array:
    """Times to reach for a plot: not reached by t_final drawn at t_final."""
    return np.where(np.isinf(ttr), t_final, ttr)
