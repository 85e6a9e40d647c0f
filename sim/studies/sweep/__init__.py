"""Sweeps of the kinematic closed loop: region-of-attraction maps and parameter sweeps.

`python -m sim sweep SCENARIO` (`sim.cli.sweep`) integrates many runs at once
(`sim.integrate.batch`) and writes, beside each PNG, a JSON summary (a frozen dataclass
each, written by `sim.outputs.files.write_json`):

- the region-of-attraction map: initial configurations at rest, x = (FK(q), q, 0), on a
  grid of cell centres over a plane of two joints (theta1, theta2 unless asked otherwise;
  every other joint at the scenario's start) inside D(V) (and, where there is one, with
  every link's far end inside the rectangle), coloured by outcome and by time to reach.
  theta2 covers (-pi, pi): both branches, elbow up (theta2 < 0) and down (theta2 > 0);
  the singular theta2 = 0 between them is outside D(V); the sampled map draws its starts
  over every joint instead;
- parameter sweeps: each alpha_j and each beta_i of the scenario in turn multiplied by
  log-spaced factors 10^[-decades, +decades], all else nominal, for the scenario's own
  initial state (x1, x2 = FK(theta0)) and for a seeded random sample of configurations at
  rest in D(V); against each value, the time to reach and the smallest W. They test the
  paper's claims (section 4): "the larger a control parameter is, the greater is the
  repulsion from the associated obstacle" (the smallest W_i over the run grows with beta_i)
  and "the larger a convergence parameter is, the slower is the trajectory" (the time to
  reach grows with alpha_j).

The outputs depend only on the inputs: no clock or random state other than `--seed`.

One concept per module:

- `options`: what a sweep covers and how its runs are integrated (`SweepOptions`);
- `domain`: the configurations it starts from (joint box, the map's plane and grid, D(V),
  random samples);
- `plan`: a grid map's plan, derived once (`map_plan`: the grid, the cells inside D(V),
  the integrator's options), which the maps, their summaries and figures receive;
- `roa`: the region-of-attraction map, its traps and its summary;
- `grid_summary`: what the summaries of the grid maps share (their plane, the outcome grid);
- `params`: the parameter sweeps (`parameter_sweeps`, `ParameterSweep`);
- `claims`: the trends that test the paper's claims, and the sweeps' summary;
- `header`: what every summary starts with (scenario, solver, criteria, versions);
- `figures`: the PNG of the map and of the sweeps;
"""
