"""The laws on the same physics: every registered law (`sim.laws`), and a user's own
from a file when the scenario runs one, from the same start, on the same MuJoCo arm,
ideal, under torque limits and under measurement noise.

Each condition is one dynamic run per law (`sim.runner.run`), and each row gives the
times to reach 0.05 and 0.01 m, the smallest clearance (per pair in the JSON), contacts,
the peak and the RMS torque of each motor (RMS over the trajectory's samples), and the
barrier a run crossed, if one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sim.laws import law_names
from sim.outputs.figure import draw_workspace, save_figure
from sim.outputs.files import write_json, write_text
from sim.outputs.names import join, number
from sim.outputs.report import versions
from sim.physics.stress import Stress
from sim.runner import RunResult, run
from sim.scenario import Scenario
from sim.trajectory import Trajectory

# Torque limits [N m], and a noise of 1e-4 rad on q (1e-3 rad/s on omega).
CONDITIONS: tuple[tuple[str, Stress], ...] = (
    ("ideal", Stress()),
    *((f"{t:g} N m", Stress(torque_limit=(t, t))) for t in (200.0, 500.0, 2000.0, 5000.0)),
    ("noise 1e-4 rad", Stress(noise=(1e-4, 1e-3), seed=0)),
)


def compare_laws(
    scenario: Scenario, t_final: float, progress: Any = None
) -> tuple[dict[str, Any], dict[str, Trajectory]]:
    """Every registered law (and the scenario's own, if it is a law from a file) under
    every condition; the summary and the ideal runs' trajectories."""
    rows: list[dict[str, Any]] = []
    ideal: dict[str, Trajectory] = {}
    scenarios = {law: scenario.with_law(law) for law in law_names()}
    if scenario.law_file is not None:
        scenarios[scenario.law_label] = scenario
    for law, s in scenarios.items():
        for label, stress in CONDITIONS:
            result = run(s, "dynamic", t_final=t_final, stress=stress)
            rows.append({"law": law, "condition": label, **_row(result)})
            if stress == Stress():
                ideal[law] = result.trajectory
            if progress is not None:
                progress(1)
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "avoidance": scenario.variant,
        "t_final": t_final,
        "laws": {law: s.law_description() for law, s in scenarios.items()},
        "conditions": {label: stress.as_json() for label, stress in CONDITIONS},
        "rows": rows,
        "versions": versions(),
    }
    return summary, ideal


def _row(result: RunResult) -> dict[str, Any]:
    """One run's measures (module docstring), read from its typed summary."""
    summary = result.report.summary
    physics = summary.physics
    assert physics is not None and result.trajectory.tau is not None  # a dynamic run
    tau = result.trajectory.tau
    applied = tau[np.all(np.isfinite(tau), axis=1)]
    stop = summary.stop
    return {
        "time_to_reach": dict(summary.time_to_reach),
        "final_distance": summary.final.distance,
        "smallest_clearance": min(physics.min_clearance.values()),
        "min_clearance": dict(physics.min_clearance),
        "contact_count": physics.contact_count,
        "peak_torque": physics.max_abs_torque,
        "rms_torque": np.sqrt(np.mean(applied**2, axis=0)).tolist() if len(applied) else None,
        "saturated_steps": physics.saturated_steps,
        "crossed": stop.function if stop is not None and stop.crossed else None,
        "stop": None if stop is None else stop.to_json(),
        "law_notes": physics.law_notes_json(),
    }


def markdown_table(summary: dict[str, Any]) -> str:
    """The rows as a markdown table, law by law."""
    head = (
        f"{summary['scenario']} ({summary['avoidance']} avoidance), t = 0..{summary['t_final']:g}"
        " s, on MuJoCo\n\n| law | condition | reach 0.05 m [s] | reach 0.01 m [s] | final "
        "distance [m] | smallest clearance [m] | contacts | peak torque [N m] | RMS torque "
        "[N m] | crossed |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n"
    )
    lines = []
    for r in summary["rows"]:
        reach = [("-" if v is None else f"{v:g}") for v in r["time_to_reach"].values()]
        peak = "-" if r["peak_torque"] is None else ", ".join(f"{v:.0f}" for v in r["peak_torque"])
        rms = "-" if r["rms_torque"] is None else ", ".join(f"{v:.0f}" for v in r["rms_torque"])
        lines.append(
            f"| {r['law']} | {r['condition']} | {reach[0]} | {reach[1]} | "
            f"{r['final_distance']:.3g} | {r['smallest_clearance']:.4f} | {r['contact_count']} "
            f"| {peak} | {rms} | {r['crossed'] or '-'} |"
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
    of the name is `laws` (with `+CLASS` for a law from a file), then `tT s` for another
    end time than the scenario's (`sim.outputs.names`)."""
    laws = "laws" if scenario.law_file is None else f"laws+{scenario.law_label}"
    other_end = t_final is not None and t_final != scenario.t_final
    end = number(t_final, "s", "t") if other_end and t_final is not None else ""
    stem = join(scenario.name, scenario.variant, laws, "compare", end)
    return out / f"{stem}.json", out / f"{stem}.md", out / f"{stem}.png"


def write_laws(
    scenario: Scenario, summary: dict[str, Any], ideal: dict[str, Trajectory], out: Path
) -> tuple[Path, Path, Path]:
    """The three files of `laws_paths`."""
    json_path, md_path, png_path = laws_paths(scenario, out, summary["t_final"])
    write_json(json_path, summary)
    write_text(md_path, markdown_table(summary))
    save_figure(laws_figure(scenario, ideal), png_path)
    return json_path, md_path, png_path
