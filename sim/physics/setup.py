"""What a dynamic run is set up from: its options, the scene's model and data at the
start, and everything the loop (`sim.physics.loop`) is handed before its first step."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controller.laws.base import ControlLaw
from sim.choices import INTEGRATORS, Array, Integrator
from sim.errors import InitialContact, ModelError, OptionError
from sim.limits import OUTPUT_STEP
from sim.mujoco_messages import one_line
from sim.physics.inverse import InverseDynamics
from sim.physics.mocap import mocap_paths
from sim.physics.queries import GeomQueries
from sim.physics.scene import KEYFRAME, build_model
from sim.physics.stress import Stress
from sim.scenario import Scenario
from sim.value_checks import require_positive

# MuJoCo's enum of each integrator this project allows (`sim.choices.INTEGRATORS`).
MJ_INTEGRATORS: dict[Integrator, mujoco.mjtIntegrator] = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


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
    integrator: Integrator = "euler"
    output_step: float = OUTPUT_STEP
    stress: Stress = field(default_factory=Stress)

    @classmethod
    def sampled(cls, dt: float, stress: Stress | None = None) -> DynamicOptions:
        """The options of a run at timestep `dt` [s] sampled at the whole multiple of dt
        nearest `OUTPUT_STEP` (at least dt), as the views and renders take them."""
        step = dt * max(1, round(OUTPUT_STEP / dt))
        return cls(dt=dt, output_step=step, stress=Stress() if stress is None else stress)

    def __post_init__(self) -> None:
        require_positive("dt", self.dt, OptionError)
        require_positive("output_step", self.output_step, OptionError)
        ratio = self.output_step / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise OptionError(
                f"dt = {self.dt} must divide the output step {self.output_step} a whole "
                "number of times"
            )
        if self.integrator not in INTEGRATORS:
            raise OptionError(
                f"integrator '{self.integrator}' unknown; allowed: {', '.join(INTEGRATORS)}"
            )


def prepare(scenario: Scenario, options: DynamicOptions) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene's model at the chosen dt and integrator, without textures (nothing
    renders it), and data at the scenario's start."""
    model = build_model(scenario, textures=False)
    model.opt.timestep = options.dt
    model.opt.integrator = MJ_INTEGRATORS[options.integrator]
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
        raise InitialContact(
            f"scenario {scenario.source}: the initial configuration already has {c.geom1} "
            f"{c.depth:.4g} m inside {c.geom2}; allowed: a start free of contact",
            c.geom1,
            c.geom2,
            c.depth,
        )
    return model, data


@dataclass
class RunSetup:
    """What a dynamic run starts from: the scene, the controller's model, the queries,
    the step counts, the limits, the noise and the moving obstacles' motions."""

    controller: ControlLaw
    options: DynamicOptions
    model: mujoco.MjModel
    data: mujoco.MjData
    inverse: InverseDynamics
    queries: GeomQueries
    n_steps: int
    stride: int
    rk4: bool
    limit: Array | None
    noise: Array | None
    mocap_names: tuple[str, ...]
    mocap_paths: Array

    @classmethod
    def of(
        cls,
        scenario: Scenario,
        controller: ControlLaw,
        t_final: float,
        options: DynamicOptions,
    ) -> RunSetup:
        model, data = prepare(scenario, options)
        stress = options.stress
        inverse = InverseDynamics(model, stress.mass_scale)
        _rehearse(model, data, inverse, scenario)
        n_steps = round(t_final / options.dt)
        names, paths = mocap_paths(model, scenario)
        return cls(
            controller=controller,
            options=options,
            model=model,
            data=data,
            inverse=inverse,
            queries=GeomQueries.of(model, scenario),
            n_steps=n_steps,
            stride=max(1, round(options.output_step / options.dt)),
            rk4=model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4,
            limit=None if stress.torque_limit is None else np.array(stress.torque_limit),
            noise=noise_table(
                stress, n_steps // stress.control_every + 1, controller.geometry.joints
            ),
            mocap_names=names,
            mocap_paths=paths,
        )


def noise_table(stress: Stress, updates: int, joints: int) -> Array | None:
    """The measurement noise of each control update: on q (n) then on omega (n).

    Drawn at once from the seeded generator, in the order a draw per update would take
    (`rng.normal(0, s, n)` is `s * rng.standard_normal(n)`), so that a law compiled
    and a law evaluated in Python see the same noise; None without noise.
    """
    if not any(stress.noise):
        return None
    z = np.random.default_rng(stress.seed).standard_normal((updates, 2 * joints))
    return z * np.repeat(np.array(stress.noise), joints)


def _rehearse(
    model: mujoco.MjModel, data: mujoco.MjData, inverse: InverseDynamics, scenario: Scenario
) -> None:
    """One step of copies through the bindings, where a MuJoCo error is an exception.

    Inside the compiled loop an mju_error would end the process; a model that makes
    MuJoCo fail does so on the first step, here, as one line instead.
    """
    try:
        trial = copy.copy(data)
        mujoco.mj_step(model, trial)
        inverse.torques(trial.qpos, trial.qvel, np.zeros(model.nv))
        inverse.dynamics(trial.qpos, trial.qvel)  # mj_fullM, which the CBF filter calls
    except mujoco.FatalError as err:
        raise ModelError(f"model {scenario.model_path}: MuJoCo failed: {one_line(err)}") from None
