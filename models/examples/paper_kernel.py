"""The paper's law as a user would give it a kernel: the door's own cost.

`PaperKernel` computes what the built-in `lyapunov` law computes, through a law file:
its Python form is `LyapunovController`'s, and its kernel calls the built-in kernel's
functions (`controller.laws.lyapunov_kernel`) on the built-in's own data. `bench --kernels`
times it against the built-in on the same scene; `tests/test_law_kernels.py` checks
that the two give the same run to the last bit. A law of your own starts from
`joint_pd.py` instead.
"""

from controller import AvoidanceTerm, LyapunovController, forward_kinematics
from controller.kernel import Kernel
from controller.laws.lyapunov_kernel import command as paper_command
from controller.laws.lyapunov_kernel import watch as paper_watch


class PaperKernel:
    """u = -alpha w - G with the scenario's own avoidance functions and betas."""

    def __init__(self, setup):
        terms = tuple(
            AvoidanceTerm(f, b) for f, b in zip(setup.avoidance, setup.betas, strict=True)
        )
        self.law = LyapunovController(setup.geometry, setup.target, setup.alpha, terms)
        self.barrier_names = self.law.names

    def acceleration(self, t, q, w):
        p = forward_kinematics(self.law.geometry, q)
        return self.law.evaluate(p, q, w, t).u

    def barriers(self, t, q, w):
        return self.law.avoidance_values(forward_kinematics(self.law.geometry, q), q, t)

    def kernel(self):
        own = self.law.kernel()
        return Kernel(watch, command, own.data, own.work)


def watch(t, p, q, w, data, work, W):
    return paper_watch(t, p, q, w, data, work, W)


def command(t, p, q, w, watched, M, b, limit, data, work, u):
    return paper_command(t, p, q, w, watched, M, b, limit, data, work, u)
