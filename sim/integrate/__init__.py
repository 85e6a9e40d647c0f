"""The kinematic model, system (4): single runs by SciPy and the batched integrator.

kinematic (solve_ivp runs, the semi-implicit Euler scheme MuJoCo's arm follows), each
(any law, one start at a time by LSODA), and the batched integrator of the sweeps,
compiled: options, tableau (the Butcher tableau), closed_loop (x' at one state), tape (a
user's avoidance functions), hessian (the curvature H), linalg, imex (one additive
Runge-Kutta step), judge and outcomes (how a run ends), runs (one trajectory start to
end), batch_state and batch (the batch). jit and borrow are how it is compiled. May
import `controller` and `sim`'s shared modules; nothing of MuJoCo, physics, studies,
outputs or the CLI.
"""
