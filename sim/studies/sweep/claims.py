"""The paper's claims put to the parameter sweeps: the trend of each measure against its
parameter (`trend`), and the sweeps' JSON summary with a verdict per claim."""

from __future__ import annotations

from typing import Any

import numpy as np

from sim.common import Array
from sim.integrate.outcomes import REACHED
from sim.outcome import OUTCOMES
from sim.scenario import Scenario
from sim.studies.sweep.header import summary_header
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.params import ParameterSweep, median_rows

# A measure that changes by less than this fraction of its size over the whole sweep is
# flat: beta_i then makes no difference worth the name to that clearance.
FLAT = 0.01


def trend(x: Array, y: Array, resolution: float = 0.0) -> dict[str, Any]:
    """How y changes as x grows: increasing, decreasing, flat, mixed or undetermined.

    +inf (not reached by t_final) counts as later than every time; NaN (trapped) is left
    out. "flat": y spans less than `FLAT` of its largest |y|. Steps back smaller than
    `resolution` (the output grid of a time to reach) or 1e-6 of |y| do not break a
    monotone trend. Spearman's rank correlation (ties averaged) comes with it.

    Args:
        x: Parameter values (v,).
        y: The measure (v,).
        resolution: How finely y is measured [units of y].

    Returns:
        trend, rank_correlation, last_over_first (None where undefined).
    """
    from scipy.stats import spearmanr

    ok = ~np.isnan(y)
    y_ok = y[ok]
    out: dict[str, Any] = {"trend": "undetermined", "rank_correlation": None}
    out["last_over_first"] = None
    if y_ok.size < 2:
        return out
    finite = y_ok[np.isfinite(y_ok)]
    if finite.size == 0:  # e.g. nothing reached by t_final: no time to compare
        return out
    top = float(np.max(np.abs(finite)))
    y_ok = np.where(np.isinf(y_ok), 2 * top + 1, y_ok)
    first, last = y_ok[0], y_ok[-1]
    if np.isfinite(y[ok][0]) and np.isfinite(y[ok][-1]) and first:
        out["last_over_first"] = round(float(last / first), 4)
    if np.ptp(y_ok) <= FLAT * max(top, 1e-300):
        out["trend"] = "flat"
        return out
    eps = max(resolution, 1e-6 * top) * (1 + 1e-9)
    diff = np.diff(y_ok)
    if np.all(diff >= -eps):
        out["trend"] = "increasing"
    elif np.all(diff <= eps):
        out["trend"] = "decreasing"
    else:
        out["trend"] = "mixed"
    rho = spearmanr(x[ok], y_ok).statistic if y_ok.size >= 3 else np.nan
    out["rank_correlation"] = None if np.isnan(rho) else round(float(rho), 4)
    return out


def params_summary(
    scenario: Scenario, sweeps: list[ParameterSweep], starts: Array, options: SweepOptions
) -> dict[str, Any]:
    """The JSON summary of the parameter sweeps, with a verdict on each claim."""
    batch = options.batch_options(scenario)
    parameters = {sw.name: _sweep_summary(sw) for sw in sweeps}
    summary = summary_header(scenario, "params", batch)
    summary.update(
        {
            "decades": options.decades,
            "values_per_parameter": options.values,
            "starts": {
                "own": "the scenario's theta0, omega0 with x1, x2 = FK(theta0)",
                "samples": len(starts) - 1,
                "seed": options.seed,
                "samples_theta_deg": np.degrees(starts[1:, 2:4]).round(4).tolist(),
            },
            "parameters": parameters,
            "claims": _claims(parameters),
        }
    )
    failed = [{"parameter": sw.name, **e} for sw in sweeps for e in sw.errors]
    if failed:  # only then: sweeps whose batches all ran have no such entry
        summary["failed_values"] = failed
    return summary


def _floats(a: Array) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in a]


def _sweep_summary(sw: ParameterSweep) -> dict[str, Any]:
    """Per-value measures of one parameter sweep, and the check of the paper's claim."""
    ttr = sw.time_to_reach()
    smallest = sw.min_W()
    own, pooled = sw.measure()
    out: dict[str, Any] = {
        "kind": "alpha" if sw.column is None else "beta",
        "nominal": sw.nominal,
        "values": [float(v) for v in sw.values],
        "own": {
            "outcome": [OUTCOMES[r.outcome[0]] for r in sw.runs],
            "time_to_reach": _floats(ttr[:, 0]),
            "smallest_W": _floats(smallest[:, 0]),
            "smallest_W_name": [r.names[int(np.argmin(r.min_W[0]))] for r in sw.runs],
        },
        "all_runs": {
            "runs": len(sw.W0),
            "reached": [int(np.sum(r.outcome == REACHED)) for r in sw.runs],
            "median_time_to_reach": _floats(median_rows(ttr)),
            "median_smallest_W": _floats(median_rows(smallest)),
        },
    }
    resolution = sw.runs[0].options.output_step if sw.column is None else 0.0
    if sw.column is None:
        measure = "time to reach [s] (not reached by t_final: later than any)"
    else:
        measure = (
            f"smallest {sw.name} over the run; pooled: median over the runs that approach "
            "the obstacle of it relative to the run's own at the nominal beta"
        )
        out["own"]["associated_min_W"] = _floats(own)
        out["own"]["approaches"] = bool(sw.approaching()[0])
        out["all_runs"]["approaching"] = int(sw.approaching().sum())
        out["all_runs"]["median_relative_min_W"] = _floats(pooled)
    out["claim"] = {
        "measure": measure,
        "own": trend(sw.values, own, resolution),
        "pooled": trend(sw.values, pooled, resolution),
    }
    return out


def _claims(parameters: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Which swept parameters bear out the paper's claim for their kind, by trend."""
    claims: dict[str, Any] = {}
    for kind, text in (
        ("beta", "larger beta_i, greater repulsion: the smallest W_i grows with beta_i"),
        ("alpha", "larger alpha_j, slower trajectory: the time to reach grows with alpha_j"),
    ):
        chosen = {k: v["claim"] for k, v in parameters.items() if v["kind"] == kind}
        if not chosen:
            continue
        claims[kind] = {"claim": text}
        for which in ("own", "pooled"):
            by_trend: dict[str, list[str]] = {}
            for name, claim in chosen.items():
                by_trend.setdefault(claim[which]["trend"], []).append(name)
            claims[kind][which] = by_trend
    return claims
