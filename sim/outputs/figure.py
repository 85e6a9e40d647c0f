"""Figures in the style of the paper's Figures 2 and 4: the arm drawn every unit of time.

Every figure of the plane of motion draws its obstacles with `draw_workspace`: the walls,
each fixed disc as a filled circle of its radius, and each moving disc as its path over
the span shown, the disc dashed where it starts and filled where it ends, in the colours
the videos give them (`sim.physics.scene`).
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from controller import link_ends
from controller.obstacles import Disc
from sim.choices import Array, Mode
from sim.outputs.files import write_atomic
from sim.outputs.video.framing import path_samples
from sim.physics.scene import DISC_RGBA, MOVING_RGBA
from sim.scenario import Scenario
from sim.trajectory import Trajectory

LINK_EVERY = 1.0  # [s], as in the paper


def draw_workspace(ax: Axes, scenario: Scenario, t_end: float | None = None) -> None:
    """Walls of the rectangle (if any), discs, shoulder and target, equal axes in metres.

    Args:
        ax: Where to draw.
        scenario: The scene.
        t_end: End of the span shown [s], over which the moving discs' paths are drawn;
            None for the scenario's t_final.
    """
    if scenario.rectangle is not None:
        a, b = scenario.rectangle.a, scenario.rectangle.b
        ax.plot([0, a, a, 0, 0], [0, 0, b, b, 0], color="0.25", lw=2, label="walls")
    span = scenario.t_final if t_end is None else t_end
    fixed = [d for d in scenario.obstacles if not d.moving]
    moving = [d for d in scenario.obstacles if d.moving]
    for k, disc in enumerate(fixed):
        _disc(ax, disc, disc.path.position(0.0), filled=True, label="disc" if k == 0 else None)
    for k, disc in enumerate(moving):
        centres = disc.path.position(path_samples(disc, span)[0])
        first = k == 0
        path = "moving disc's path" if first else None
        ax.plot(*centres.T, ":", color=MOVING_RGBA, lw=1.2, label=path)
        _disc(ax, disc, centres[0], filled=False, label="moving disc at t = 0" if first else None)
        _disc(ax, disc, centres[-1], filled=True, label=f"at t = {span:g} s" if first else None)
    ax.plot(0, 0, "ks", ms=7, label="shoulder")
    ax.plot(scenario.target.x, scenario.target.y, "*", color="tab:green", ms=14, label="target")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)


def _disc(ax: Axes, disc: Disc, centre: Array, filled: bool, label: str | None) -> None:
    """`disc` at `centre` (2,) [m], named above: filled, or a dashed outline."""
    colour = MOVING_RGBA if disc.moving else DISC_RGBA
    ax.add_patch(
        Circle(
            (float(centre[0]), float(centre[1])),
            disc.radius,
            fill=filled,
            facecolor=(*colour[:3], 0.6),
            edgecolor=colour,
            ls="-" if filled else "--",
            lw=1.2,
            label=label,
        )
    )
    if filled:
        ax.text(
            centre[0], centre[1] + disc.radius, disc.name, ha="center", va="bottom", fontsize=7
        )


def arm_figure(scenario: Scenario, tr: Trajectory, mode: Mode) -> Figure:
    """The end-effector path with the n links drawn every `LINK_EVERY` seconds.

    Args:
        scenario: The scenario run (walls, discs, target, variant).
        tr: Its trajectory.
        mode: How it was run, for the title.
    """
    fig, ax = plt.subplots(figsize=(6.4, 6.4), layout="constrained")
    draw_workspace(ax, scenario, float(tr.t[-1]))
    picks = np.unique(np.searchsorted(tr.t, np.arange(0.0, tr.t[-1] + 1e-9, LINK_EVERY)))
    picks = picks[picks < len(tr.t)]
    # The links between joints from FK, the last one to the end-effector the path shows
    # (system (4) carries p as a state of its own, which may start off FK(q)).
    joints = link_ends(scenario.geometry, tr.q[picks])[:, :-1]
    for k, (i, inner) in enumerate(zip(picks, joints, strict=True)):
        shade = 0.3 + 0.6 * k / max(1, len(picks) - 1)
        xs = [0.0, *inner[:, 0], tr.p[i, 0]]
        ys = [0.0, *inner[:, 1], tr.p[i, 1]]
        ax.plot(
            xs,
            ys,
            "-o",
            color=(0.2, 0.35, shade),
            lw=1.2,
            ms=2.5,
            label="links every 1 s" if k == 0 else None,
        )
    ax.plot(tr.p[:, 0], tr.p[:, 1], color="tab:orange", lw=1.8, label="end-effector path")
    ax.plot(*tr.p[0], "o", color="tab:red", ms=6, label="start")
    ax.set_title(f"{scenario.name}: {mode}, {scenario.variant} avoidance, t = 0..{tr.t[-1]:g} s")
    ax.legend(loc="best", fontsize=8)
    return fig


def save_figure(fig: Figure, path: Path) -> None:
    """Save a figure as PNG atomically and close it."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, lambda handle: handle.write(buffer.getvalue()))
