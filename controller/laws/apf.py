"""Khatib's artificial potential field as an acceleration law: the third control law.

The end-effector is pulled to p* by an attractive potential and pushed off each obstacle
by a repulsive one that acts only near it (O. Khatib, "Real-time obstacle avoidance for
manipulators and mobile robots", 1986). With e = p - p*, the avoidance functions
W_i(p, q, t) (`controller.avoidance`, `controller.obstacles`) in place of the distances
to the obstacles, each repels below its influence level rho_i (`ApfGains.level`):

- a W_i in metres (the half-planes of the end-effector and the elbow) is a distance, and
  rho_i = rho_m; one in radians (the joint bounds) an angle, and rho_i = rho_rad;
- an obstacle's W_i is its kind's, not always a distance (a disc's is 1/2 (d^2 - R^2)
  [m^2], d the distance of the disc's centre from the link's axis and R the disc's
  radius plus the link's margin): rho_i is its value at the clearance rho_m, which the
  kind gives (`controller.obstacles.Obstacle.level`; for a disc 1/2 ((R + rho_m)^2 -
  R^2)), so that the push off an obstacle starts at the same clearance as off a wall.

    U_att   = 1/2 kp |e|^2
    U_rep,i = 1/2 eta (1/W_i - 1/rho_i)^2   if W_i < rho_i,  0 otherwise
    U       = U_att + sum_i U_rep,i                    (the potential, on W_i > 0)

U_rep,i and its gradient vanish at W_i = rho_i, so U is continuously differentiable
(its curvature jumps there). The points each W_i watches move with the joints, so the
chain rule through p' = J(p, q) w and q' = w maps the gradients to the joints:

    a_i = J(p, q)^T dW_i/dp + dW_i/dq
    G   = kp J^T e - sum_{i: W_i < rho_i} eta (1/W_i - 1/rho_i) / W_i^2 a_i
    u   = -kd w - G

kp is a tuple (kp_1, ..., kp_n), one per joint, for the same shape of gains as the CBF
law's: kp_j multiplies the joint-space component (J^T e)_j, and all must be equal, since
diag(kp) J^T e is the gradient of a function only then (its curl has the terms
(kp_i - kp_j) d^2(1/2 |e|^2)/dq_i dq_j, not zero in general). kd_j damps joint j. With
V = U + 1/2 |w|^2, along the kinematic closed loop p' = J w, q' = w, w' = u,

    dV/dt = w . (G + u) = -sum_j kd_j w_j^2  <= 0   exactly,

with fixed obstacles. A moving obstacle adds dU/dt at fixed (p, q), -sum_{i: W_i < rho_i}
eta (1/W_i - 1/rho_i) / W_i^2 dW_i/dt, positive while it comes closer, which no u
cancels: V may then rise, and what follows holds for fixed obstacles only.

What that guarantees, in continuous time: V never rises, and U_rep,i grows without bound
as W_i -> 0+, so (with eta > 0) no W_i reaches 0: U_rep,i <= V(0) keeps
W_i >= 1 / (1/rho_i + sqrt(2 V(0) / eta)). By LaSalle's principle w -> 0 and the state
settles where G = 0, a critical point of U. What it does not guarantee:
- reaching p*: a critical point may be a local minimum of U away from p* (the pull and a
  push cancel: a trap), or the pull may vanish at a singular configuration of J; where
  an influence region covers p*, the minimum sits off p*, pushed away from the obstacle;
- safety in discrete time: there is no Lyapunov certificate against crossing in
  discrete time. The push grows as 1/W^3, so near a barrier the loop is stiff: a
  sampled loop (MuJoCo's 1 ms steps) that meets it fast can overshoot, be thrown back
  faster than it came, or jump it; the loops watch W and stop a run that crosses;
- torques within a limit: u is asked for regardless, and the repulsion is unbounded.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from controller.avoidance import (
    UNITS,
    AffineAvoidance,
    AvoidanceFunction,
    AvoidanceValue,
    GroupEvaluator,
    affine_arrays,
    evaluate_groups,
    grouped,
)
from controller.compiled import affine_one, angles_one, feature_count, jacobian_one
from controller.kinematics import rows
from controller.laws.base import ControlLaw, ControlOutput
from controller.obstacles import ObstacleAvoidance
from controller.params import MAX_LINKS, ArmGeometry, ParameterError, Target, require_finite
from controller.types import Array, IndexArray

MAX_GAIN = 1e6  # as `sim.limits.MAX_GAIN`: far beyond any scenario, short of overflow


@dataclass(frozen=True)
class ApfGains:
    """Gains of the potential-field law.

    Attributes:
        kp: Attractive stiffness, one per joint [1/s^2]: kp_j multiplies
            (J^T (p - p*))_j; all equal (the module docstring says why).
        kd: Damping, one per joint [1/s].
        eta: Repulsive gain >= 0 [m^2/s^2 times W's unit squared, as U_rep ~ eta / W^2];
            0 turns the repulsion off.
        rho_m: Influence distance of the avoidance functions measured in metres, and the
            clearance at which an obstacle's starts (`level`) [m].
        rho_rad: Influence distance of those measured in radians [rad].
    """

    kp: tuple[float, ...]
    kd: tuple[float, ...]
    eta: float
    rho_m: float
    rho_rad: float

    def __post_init__(self) -> None:
        for name, values in (("kp", self.kp), ("kd", self.kd)):
            if not isinstance(values, tuple) or not 2 <= len(values) <= MAX_LINKS:
                raise ParameterError(
                    f"APF gain {name} must be a tuple of one value per joint (2 to "
                    f"{MAX_LINKS}), got {values!r}"
                )
            for value in values:
                _require_gain(f"APF gain {name}", value, positive=True)
        if len(self.kp) != len(self.kd):
            raise ParameterError(
                f"APF gains kp and kd need one value per joint each, got {len(self.kp)} "
                f"and {len(self.kd)}"
            )
        if len(set(self.kp)) != 1:
            raise ParameterError(
                f"APF gain kp must be equal for every joint (so that kp J^T e is a "
                f"gradient), got {list(self.kp)}"
            )
        _require_gain("APF gain eta", self.eta, positive=False)
        _require_gain("APF gain rho_m", self.rho_m, positive=True)
        _require_gain("APF gain rho_rad", self.rho_rad, positive=True)

    def rho(self, unit: str) -> float:
        """The influence distance of an avoidance function measured in `unit` [m or rad]."""
        return self.rho_m if unit == "m" else self.rho_rad

    def level(self, f: AvoidanceFunction) -> float:
        """Where f's influence ends, in f's own unit: `rho` for a distance or an angle;
        for an obstacle's W (`controller.obstacles`), its value at a clearance rho_m
        beyond the obstacle (its kind's `level`: for a disc's W = 1/2 (d^2 - R^2),
        1/2 ((R + rho_m)^2 - R^2) [m^2])."""
        if isinstance(f, ObstacleAvoidance):
            return f.level(self.rho_m)
        return self.rho(f.unit)


def _require_gain(name: str, value: float, positive: bool) -> None:
    """A finite number, > 0 (or >= 0 when not `positive`), at most MAX_GAIN."""
    require_finite(name, value)
    if value < 0.0 or (positive and value == 0.0):
        raise ParameterError(f"{name} must be {'> 0' if positive else '>= 0'}, got {value!r}")
    if value > MAX_GAIN:
        raise ParameterError(f"{name} must be at most {MAX_GAIN:g}, got {value!r}")


# Both scenarios on MuJoCo with the clearance margins reach 0.01 m of the target without
# contact (tests/test_controller_apf.py): Scenario 1 in about 11 s, Scenario 2 in about
# 1.1 s. Scenario 2 sets the gains: at its target link 1 is 0.0135 rad inside its bound
# off the left wall, and where link 2 swings up past horizontal, W(ee_right_wall) < 0.05
# m and W(link1_left_wall) < 0.017 rad at once.
# - rho_rad = 0.012 < 0.0135: the target lies outside every influence region, so U's
#   minimum is p* itself (rho_rad = 0.02 leaves the arm 0.012 m off it, 0.3 0.078 m);
# - eta = 3e-4: the pull gets through that gap (eta = 0.01 with kp = 5 traps the arm
#   there, 2.7 m from the target);
# - kd1 = 60 > kd2 = 20: link 1 meets its thin barrier slowly; at kd = (20, 20) it
#   arrives at 5 rad/s and the stiff 1/W^3 push, in 1 ms steps, throws it back faster
#   than it came, across the right wall. kd2 = 20 speeds up Scenario 1, whose slow mode
#   is overdamped: 11 s to 0.01 m, 15 s at kd = (60, 30).
# Around them (kp 8..12 with kd1 50..70 and kd2 17..23; eta 3e-4..3e-3 with rho_m
# 0.05..0.2 and rho_rad 0.01..0.013) every combination tried reached as well.
APF_DEFAULT = ApfGains(kp=(10.0, 10.0), kd=(60.0, 20.0), eta=3e-4, rho_m=0.1, rho_rad=0.012)


@dataclass(frozen=True)
class PotentialFieldLaw(ControlLaw):
    """The potential-field law u(p, q, w) for any avoidance functions.

    Attributes:
        geometry: Link lengths.
        target: Planar target p*.
        gains: Attraction, damping, repulsion and influence distances.
        functions: The avoidance functions W_i, each with its `unit` ("m" or "rad").
    """

    geometry: ArmGeometry
    target: Target
    gains: ApfGains
    functions: tuple[AvoidanceFunction, ...]
    _groups: tuple[GroupEvaluator, ...] = field(init=False, repr=False, compare=False)
    _order: IndexArray | None = field(init=False, repr=False, compare=False)
    _rho: Array = field(init=False, repr=False, compare=False)
    _settings: Array = field(init=False, repr=False, compare=False)
    _table: tuple[Array, Array] | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [f.name for f in self.functions]
        if len(set(names)) != len(names):
            raise ParameterError(f"avoidance function names must be unique, got {names}")
        for f in self.functions:  # an obstacle's W has its kind's unit and `level`
            unit = getattr(f, "unit", "m")
            if not isinstance(f, ObstacleAvoidance) and unit not in UNITS:
                raise ParameterError(
                    f"{f.name}: unit must be one of {', '.join(UNITS)}, got {unit!r}"
                )
        groups, order = grouped(self.functions)
        g, n = self.gains, self.geometry.joints
        if len(g.kp) != n:
            raise ParameterError(
                f"APF gains kp, kd need one value per joint ({n}), got {len(g.kp)}"
            )
        for f in self.functions:
            if isinstance(f, AffineAvoidance) and f.joints != n:
                raise ParameterError(
                    f"avoidance function {f.name} is of an arm of {f.joints} joints, the "
                    f"arm has {n}"
                )
        settings = (self.target.x, self.target.y, *g.kp, *g.kd, g.eta, *self.geometry.lengths)
        # A subclass may override `evaluate`: only the class itself is its coefficients.
        affine = [f for f in self.functions if type(f) is AffineAvoidance]
        table = None
        if len(affine) == len(self.functions):
            A, offset = affine_arrays(affine)
            table = (A.reshape(-1, feature_count(n)), offset)
        object.__setattr__(self, "_groups", groups)
        object.__setattr__(self, "_order", order)
        rho = [g.level(f) for f in self.functions]
        object.__setattr__(self, "_rho", np.array(rho, np.float64))
        object.__setattr__(self, "_settings", np.array(settings, dtype=np.float64))
        object.__setattr__(self, "_table", table)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the avoidance functions, in order."""
        return tuple(f.name for f in self.functions)

    def avoidance(self, p: Array, q: Array, t: float | Array = 0.0) -> AvoidanceValue:
        """W_i and their gradients at p (..., 2), q (..., n) and time t, in order (..., k)."""
        if not self.functions:
            shape = np.broadcast_shapes(p.shape[:-1], q.shape[:-1])
            n = self.geometry.joints
            return AvoidanceValue(
                np.zeros((*shape, 0)), np.zeros((*shape, 0, 2)), np.zeros((*shape, 0, n))
            )
        return evaluate_groups(self._groups, self._order, p, q, t)

    def avoidance_values(self, p: Array, q: Array, t: float | Array = 0.0) -> Array:
        """W_i at the given states and times (..., k)."""
        return self.avoidance(p, q, t).value

    def evaluate(self, p: Array, q: Array, w: Array, t: float | Array = 0.0) -> ControlOutput:
        """u, G, V and the W_i at end-effector positions p, joint angles q and rates w.

        Only meaningful inside D(V), where every W_i > 0; the caller checks `W`.

        Args:
            p: End-effector position (..., 2) [m].
            q: Joint angles (..., n) [rad].
            w: Joint rates (..., n) [rad/s].
            t: Time [s], one or one per state: where moving obstacles are.

        Returns:
            u [rad/s^2], G = -(u + kd w), V = U_att + sum U_rep + 1/2 |w|^2 and the W_i.
        """
        shape = p.shape[:-1]  # broadcast_shapes costs more than the law on one state
        if not p.shape[:-1] == q.shape[:-1] == w.shape[:-1] or np.ndim(t):
            shape = np.broadcast_shapes(shape, q.shape[:-1], w.shape[:-1], np.shape(t))
        n = self.geometry.joints
        P, Q, Wd = rows(p, shape, 2), rows(q, shape, n), rows(w, shape, n)
        r, k = P.shape[0], len(self.functions)
        W, GP, GQ = np.empty((r, k)), np.empty((r, k, 2)), np.empty((r, k, n))
        table = self._table
        if table is None:  # obstacles or a user's functions: evaluated by NumPy, then the law
            T = np.broadcast_to(np.asarray(t, np.float64), shape).reshape(-1)
            av = self.avoidance(P, Q, T)
            W[:], GP[:], GQ[:] = av.value, av.grad_p, av.grad_q
            A, c = np.zeros((0, feature_count(n))), np.zeros(0)
        else:
            A, c = table
        out, V = np.empty((r, 2 * n)), np.empty(r)
        apf_rows(P, Q, Wd, self._settings, self._rho, A, c, table is not None, W, GP, GQ, out, V)
        return ControlOutput(
            u=out[:, :n].reshape(*shape, n),
            G=out[:, n:].reshape(*shape, n),
            V=V.reshape(shape),
            W=W.reshape(*shape, k),
        )


@numba.njit(cache=True, error_model="numpy")
def apf_rows(
    P: Array,
    Q: Array,
    Wd: Array,
    settings: Array,
    rho: Array,
    A: Array,
    c: Array,
    affine: bool,
    W: Array,
    GP: Array,
    GQ: Array,
    out: Array,
    V: Array,
) -> None:
    """The law of the module docstring at r states (P (r, 2), Q and Wd: joint angles and
    rates (r, n)).

    With `affine`, W, GP = dW/dp and GQ = dW/dq (r, k), (r, k, 2) and (r, k, n) are
    computed here from A, c (`controller.compiled.affine_one`); otherwise they are read
    (the caller evaluated its own functions). NumPy's error model: W = 0 gives inf, not
    an error.

    Args:
        settings: (target x [m], target y [m], kp_1..kp_n [1/s^2], kd_1..kd_n [1/s], eta,
            l_1..l_n [m]).
        rho: Influence distance of each function (k,) [m or rad].
        out: Out: (u_1..u_n) [rad/s^2], then (G_1..G_n), per state (r, 2n).
        V: Out: V per state (r,).
    """
    n = Q.shape[1]
    tx, ty, eta = settings[0], settings[1], settings[2 + 2 * n]
    kp, kd, lengths = settings[2 : 2 + n], settings[2 + n : 2 + 2 * n], settings[3 + 2 * n :]
    trig, J = np.empty((n, 2)), np.empty((2, n))
    attraction, repulsion = np.empty(n), np.empty(n)
    for j in range(P.shape[0]):
        p, q, w = P[j], Q[j], Wd[j]
        angles_one(q, trig)
        if affine:
            affine_one(A, c, p, q, trig, W[j], GP[j], GQ[j])
        jacobian_one(p, lengths, trig, J)  # the paper's J(p, q)
        e0, e1 = p[0] - tx, p[1] - ty
        for m in range(n):
            attraction[m] = kp[m] * (J[0, m] * e0 + J[1, m] * e1)
            repulsion[m] = 0.0
        excess2 = 0.0
        for i in range(rho.shape[0]):
            value = W[j, i]
            if value < rho[i]:
                excess = 1.0 / value - 1.0 / rho[i]
                excess2 += excess * excess
                push = eta * excess / (value * value)  # -dU_rep/dW
                gp0, gp1 = GP[j, i, 0], GP[j, i, 1]
                for m in range(n):
                    repulsion[m] += push * (J[0, m] * gp0 + J[1, m] * gp1 + GQ[j, i, m])
        rates = 0.0
        for m in range(n):
            # Grouped so that with nothing pushing, u is the attractor alone to the last bit.
            out[j, m] = (-kd[m] * w[m] - attraction[m]) + repulsion[m]
            out[j, n + m] = attraction[m] - repulsion[m]
            rates += w[m] * w[m]
        U = 0.5 * kp[0] * (e0 * e0 + e1 * e1) + 0.5 * eta * excess2
        V[j] = U + 0.5 * rates
