"""The paper's claims put to the parameter sweeps: the trend of each measure against its
parameter (`trend`), and the sweeps' JSON summary with a verdict per claim."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from sim.common import Array
from sim.integrate.kinematic import split_state
from sim.outcome import OUTCOMES, REACHED
from sim.scenario import Scenario
from sim.studies.sweep.header import summary_header
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.params import ParameterSweep, median_rows

# A measure that changes by less than this fraction of its size over the whole sweep is
# flat: beta_i then makes no difference worth the name to that clearance.
FLAT = 0.01

TrendName = Literal["increasing", "decreasing", "flat", "mixed", "undetermined"]


@dataclass(frozen=True)
class Trend:
    """How a measure changes as its parameter grows.

    Attributes:
        trend: increasing, decreasing, flat, mixed or undetermined.
        rank_correlation: Spearman's rank correlation, None where undefined.
        last_over_first: The measure at the last value over that at the first, None
            where either is not finite or the first is 0.
    """

    trend: TrendName
    rank_correlation: float | None = None
    last_over_first: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The trend as a claim of the summary lists it."""
        return asdict(self)


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, and the swept parameters grouped by the trend of their
    measure, for the scenario's own start (`own`) and pooled over the runs (`pooled`).

    Attributes:
        kind: "alpha" or "beta": the parameters it is about.
        text: The claim.
        own: Trend -> the parameters whose own-start measure has it.
        pooled: Trend -> the parameters whose pooled measure has it.
    """

    kind: str
    text: str
    own: dict[str, list[str]]
    pooled: dict[str, list[str]]

    def to_json(self) -> dict[str, Any]:
        """The claim as the summary's `claims` lists it."""
        return {"claim": self.text, "own": self.own, "pooled": self.pooled}


def trend(x: Array, y: Array, resolution: float = 0.0) -> Trend:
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
    if y_ok.size < 2:
        return Trend("undetermined")
    finite = y_ok[np.isfinite(y_ok)]
    if finite.size == 0:  # e.g. nothing reached by t_final: no time to compare
        return Trend("undetermined")
    top = float(np.max(np.abs(finite)))
    y_ok = np.where(np.isinf(y_ok), 2 * top + 1, y_ok)
    first, last = y_ok[0], y_ok[-1]
    ratio = None
    if np.isfinite(y[ok][0]) and np.isfinite(y[ok][-1]) and first:
        ratio = round(float(last / first), 4)
    if np.ptp(y_ok) <= FLAT * max(top, 1e-300):
        return Trend("flat", None, ratio)
    eps = max(resolution, 1e-6 * top) * (1 + 1e-9)
    diff = np.diff(y_ok)
    name: TrendName = "mixed"
    if np.all(diff >= -eps):
        name = "increasing"
    elif np.all(diff <= eps):
        name = "decreasing"
    rho = spearmanr(x[ok], y_ok).statistic if y_ok.size >= 3 else np.nan
    return Trend(name, None if np.isnan(rho) else round(float(rho), 4), ratio)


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
                "samples_theta_deg": np.degrees(split_state(starts[1:])[1]).round(4).tolist(),
            },
            "parameters": parameters,
            "claims": {claim.kind: claim.to_json() for claim in claims(sweeps)},
        }
    )
    failed = [
        {"parameter": sw.name, "value": e.value, "error": e.error}
        for sw in sweeps
        for e in sw.errors
    ]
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
        "kind": sw.kind,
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
    own_trend, pooled_trend = trends(sw)
    out["claim"] = {
        "measure": measure,
        "own": own_trend.to_json(),
        "pooled": pooled_trend.to_json(),
    }
    return out


def trends(sw: ParameterSweep) -> tuple[Trend, Trend]:
    """The trend of a sweep's measure for the scenario's own start and pooled over the
    runs (`ParameterSweep.measure`)."""
    resolution = sw.runs[0].options.output_step if sw.column is None else 0.0
    own, pooled = sw.measure()
    return trend(sw.values, own, resolution), trend(sw.values, pooled, resolution)


CLAIMS = (
    ("beta", "larger beta_i, greater repulsion: the smallest W_i grows with beta_i"),
    ("alpha", "larger alpha_j, slower trajectory: the time to reach grows with alpha_j"),
)


def claims(sweeps: list[ParameterSweep]) -> list[Claim]:
    """Which swept parameters bear out the paper's claim for their kind, by trend; a
    claim none of whose parameters was swept is left out."""
    out = []
    for kind, text in CLAIMS:
        chosen = [sw for sw in sweeps if sw.kind == kind]
        if not chosen:
            continue
        by_trend: tuple[dict[str, list[str]], dict[str, list[str]]] = ({}, {})
        for sw in chosen:
            for grouped, found in zip(by_trend, trends(sw), strict=True):
                grouped.setdefault(found.trend, []).append(sw.name)
        out.append(Claim(kind, text, *by_trend))
    return out
