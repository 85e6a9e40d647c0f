"""The laws on the same physics: every registered law (`sim.laws`), and a user's own
from a file when the scenario runs one, from the same start, on the same MuJoCo arm,
ideal, under torque limits and under measurement noise.

Each condition is one dynamic run per law (`sim.runner.run`), and each row gives how it
ended (`sim.outcome`), the times to reach 0.05 and 0.01 m, the smallest clearance (per
pair in the JSON), contacts, the peak and the RMS torque of each motor (RMS over the
trajectory's samples), and the barrier a run crossed, if one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim.json_document import INLINE, SKIP, JsonObject
from sim.laws import law_names
from sim.outcome import Verdict
from sim.outputs.figure import draw_workspace, save_figure
from sim.outputs.files import write_json, write_text
from sim.outputs.names import end_time, join
from sim.outputs.report import LawNote, joint_values, versions
from sim.physics.stress import Stress
from sim.runner import RunResult, run
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Trajectory

# Torque limits [N m] on every motor, and a noise of 1e-4 rad on q (1e-3 rad/s on omega).
CONDITIONS: tuple[tuple[str, Stress], ...] = (
    ("ideal", Stress()),
    *((f"{t:g} N m", Stress(torque_limit=(t,))) for t in (200.0, 500.0, 2000.0, 5000.0)),
    ("noise 1e-4 rad", Stress(noise=(1e-4, 1e-3), seed=0)),
)


@dataclass(frozen=True, kw_only=True)
class LawRow:
    """One law under one condition, a row of the JSON in this order (lengths [m], times
    [s], torques [N m]).

    Attributes:
        law: The law's registered name or a file law's class name.
        condition: One of `CONDITIONS`' labels.
        verdict: How the run ended (`sim.outcome`; written in place).
        time_to_reach: Per tolerance ("0.05", "0.01"), or None.
        final_distance: To the target at the end.
        smallest_clearance: Over every arm-obstacle pair.
        min_clearance: Per pair.
        contact_count: Contact records.
        peak_torque: Largest |tau| per motor, None if none was applied.
        rms_torque: RMS of tau per motor over the samples, None if none was applied.
        saturated_steps: Steps at which a motor could not give the torque asked for.
        crossed: The avoidance function a crossing stopped the run at, or None.
        stop: Why the run stopped early, if it did.
        law_notes: What the law gave up, by note.
    """

    law: str
    condition: str
    verdict: Verdict = field(metadata=INLINE)
    time_to_reach: dict[str, float | None]
    final_distance: float
    smallest_clearance: float
    min_clearance: dict[str, float]
    contact_count: int
    peak_torque: list[float] | None
    rms_torque: list[float] | None
    saturated_steps: int
    crossed: str | None
    stop: Stop | None
    law_notes: dict[str, LawNote]


@dataclass(frozen=True, kw_only=True)
class LawsComparison:
    """Every law under every condition, from the scenario's start.

    Attributes:
        scenario: Scenario name.
        avoidance: The avoidance variant.
        t_final: End of every run [s].
        laws: Per law, its description (`Scenario.law_description`).
        conditions: Each condition's stress for this arm, by its label (`CONDITIONS`, a
            torque limit per joint).
        rows: Per law, per condition, its measures.
        ideal: Per law, the trajectory of its ideal run (drawn, not written).
        versions: Versions that decide the numbers.
    """

    scenario: str
    avoidance: str
    t_final: float
    laws: dict[str, JsonObject]
    conditions: dict[str, Stress]
    rows: list[LawRow]
    ideal: dict[str, Trajectory] = field(metadata=SKIP)
    versions: dict[str, str] = field(default_factory=versions)


def compare_laws(scenario: Scenario, t_final: float, progress: Any = None) -> LawsComparison:
    """Every registered law (and the scenario's own, if it is a law from a file) under
    every condition."""
    rows: list[LawRow] = []
    ideal: dict[str, Trajectory] = {}
    conditions = {
        label: stress.for_joints(scenario.geometry.joints) for label, stress in CONDITIONS
    }
    scenarios = {law: scenario.with_law(law) for law in law_names()}
    scenarios.setdefault(scenario.law_label, scenario)  # its own law, if not registered
    for law, s in scenarios.items():
        for label, stress in conditions.items():
            result = run(s, "dynamic", t_final=t_final, stress=stress)
            rows.append(_row(law, label, result))
            if stress == Stress():
                ideal[law] = result.trajectory
            if progress is not None:
                progress(1)
    laws = {law: s.law_description() for law, s in scenarios.items()}
    return LawsComparison(
        scenario=scenario.name,
        avoidance=scenario.variant,
        t_final=t_final,
        laws=laws,
        conditions=conditions,
        rows=rows,
        ideal=ideal,
    )


def _row(law: str, condition: str, result: RunResult) -> LawRow:
    """One run's measures (module docstring), read from its typed summary."""
    summary = result.report.summary
    physics = summary.physics
    assert physics is not None and result.trajectory.tau is not None  # a dynamic run
    tau = result.trajectory.tau
    applied = tau[np.all(np.isfinite(tau), axis=1)]
    stop = summary.stop
    return LawRow(
        law=law,
        condition=condition,
        verdict=summary.verdict,
        time_to_reach=dict(summary.time_to_reach),
        final_distance=summary.final.distance,
        smallest_clearance=min(physics.min_clearance.values()),
        min_clearance=dict(physics.min_clearance),
        contact_count=physics.contact_count,
        peak_torque=physics.max_abs_torque,
        rms_torque=np.sqrt(np.mean(applied**2, axis=0)).tolist() if len(applied) else None,
        saturated_steps=physics.saturated_steps,
        crossed=stop.function if stop is not None and stop.crossed else None,
        stop=stop,
        law_notes=dict(physics.law_notes),
    )


def markdown_table(c: LawsComparison) -> str:
    """The rows as a markdown table, law by law."""
    head = (
        f"{c.scenario} ({c.avoidance} avoidance), t = 0..{c.t_final:g}"
        " s, on MuJoCo\n\n| law | condition | outcome | reach 0.05 m [s] | reach 0.01 m [s] "
        "| final distance [m] | smallest clearance [m] | contacts | peak torque [N m] | RMS "
        "torque [N m] | crossed |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- "
        "| --- |\n"
    )
    lines = []
    for r in c.rows:
        reach = [("-" if v is None else f"{v:g}") for v in r.time_to_reach.values()]
        peak = "-" if r.peak_torque is None else joint_values(r.peak_torque, ".0f")
        rms = "-" if r.rms_torque is None else joint_values(r.rms_torque, ".0f")
        lines.append(
            f"| {r.law} | {r.condition} | {r.verdict.outcome} | {reach[0]} | {reach[1]} | "
            f"{r.final_distance:.3g} | {r.smallest_clearance:.4f} | {r.contact_count} "
            f"| {peak} | {rms} | {r.crossed or '-'} |"
        )
    return head + "\n".join(lines) + "\n"


def laws_figure(scenario: Scenario, ideal: dict[str, Trajectory]) -> Any:
    """The ideal runs of both laws: end-effector paths, and the smallest clearance."""
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5.4), layout="constrained")
    draw_workspace(left, scenario)
    for (law, tr), colour in zip(ideal.items(), ("tab:blue", "tab:orange"), strict=False):
        left.plot(tr.p[:, 0], tr.p[:, 1], color=colour, lw=1.5, label=law)
        assert tr.clearance is not None  # a dynamic run
        right.semilogy(tr.t, np.maximum(tr.clearance.min(axis=1), 1e-6), color=colour, label=law)
    left.legend(fontsize=8)
    left.set_title("end-effector paths, ideal loop")
    right.set_xlabel("t [s]")
    right.set_ylabel("smallest arm-obstacle clearance [m]")
    right.grid(alpha=0.3, which="both")
    right.legend(fontsize=8)
    fig.suptitle(f"{scenario.name} ({scenario.variant}): the paper's law and the CBF-QP filter")
    return fig


def laws_paths(
    scenario: Scenario, out: Path, t_final: float | None = None
) -> tuple[Path, Path, Path]:
    """Where the comparison of the laws writes its JSON, markdown and PNG: the law part
    of the name is `laws` (with `+CLASS` for a law from a file), then `tTs` for another
    end time than the scenario's (`sim.outputs.names`)."""
    laws = "laws" if scenario.law_label in law_names() else f"laws+{scenario.law_label}"
    stem = join(scenario.name, scenario.variant, laws, "compare", end_time(scenario, t_final))
    return out / f"{stem}.json", out / f"{stem}.md", out / f"{stem}.png"


def write_laws(scenario: Scenario, c: LawsComparison, out: Path) -> tuple[Path, Path, Path]:
    """The three files of `laws_paths`."""
    json_path, md_path, png_path = laws_paths(scenario, out, c.t_final)
    write_json(json_path, c)
    write_text(md_path, markdown_table(c))
    save_figure(laws_figure(scenario, c.ideal), png_path)
    return json_path, md_path, png_path
