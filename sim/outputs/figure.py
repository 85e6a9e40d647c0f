"""Figures in the style of the paper's Figures 2 and 4: the arm drawn every unit of time.

Every figure of the plane of motion draws its obstacles with `draw_workspace`: the walls,
each fixed obstacle as its filled footprint (`controller.obstacles`: a circle or a
rectangle), and each moving one as its centre's path over the span shown, the footprint
dashed where it starts and filled where it ends, in the colours the videos give them
(`sim.physics.scene`).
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
from matplotlib.patches import Circle, Patch, Polygon

from controller import link_ends
from controller.obstacles import CircleFootprint, Obstacle
from sim.choices import Mode
from sim.outputs.files import write_atomic
from sim.outputs.video.framing import path_samples
from sim.physics.scene import MOVING_RGBA, OBSTACLE_RGBA
from sim.scenario import Scenario
from sim.trajectory import Trajectory

LINK_EVERY = 1.0  # [s], as in the paper


def draw_workspace(ax: Axes, scenario: Scenario, t_end: float | None = None) -> None:
    """Walls of the rectangle (if any), obstacles, shoulder and target, equal axes in
    metres.

    Args:
        ax: Where to draw.
        scenario: The scene.
        t_end: End of the span shown [s], over which the moving obstacles' paths are drawn;
            None for the scenario's t_final.
    """
    if scenario.rectangle is not None:
        a, b = scenario.rectangle.a, scenario.rectangle.b
        ax.plot([0, a, a, 0, 0], [0, 0, b, b, 0], color="0.25", lw=2, label="walls")
    span = scenario.t_final if t_end is None else t_end
    fixed = [o for o in scenario.obstacles if not o.moving]
    moving = [o for o in scenario.obstacles if o.moving]
    for obstacle, first in _first_of_kind(fixed):
        _draw(ax, obstacle, 0.0, filled=True, label=obstacle.kind if first else None)
    for obstacle, first in _first_of_kind(moving):
        times = path_samples(obstacle, span)[0]
        path = f"moving {obstacle.kind}'s path" if first else None
        ax.plot(*obstacle.path.position(times).T, ":", color=MOVING_RGBA, lw=1.2, label=path)
        start = f"moving {obstacle.kind} at t = 0" if first else None
        _draw(ax, obstacle, 0.0, filled=False, label=start)
        end = f"at t = {span:g} s" if first else None
        _draw(ax, obstacle, float(times[-1]), filled=True, label=end)
    ax.plot(0, 0, "ks", ms=7, label="shoulder")
    ax.plot(scenario.target.x, scenario.target.y, "*", color="tab:green", ms=14, label="target")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)


def _first_of_kind(obstacles: list[Obstacle]) -> list[tuple[Obstacle, bool]]:
    """Each obstacle, and whether it is the first of its kind (the one the legend names)."""
    kinds = [o.kind for o in obstacles]
    return [(o, o.kind not in kinds[:i]) for i, o in enumerate(obstacles)]


def _draw(ax: Axes, obstacle: Obstacle, t: float, filled: bool, label: str | None) -> None:
    """`obstacle` where it is at time t [s], named above: filled, or a dashed outline."""
    colour = MOVING_RGBA if obstacle.moving else OBSTACLE_RGBA
    shape = obstacle.footprint(t)
    x, y = float(shape.centre[0]), float(shape.centre[1])
    style = {
        "fill": filled,
        "facecolor": (*colour[:3], 0.6),
        "edgecolor": colour,
        "ls": "-" if filled else "--",
        "lw": 1.2,
        "label": label,
    }
    if isinstance(shape, CircleFootprint):
        patch: Patch = Circle((x, y), shape.radius, **style)
        top = y + shape.radius
    else:
        patch = Polygon(shape.corners, closed=True, **style)
        top = float(np.max(shape.corners[:, 1]))
    ax.add_patch(patch)
    if filled:
        ax.text(x, top, obstacle.name, ha="center", va="bottom", fontsize=7)


def arm_figure(scenario: Scenario, tr: Trajectory, mode: Mode) -> Figure:
    """The end-effector path with the n links drawn every `LINK_EVERY` seconds.

    Args:
        scenario: The scenario run (walls, obstacles, target, variant).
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
