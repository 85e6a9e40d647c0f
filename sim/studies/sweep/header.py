"""The header every sweep summary (JSON) starts with: what was run, how it was integrated
and judged, and the versions that decide the numbers."""

from __future__ import annotations

from typing import Any

from sim.integrate.options import BatchOptions
from sim.integrate.per_start import JUDGED as EACH_JUDGED
from sim.integrate.tableau import ARK324_NAME
from sim.outcome import FLAT
from sim.outputs.report import project_path, versions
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


def summary_header(scenario: Scenario, kind: str, batch: BatchOptions) -> dict[str, Any]:
    """The summary's kind, the scenario and its parameters, solver, criteria and versions."""
    method = ARK324_NAME
    judged = BATCH_JUDGED if scenario.geometry.joints == 2 else REDUNDANT_JUDGED
    if not scenario.batched:  # integrated one start at a time (`sim.integrate.per_start`)
        method, judged = "LSODA", EACH_JUDGED
    return {
        "kind": kind,
        "scenario": scenario.name,
        "source": project_path(scenario.source),
        "avoidance": scenario.variant,
        "law": scenario.law_description(),
        "target": [scenario.target.x, scenario.target.y],
        "gains": list(scenario.gains.alpha),
        "beta": scenario.betas(),
        "t_final": batch.t_final,
        "solver": {"method": method, "rtol": batch.rtol, "atol": batch.atol},
        "criteria": {
            "reach_tolerance": batch.reach_tolerance,
            "rest_speed": batch.rest_speed,
            "rest_angle": batch.rest_angle,
            "judged": judged,
            "V_settle": batch.V_settle,
            "output_step": batch.output_step,
        },
        "versions": versions(),
    }
