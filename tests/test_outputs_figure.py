"""The paper-style figure of a run: the arm drawn every second, for any number of links."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from controller import link_ends
from helpers import three_links
from sim.integrate.kinematic import simulate_kinematic
from sim.outputs.figure import LINK_EVERY, arm_figure


def test_the_figure_of_a_three_link_run_draws_three_links_every_second() -> None:
    """A kinematic run of 3 s: four poses (t = 0, 1, 2, 3 s), each a polyline of three
    segments from the shoulder through the far ends of links 1 and 2 (FK) to the
    end-effector on the path."""
    scenario = three_links()
    tr = simulate_kinematic(scenario.control_law(), scenario.initial_state(fk_start=False), 3.0)
    fig = arm_figure(scenario, tr, "kinematic")
    try:
        poses = [
            line.get_xydata()
            for line in fig.axes[0].lines
            if line.get_marker() == "o" and len(line.get_xdata()) > 1
        ]
    finally:
        plt.close(fig)
    times = np.arange(4) * LINK_EVERY
    assert len(poses) == len(times)
    for pose, t in zip(poses, times, strict=True):
        i = int(np.searchsorted(tr.t, t))
        expected = np.concatenate(
            ([[0.0, 0.0]], link_ends(scenario.geometry, tr.q[i])[:-1], [tr.p[i]])
        )
        assert np.asarray(pose).shape == (4, 2)
        assert np.allclose(pose, expected, rtol=0, atol=1e-12)
