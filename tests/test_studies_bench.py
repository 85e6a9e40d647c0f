"""The benchmarks measure what they say: the replays retrace the closed loop."""

from __future__ import annotations

import pytest

from sim import Scenario
from sim.studies.bench import bench_dynamic


@pytest.mark.parametrize("variant", ["clearance", "paper"])
def test_the_dynamic_benchmark_replays_the_closed_loop_and_times_every_part(
    scenario2: Scenario, variant: str
) -> None:
    """Both bare loops retrace the closed loop (else it raises); every figure is > 0."""
    result = bench_dynamic(scenario2.with_variant(variant), t_final=2.0, repeats=1)
    assert result["steps"] == 2000
    assert result["contact_steps"] == (341 if variant == "paper" else 0)
    assert set(result["us_per_step"]) == {
        "bare_mj_step",
        "bare_mj_step_compiled",
        "closed_loop",
        "closed_loop_python",
        "control_law",
        "control_law_call",
        "mj_inverse",
        "control_law_batch",
    }
    assert all(v > 0 for v in result["us_per_step"].values())
