"""What each benchmark figure should reach, in one table, and how a figure is judged."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Target:
    """A bound on one benchmark figure.

    Attributes:
        name: What is bounded, as the verdict line names it.
        bound: "at most" or "at least".
        limit: The bound, in `unit`.
        unit: The figure's unit as printed after it ("x", " us", " s", " %", "").
    """

    name: str
    bound: Literal["at most", "at least"]
    limit: float
    unit: str = ""

    def met(self, value: float) -> bool:
        """Whether `value` is within the bound."""
        return value <= self.limit if self.bound == "at most" else value >= self.limit

    def verdict(self, value: float) -> str:
        """'target NAME: at most LIMIT: met (VALUE)' or '... MISSED by X % (VALUE)'."""
        miss = f"MISSED by {100 * abs(value / self.limit - 1):.0f} %"
        judged = "met" if self.met(value) else miss
        return (
            f"target {self.name}: {self.bound} {self.limit:g}{self.unit}: {judged} "
            f"({value:.3g}{self.unit})"
        )


# Every target, by the key its benchmark reports the figure under.
TARGETS = {
    "closed_loop_clearance": Target("closed loop, clearance", "at most", 1.3, "x bare"),
    "closed_loop_paper": Target("closed loop, paper", "at most", 1.3, "x bare"),
    "closed_loop_3_links": Target("closed loop, 3 links", "at most", 1.3, "x bare"),
    "closed_loop_5_links": Target("closed loop, 5 links", "at most", 1.3, "x bare"),
    "control_law": Target("control law, one state", "at most", 1.0, " us"),
    "control_law_batch": Target("control law, batch", "at most", 0.2, " us"),
    "run_warm": Target("run --mode dynamic, warm", "at most", 1.5, " s"),
    "map_10k": Target("10,000-start map", "at most", 2.0, " s"),
    "map_speedup": Target("speed-up over same-tolerance LSODA", "at least", 60.0, "x"),
    "map_speedup_like_for_like": Target("the same, like for like", "at least", 60.0, "x"),
    "map_agreement": Target("outcome agreement", "at least", 99.0, " %"),
    "physics_map_over_floor": Target("map over the physics floor", "at most", 1.3),
    "physics_map_scaling": Target("scaling efficiency", "at least", 0.9),
    "cbf_loop": Target(
        "CBF law's closed loop over the paper's, no torque rows", "at most", 2.0, "x"
    ),
    "cbf_loop_500_N_m": Target(
        "CBF law's closed loop over the paper's, torque rows at 500 N m", "at most", 2.0, "x"
    ),
    "cbf_loop_5_links": Target("the same, 5 links, no torque rows", "at most", 2.0, "x"),
    "cbf_loop_5_links_500_N_m": Target(
        "the same, 5 links, torque rows at 500 N m", "at most", 2.0, "x"
    ),
    "cbf_physics_map": Target("CBF law's physics map over the paper's", "at most", 2.0, "x"),
    "file_kernel": Target(
        "the paper's law as a file kernel over the built-in", "at most", 1.05, "x"
    ),
    "compiled_joint_pd": Target(
        "the compiled joint PD from a file over the paper's law", "at most", 1.3, "x"
    ),
    "first_run_compile": Target(
        "what the first dynamic run compiles (cold - warm)", "at most", 10.0, " s"
    ),
    "loop_fixed_box": Target("closed loop with a box over one with a disc", "at most", 1.15, "x"),
    "loop_moving_box": Target(
        "closed loop with a moving box over one with a moving disc", "at most", 1.15, "x"
    ),
    "map_fixed_box": Target(
        "batched map's step with a box over one with a disc", "at most", 1.15, "x"
    ),
    "map_moving_box": Target(
        "batched map's step with a moving box over one with a moving disc", "at most", 1.15, "x"
    ),
    "loop_drifting_box": Target(
        "closed loop with the moving box not turning over one with a moving disc",
        "at most",
        1.15,
        "x",
    ),
    "map_drifting_box": Target(
        "batched map's step with the moving box not turning over one with a moving disc",
        "at most",
        1.15,
        "x",
    ),
}
