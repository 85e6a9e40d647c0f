"""The controller on the rigid-body arm: u -> torques by inverse dynamics -> MuJoCo.

At every physics step: read q and omega from MjData, compute u from the controller, set
qacc = u on the controller's own model, call mj_inverse, map qfrc_inverse to ctrl through
the motors, and let MuJoCo integrate. The arm moves only because MuJoCo integrates those
torques; nothing copies a state in.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from controller import LyapunovController, forward_kinematics
from sim.errors import SimError
from sim.physics.scene import KEYFRAME, GeomQueries, build_model
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Contact, Trajectory

Array = NDArray[np.float64]

INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


class InverseDynamics:
    """Motor commands that give the arm a commanded joint acceleration.

    The controller's model of the arm is the free rigid body: a copy of the plant's model
    with contacts and sensors off, so that tau = M(q) u + c(q, w) + g(q) holds and a
    contact acts on the plant as the disturbance it is (mj_inverse on the plant's own data
    would add exactly the torque that cancels the contact force, pushing through walls).
    """

    def __init__(self, model: mujoco.MjModel, mass_scale: float = 1.0) -> None:
        """Prepare the controller's model.

        Args:
            model: The plant's model.
            mass_scale: Factor on every body's mass and inertia in the controller's
                model (1 for an exact model).
        """
        self.model = copy.copy(model)
        self.model.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_SENSOR
        )
        self.model.body_mass[:] *= mass_scale
        self.model.body_inertia[:] *= mass_scale
        self.data = mujoco.MjData(self.model)
        if np.any(model.actuator_trntype != mujoco.mjtTrn.mjTRN_JOINT):
            raise SimError("every actuator must drive a joint directly (motor on a hinge)")
        joints = model.actuator_trnid[:, 0]
        self._dofs = model.jnt_dofadr[joints]
        self._gear = model.actuator_gear[:, 0].copy()

    def torques(self, qpos: Array, qvel: Array, qacc: Array) -> Array:
        """ctrl such that the motors' generalized force equals qfrc_inverse.

        A motor on a hinge with gear g applies qfrc_actuator[dof] = g * ctrl.
        """
        d = self.data
        d.qpos[:] = qpos
        d.qvel[:] = qvel
        d.qacc[:] = qacc
        mujoco.mj_inverse(self.model, d)
        return d.qfrc_inverse[self._dofs] / self._gear


MAX_MASS_SCALE = 100.0  # a controller model 100 times too heavy is already absurd


@dataclass(frozen=True)
class Stress:
    """What a dynamic run may do to the ideal loop.

    Attributes:
        torque_limit: Saturation of the motors (shoulder, elbow) [N m], or None.
        mass_scale: Factor on the masses and inertias of the controller's model of the
            arm; 1 is an exact model, anything else a model mismatch.
        noise: Standard deviations of the measurement noise on q [rad] and omega
            [rad/s] that the controller sees; the physics runs on the true state.
        seed: Seed of the measurement noise.
        control_every: The controller updates every this many physics steps and its
            torques are held in between (1: every step).
    """

    torque_limit: tuple[float, float] | None = None
    mass_scale: float = 1.0
    noise: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    control_every: int = 1

    def __post_init__(self) -> None:
        limit = self.torque_limit
        if limit is not None and not (len(limit) == 2 and all(_positive(v) for v in limit)):
            raise SimError(f"torque limit must be two finite numbers > 0, got {limit}")
        if not (_positive(self.mass_scale) and self.mass_scale <= MAX_MASS_SCALE):
            raise SimError(
                f"mass scale must be a number in (0, {MAX_MASS_SCALE:g}], got {self.mass_scale!r}"
            )
        if not (len(self.noise) == 2 and all(_positive(v) or v == 0 for v in self.noise)):
            raise SimError(f"noise must be two finite numbers >= 0, got {self.noise}")
        for name, smallest in (("seed", 0), ("control_every", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < smallest:
                raise SimError(f"{name} must be a whole number >= {smallest}, got {value!r}")

    def as_json(self) -> dict[str, Any]:
        """The fields as JSON values (pairs as lists), as a report stores them."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Stress:
        """From `as_json` output, also after a trip through JSON.

        Raises:
            SimError: A field is missing or of the wrong type.
        """
        try:
            limit = data["torque_limit"]
            return cls(
                torque_limit=None if limit is None else (float(limit[0]), float(limit[1])),
                mass_scale=float(data["mass_scale"]),
                noise=(float(data["noise"][0]), float(data["noise"][1])),
                seed=data["seed"],
                control_every=data["control_every"],
            )
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise SimError(f"stress settings are not valid: {err!r}") from None


def _positive(value: object) -> bool:
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value > 0
    )


@dataclass(frozen=True)
class DynamicOptions:
    """How a dynamic run is set up.

    Attributes:
        dt: Physics timestep [s].
        integrator: "euler" (semi-implicit, the default), "implicitfast" or "rk4".
        output_step: Sampling step of the trajectory [s], a whole multiple of dt.
        stress: Torque limits, model mismatch, noise, control rate; ideal by default.
    """

    dt: float = 1e-3
    integrator: str = "euler"
    output_step: float = 0.01
    stress: Stress = Stress()

    def __post_init__(self) -> None:
        for name in ("dt", "output_step"):
            value = getattr(self, name)
            if not _positive(value):
                raise SimError(f"{name} must be a finite number > 0, got {value!r}")
        ratio = self.output_step / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise SimError(
                f"dt = {self.dt} must divide the output step {self.output_step} a whole "
                "number of times"
            )
        if self.integrator not in INTEGRATORS:
            raise SimError(
                f"integrator '{self.integrator}' unknown; allowed: {', '.join(INTEGRATORS)}"
            )


def prepare(scenario: Scenario, options: DynamicOptions) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene's model at the chosen dt and integrator, data at the scenario's start."""
    model = build_model(scenario)
    model.opt.timestep = options.dt
    model.opt.integrator = INTEGRATORS[options.integrator]
    if options.stress.torque_limit is not None:
        model.actuator_ctrllimited[:] = 1
        limit = np.array(options.stress.torque_limit)
        model.actuator_ctrlrange[:] = np.stack((-limit, limit), axis=1)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(KEYFRAME).id)
    mujoco.mj_forward(model, data)
    touching = GeomQueries.of(model, scenario).contacts(data)
    if touching:
        c = touching[0]
        raise SimError(
            f"scenario {scenario.source}: the initial configuration already has {c.geom1} "
            f"{c.depth:.4g} m inside {c.geom2}; allowed: a start free of contact"
        )
    return model, data


Observer = Callable[[mujoco.MjModel, mujoco.MjData, list[Contact]], None]


def simulate_dynamic(
    scenario: Scenario,
    controller: LyapunovController,
    t_final: float,
    options: DynamicOptions,
    observer: Observer | None = None,
) -> Trajectory:
    """Run the closed loop on MuJoCo's rigid-body arm from the scenario's initial state.

    The run stops early, saying when and which, if a W_i <= 0 at a step (discrete time
    can jump a barrier), if the state turns non-finite or if MuJoCo warns. W, V and the
    stop are those of the true state, whatever noise the controller sees.

    Args:
        scenario: Scene and initial state.
        controller: The control law.
        t_final: End time [s].
        options: Timestep, integrator and output step.
        observer: Called at every step with the model, the data at t_k (positions and
            velocities computed) and that state's contacts; a renderer takes frames here.

    Returns:
        The sampled trajectory with torques, every contact and the smallest clearances.
    """
    model, data = prepare(scenario, options)
    stress = options.stress
    inverse = InverseDynamics(model, stress.mass_scale)
    queries = GeomQueries.of(model, scenario)
    geometry = controller.geometry
    n_steps = round(t_final / options.dt)
    stride = max(1, round(options.output_step / options.dt))
    rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    limit = None if stress.torque_limit is None else np.array(stress.torque_limit)
    noise = np.array(stress.noise) if any(stress.noise) else None
    rng = np.random.default_rng(stress.seed)
    saturated, saturating = 0, False
    control_every = stress.control_every
    tau = np.zeros(2)

    samples: list[tuple[float, Array, Array, Array, float, Array, Array, Array]] = []
    contacts: list[Contact] = []
    min_W = np.full(len(controller.names), np.inf)
    min_clearance = np.full(len(queries.clearance_names), np.inf)
    stop = None
    for k in range(n_steps + 1):
        # Positions and velocities at t_k: collisions and distance sensors of this state.
        mujoco.mj_step1(model, data)
        now = queries.contacts(data)
        contacts += now
        if observer is not None:
            observer(model, data, now)
        clearance = queries.clearances(data)
        np.minimum(min_clearance, clearance, out=min_clearance)
        q, w = data.qpos.copy(), data.qvel.copy()
        p = forward_kinematics(geometry, q)
        out = controller.evaluate(p, q, w)
        np.minimum(min_W, out.W, out=min_W)
        # MuJoCo's warning counters only grow: checking at each sample misses none.
        stop = _why_stop(controller, out.W, float(out.V), data, warnings=k % stride == 0)
        if stop is None and k % control_every == 0:
            tau = _command(controller, inverse, q, w, out.u, noise, rng)
            if limit is not None:
                saturating = bool(np.any(np.abs(tau) > limit))
                tau = np.clip(tau, -limit, limit)  # what the motors apply
        elif stop is not None:
            tau = np.full(2, np.nan)
        if k % stride == 0 or stop is not None or k == n_steps:
            samples.append((k * options.dt, p, q, w, float(out.V), out.W, tau, clearance))
        if stop is not None or k == n_steps:
            break
        saturated += saturating
        data.ctrl[:] = tau
        if rk4:  # mj_step2 would fall back to Euler; RK4 needs the whole step
            mujoco.mj_step(model, data)
        else:
            mujoco.mj_step2(model, data)

    t, p, q, w, V, W, tau_s, clearance_s = (np.array(c) for c in zip(*samples, strict=True))
    return Trajectory(
        t=t,
        p=p,
        q=q,
        w=w,
        V=V,
        W=W,
        names=controller.names,
        tau=tau_s,
        stop=stop,
        min_W={name: float(v) for name, v in zip(controller.names, min_W, strict=True)},
        contacts=contacts,
        clearance=clearance_s,
        clearance_names=queries.clearance_names,
        saturated_steps=saturated,
        min_clearance={
            name: float(v) for name, v in zip(queries.clearance_names, min_clearance, strict=True)
        },
    )


def _command(
    controller: LyapunovController,
    inverse: InverseDynamics,
    q: Array,
    w: Array,
    u: Array,
    noise: Array | None,
    rng: np.random.Generator,
) -> Array:
    """Motor torques the controller asks for, from the state it measures."""
    if noise is None:
        return inverse.torques(q, w, u)
    q_m = q + rng.normal(0.0, noise[0], 2)
    w_m = w + rng.normal(0.0, noise[1], 2)
    u_m = controller.evaluate(forward_kinematics(controller.geometry, q_m), q_m, w_m).u
    return inverse.torques(q_m, w_m, u_m)


def _why_stop(
    controller: LyapunovController, W: Array, V: float, data: mujoco.MjData, warnings: bool
) -> Stop | None:
    """Why the run cannot go on at this step, or None (the common case, checked cheaply).

    A non-finite state makes W or V non-finite, so the comparisons below catch it too.
    """
    now = float(data.time)
    if (W.size == 0 or W.min() > 0) and math.isfinite(V):
        if not warnings or not data.warning.number.any():
            return None
        warned = mujoco.mjtWarning(int(np.flatnonzero(data.warning.number)[0])).name
        return Stop("warning", now, f"MuJoCo warning {warned} at t = {now:.4f} s")
    if not math.isfinite(V):
        return Stop("nonfinite", now, f"state became non-finite at t = {now:.4f} s")
    i = int(np.argmin(W))
    name = controller.names[i]
    return Stop(
        "crossed",
        now,
        f"W {name} = {W[i]:.3g} <= 0 at t = {now:.4f} s: "
        "the discrete-time state crossed a barrier and left D(V)",
        function=name,
    )
