"""The kinematic model, system (4): single runs by SciPy and the batched integrator.

kinematic (solve_ivp runs, the semi-implicit Euler scheme MuJoCo's arm follows), and the
batched integrator of the sweeps: options, tableau (the Butcher tableaux), ark (one
additive Runge-Kutta step), rhs, curvature, outcomes (how a run ends), batch and
reference (the per-start LSODA loop it is measured against). May import `controller`
and `sim`'s shared modules; nothing of MuJoCo, physics, studies, outputs or the CLI.
"""
