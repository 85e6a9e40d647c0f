"""The physics: the MJCF scene, the closed loop on MuJoCo, inverse dynamics.

arm (what the code reads off an arm MJCF), scene (the scenario's walls, target and
keyframe added to it), queries (contacts and clearances), inverse (qacc -> motor
commands by mj_inverse), stress (torque limits, mass mismatch, noise, control rate),
loop (the closed loop, `simulate_dynamic`) and compiled (the same loop in numba).
May import `controller`, `sim.common`, `sim.errors`, `sim.stop`, `sim.trajectory` and
`sim.scenario`; nothing of integrate, studies, outputs or the command line.
"""
