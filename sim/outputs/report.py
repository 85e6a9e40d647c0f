"""The run report: what a run was asked for, what it measured, what repeats it.

`RunReport.to_json()` is the JSON document `run --json` writes (`sim.outputs.files`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import scipy

from sim.common import MODELS_DIR, Mode, Variant
from sim.outcome import REACH_TOLERANCE, EndState, Verdict, judge_end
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
class PhysicsSummary:
    """What only a MuJoCo run measures.

    Attributes:
        contacts: Active arm-obstacle contacts, one record per physics step and pair.
        contact_episodes: The same merged into contiguous stretches per pair.
        min_clearance: Smallest signed distance per "ARM_GEOM|OBSTACLE_GEOM" pair [m].
        saturated_steps: Steps at which a motor could not give the torque asked for.
        max_abs_torque: Largest |tau| of each motor [N m], None if none was applied.
        law_notes: What the law gave up, with its control updates and first time [s].
    """

    contacts: list[Contact]
    contact_episodes: list[ContactEpisode]
    min_clearance: dict[str, float]
    saturated_steps: int
    max_abs_torque: list[float] | None
    law_notes: dict[str, tuple[int, float]]

    @property
    def contact_count(self) -> int:
        """Number of contact records (not of separate contacts: see `contact_episodes`)."""
        return len(self.contacts)

    @property
    def contact_count_by_obstacle(self) -> dict[str, int]:
        """Contact records per obstacle geom (`left_wall`, `pillar`), over every arm geom
        that touched it; obstacles never touched are left out."""
        counts: dict[str, int] = {}
        for c in self.contacts:
            counts[c.geom2] = counts.get(c.geom2, 0) + 1
        return counts

    @property
    def min_clearance_by_obstacle(self) -> dict[str, float]:
        """Smallest signed distance per obstacle geom [m]: the minimum of `min_clearance`
        over that obstacle's pairs ("link1|pillar" and "link2|pillar" give "pillar"; a
        pair of links, "link1|link3", counts under its second link)."""
        smallest: dict[str, float] = {}
        for pair, value in self.min_clearance.items():
            obstacle = pair.split("|", 1)[1]
            smallest[obstacle] = min(value, smallest.get(obstacle, value))
        return smallest

    def law_notes_json(self) -> dict[str, dict[str, Any]]:
        """`law_notes` as reports store them: per note, its updates and first time [s]."""
        return {note: {"updates": n, "first_t": _t(t)} for note, (n, t) in self.law_notes.items()}

    def to_json(self) -> dict[str, Any]:
        """The fields as a report stores them, at its top level."""
        return {
            "contact_count": self.contact_count,
            "contacts": [
                {"t": _t(c.t), "geom1": c.geom1, "geom2": c.geom2, "depth": c.depth}
                for c in self.contacts
            ],
            "contact_episodes": [
                {
                    "geom1": e.geom1,
                    "geom2": e.geom2,
                    "start": _t(e.start),
                    "end": _t(e.end),
                    "max_depth": e.max_depth,
                }
                for e in self.contact_episodes
            ],
            "min_clearance": dict(self.min_clearance),
            "min_clearance_by_obstacle": self.min_clearance_by_obstacle,
            "contact_count_by_obstacle": self.contact_count_by_obstacle,
            "saturated_steps": self.saturated_steps,
            "max_abs_torque": self.max_abs_torque,
            "law_notes": self.law_notes_json(),
        }


@dataclass(frozen=True)
class Summary:
    """The measures every run report has, from the sampled trajectory.

    Attributes:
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
        verdict: How it ended (`sim.outcome`).
    """

    t_end: float
    final: FinalState
    distance_at: dict[str, float]
    time_to_reach: dict[str, float | None]
    min_W: dict[str, float]
    V: VSummary
    stop: Stop | None
    physics: PhysicsSummary | None
    verdict: Verdict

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
        physics = None
        if tr.tau is not None:
            finite = tr.tau[np.all(np.isfinite(tr.tau), axis=1)]
            physics = PhysicsSummary(
                contacts=list(tr.contacts),
                contact_episodes=list(tr.contact_episodes),
                min_clearance=dict(tr.min_clearance),
                saturated_steps=tr.saturated_steps,
                # A run stopped at its first step applied no torque at all.
                max_abs_torque=np.max(np.abs(finite), axis=0).tolist() if len(finite) else None,
                law_notes=dict(tr.law_notes),
            )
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
            physics=physics,
            verdict=Verdict.of(
                judge_end(float(distance[-1]), tr.w[-1], tolerance) if end is None else end,
                tr.stop,
                contact=bool(tr.contact_episodes),
                saturated=tr.saturated_steps > 0,
            ),
        )

    def to_json(self) -> dict[str, Any]:
        """The measures as a report stores them, at its top level."""
        out: dict[str, Any] = {
            **self.verdict.to_json(),
            "t_end": self.t_end,
            "final": asdict(self.final),
            "distance_at": dict(self.distance_at),
            "time_to_reach": dict(self.time_to_reach),
            "min_W": dict(self.min_W),
            "V": {
                "initial": self.V.initial,
                "final": self.V.final,
                "largest_increase": self.V.largest_increase,
                "monotone": self.V.monotone,
            },
            "stop": None if self.stop is None else self.stop.to_json(),
        }
        if self.physics is not None:
            out.update(self.physics.to_json())
        return out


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
        method: How it was integrated: the solver (kinematic; stored as "solver") or the
            physics settings (dynamic; stored as "physics").
        initial: Where it started.
        summary: What it measured.
        fk_residual: Kinematic runs: |(x1, x2) - FK(theta)| at t = 0 and its largest
            change [m]; None for dynamic runs.
        settings: What `run --from-report` repeats.
        scenario_resolved: The scenario as a document, every default filled in.
        model_sha256: SHA-256 of the arm MJCF.
        versions: Versions that decide the numbers.
        model_includes_sha256: SHA-256 of each file the MJCF includes, by its name there
            (written only when it includes some).
    """

    scenario: str
    source: str
    mode: Mode
    avoidance: Variant
    law: dict[str, Any]
    t_final: float
    target: tuple[float, float]
    method: dict[str, Any]
    initial: InitialState
    summary: Summary
    fk_residual: dict[str, float] | None
    settings: RunSettings
    scenario_resolved: dict[str, Any]
    model_sha256: str
    versions: dict[str, str]
    model_includes_sha256: dict[str, str] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The report as JSON values, keys in the order the files have them."""
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "source": self.source,
            "mode": self.mode,
            "avoidance": self.avoidance,
            "law": dict(self.law),
            "t_final": self.t_final,
            "target": list(self.target),
            "solver" if self.mode == "kinematic" else "physics": dict(self.method),
            "initial": asdict(self.initial),
            **self.summary.to_json(),
        }
        if self.fk_residual is not None:
            out["fk_residual"] = dict(self.fk_residual)
        out["settings"] = self.settings.to_json()
        out["scenario_resolved"] = self.scenario_resolved
        out["model_sha256"] = self.model_sha256
        if self.model_includes_sha256:
            out["model_includes_sha256"] = dict(self.model_includes_sha256)
        out["versions"] = dict(self.versions)
        return out
