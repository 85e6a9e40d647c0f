"""The run report: what a run was asked for, what it measured, what repeats it.

`run --json` writes a `RunReport` (`sim.outputs.files.write_json`), its fields in order.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import scipy

from sim.choices import Mode, Variant
from sim.folders import MODELS_DIR
from sim.json_document import INLINE, OMIT_EMPTY, OMIT_NONE, TIME, JsonObject
from sim.outcome import REACH_TOLERANCE, EndState, Verdict, judge_end
from sim.physics.stress import Stress
from sim.settings import RunSettings
from sim.stop import Stop
from sim.trajectory import (
    Contact,
    ContactEpisode,
    Trajectory,
    largest_increase,
    time_to_reach,
)
from sim.version import VERSION

# V may rise by this much (relative to V at t = 0) between samples and still count as
# monotone: the solver's and the physics step's rounding, far below any real rise.
V_RISE_TOLERANCE = 1e-9
DISTANCE_TIMES = (10.0, 15.0)
REACH_TOLERANCES = (0.05, REACH_TOLERANCE)  # [m]: the times to reach a report gives


def versions() -> dict[str, str]:
    """Versions that decide the numbers of a run (the project's as installed, from
    pyproject.toml)."""
    return {
        "project": VERSION,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def project_path(path: Path) -> str:
    """A path inside the project relative to its root, so reports read the same anywhere."""
    try:
        return str(path.resolve().relative_to(MODELS_DIR.parent))
    except ValueError:
        return str(path)


def joint_values(values: Iterable[float], spec: str) -> str:
    """One number per joint, in joint order, each in format `spec`, joined by commas."""
    return ", ".join(f"{v:{spec}}" for v in values)


def _t(value: float) -> float:
    """Times as sums of steps carry rounding noise; nine decimals keep them readable."""
    return round(float(value), 9)


@dataclass(frozen=True)
class FinalState:
    """Where a run ended.

    Attributes:
        ee: End-effector position [m].
        q: Joint angles [rad].
        omega: Joint rates [rad/s].
        distance: End-effector distance to the target [m].
    """

    ee: list[float]
    q: list[float]
    omega: list[float]
    distance: float


@dataclass(frozen=True)
class VSummary:
    """The Lyapunov function along a run.

    Attributes:
        initial: V at t = 0.
        final: V at the end.
        largest_increase: Largest rise between consecutive samples (0 if none).
        monotone: Whether V never rose beyond rounding (`V_RISE_TOLERANCE`).
    """

    initial: float
    final: float
    largest_increase: float
    monotone: bool


@dataclass(frozen=True)
class LawNote:
    """What the law gave up on a run, one kind of note.

    Attributes:
        updates: Control updates that carried the note.
        first_t: When the first did [s].
    """

    updates: int
    first_t: float = field(metadata=TIME)


@dataclass(frozen=True)
class PhysicsSummary:
    """What only a MuJoCo run measures; a report writes it at its top level.

    Attributes:
        contact_count: Contact records (not of separate contacts: see `contact_episodes`).
        contacts: Active arm-obstacle contacts, one record per physics step and pair.
        contact_episodes: The same merged into contiguous stretches per pair.
        min_clearance: Smallest signed distance per "ARM_GEOM|OBSTACLE_GEOM" pair [m].
        min_clearance_by_obstacle: Its minimum over each obstacle geom's pairs
            ("link1|pillar" and "link2|pillar" give "pillar"; a pair of links,
            "link1|link3", counts under its second link) [m].
        contact_count_by_obstacle: Contact records per obstacle geom (`left_wall`,
            `pillar`), over every arm geom that touched it; obstacles never touched are
            left out.
        saturated_steps: Steps at which a motor could not give the torque asked for.
        max_abs_torque: Largest |tau| of each motor [N m], None if none was applied.
        law_notes: What the law gave up, by note.
    """

    contact_count: int
    contacts: list[Contact]
    contact_episodes: list[ContactEpisode]
    min_clearance: dict[str, float]
    min_clearance_by_obstacle: dict[str, float]
    contact_count_by_obstacle: dict[str, int]
    saturated_steps: int
    max_abs_torque: list[float] | None
    law_notes: dict[str, LawNote]

    @classmethod
    def of(cls, trajectory: Trajectory) -> PhysicsSummary:
        """The measures of a MuJoCo run (one with torques)."""
        tr = trajectory
        assert tr.tau is not None  # a MuJoCo run
        finite = tr.tau[np.all(np.isfinite(tr.tau), axis=1)]
        counts: dict[str, int] = {}
        for c in tr.contacts:
            counts[c.geom2] = counts.get(c.geom2, 0) + 1
        smallest: dict[str, float] = {}
        for pair, value in tr.min_clearance.items():
            obstacle = pair.split("|", 1)[1]
            smallest[obstacle] = min(value, smallest.get(obstacle, value))
        return cls(
            contact_count=len(tr.contacts),
            contacts=list(tr.contacts),
            contact_episodes=list(tr.contact_episodes),
            min_clearance=dict(tr.min_clearance),
            min_clearance_by_obstacle=smallest,
            contact_count_by_obstacle=counts,
            saturated_steps=tr.saturated_steps,
            # A run stopped at its first step applied no torque at all.
            max_abs_torque=np.max(np.abs(finite), axis=0).tolist() if len(finite) else None,
            law_notes={note: LawNote(n, t) for note, (n, t) in tr.law_notes.items()},
        )


@dataclass(frozen=True)
class Summary:
    """The measures every run report has, from the sampled trajectory.

    Attributes:
        verdict: How it ended (`sim.outcome`).
        t_end: Time of the last sample [s].
        final: Where the run ended.
        distance_at: Distance to the target at the times of `DISTANCE_TIMES` the run
            reached, by time as text ("10") [m].
        time_to_reach: First sample time after which the distance stays within each
            tolerance of `REACH_TOLERANCES`, by tolerance as text ("0.01"); None when
            not reached or the run stopped early [s].
        min_W: Smallest value of each avoidance function over every step.
        V: The Lyapunov function along the run.
        stop: Why the run ended early, or None.
        physics: Contacts, clearances and torques of a MuJoCo run; None if kinematic.
    """

    verdict: Verdict = field(metadata=INLINE)
    t_end: float
    final: FinalState
    distance_at: dict[str, float]
    time_to_reach: dict[str, float | None]
    min_W: dict[str, float]
    V: VSummary
    stop: Stop | None
    physics: PhysicsSummary | None = field(metadata=INLINE)

    @classmethod
    def of(
        cls,
        trajectory: Trajectory,
        target: tuple[float, float],
        tolerance: float = REACH_TOLERANCE,
        end: EndState | None = None,
    ) -> Summary:
        """Summarise a trajectory run towards `target` [m].

        Args:
            trajectory: The run.
            target: Where its end-effector was sent [m].
            tolerance: The reach tolerance of its verdict [m].
            end: How it stood at its last state, where its model judged that itself
                (`sim.integrate.judge.kinematic_end`); else from its last distance and
                rates (`sim.outcome.judge_end`).
        """
        tr = trajectory
        distance = tr.distance(target)
        rise = largest_increase(tr.V)
        reach: dict[str, float | None] = {}
        for tol in REACH_TOLERANCES:
            reached = time_to_reach(tr.t, distance, tol) if tr.stop is None else None
            reach[f"{tol:g}"] = None if reached is None else _t(reached)
        return cls(
            t_end=_t(tr.t[-1]),
            final=FinalState(
                ee=tr.p[-1].tolist(),
                q=tr.q[-1].tolist(),
                omega=tr.w[-1].tolist(),
                distance=float(distance[-1]),
            ),
            distance_at={
                f"{t:g}": float(np.interp(t, tr.t, distance))
                for t in DISTANCE_TIMES
                if t <= tr.t[-1]
            },
            time_to_reach=reach,
            min_W=dict(tr.min_W),
            V=VSummary(
                initial=float(tr.V[0]),
                final=float(tr.V[-1]),
                largest_increase=rise,
                monotone=rise <= V_RISE_TOLERANCE * max(1.0, float(tr.V[0])),
            ),
            stop=tr.stop,
            physics=None if tr.tau is None else PhysicsSummary.of(tr),
            verdict=Verdict.of(
                judge_end(float(distance[-1]), tr.w[-1], tolerance) if end is None else end,
                tr.stop,
                contact=bool(tr.contact_episodes),
                saturated=tr.saturated_steps > 0,
            ),
        )


@dataclass(frozen=True)
class InitialState:
    """Where a run started.

    Attributes:
        theta: Joint angles [rad].
        omega: Joint rates [rad/s].
        ee: End-effector position (x1, x2) [m].
        ee_source: "fk" (x1, x2 = FK(theta)) or "scenario" (as the file prints them).
    """

    theta: list[float]
    omega: list[float]
    ee: list[float]
    ee_source: str


@dataclass(frozen=True)
class SolverSettings:
    """How kinematic runs were integrated, as every report and summary states it.

    Attributes:
        method: "LSODA" (SciPy's `solve_ivp`, one start at a time) or "ARK324" (the
            batched integrator).
        rtol: Its relative tolerance.
        atol: Its absolute tolerance [units of the state].
    """

    method: str
    rtol: float
    atol: float


@dataclass(frozen=True)
class PhysicsSettings:
    """How MuJoCo runs were stepped, as every report and summary states it.

    Attributes:
        dt: Physics timestep [s].
        integrator: MuJoCo's integrator.
        gravity: Whether gravity acted.
        stress: A run's torque limits, model mismatch, noise and control rate (written
            in place); None where a summary's runs each have their own (a map's: none).
    """

    dt: float
    integrator: str
    gravity: bool
    stress: Stress | None = field(default=None, metadata=INLINE)


@dataclass(frozen=True)
class FkResidual:
    """|(x1, x2) - FK(theta)| of a kinematic run [m]: at t = 0, and its largest change."""

    initial: float
    max_change: float


@dataclass(frozen=True, kw_only=True)
class RunReport:
    """The JSON run report: the run, what it measured, and what repeats it.

    Attributes:
        scenario: Scenario name.
        source: Scenario file, relative to the project when inside it.
        mode: "kinematic" or "dynamic".
        avoidance: The avoidance variant.
        law: Which control law ran, with its parameters.
        t_final: Requested end time [s].
        target: Planar target [m].
        solver: A kinematic run's solver; None for a MuJoCo run.
        physics: A MuJoCo run's physics settings; None for a kinematic run.
        initial: Where it started.
        summary: What it measured (written in place).
        fk_residual: A kinematic run's FK residual; None for a MuJoCo run.
        settings: What `run --from-report` repeats.
        scenario_resolved: The scenario as a document, every default filled in.
        model_sha256: SHA-256 of the arm MJCF.
        model_includes_sha256: SHA-256 of each file the MJCF includes, by its name there
            (written only when it includes some).
        versions: Versions that decide the numbers.
    """

    scenario: str
    source: str
    mode: Mode
    avoidance: Variant
    law: JsonObject
    t_final: float
    target: tuple[float, float]
    solver: SolverSettings | None = field(default=None, metadata=OMIT_NONE)
    physics: PhysicsSettings | None = field(default=None, metadata=OMIT_NONE)
    initial: InitialState
    summary: Summary = field(metadata=INLINE)
    fk_residual: FkResidual | None = field(default=None, metadata=OMIT_NONE)
    settings: RunSettings
    scenario_resolved: JsonObject
    model_sha256: str
    model_includes_sha256: dict[str, str] = field(default_factory=dict, metadata=OMIT_EMPTY)
    versions: dict[str, str]
