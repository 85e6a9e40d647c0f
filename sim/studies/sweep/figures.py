"""The figures of the sweeps: the region-of-attraction map (outcome, time to reach, the
workspace) and the parameter sweeps (time to reach and clearance against each value)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from controller import elbow_position, forward_kinematics
from sim.common import Array
from sim.integrate.outcomes import TRAPPED
from sim.outcome import OUTCOMES
from sim.scenario import Scenario
from sim.studies.sweep.domain import target_configurations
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
    """Outcome and time-to-reach maps over (theta1, theta2), and the workspace view."""
    import matplotlib.pyplot as plt

    from sim.outputs.figure import draw_workspace

    s = m.scenario
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.6), layout="constrained")
    extent = (*np.degrees(edges(m.theta2)), *np.degrees(edges(m.theta1)))
    ax = axes[0]
    outcome_panel(ax, m.outcome_grid(), OUTCOME_COLOURS, OUTCOMES, m.result.counts(), extent, 8)
    ax.set_title(f"outcome at t = {m.result.options.t_final:g} s, from rest")
    ax = axes[1]
    times = np.ma.masked_invalid(m.time_grid())
    ax.imshow(
        np.where(m.inside, 1.0, np.nan),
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
        mark_states(ax, s)
        ax.axvline(0.0, color="k", lw=0.6, ls=":")
        ax.set_xlabel("theta2 [deg]   (< 0: elbow up, > 0: elbow down)")
        ax.set_ylabel("theta1 [deg]")
    _workspace_panel(axes[2], m)
    draw_workspace(axes[2], s)
    legend = axes[2].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7)
    for handle in legend.legend_handles:
        if hasattr(handle, "set_sizes"):  # the scatter dots, too small to see at size 4
            handle.set_sizes([16.0])
    fig.suptitle(
        f"{s.name} ({s.variant} avoidance): region of attraction, {m.inside.sum()} "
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


def mark_states(ax: Any, s: Scenario) -> None:
    q0 = np.degrees(s.theta0)
    ax.plot(q0[1], q0[0], "*", ms=16, mfc="white", mec="k", label="scenario initial state")
    for i, q in enumerate(np.degrees(target_configurations(s))):
        ax.plot(
            q[1],
            q[0],
            "P",
            ms=10,
            mfc="tab:green",
            mec="k",
            label="target configurations" if i == 0 else None,
        )


def _workspace_panel(ax: Any, m: RoaMap) -> None:
    """Initial end-effector positions by outcome; trapped arms drawn where they stop."""
    s, r = m.scenario, m.result
    q = m.configurations()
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
        qt = np.radians(site.theta_deg)
        elbow = elbow_position(s.geometry, qt)
        tip = forward_kinematics(s.geometry, qt)
        ax.plot(
            [0, elbow[0], tip[0]],
            [0, elbow[1], tip[1]],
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
