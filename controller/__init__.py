"""Lyapunov acceleration control of a planar arm of n links (NumPy and numba).

The package implements the controller of Vanualailai & Sharma, "Moving a Robot Arm: An
Interesting Application of the Direct Method of Lyapunov", in the generic form

    V = 1/2 |p - p*|^2 + 1/2 |w|^2 + F(p) * sum_i beta_i / W_i(p, q),
    G = J(p, q)^T dV/dp + dV/dq,            u = -alpha * w - G,

so that dV/dt = -sum_k alpha_k w_k^2 along the kinematic system (4) for any
set of avoidance functions W_i. It knows nothing of MuJoCo: `sim` owns the physics.
"""

from controller.avoidance import AffineAvoidance, AvoidanceFunction, AvoidanceValue, feature_names
from controller.kinematics import (
    end_effector_jacobian,
    forward_kinematics,
    inverse_kinematics,
    link_ends,
)
from controller.laws.base import ControlLaw, ControlOutput
from controller.laws.lyapunov import AvoidanceTerm, LyapunovController
from controller.paper_avoidance import (
    Margins,
    abs_joint_bound,
    end_effector_half_plane,
    joint_bound,
    link_end_half_plane,
    paper_avoidance_functions,
)
from controller.params import ArmGeometry, Gains, ParameterError, Rectangle, Target

__all__ = [
    "AffineAvoidance",
    "ArmGeometry",
    "AvoidanceFunction",
    "AvoidanceTerm",
    "AvoidanceValue",
    "ControlLaw",
    "ControlOutput",
    "Gains",
    "LyapunovController",
    "Margins",
    "ParameterError",
    "Rectangle",
    "Target",
    "abs_joint_bound",
    "end_effector_half_plane",
    "end_effector_jacobian",
    "feature_names",
    "forward_kinematics",
    "inverse_kinematics",
    "joint_bound",
    "link_end_half_plane",
    "link_ends",
    "paper_avoidance_functions",
]
