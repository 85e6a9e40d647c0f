"""The control laws, each with its compiled kernel beside it (`controller.kernel`).

- `lyapunov`: the paper's law, u = -alpha w - G, and `lyapunov_kernel`, its kernel (its
  formulas compiled in `controller.compiled`);
- `cbf`: the CBF-QP safety filter on the same avoidance functions, with its rows and QP
  compiled (`cbf_compiled`, `qp`) and its kernel (`cbf_kernel`);
- `apf`: Khatib's artificial potential field, evaluated by the physics loop in Python.

The arm's kinematics (`controller.kinematics`) and the avoidance functions
(`controller.avoidance`, `controller.obstacles`) are apart from them: every law uses them.
"""
