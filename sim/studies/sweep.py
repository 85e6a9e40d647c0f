"""Sweeps of the kinematic closed loop: region-of-attraction maps and parameter sweeps.

`python -m sim sweep SCENARIO` integrates many runs at once (`sim.integrate.batch`) and
writes, beside each PNG, a JSON summary:

- the region-of-attraction map: initial configurations at rest, x = (FK(q), q, 0), on a
  grid of cell centres over (theta1, theta2) inside D(V) (and, where there is one, with
  elbow and end-effector inside the rectangle), coloured by outcome and by time to reach.
  theta2 covers (-pi, pi): both branches, elbow up (theta2 < 0) and down (theta2 > 0);
  the singular theta2 = 0 between them is outside D(V);
- parameter sweeps: each alpha_j and each beta_i of the scenario in turn multiplied by
  log-spaced factors 10^[-decades, +decades], all else nominal, for the scenario's own
  initial state (x1, x2 = FK(theta0)) and for a seeded random sample of configurations at
  rest in D(V); against each value, the time to reach and the smallest W. They test the
  paper's claims (section 4): "the larger a control parameter is, the greater is the
  repulsion from the associated obstacle" (the smallest W_i over the run grows with beta_i)
  and "the larger a convergence parameter is, the slower is the trajectory" (the time to
  reach grows with alpha_j).

The outputs depend only on the inputs: no clock or random state other than `--seed`.
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from controller import (
    Gains,
    LyapunovController,
    elbow_position,
    forward_kinematics,
    inverse_kinematics,
)
from sim.cli.args import add_scenario, at_least, positive_float
from sim.common import RENDERS
from sim.errors import SimError
from sim.integrate.batch import (
    OUTCOMES,
    REACHED,
    TRAPPED,
    BatchOptions,
    BatchResult,
    integrate_batch,
    integrate_reference,
    states_at_rest,
)
from sim.integrate.kinematic import DOMAIN_EDGE
from sim.outputs.report import project_path
from sim.scenario import Scenario

Array = NDArray[np.float64]
Progress = Callable[[int], object]


KINDS = ("roa", "params")
ALPHAS = ("alpha1", "alpha2")
# Outcome colours of the maps, in the order of `OUTCOMES`.
COLOURS = ("tab:green", "tab:red", "tab:orange", "tab:purple", "black")
OUTSIDE_COLOUR = "0.92"
# Final configurations of trapped runs closer than this are one trap [rad].
TRAP_RESOLUTION = 1e-2


MAX_DECADES = 6.0  # beyond 10^6 times a parameter the sweep measures only overflow


@dataclass(frozen=True)
class SweepOptions:
    """What a sweep covers and how it is integrated.

    Attributes:
        grid: Cells per axis of the (theta1, theta2) map.
        t_final: End of every run [s]; the scenario's when None.
        tolerance: Distance to the target that counts as reached [m].
        rtol: Relative tolerance of the batched integrator (atol = rtol / 100).
        values: Values per swept parameter.
        decades: The sweep spans nominal x 10^[-decades, +decades].
        samples: Random initial configurations at rest in each parameter sweep.
        seed: Seed of that random sample.
        params: Parameters to sweep ("alpha1", "alpha2" or an avoidance function name
            for its beta); all when empty.
    """

    grid: int = 100
    t_final: float | None = None
    tolerance: float = 0.01
    rtol: float = 1e-5
    values: int = 9
    decades: float = 1.0
    samples: int = 16
    seed: int = 0
    params: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("grid", "values"):
            _require_int(name, getattr(self, name), 1)
        _require_int("samples", self.samples, 0)
        _require_int("seed", self.seed, 0)
        for name in ("tolerance", "rtol", "decades"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise SimError(f"{name} must be a finite number > 0, got {value!r}")
        if self.t_final is not None and not (math.isfinite(self.t_final) and self.t_final > 0):
            raise SimError(f"t_final must be a finite number > 0, got {self.t_final!r}")
        if self.decades > MAX_DECADES:
            raise SimError(f"decades must be at most {MAX_DECADES}, got {self.decades!r}")

    def batch_options(self, scenario: Scenario) -> BatchOptions:
        """Integrator options for runs of `scenario`."""
        t_final = scenario.t_final if self.t_final is None else self.t_final
        return BatchOptions(
            t_final=t_final,
            rtol=self.rtol,
            atol=self.rtol / 100,
            output_step=min(0.05, t_final),
            reach_tolerance=self.tolerance,
        )


def _require_int(name: str, value: int, smallest: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < smallest:
        raise SimError(f"{name} must be an integer >= {smallest}, got {value!r}")


# ---------------------------------------------------------------------------------------
# Initial configurations


def joint_box(scenario: Scenario) -> tuple[tuple[float, float], tuple[float, float]]:
    """Ranges of (theta1, theta2) that can hold configurations inside D(V) [rad].

    With a rectangle at the shoulder's corner the elbow l1 (cos theta1, sin theta1) must
    be in the first quadrant, so 0 < theta1 < pi/2; without one theta1 is free.
    """
    theta1 = (0.0, math.pi / 2) if scenario.rectangle is not None else (-math.pi, math.pi)
    return theta1, (-math.pi, math.pi)


def grid_axes(scenario: Scenario, n: int) -> tuple[Array, Array]:
    """Cell centres of an n x n grid over `joint_box` (theta1, theta2) [rad].

    Cell centres keep the grid off the box's edges, and for even n off theta2 = 0.
    """
    (a1, b1), (a2, b2) = joint_box(scenario)
    k = (np.arange(n) + 0.5) / n
    return a1 + (b1 - a1) * k, a2 + (b2 - a2) * k


def in_domain(scenario: Scenario, controller: LyapunovController, q: Array) -> NDArray[np.bool_]:
    """Which configurations q (m, 2), at rest, are inside D(V) and the rectangle."""
    x = states_at_rest(scenario.geometry, q)
    inside = np.ones(len(q), dtype=bool)
    if controller.names:
        with np.errstate(divide="ignore", invalid="ignore"):
            W = controller.avoidance_values(x[:, 0:2], x[:, 2:4])
        inside &= np.all(W > DOMAIN_EDGE, axis=1)
    if scenario.rectangle is not None:
        a, b = scenario.rectangle.a, scenario.rectangle.b
        for point in (x[:, 0:2], elbow_position(scenario.geometry, q)):
            inside &= (point[:, 0] > 0) & (point[:, 0] < a) & (point[:, 1] > 0)
            inside &= point[:, 1] < b
    return inside


def random_configurations(
    scenario: Scenario, controller: LyapunovController, count: int, seed: int
) -> Array:
    """`count` configurations (count, 2) uniform over `joint_box` within the domain [rad].

    Drawn in rounds of 4 count + 64 candidates by rejection, from one seeded generator, so
    the same seed gives the same configurations.

    Raises:
        SimError: The domain is too small to find them (under 1 in 10^4 of the box).
    """
    rng = np.random.default_rng(seed)
    (a1, b1), (a2, b2) = joint_box(scenario)
    found: list[Array] = []
    total, drawn = 0, 0
    while total < count:
        m = 4 * count + 64
        q = np.column_stack((rng.uniform(a1, b1, m), rng.uniform(a2, b2, m)))
        q = q[in_domain(scenario, controller, q)]
        found.append(q)
        total += len(q)
        drawn += m
        if drawn > 10_000 * (count + 1) and total < count:
            raise SimError(f"{scenario.name}: D(V) is too small to sample {count} states")
    return np.concatenate(found)[:count] if found else np.zeros((0, 2))


def initial_state(scenario: Scenario) -> Array:
    """The scenario's own initial state with x1, x2 = FK(theta0) (6,)."""
    return scenario.initial_state(fk_start=True)


def target_configurations(scenario: Scenario) -> Array:
    """Both inverse-kinematics solutions (theta1, theta2) of the target (2, 2) [rad]."""
    return inverse_kinematics(scenario.geometry, np.array((scenario.target.x, scenario.target.y)))


# ---------------------------------------------------------------------------------------
# Region-of-attraction map


@dataclass(frozen=True)
class RoaMap:
    """Outcomes of runs from rest on a grid of configurations.

    Attributes:
        scenario: What was run.
        theta1: Grid axis (n1,) [rad].
        theta2: Grid axis (n2,) [rad].
        inside: Which cells are inside the domain (n1, n2).
        result: The runs of the inside cells, in row-major (theta1, theta2) order.
        own: The run of the scenario's own initial state.
    """

    scenario: Scenario
    theta1: Array
    theta2: Array
    inside: NDArray[np.bool_]
    result: BatchResult
    own: BatchResult

    def outcome_grid(self) -> NDArray[np.int8]:
        """Outcome index per cell (n1, n2); -1 outside the domain."""
        grid = np.full(self.inside.shape, -1, dtype=np.int8)
        grid[self.inside] = self.result.outcome
        return grid

    def time_grid(self) -> Array:
        """Time to reach per cell (n1, n2); NaN where not reached or outside [s]."""
        grid = np.full(self.inside.shape, np.nan)
        grid[self.inside] = self.result.time_to_reach
        return grid

    def configurations(self) -> Array:
        """Configurations of the inside cells (m, 2), in the order of `result` [rad]."""
        T1, T2 = np.meshgrid(self.theta1, self.theta2, indexing="ij")
        return np.column_stack((T1[self.inside], T2[self.inside]))


def roa_grid(scenario: Scenario, grid: int) -> tuple[Array, Array, NDArray[np.bool_]]:
    """The map's axes theta1 (n,), theta2 (n,) [rad] and which cells are inside (n, n)."""
    theta1, theta2 = grid_axes(scenario, grid)
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    q = np.column_stack((T1.ravel(), T2.ravel()))
    return theta1, theta2, in_domain(scenario, scenario.controller(), q).reshape(T1.shape)


def roa_map(scenario: Scenario, options: SweepOptions, progress: Progress | None = None) -> RoaMap:
    """Integrate from rest at every grid cell inside the domain, and the scenario's start.

    Args:
        scenario: The scenario (its variant decides the domain).
        options: Grid size, end time, tolerances.
        progress: Called with the number of runs just finished.

    Returns:
        The map.
    """
    controller = scenario.controller()
    theta1, theta2, inside = roa_grid(scenario, options.grid)
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    x0 = states_at_rest(scenario.geometry, np.column_stack((T1[inside], T2[inside])))
    batch = options.batch_options(scenario)
    result = integrate_batch(controller, x0, batch, progress)
    own = integrate_batch(controller, initial_state(scenario)[None], batch, progress)
    return RoaMap(scenario, theta1, theta2, inside, result, own)


def trap_sites(result: BatchResult, controller: LyapunovController) -> list[dict[str, Any]]:
    """Distinct final configurations of the trapped runs, most frequent first.

    Final configurations in one cell of a `TRAP_RESOLUTION` grid are one trap. Each gets
    its count, mean angles, end-effector position, distance to the target and its
    smallest avoidance function at the end (the obstacle it is stuck against).
    """
    trapped = np.flatnonzero(result.outcome == TRAPPED)
    if trapped.size == 0:
        return []
    keys = np.round(result.final[trapped, 2:4] / TRAP_RESOLUTION).astype(np.int64)
    _, label, count = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    sites = []
    for site in np.argsort(-count, kind="stable"):
        members = trapped[label.ravel() == site]
        x = result.final[members].mean(axis=0)
        W = controller.avoidance_values(x[0:2], x[2:4]) if result.names else np.zeros(0)
        closest = np.argsort(W, kind="stable")[:3]
        sites.append(
            {
                "count": int(count[site]),
                "theta_deg": np.degrees(x[2:4]).round(3).tolist(),
                "ee": x[0:2].round(4).tolist(),
                "distance": round(float(result.distance[members].mean()), 4),
                "smallest_W_there": {result.names[i]: round(float(W[i]), 5) for i in closest},
            }
        )
    return sites


def _outcome_counts(outcome: NDArray[np.int8]) -> dict[str, int]:
    return {name: int(np.sum(outcome == i)) for i, name in enumerate(OUTCOMES)}


def _stats(values: Array) -> dict[str, float] | None:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    return {
        "min": round(float(finite.min()), 6),
        "median": round(float(np.median(finite)), 6),
        "max": round(float(finite.max()), 6),
    }


def _run_summary(result: BatchResult, i: int) -> dict[str, Any]:
    """One run's outcome, time to reach, end and smallest W."""
    ttr = result.time_to_reach[i]
    k = int(np.argmin(result.min_W[i])) if result.names else -1
    return {
        "outcome": OUTCOMES[result.outcome[i]],
        "time_to_reach": None if np.isnan(ttr) else round(float(ttr), 6),
        "t_end": round(float(result.t_end[i]), 6),
        "final_theta_deg": np.degrees(result.final[i, 2:4]).round(4).tolist(),
        "final_distance": float(result.distance[i]),
        "smallest_W": None if k < 0 else {result.names[k]: float(result.min_W[i, k])},
    }


def _header(scenario: Scenario, kind: str, batch: BatchOptions) -> dict[str, Any]:
    from sim.outputs.report import versions

    return {
        "kind": kind,
        "scenario": scenario.name,
        "source": project_path(scenario.source),
        "avoidance": scenario.variant,
        "target": [scenario.target.x, scenario.target.y],
        "gains": [scenario.gains.alpha1, scenario.gains.alpha2],
        "beta": scenario.betas(),
        "t_final": batch.t_final,
        "solver": {"method": batch.method, "rtol": batch.rtol, "atol": batch.atol},
        "criteria": {
            "reach_tolerance": batch.reach_tolerance,
            "rest_speed": batch.rest_speed,
            "rest_angle": batch.rest_angle,
            "judged": "slow: |w_j| < rest_speed; reached: within reach_tolerance, slow, "
            "H = dG/dq positive definite and p - J H^-1 G within reach_tolerance; trapped: "
            "outside, slow, H positive definite, |H^-1 G| < rest_angle; else moving",
            "V_settle": batch.V_settle,
            "output_step": batch.output_step,
        },
        "versions": versions(),
    }


def roa_summary(m: RoaMap) -> dict[str, Any]:
    """The JSON summary of a map: counts per outcome and branch, traps, the grid itself."""
    r, grid = m.result, m.outcome_grid()
    q = m.configurations()
    letters = "RTMLF"
    rows = ["".join("." if v < 0 else letters[v] for v in row) for row in grid]
    summary = _header(m.scenario, "roa", r.options)
    summary.update(
        {
            "grid": {
                "theta1_deg": np.degrees([m.theta1[0], m.theta1[-1]]).round(6).tolist(),
                "theta2_deg": np.degrees([m.theta2[0], m.theta2[-1]]).round(6).tolist(),
                "cells": list(grid.shape),
                "inside": int(m.inside.sum()),
                "points": "cell centres, at rest: x = (FK(q), q, 0, 0)",
            },
            "counts": r.counts(),
            "branches": {
                "theta2 < 0 (elbow up)": _outcome_counts(r.outcome[q[:, 1] < 0]),
                "theta2 > 0 (elbow down)": _outcome_counts(r.outcome[q[:, 1] > 0]),
            },
            "time_to_reach": _stats(r.time_to_reach),
            "settled_early": int(r.settled.sum()),
            "traps": trap_sites(r, m.scenario.controller()),
            "left_domain_by_W": _left_by_W(r),
            "initial_state": {
                "theta_deg": np.degrees(m.scenario.theta0).round(6).tolist(),
                "omega_deg": np.degrees(m.scenario.omega0).round(6).tolist(),
                "ee": "FK(theta)",
                **_run_summary(m.own, 0),
            },
            "outcome_grid": {
                "legend": dict(zip(letters, OUTCOMES, strict=True)) | {".": "outside D(V)"},
                "rows": "theta1 ascending (one row each); columns: theta2 ascending",
                "cells": rows,
            },
        }
    )
    return summary


def _left_by_W(r: BatchResult) -> dict[str, int]:
    left = np.flatnonzero(r.outcome == OUTCOMES.index("left_domain"))
    names = [r.names[int(np.argmin(r.min_W[i]))] for i in left]
    return {name: names.count(name) for name in sorted(set(names))}


# ---------------------------------------------------------------------------------------
# Parameter sweeps


def parameter_names(scenario: Scenario) -> tuple[str, ...]:
    """Sweepable parameters: alpha1, alpha2 and the beta of each avoidance function."""
    return (*ALPHAS, *scenario.betas())


def check_parameters(scenario: Scenario, names: tuple[str, ...]) -> tuple[str, ...]:
    """The parameters to sweep: `names`, or all when empty.

    Raises:
        SimError: A name is not a parameter of the scenario.
    """
    allowed = parameter_names(scenario)
    for name in names:
        if name not in allowed:
            raise SimError(
                f"unknown parameter '{name}' for {scenario.name} ({scenario.variant} "
                f"variant); allowed: {', '.join(allowed)}"
            )
    return tuple(dict.fromkeys(names)) if names else allowed


def nominal_value(scenario: Scenario, name: str) -> float:
    """The scenario's value of an alpha or a beta."""
    if name in ALPHAS:
        return float(getattr(scenario.gains, name))
    return float(scenario.betas()[name])


def with_parameter(scenario: Scenario, name: str, value: float) -> Scenario:
    """The scenario with one alpha or beta (of its variant) set to `value`."""
    if name in ALPHAS:
        gains = {"alpha1": scenario.gains.alpha1, "alpha2": scenario.gains.alpha2}
        gains[name] = value
        return replace(scenario, gains=Gains(**gains))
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
    """

    name: str
    nominal: float
    values: Array
    runs: tuple[BatchResult, ...]
    W0: Array
    W_end: Array
    column: int | None

    @property
    def nominal_index(self) -> int:
        """The swept value closest to the nominal one."""
        return int(np.argmin(np.abs(np.log(self.values / self.nominal))))

    def own_outcome(self) -> NDArray[np.int8]:
        """Outcome of the scenario's own start per value (v,)."""
        return np.array([r.outcome[0] for r in self.runs], dtype=np.int8)

    def time_to_reach(self) -> Array:
        """Time to reach per value and run (v, runs); +inf if still moving at t_final,
        NaN if trapped, out of D(V) or failed [s]."""
        ttr = np.array([r.time_to_reach for r in self.runs])
        moving = np.array([r.outcome == OUTCOMES.index("moving") for r in self.runs])
        return np.where(moving, np.inf, ttr)

    def min_W(self, column: int | None = None) -> Array:
        """Smallest W_column (or smallest of all W) over each run (v, runs)."""
        if column is None:
            return np.array([r.min_W.min(axis=1) for r in self.runs])
        return np.array([r.min_W[:, column] for r in self.runs])

    def approaching(self) -> NDArray[np.bool_]:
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
            return ttr[:, 0], _median_rows(ttr)
        W = self.min_W(self.column)
        near = self.approaching()
        if not near.any():
            return W[:, 0], np.full(len(W), np.nan)
        relative = W[:, near] / W[self.nominal_index, near]
        return W[:, 0], _median_rows(relative)


# A run approaches obstacle i when its smallest W_i is this fraction below its initial W_i.
APPROACH = 1e-3


def parameter_sweep(
    scenario: Scenario,
    name: str,
    starts: Array,
    options: SweepOptions,
    progress: Progress | None = None,
) -> ParameterSweep:
    """Run `starts` (m, 6) once for each value of parameter `name`."""
    nominal = nominal_value(scenario, name)
    values = parameter_values(nominal, options)
    batch = options.batch_options(scenario)
    runs = tuple(
        integrate_batch(
            with_parameter(scenario, name, float(v)).controller(), starts, batch, progress
        )
        for v in values
    )
    controller = scenario.controller()
    W0 = controller.avoidance_values(starts[:, 0:2], starts[:, 2:4])
    end = runs[int(np.argmin(np.abs(np.log(values / nominal))))].final
    W_end = controller.avoidance_values(end[:, 0:2], end[:, 2:4])
    column = None if name in ALPHAS else controller.names.index(name)
    return ParameterSweep(name, nominal, values, runs, W0, W_end, column)


def sweep_starts(scenario: Scenario, options: SweepOptions) -> Array:
    """The scenario's own start, then `samples` seeded random states at rest (m, 6)."""
    q = random_configurations(scenario, scenario.controller(), options.samples, options.seed)
    return np.concatenate((initial_state(scenario)[None], states_at_rest(scenario.geometry, q)))


def _median_rows(a: Array) -> Array:
    """Median of each row over its non-NaN entries (+inf counts); NaN for an empty row."""
    out = np.full(len(a), np.nan)
    for i, row in enumerate(a):
        row = row[~np.isnan(row)]
        if row.size:
            out[i] = np.median(row)
    return out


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
            "median_time_to_reach": _floats(_median_rows(ttr)),
            "median_smallest_W": _floats(_median_rows(smallest)),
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


def params_summary(
    scenario: Scenario, sweeps: list[ParameterSweep], starts: Array, options: SweepOptions
) -> dict[str, Any]:
    """The JSON summary of the parameter sweeps, with a verdict on each claim."""
    batch = options.batch_options(scenario)
    parameters = {sw.name: _sweep_summary(sw) for sw in sweeps}
    summary = _header(scenario, "params", batch)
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
    return summary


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


# ---------------------------------------------------------------------------------------
# Figures


def roa_figure(m: RoaMap) -> Any:
    """Outcome and time-to-reach maps over (theta1, theta2), and the workspace view."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    from sim.outputs.figure import draw_workspace

    s = m.scenario
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.6), layout="constrained")
    extent = (*np.degrees(_edges(m.theta2)), *np.degrees(_edges(m.theta1)))
    grid = m.outcome_grid().astype(float) + 1  # 0 outside, 1 + outcome inside
    cmap = ListedColormap([OUTSIDE_COLOUR, *COLOURS])
    ax = axes[0]
    ax.imshow(
        grid,
        origin="lower",
        extent=extent,
        cmap=cmap,
        vmin=-0.5,
        vmax=len(COLOURS) + 0.5,
        aspect="auto",
        interpolation="nearest",
    )
    counts = m.result.counts()
    handles = [
        Patch(color=c, label=f"{o} ({counts[o]})")
        for o, c in zip(OUTCOMES, COLOURS, strict=True)
        if counts[o]
    ]
    handles.append(Patch(color=OUTSIDE_COLOUR, label="outside D(V)"))
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    ax.set_title(f"outcome at t = {m.result.options.t_final:g} s, from rest")
    ax = axes[1]
    times = np.ma.masked_invalid(m.time_grid())
    ax.imshow(
        np.where(m.inside, 1.0, np.nan),
        origin="lower",
        extent=extent,
        cmap="Greys",
        vmin=0,
        vmax=4,
        aspect="auto",
        interpolation="nearest",
    )
    image = ax.imshow(
        times,
        origin="lower",
        extent=extent,
        cmap="viridis",
        aspect="auto",
        interpolation="nearest",
    )
    fig.colorbar(
        image, ax=ax, label=f"time to reach within {m.result.options.reach_tolerance:g} m [s]"
    )
    ax.set_title("time to reach (grey: not reached)")
    for ax in axes[:2]:
        _mark_states(ax, s)
        ax.axvline(0.0, color="k", lw=0.6, ls=":")
        ax.set_xlabel("theta2 [deg]   (< 0: elbow up, > 0: elbow down)")
        ax.set_ylabel("theta1 [deg]")
    _workspace_panel(axes[2], m)
    draw_workspace(axes[2], s)
    legend = axes[2].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7)
    for handle in legend.legend_handles:
        if hasattr(handle, "set_sizes"):  # the scatter dots, too small to see at size 4
            handle.set_sizes([16.0])
    fig.suptitle(
        f"{s.name} ({s.variant} avoidance): region of attraction, {m.inside.sum()} "
        f"initial configurations at rest"
    )
    return fig


def _edges(centres: Array) -> tuple[float, float]:
    half = 0.5 * (centres[1] - centres[0]) if len(centres) > 1 else 0.5
    return float(centres[0] - half), float(centres[-1] + half)


def _mark_states(ax: Any, s: Scenario) -> None:
    q0 = np.degrees(s.theta0)
    ax.plot(q0[1], q0[0], "*", ms=16, mfc="white", mec="k", label="scenario initial state")
    for i, q in enumerate(np.degrees(target_configurations(s))):
        ax.plot(
            q[1],
            q[0],
            "P",
            ms=10,
            mfc="tab:green",
            mec="k",
            label="target configurations" if i == 0 else None,
        )


def _workspace_panel(ax: Any, m: RoaMap) -> None:
    """Initial end-effector positions by outcome; trapped arms drawn where they stop."""
    s, r = m.scenario, m.result
    q = m.configurations()
    ee = forward_kinematics(s.geometry, q)
    for i, (name, colour) in enumerate(zip(OUTCOMES, COLOURS, strict=True)):
        sel = r.outcome == i
        if sel.any():
            ax.scatter(
                ee[sel, 0],
                ee[sel, 1],
                s=4,
                color=colour,
                alpha=0.5,
                lw=0,
                label=f"start of {name}",
            )
    for k, site in enumerate(trap_sites(r, s.controller())[:5]):
        qt = np.radians(site["theta_deg"])
        elbow = elbow_position(s.geometry, qt)
        tip = forward_kinematics(s.geometry, qt)
        ax.plot(
            [0, elbow[0], tip[0]],
            [0, elbow[1], tip[1]],
            "-o",
            color="darkred",
            lw=2,
            ms=4,
            label=f"trapped here ({site['count']})" if k == 0 else None,
        )
    ax.set_title("initial end-effector positions; trapped arms")


def params_figure(scenario: Scenario, sweeps: list[ParameterSweep]) -> Any:
    """Time to reach and smallest clearance against each alpha and each beta.

    Solid: the scenario's own start; dashed: the median over all runs (alpha) or over the
    runs that approach the obstacle (beta), relative clearances to the nominal value;
    crosses: values where the own start is trapped.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5), layout="constrained")
    colours = plt.get_cmap("tab20")
    t_final = sweeps[0].runs[0].options.t_final if sweeps else 0.0
    for k, sw in enumerate(sweeps):
        factor = sw.values / sw.nominal
        style = {"color": colours(k % 20), "marker": "o", "ms": 3.5, "lw": 1.4}
        own, pooled = sw.measure()
        trapped = sw.own_outcome() == TRAPPED
        ttr = _shown(sw.time_to_reach()[:, 0], t_final)
        if sw.column is None:
            axes[0, 0].plot(factor, ttr, label=sw.name, **style)
            axes[0, 0].plot(factor, _shown(pooled, t_final), ls="--", **style)
            _crosses(axes[0, 0], factor[trapped], t_final, style["color"])
            axes[0, 1].plot(factor, sw.min_W()[:, 0], label=sw.name, **style)
            continue
        i = sw.nominal_index
        if sw.approaching()[0]:
            axes[1, 0].plot(factor, own / own[i], label=sw.name, **style)
            _crosses(axes[1, 0], factor[trapped], (own / own[i])[trapped], style["color"])
        if np.isfinite(pooled[i]):
            axes[1, 0].plot(factor, pooled, ls="--", **style)
        axes[1, 1].plot(factor, ttr, label=sw.name, **style)
        _crosses(axes[1, 1], factor[trapped], t_final, style["color"])
    titles = (
        ("time to reach vs alpha_j: larger alpha slower?", "time to reach [s]"),
        ("smallest W_i over the run vs alpha_j (own start)", "smallest W_i [m or rad]"),
        (
            "smallest associated W_i vs beta_i: larger beta more repulsion?",
            "min W_i / min W_i at the nominal beta_i",
        ),
        ("time to reach vs beta_i (own start)", "time to reach [s]"),
    )
    for ax, (title, ylabel) in zip(axes.ravel(), titles, strict=True):
        ax.set_xscale("log")
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.set_xlabel("value / nominal value")
        ax.axvline(1.0, color="0.5", lw=0.8, ls=":")
        ax.grid(alpha=0.3, which="both")
        if any(not line.get_label().startswith("_") for line in ax.lines):
            ax.legend(fontsize=7, ncol=2)
    for ax in (axes[0, 0], axes[1, 1]):
        ax.set_ylim(0.0, 1.08 * t_final)
        ax.axhline(t_final, color="tab:red", lw=0.8, ls=":")
        note = " t_final: not reached by then (x: own start trapped)"
        ax.text(ax.get_xlim()[0], t_final, note, color="tab:red", va="bottom", fontsize=7)
    axes[1, 0].text(
        0.01, 0.99, " x: own start trapped", transform=axes[1, 0].transAxes, va="top", fontsize=7
    )
    axes[0, 1].set_yscale("log")
    axes[1, 0].set_yscale("log")
    fig.suptitle(
        f"{scenario.name} ({scenario.variant} avoidance): parameter sweeps. Solid: own start "
        "(x1, x2 = FK(theta0)); dashed: median over the sampled starts"
    )
    return fig


def _crosses(ax: Any, x: Array, y: Array | float, colour: Any) -> None:
    """Mark values where the own start is trapped."""
    if len(x):
        ax.plot(x, np.broadcast_to(y, x.shape), "x", ms=9, mew=2, color=colour)


def _shown(ttr: Array, t_final: float) -> Array:
    """Times to reach for a plot: not reached by t_final drawn at t_final."""
    return np.where(np.isinf(ttr), t_final, ttr)


# ---------------------------------------------------------------------------------------
# Benchmark


def bench_sweep(
    scenario: Scenario,
    points: int = 10_000,
    sample: int = 200,
    seed: int = 0,
    options: SweepOptions | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Time a batched map of `points` states at rest against per-trajectory LSODA runs.

    The map's grid is the smallest n x n whose inside cells number at least `points`;
    `points` of them, evenly spread, are integrated by `integrate_batch` (wall clock,
    peak resident memory of the process after it). A seeded sample of `sample` of those
    is then run one by one by `integrate_reference` (solve_ivp LSODA, rtol 1e-10,
    atol 1e-12, terminal event at W_i = DOMAIN_EDGE), and by the batch again on its own.

    Returns:
        Timings [s], per-trajectory costs [ms], speed-ups, outcome agreement and memory.
    """
    opts = options or SweepOptions()
    batch = opts.batch_options(scenario)
    controller = scenario.controller()
    q = _bench_configurations(scenario, controller, points)
    x0 = states_at_rest(scenario.geometry, q)
    with _bar(len(x0), "batched map", progress) as bar:
        start = time.perf_counter()
        mapped = integrate_batch(controller, x0, batch, bar)
        map_wall = time.perf_counter() - start
    peak_rss = _peak_rss_bytes()
    pick = np.sort(
        np.random.default_rng(seed).choice(len(x0), size=min(sample, len(x0)), replace=False)
    )
    with _bar(len(pick), "per-trajectory LSODA", progress) as bar:
        start = time.perf_counter()
        reference = integrate_reference(controller, x0[pick], batch, bar)
        ref_wall = time.perf_counter() - start
    start = time.perf_counter()
    again = integrate_batch(controller, x0[pick], replace(batch, settle=False))
    sample_wall = time.perf_counter() - start
    agree = mapped.outcome[pick] == reference.outcome
    both = np.isfinite(mapped.time_to_reach[pick]) & np.isfinite(reference.time_to_reach)
    ttr_diff = np.abs(mapped.time_to_reach[pick] - reference.time_to_reach)[both]
    final_diff = np.abs(again.final - reference.final).max(axis=1)
    per_map = map_wall / len(x0)
    per_ref = ref_wall / len(pick)
    return {
        "scenario": scenario.name,
        "avoidance": scenario.variant,
        "t_final": batch.t_final,
        "batched": {
            "method": batch.method,
            "rtol": batch.rtol,
            "atol": batch.atol,
            "settle": batch.settle,
        },
        "reference": {"method": "LSODA", "rtol": 1e-10, "atol": 1e-12},
        "map": {
            "points": len(x0),
            "wall_s": round(map_wall, 3),
            "per_trajectory_ms": round(1e3 * per_map, 4),
            "counts": mapped.counts(),
            "steps_mean": round(float(mapped.steps.mean()), 1),
            "peak_rss_MiB": round(peak_rss / 2**20, 1),
        },
        "sample": {
            "points": len(pick),
            "seed": seed,
            "reference_wall_s": round(ref_wall, 3),
            "reference_per_trajectory_ms": round(1e3 * per_ref, 3),
            "batched_alone_wall_s": round(sample_wall, 3),
            "reference_counts": reference.counts(),
            "outcome_agreement": round(float(agree.mean()), 4),
            "disagreements": [
                {
                    "theta_deg": np.degrees(q[pick[i]]).round(4).tolist(),
                    "batched": OUTCOMES[mapped.outcome[pick[i]]],
                    "reference": OUTCOMES[reference.outcome[i]],
                }
                for i in np.flatnonzero(~agree)
            ],
            "time_to_reach_max_diff_s": round(float(ttr_diff.max()), 4) if ttr_diff.size else None,
            "final_state_max_diff": float(final_diff.max()),
            "final_state_median_diff": float(np.median(final_diff)),
        },
        "speedup_per_trajectory": round(per_ref / per_map, 1),
        "speedup_sample_alone": round(ref_wall / sample_wall, 1),
        "machine": {"cpus": _cpus(), "load_1min": round(_load(), 2)},
    }


def _bench_configurations(
    scenario: Scenario, controller: LyapunovController, points: int
) -> Array:
    """`points` inside cells, evenly spread, of the smallest square grid with enough."""
    n = max(2, math.ceil(math.sqrt(points)))
    while True:
        t1, t2 = grid_axes(scenario, n)
        T1, T2 = np.meshgrid(t1, t2, indexing="ij")
        q = np.column_stack((T1.ravel(), T2.ravel()))
        q = q[in_domain(scenario, controller, q)]
        if len(q) >= points:
            keep = np.unique(np.round(np.linspace(0, len(q) - 1, points)).astype(int))
            return q[keep]
        n = max(n + 1, math.ceil(n * math.sqrt(points / max(len(q), 1))))


def _peak_rss_bytes() -> int:
    """Peak resident set size of this process so far (Linux reports KiB)."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return int(peak) * (1 if sys.platform == "darwin" else 1024)


def _cpus() -> int:
    import os

    return (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    )


def _load() -> float:
    import os

    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


@contextmanager
def _bar(total: int, label: str, enabled: bool = True) -> Iterator[Progress]:
    """A tqdm progress bar on stderr (off when stderr is not a terminal)."""
    from tqdm import tqdm

    bar = tqdm(
        total=total,
        desc=label,
        unit="run",
        disable=None if enabled else True,
        file=sys.stderr,
        leave=False,
    )
    try:
        yield bar.update
    finally:
        bar.close()


# ---------------------------------------------------------------------------------------
# Command line


def add_parser(subparsers: Any) -> None:
    """Add the `sweep` sub-command to the CLI's sub-parsers."""
    p = subparsers.add_parser(
        "sweep",
        help="region-of-attraction map and parameter sweeps (PNG + JSON)",
        description="Batched kinematic runs: a region-of-attraction map over (theta1, "
        "theta2) and sweeps of each alpha and beta. Writes SWEEP-roa.png/.json and "
        "SWEEP-params.png/.json in --out.",
    )
    add_scenario(p)
    p.add_argument("--only", choices=KINDS, help="only the map (roa) or only the sweeps (params)")
    p.add_argument(
        "--grid",
        type=at_least(1),
        default=SweepOptions.grid,
        help=f"cells per axis of the map (default {SweepOptions.grid})",
    )
    p.add_argument(
        "--t-final", type=positive_float, help="end of each run [s] (default: the scenario's)"
    )
    p.add_argument(
        "--tolerance",
        type=positive_float,
        default=SweepOptions.tolerance,
        help="distance that counts as reached [m] (default 0.01)",
    )
    p.add_argument(
        "--rtol",
        type=positive_float,
        default=SweepOptions.rtol,
        help=f"relative tolerance of the integrator (default {SweepOptions.rtol:g})",
    )
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME",
        help="parameter to sweep (alpha1, alpha2 or an avoidance function name for "
        "its beta); repeat for more; default all",
    )
    p.add_argument(
        "--values",
        type=at_least(1),
        default=SweepOptions.values,
        help=f"values per parameter (default {SweepOptions.values})",
    )
    p.add_argument(
        "--decades",
        type=positive_float,
        default=SweepOptions.decades,
        help="sweep nominal x 10^[-D, D] (default 1)",
    )
    p.add_argument(
        "--samples",
        type=at_least(0),
        default=SweepOptions.samples,
        help=f"random initial states per parameter value (default {SweepOptions.samples})",
    )
    p.add_argument(
        "--seed",
        type=at_least(0),
        default=SweepOptions.seed,
        help="seed of the random initial states (default 0)",
    )
    p.add_argument("--out", type=Path, help="output folder (default renders/)")
    p.add_argument(
        "--bench",
        action="store_true",
        help="instead: time a batched map against per-trajectory solve_ivp runs",
    )
    p.add_argument(
        "--bench-points",
        type=at_least(1),
        default=10_000,
        help="states in the benchmark map (default 10000)",
    )
    p.add_argument(
        "--bench-sample",
        type=at_least(1),
        default=200,
        help="states run one by one for the reference (default 200)",
    )


def _outputs(folder: Path, stem: str, kinds: tuple[str, ...]) -> dict[str, tuple[Path, Path]]:
    return {k: (folder / f"{stem}-{k}.png", folder / f"{stem}-{k}.json") for k in kinds}


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run `python -m sim sweep`; returns the exit code."""
    from sim.outputs.figure import save_figure
    from sim.outputs.report import check_writable, write_json
    from sim.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.avoidance:
        scenario = scenario.with_variant(args.avoidance)
    options = SweepOptions(
        grid=args.grid,
        t_final=args.t_final,
        tolerance=args.tolerance,
        rtol=args.rtol,
        values=args.values,
        decades=args.decades,
        samples=args.samples,
        seed=args.seed,
        params=tuple(args.param),
    )
    params = check_parameters(scenario, options.params)
    folder = args.out if args.out is not None else RENDERS
    stem = f"sweep-{scenario.name}" + (
        "" if scenario.variant == "paper" else f"-{scenario.variant}"
    )
    if args.bench:
        path = folder / f"{stem}-bench.json"
        check_writable(path)
        report = bench_sweep(scenario, args.bench_points, args.bench_sample, args.seed, options)
        write_json(path, report)
        print(_bench_line(report))
        print(f"{path}: benchmark report")
        return 0
    kinds = (args.only,) if args.only else KINDS
    outputs = _outputs(folder, stem, kinds)
    for png, js in outputs.values():
        check_writable(png)
        check_writable(js)
    if "roa" in outputs:
        inside = int(roa_grid(scenario, options.grid)[2].sum())
        with _bar(inside + 1, f"{scenario.name} map") as bar:
            m = roa_map(scenario, options, bar)
        png, js = outputs["roa"]
        summary = roa_summary(m)
        write_json(js, summary)
        save_figure(roa_figure(m), png)
        print(_roa_line(summary))
        print(f"{png}, {js.name}: region-of-attraction map")
    if "params" in outputs:
        starts = sweep_starts(scenario, options)
        total = len(params) * options.values * len(starts)
        with _bar(total, f"{scenario.name} sweeps") as bar:
            sweeps = [parameter_sweep(scenario, p, starts, options, bar) for p in params]
        png, js = outputs["params"]
        summary = params_summary(scenario, sweeps, starts, options)
        write_json(js, summary)
        save_figure(params_figure(scenario, sweeps), png)
        print(_params_line(summary))
        print(f"{png}, {js.name}: parameter sweeps")
    return 0


def _roa_line(s: dict[str, Any]) -> str:
    counts = ", ".join(f"{k} {v}" for k, v in s["counts"].items() if v)
    traps = "; ".join(
        f"{t['count']} at theta {t['theta_deg']} deg, ee {t['ee']}, {t['distance']:.3g} m "
        f"from the target; smallest W there {t['smallest_W_there']}"
        for t in s["traps"][:3]
    )
    return f"{s['scenario']} ({s['avoidance']}): {s['grid']['inside']} states: {counts}" + (
        f"\n  traps: {traps}" if traps else "\n  no traps"
    )


def _params_line(s: dict[str, Any]) -> str:
    lines = [f"{s['scenario']} ({s['avoidance']}) parameter sweeps (trend of the pooled measure):"]
    for c in s["claims"].values():
        trends = ", ".join(f"{k}: {', '.join(v)}" for k, v in c["pooled"].items())
        lines.append(f"  {c['claim']}\n    {trends}")
    return "\n".join(lines)


def _bench_line(r: dict[str, Any]) -> str:
    m, s = r["map"], r["sample"]
    return (
        f"{r['scenario']} ({r['avoidance']}): map of {m['points']} in {m['wall_s']:.1f} s "
        f"({m['per_trajectory_ms']:.2f} ms each, peak RSS {m['peak_rss_MiB']:.0f} MiB); "
        f"LSODA {s['reference_per_trajectory_ms']:.0f} ms each; speed-up "
        f"{r['speedup_per_trajectory']:.0f}x per trajectory; outcomes agree on "
        f"{100 * s['outcome_agreement']:.1f}% of {s['points']}"
    )
