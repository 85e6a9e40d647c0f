"""The physics: the MJCF scene, the closed loop on MuJoCo, inverse dynamics.

scene (the scenario's arm MJCF, read by `sim.arm`, with its walls, target and keyframe),
queries (contacts and clearances), inverse (qacc -> motor commands by mj_inverse),
stress (torque limits, mass mismatch, noise, control rate), loop (the closed loop,
`simulate_dynamic`) and compiled (the same loop in numba). May import `controller`,
`sim.arm`, `sim.common`, `sim.errors`, `sim.stop`, `sim.trajectory` and `sim.scenario`;
nothing of integrate, studies, outputs or the command line.
"""
