"""Parameter sweeps: each alpha_j or beta_i in turn set to log-spaced multiples of its
nominal value, the same starts run for each value (`ParameterSweep`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from controller import Gains
from sim.choices import Array, BoolArray
from sim.errors import OptionError
from sim.folders import MODELS_DIR
from sim.integrate.batch import integrate_or_error, states_at_rest
from sim.integrate.batch_result import BatchResult
from sim.integrate.kinematic import split_state
from sim.integrate.options import BatchOptions
from sim.json_document import JsonObject
from sim.outcome import MOVING
from sim.scenario import Scenario, parse_scenario
from sim.studies.parallel import map_ordered
from sim.studies.sweep.domain import initial_state, random_configurations
from sim.studies.sweep.options import Progress, SweepOptions

# A run approaches obstacle i when its smallest W_i is this fraction below its initial W_i.
APPROACH = 1e-3


def alpha_names(scenario: Scenario) -> tuple[str, ...]:
    """alpha1, ..., alphan: the gain of each joint, by the name a sweep gives it."""
    return tuple(f"alpha{k}" for k in range(1, len(scenario.gains.alpha) + 1))


def parameter_names(scenario: Scenario) -> tuple[str, ...]:
    """Sweepable parameters: each joint's alpha and the beta of each avoidance function."""
    return (*alpha_names(scenario), *scenario.betas())


def check_parameters(scenario: Scenario, names: tuple[str, ...]) -> tuple[str, ...]:
    """The parameters to sweep: `names`, or all when empty.

    Raises:
        OptionError: A name is not a parameter of the scenario.
    """
    allowed = parameter_names(scenario)
    for name in names:
        if name not in allowed:
            raise OptionError(
                f"unknown parameter '{name}' for {scenario.name} ({scenario.variant} "
                f"variant); allowed: {', '.join(allowed)}"
            )
    return tuple(dict.fromkeys(names)) if names else allowed


def nominal_value(scenario: Scenario, name: str) -> float:
    """The scenario's value of an alpha or a beta."""
    alphas = alpha_names(scenario)
    if name in alphas:
        return scenario.gains.alpha[alphas.index(name)]
    return float(scenario.betas()[name])


def with_parameter(scenario: Scenario, name: str, value: float) -> Scenario:
    """The scenario with one alpha or beta (of its variant) set to `value`."""
    alphas = alpha_names(scenario)
    if name in alphas:
        alpha = list(scenario.gains.alpha)
        alpha[alphas.index(name)] = value
        return replace(scenario, gains=Gains(tuple(alpha)))
    if scenario.variant == "clearance" and name in dict(scenario.clearance_beta):
        table = dict(scenario.clearance_beta) | {name: value}
        return replace(scenario, clearance_beta=tuple(table.items()))
    table = dict(scenario.beta) | {name: value}
    return replace(scenario, beta=tuple(table.items()))


def parameter_values(nominal: float, options: SweepOptions) -> Array:
    """nominal x 10^e for `values` exponents e evenly spaced in [-decades, decades]."""
    if options.values == 1:
        return np.array([nominal])
    return nominal * np.logspace(-options.decades, options.decades, options.values)


@dataclass(frozen=True)
class FailedValue:
    """A parameter value whose batch of runs raised, as the summary's `failed_values`
    lists it.

    Attributes:
        parameter: The parameter swept.
        value: Its value.
        error: The error, in one line.
    """

    parameter: str
    value: float
    error: str


@dataclass(frozen=True)
class ParameterSweep:
    """Runs of the same starts for each value of one parameter.

    Attributes:
        name: The parameter.
        nominal: Its scenario value.
        values: The values swept (v,).
        runs: One batch per value: the scenario's own start first, then the samples.
        W0: Avoidance functions at each start (runs, k); beta does not change them.
        W_end: Avoidance functions at the end of each run at the nominal value (runs, k).
        column: Index of the associated W_i of a beta, None for an alpha.
        errors: Values whose batch raised; their runs are `failed` at their starts.
    """

    name: str
    nominal: float
    values: Array
    runs: tuple[BatchResult, ...]
    W0: Array
    W_end: Array
    column: int | None
    errors: tuple[FailedValue, ...] = ()

    @property
    def kind(self) -> str:
        """ "alpha" or "beta": which of the law's parameters this sweep varies."""
        return "alpha" if self.column is None else "beta"

    @property
    def nominal_index(self) -> int:
        """The swept value closest to the nominal one."""
        return _closest(self.values, self.nominal)

    def own_outcome(self) -> NDArray[np.int8]:
        """Outcome of the scenario's own start per value (v,)."""
        return np.array([r.outcome[0] for r in self.runs], dtype=np.int8)

    def time_to_reach(self) -> Array:
        """Time to reach per value and run (v, runs); +inf if still moving at t_final,
        NaN if trapped, out of D(V) or failed [s]."""
        ttr = np.array([r.time_to_reach for r in self.runs])
        moving = np.array([r.outcome == MOVING for r in self.runs])
        return np.where(moving, np.inf, ttr)

    def min_W(self, column: int | None = None) -> Array:
        """Smallest W_column (or smallest of all W) over each run (v, runs)."""
        if column is None:
            return np.array([r.min_W.min(axis=1) for r in self.runs])
        return np.array([r.min_W[:, column] for r in self.runs])

    def approaching(self) -> BoolArray:
        """Runs that pass closer to the associated obstacle than they start and end (runs,).

        At the nominal value. A run whose smallest W_i is its initial W_i moves away from
        obstacle i at once, and one whose smallest W_i is its final W_i just settles at the
        target (W_i there is the target's clearance): beta_i cannot show in either, so they
        are no evidence either way.
        """
        if self.column is None:
            return np.ones(len(self.W0), dtype=bool)
        lowest = self.min_W(self.column)[self.nominal_index]
        ends = np.minimum(self.W0[:, self.column], self.W_end[:, self.column])
        return lowest < (1.0 - APPROACH) * ends

    def measure(self) -> tuple[Array, Array]:
        """What the paper's claim is about, for the own start and pooled (v,), (v,).

        alpha: time to reach; pooled: its median over all runs. beta: the smallest
        associated W_i; pooled: the median over the runs that approach obstacle i of that
        W_i relative to the run's own at the nominal beta_i (NaN if no run approaches).
        """
        if self.column is None:
            ttr = self.time_to_reach()
            return ttr[:, 0], median_rows(ttr)
        W = self.min_W(self.column)
        near = self.approaching()
        if not near.any():
            return W[:, 0], np.full(len(W), np.nan)
        relative = W[:, near] / W[self.nominal_index, near]
        return W[:, 0], median_rows(relative)


def parameter_sweeps(
    scenario: Scenario,
    names: tuple[str, ...],
    starts: Array,
    options: SweepOptions,
    progress: Progress | None = None,
    workers: int | None = 1,
    scheduler: str | None = None,
) -> list[ParameterSweep]:
    """Run `starts` (m, 2 + 2 n) once for each value of each parameter in `names`.

    With `workers` other than 1 or a `scheduler`, every (parameter, value) batch is one
    chunk on `map_ordered` (local processes or Dask), all of them at once; the runs are
    the same bit for bit. A value whose batch raises is kept as `failed` runs and listed
    in its sweep's `errors`.
    """
    batch = options.batch_options(scenario)
    values = {name: parameter_values(nominal_value(scenario, name), options) for name in names}
    document, source = scenario.resolved(), str(scenario.source)
    chunks = [
        ValueChunk(document, source, name, float(v), starts, batch)
        for name in names
        for v in values[name]
    ]
    if workers == 1 and scheduler is None:
        parts = [integrate_value(chunk, progress) for chunk in chunks]
    else:
        tick = progress or (lambda _n: None)
        parts = map_ordered(
            integrate_value, chunks, workers, scheduler, lambda _c: tick(len(starts))
        )
    controller = scenario.controller()
    W0 = controller.avoidance_values(*split_state(starts)[:2])
    sweeps, k = [], 0
    for name in names:
        runs, errors = [], []
        for value, part in zip(values[name], parts[k : k + len(values[name])], strict=True):
            if isinstance(part, str):
                errors.append(FailedValue(name, float(value), part))
                part = BatchResult.failed(starts, controller.names, batch)
            runs.append(part)
        k += len(values[name])
        nominal = nominal_value(scenario, name)
        end = runs[_closest(values[name], nominal)].final
        W_end = controller.avoidance_values(*split_state(end)[:2])
        column = None if name in alpha_names(scenario) else controller.names.index(name)
        sweeps.append(
            ParameterSweep(
                name, nominal, values[name], tuple(runs), W0, W_end, column, tuple(errors)
            )
        )
    return sweeps


@dataclass(frozen=True)
class ValueChunk:
    """The starts of one parameter value, as plain data for a worker.

    Attributes:
        document: `Scenario.resolved()`.
        source: Where the scenario came from.
        name: The parameter.
        value: Its value.
        starts: Initial states (m, 2 + 2 n).
        batch: The integrator's options.
    """

    document: JsonObject
    source: str
    name: str
    value: float
    starts: Array
    batch: BatchOptions


def integrate_value(chunk: ValueChunk, progress: Progress | None = None) -> BatchResult | str:
    """The runs of a chunk's starts with its parameter value, or their error in one line."""
    scenario = parse_scenario(chunk.document, MODELS_DIR.parent / chunk.source)
    controller = with_parameter(scenario, chunk.name, chunk.value).controller()
    return integrate_or_error(controller, chunk.starts, chunk.batch, progress)


def _closest(values: Array, nominal: float) -> int:
    """Index of the value closest to `nominal` by ratio."""
    return int(np.argmin(np.abs(np.log(values / nominal))))


def sweep_starts(scenario: Scenario, options: SweepOptions) -> Array:
    """The scenario's own start, then `samples` seeded random states at rest
    (m, 2 + 2 n)."""
    q = random_configurations(scenario, scenario.controller(), options.samples, options.seed)
    return np.concatenate((initial_state(scenario)[None], states_at_rest(scenario.geometry, q)))


def median_rows(a: Array) -> Array:
    """Median of each row over its non-NaN entries (+inf counts); NaN for an empty row."""
    out = np.full(len(a), np.nan)
    for i, row in enumerate(a):
        row = row[~np.isnan(row)]
        if row.size:
            out[i] = np.median(row)
    return out
