"""The built-in laws, registered under their names.

- `lyapunov`: the paper's law, u = -alpha w - G (`controller.laws.lyapunov`); its parameters
  are the scenario's own `[gains] alpha` and `[beta]`.
- `cbf`: a CBF-QP safety filter on the same W_i (`controller.laws.cbf`), walls and
  obstacles, gains `[law.cbf]`.
- `apf`: Khatib's artificial potential field on the same W_i (`controller.laws.apf`), walls
  and obstacles, gains `[law.apf]`.
"""

from __future__ import annotations

from controller import AvoidanceTerm, LyapunovController
from controller.laws.apf import APF_DEFAULT, ApfGains, PotentialFieldLaw
from controller.laws.base import ControlLaw
from controller.laws.cbf import CbfFilter, CbfGains
from sim.laws.registry import LawEntry, LawSetup, register


def _lyapunov(s: LawSetup) -> ControlLaw:
    terms = tuple(AvoidanceTerm(f, b) for f, b in zip(s.avoidance, s.betas, strict=True))
    return LyapunovController(s.geometry, s.target, s.alpha, terms)


def _cbf(s: LawSetup) -> ControlLaw:
    # CbfFilter refuses avoidance functions other than affine and obstacle ones, in one line.
    return CbfFilter(s.geometry, s.target, s.params, s.avoidance)


def _apf(s: LawSetup) -> ControlLaw:
    return PotentialFieldLaw(s.geometry, s.target, s.params, s.avoidance)


# K_p = 10, K_d = 30 reach the target about as fast as the paper's law in both scenarios
# (`docs/results.md`, the laws); k0 = 25 [1/s^2], k1 = 10 [1/s]: a double root at -5 1/s.
CBF_DEFAULT = CbfGains(kp=(10.0, 10.0), kd=(30.0, 30.0), k0=25.0, k1=10.0)

register(
    LawEntry(
        name="lyapunov",
        description="the paper's law, u = -alpha w - G (parameters: [gains] alpha, [beta])",
        table="gains",
        params=None,
        default=None,
        build=_lyapunov,
        batched=True,
    )
)
register(
    LawEntry(
        name="cbf",
        description="a CBF-QP safety filter on the same W_i (gains: [law.cbf])",
        table="law.cbf",
        params=CbfGains,
        default=CBF_DEFAULT,
        build=_cbf,
    )
)
register(
    LawEntry(
        name="apf",
        description="Khatib's artificial potential field on the same W_i (gains: [law.apf])",
        table="law.apf",
        params=ApfGains,
        default=APF_DEFAULT,
        build=_apf,
    )
)
