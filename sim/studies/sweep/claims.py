"""The paper's claims put to the parameter sweeps: the trend of each measure against its
parameter (`trend`), and the sweeps' JSON summary with a verdict per claim
(`ParamsSummary`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from sim.choices import Array
from sim.integrate.kinematic import split_state
from sim.json_document import INLINE, OMIT_EMPTY, OMIT_NONE, SKIP, named
from sim.outcome import OUTCOMES, REACHED
from sim.scenario import Scenario
from sim.studies.sweep.header import SummaryHeader, summary_header
from sim.studies.sweep.options import SweepOptions
from sim.studies.sweep.params import FailedValue, ParameterSweep, median_rows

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


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, and the swept parameters grouped by the trend of their
    measure, for the scenario's own start (`own`) and pooled over the runs (`pooled`), as
    the summary's `claims` lists it under its kind.

    Attributes:
        kind: "alpha" or "beta": the parameters it is about (the key it is listed under).
        text: The claim (written as `claim`).
        own: Trend -> the parameters whose own-start measure has it.
        pooled: Trend -> the parameters whose pooled measure has it.
    """

    kind: str = field(metadata=SKIP)
    text: str = field(metadata=named("claim"))
    own: dict[str, list[str]]
    pooled: dict[str, list[str]]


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


@dataclass(frozen=True)
class OwnMeasures:
    """What one parameter's sweep measured for the scenario's own start, per value.

    Attributes:
        outcome: The outcome.
        time_to_reach: The time to reach [s]; None where not reached or trapped.
        smallest_W: The smallest avoidance function over the run [m or rad].
        smallest_W_name: Which function that is.
        associated_min_W: A beta's: the smallest W_i of its own function [m or rad];
            left out for an alpha.
        approaches: A beta's: whether the start passes closer to its obstacle than it
            starts and ends (`ParameterSweep.approaching`); left out for an alpha.
    """

    outcome: list[str]
    time_to_reach: list[float | None]
    smallest_W: list[float | None]
    smallest_W_name: list[str]
    associated_min_W: list[float | None] | None = field(default=None, metadata=OMIT_NONE)
    approaches: bool | None = field(default=None, metadata=OMIT_NONE)


@dataclass(frozen=True)
class PooledMeasures:
    """What one parameter's sweep measured over all its runs, per value.

    Attributes:
        runs: Runs per value: the own start and the samples.
        reached: How many reached.
        median_time_to_reach: Their median time to reach (not reached: later than any)
            [s]; None where undefined.
        median_smallest_W: Their median smallest W [m or rad].
        approaching: A beta's: the runs that approach its obstacle; left out for an alpha.
        median_relative_min_W: A beta's: over those, the median of W_i relative to the
            run's own at the nominal beta; left out for an alpha.
    """

    runs: int
    reached: list[int]
    median_time_to_reach: list[float | None]
    median_smallest_W: list[float | None]
    approaching: int | None = field(default=None, metadata=OMIT_NONE)
    median_relative_min_W: list[float | None] | None = field(default=None, metadata=OMIT_NONE)


@dataclass(frozen=True)
class ClaimCheck:
    """One parameter's sweep put to its claim.

    Attributes:
        measure: What the claim is about, in words.
        own: Its trend for the scenario's own start.
        pooled: Its trend pooled over the runs.
    """

    measure: str
    own: Trend
    pooled: Trend


@dataclass(frozen=True)
class SweepSummary:
    """One parameter's sweep, as the summary's `parameters` lists it by name.

    Attributes:
        kind: "alpha" or "beta".
        nominal: The scenario's value.
        values: The values swept.
        own: The measures of the scenario's own start.
        all_runs: The measures over all runs.
        claim: The check of the paper's claim.
    """

    kind: str
    nominal: float
    values: list[float]
    own: OwnMeasures
    all_runs: PooledMeasures
    claim: ClaimCheck


@dataclass(frozen=True)
class SweepStarts:
    """The starts every value of every parameter is run from.

    Attributes:
        own: The scenario's own start, in words.
        samples: Random starts at rest beside it.
        seed: Their seed.
        samples_theta_deg: Their joint angles [deg].
    """

    own: str
    samples: int
    seed: int
    samples_theta_deg: list[list[float]]


@dataclass(frozen=True)
class ParamsSummary:
    """The JSON summary of the parameter sweeps (`params_summary`).

    Attributes:
        header: What ran and how (written in place).
        decades: The sweeps span nominal x 10^[-decades, +decades].
        values_per_parameter: Values per swept parameter.
        starts: The starts they run from.
        parameters: Each parameter's sweep, by name.
        claims: Each claim with a parameter swept, by kind ("beta", "alpha").
        failed_values: The values whose batch raised; left out when none did.
    """

    header: SummaryHeader = field(metadata=INLINE)
    decades: float
    values_per_parameter: int
    starts: SweepStarts
    parameters: dict[str, SweepSummary]
    claims: dict[str, Claim]
    failed_values: list[FailedValue] = field(default_factory=list, metadata=OMIT_EMPTY)


def params_summary(
    scenario: Scenario, sweeps: list[ParameterSweep], starts: Array, options: SweepOptions
) -> ParamsSummary:
    """The JSON summary of the parameter sweeps, with a verdict on each claim."""
    return ParamsSummary(
        header=summary_header(scenario, "params", options.batch_options(scenario)),
        decades=options.decades,
        values_per_parameter=options.values,
        starts=SweepStarts(
            own="the scenario's theta0, omega0 with x1, x2 = FK(theta0)",
            samples=len(starts) - 1,
            seed=options.seed,
            samples_theta_deg=np.degrees(split_state(starts[1:])[1]).round(4).tolist(),
        ),
        parameters={sw.name: _sweep_summary(sw) for sw in sweeps},
        claims={claim.kind: claim for claim in claims(sweeps)},
        failed_values=[e for sw in sweeps for e in sw.errors],
    )


def _floats(a: Array) -> list[float | None]:
    return [None if not np.isfinite(v) else float(v) for v in a]


def _sweep_summary(sw: ParameterSweep) -> SweepSummary:
    """Per-value measures of one parameter sweep, and the check of the paper's claim."""
    ttr = sw.time_to_reach()
    smallest = sw.min_W()
    own, pooled = sw.measure()
    if sw.column is None:
        measure = "time to reach [s] (not reached by t_final: later than any)"
        associated, approaches, approaching, relative = None, None, None, None
    else:
        measure = (
            f"smallest {sw.name} over the run; pooled: median over the runs that approach "
            "the obstacle of it relative to the run's own at the nominal beta"
        )
        near = sw.approaching()
        associated, approaches = _floats(own), bool(near[0])
        approaching, relative = int(near.sum()), _floats(pooled)
    return SweepSummary(
        kind=sw.kind,
        nominal=sw.nominal,
        values=[float(v) for v in sw.values],
        own=OwnMeasures(
            outcome=[OUTCOMES[r.outcome[0]] for r in sw.runs],
            time_to_reach=_floats(ttr[:, 0]),
            smallest_W=_floats(smallest[:, 0]),
            smallest_W_name=[r.names[int(np.argmin(r.min_W[0]))] for r in sw.runs],
            associated_min_W=associated,
            approaches=approaches,
        ),
        all_runs=PooledMeasures(
            runs=len(sw.W0),
            reached=[int(np.sum(r.outcome == REACHED)) for r in sw.runs],
            median_time_to_reach=_floats(median_rows(ttr)),
            median_smallest_W=_floats(median_rows(smallest)),
            approaching=approaching,
            median_relative_min_W=relative,
        ),
        claim=ClaimCheck(measure, *trends(sw)),
    )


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
