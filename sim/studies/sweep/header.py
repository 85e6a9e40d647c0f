"""The header every sweep summary (JSON) starts with: what was run, how it was integrated
and judged, and the versions that decide the numbers (`SummaryHeader`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.integrate.options import BatchOptions
from sim.integrate.per_start import JUDGED as EACH_JUDGED
from sim.integrate.tableau import ARK324_NAME
from sim.json_document import INLINE, JsonObject
from sim.outcome import FLAT
from sim.outputs.report import SolverSettings, project_path, versions
from sim.scenario import Scenario

BATCH_JUDGED = (
    "slow: |w_j| < rest_speed; reached: within reach_tolerance, slow, H = dG/dq positive "
    "definite and p - J H^-1 G within reach_tolerance; trapped: outside, slow, H positive "
    "definite, |H^-1 G| < rest_angle; else moving"
)
# A redundant arm's H is semi-definite along its self-motions (`sim.integrate.judge`).
REDUNDANT_JUDGED = (
    "slow: |w_j| < rest_speed; reached: within reach_tolerance, slow and p - J H^+ G "
    "within reach_tolerance (H^+ the pseudo-inverse; no curvature asked: V = 0 along the "
    f"self-motions at the target); trapped: outside, slow, no eigenvalue of H below -{FLAT:g} "
    "times the largest, |H^+ G| < rest_angle; else moving"
)


@dataclass(frozen=True)
class Subject:
    """What a summary is of: its kind, and the scenario and law that ran.

    Attributes:
        kind: "roa", "params", "sample", "physics-sample" or "physics".
        scenario: The scenario's name.
        source: Its file, relative to the project's root where it lies inside it.
        avoidance: Its avoidance variant ("paper" or "clearance").
        law: The law and its parameters (`Scenario.law_description`).
    """

    kind: str
    scenario: str
    source: str
    avoidance: str
    law: JsonObject

    @classmethod
    def of(cls, scenario: Scenario, kind: str) -> Subject:
        """The subject of a summary of `kind` of `scenario`."""
        return cls(
            kind=kind,
            scenario=scenario.name,
            source=project_path(scenario.source),
            avoidance=scenario.variant,
            law=scenario.law_description(),
        )


@dataclass(frozen=True)
class Criteria:
    """How a kinematic run is judged at its end.

    Attributes:
        reach_tolerance: Distance to the target that counts as reached [m].
        rest_speed: Joint speed below which the arm is at rest [rad/s].
        rest_angle: Step |H^-1 G| below which a run at rest is trapped [rad].
        judged: The rule, in words.
        V_settle: V below which a run at rest has settled early (`BatchOptions`).
        output_step: Step of the output grid the distance is sampled on [s].
    """

    reach_tolerance: float
    rest_speed: float
    rest_angle: float
    judged: str
    V_settle: float
    output_step: float


@dataclass(frozen=True)
class SummaryHeader:
    """The first keys of every kinematic sweep summary.

    Attributes:
        subject: The kind, scenario and law (written in place).
        target: The target [m].
        gains: alpha of each joint.
        beta: Beta per avoidance function name.
        t_final: End of every run [s].
        solver: The integrator.
        criteria: How a run is judged.
        versions: Versions that decide the numbers, by package.
    """

    subject: Subject = field(metadata=INLINE)
    target: list[float]
    gains: list[float]
    beta: dict[str, float]
    t_final: float
    solver: SolverSettings
    criteria: Criteria
    versions: dict[str, str]


def summary_header(scenario: Scenario, kind: str, batch: BatchOptions) -> SummaryHeader:
    """The summary's kind, the scenario and its parameters, solver, criteria and versions."""
    method = ARK324_NAME
    judged = BATCH_JUDGED if scenario.geometry.joints == 2 else REDUNDANT_JUDGED
    if not scenario.batched:  # integrated one start at a time (`sim.integrate.per_start`)
        method, judged = "LSODA", EACH_JUDGED
    return SummaryHeader(
        subject=Subject.of(scenario, kind),
        target=[scenario.target.x, scenario.target.y],
        gains=list(scenario.gains.alpha),
        beta=scenario.betas(),
        t_final=batch.t_final,
        solver=SolverSettings(method, batch.rtol, batch.atol),
        criteria=Criteria(
            reach_tolerance=batch.reach_tolerance,
            rest_speed=batch.rest_speed,
            rest_angle=batch.rest_angle,
            judged=judged,
            V_settle=batch.V_settle,
            output_step=batch.output_step,
        ),
        versions=versions(),
    )
