"""The controller on the rigid-body arm: u -> torques by inverse dynamics -> MuJoCo.

At every physics step: read q and omega from MjData, compute u from the controller, set
qacc = u on the controller's own model, call mj_inverse, map qfrc_inverse to ctrl through
the motors, and let MuJoCo integrate. The arm moves only because MuJoCo integrates those
torques; nothing copies a state in.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from controller import forward_kinematics
from controller.law import ControlLaw, TorqueBounds
from sim.arm import one_line, quiet_warnings
from sim.common import (
    INTEGRATORS,
    MAX_NOISE_UPDATES,
    MAX_STEPS,
    MAX_T_FINAL,
    OUTPUT_STEP,
    Array,
    Integrator,
    require_at_most,
    require_positive,
)
from sim.errors import InitialContact, ModelError, OptionError
from sim.physics import compiled
from sim.physics.inverse import InverseDynamics
from sim.physics.queries import GeomQueries
from sim.physics.scene import KEYFRAME, build_model
from sim.physics.stops import why_stop
from sim.physics.stress import Stress
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Contact, Trajectory, contact_episodes

# MuJoCo's enum of each integrator this project allows (`sim.common.INTEGRATORS`).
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
    """The scene's model at the chosen dt and integrator, data at the scenario's start."""
    model = build_model(scenario)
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


Observer = Callable[[mujoco.MjModel, mujoco.MjData, list[Contact]], None]


def simulate_dynamic(
    scenario: Scenario,
    controller: ControlLaw,
    t_final: float,
    options: DynamicOptions,
    observer: Observer | None = None,
) -> Trajectory:
    """Run the closed loop on MuJoCo's rigid-body arm from the scenario's initial state.

    At every physics step t_k: positions and velocities (mj_step1), contacts and
    clearances, u from the controller, qacc = u on the controller's model, mj_inverse,
    ctrl = qfrc_inverse / gear (within the torque limits), mj_step2. The run stops
    early, saying when and which, if a W_i <= 0 at a step (discrete time can jump a
    barrier), if the state turns non-finite or if MuJoCo warns. W, V and the stop are
    those of the true state, whatever noise the controller sees.

    The loop runs compiled (`sim.physics.compiled`) when the law's avoidance functions
    are all affine and the installed MuJoCo is one the compiled path is declared for;
    otherwise, in Python through the bindings, with the same steps.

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
    require_positive("t_final", t_final, OptionError)
    require_at_most("t_final", t_final, MAX_T_FINAL, "s")
    steps = t_final / options.dt
    require_at_most("t_final / dt", steps, MAX_STEPS, "physics steps")
    require_at_most("--control-every", options.stress.control_every, max(1.0, steps), "steps")
    if any(options.stress.noise):
        updates = steps / options.stress.control_every
        require_at_most("noisy control updates", updates, MAX_NOISE_UPDATES, "(drawn at once)")
    with quiet_warnings():
        setup = _Setup.of(scenario, controller, t_final, options)
        table = controller.affine_table() if COMPILED else None
        if table is not None and not compiled.available():
            _notice_once(
                f"note: the compiled loop is declared for MuJoCo "
                f"{', '.join(compiled.SUPPORTED_MUJOCO)}, not {mujoco.__version__}; "
                "running the loop through the bindings (slower, the same physics)"
            )
            table = None
        if table is None:
            return _simulate_python(setup, observer)
        return _simulate_compiled(setup, table, observer)


# Whether dynamic runs may take the compiled loop (tests compare the two paths).
COMPILED = True
_NOTICES: set[str] = set()


def _notice_once(line: str) -> None:
    """One line on stderr, once per process (a sweep of runs says it once)."""
    if line not in _NOTICES:
        _NOTICES.add(line)
        print(line, file=sys.stderr)


@dataclass
class _Setup:
    """What both loops start from."""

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

    @classmethod
    def of(
        cls,
        scenario: Scenario,
        controller: ControlLaw,
        t_final: float,
        options: DynamicOptions,
    ) -> _Setup:
        model, data = prepare(scenario, options)
        stress = options.stress
        inverse = InverseDynamics(model, stress.mass_scale)
        _rehearse(model, data, inverse, scenario)
        n_steps = round(t_final / options.dt)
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
            noise=noise_table(stress, n_steps // stress.control_every + 1),
        )


def noise_table(stress: Stress, updates: int) -> Array | None:
    """The measurement noise of each control update: on q (2) then on omega (2).

    Drawn at once from the seeded generator, in the order a draw per update would take
    (`rng.normal(0, s, 2)` is `s * rng.standard_normal(2)`), so that the compiled loop
    and the Python loop see the same noise; None without noise.
    """
    if not any(stress.noise):
        return None
    z = np.random.default_rng(stress.seed).standard_normal((updates, 4))
    return z * np.repeat(np.array(stress.noise), 2)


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
    except mujoco.FatalError as err:
        raise ModelError(f"model {scenario.model_path}: MuJoCo failed: {one_line(err)}") from None


def _simulate_python(s: _Setup, observer: Observer | None) -> Trajectory:
    try:
        return _python_steps(s, observer)
    except mujoco.FatalError as err:
        raise ModelError(f"MuJoCo failed during the run: {one_line(err)}") from None


def _python_steps(s: _Setup, observer: Observer | None) -> Trajectory:
    model, data, controller = s.model, s.data, s.controller
    geometry = controller.geometry
    control_every = s.options.stress.control_every
    saturated, saturating = 0, False
    tau = np.zeros(2)
    samples: list[tuple[float, Array, Array, Array, float, Array, Array, Array]] = []
    contacts: list[Contact] = []
    min_W = np.full(len(controller.names), np.inf)
    min_clearance = np.full(len(s.queries.clearance_names), np.inf)
    notes: dict[str, tuple[int, float]] = {}  # what the law gave up: (updates, first t)
    stop = None
    for k in range(s.n_steps + 1):
        # Positions and velocities at t_k: collisions and distance sensors of this state.
        mujoco.mj_step1(model, data)
        now = s.queries.contacts(data)
        contacts += now
        if observer is not None:
            observer(model, data, now)
        clearance = s.queries.clearances(data)
        np.minimum(min_clearance, clearance, out=min_clearance)
        q, w = data.qpos.copy(), data.qvel.copy()
        p = forward_kinematics(geometry, q)
        # V and W of this state (and u, from a law that computes them together).
        out = controller.watch(p, q, w, t=k * s.options.dt)
        np.minimum(min_W, out.W, out=min_W)
        # MuJoCo's warning counters only grow: checking at each sample misses none.
        stop = why_stop(controller.names, out.W, float(out.V), data, warnings=k % s.stride == 0)
        if stop is None and k % control_every == 0:
            noise = None if s.noise is None else s.noise[k // control_every]
            t_k = k * s.options.dt
            tau, note = _command(controller, s.inverse, q, w, out.u, noise, s.limit, t_k)
            if note is not None:
                count, first = notes.get(note, (0, k * s.options.dt))
                notes[note] = (count + 1, first)
            if s.limit is not None:
                saturating = bool(np.any(np.abs(tau) > s.limit))
                tau = np.clip(tau, -s.limit, s.limit)  # what the motors apply
        elif stop is not None:
            tau = np.full(2, np.nan)
        if k % s.stride == 0 or stop is not None or k == s.n_steps:
            samples.append((k * s.options.dt, p, q, w, float(out.V), out.W, tau, clearance))
        if stop is not None or k == s.n_steps:
            break
        saturated += saturating
        data.ctrl[:] = tau
        if s.rk4:  # mj_step2 would fall back to Euler; RK4 needs the whole step
            mujoco.mj_step(model, data)
        else:
            mujoco.mj_step2(model, data)
    t, p, q, w, V, W, tau_s, clearance_s = (np.array(c) for c in zip(*samples, strict=True))
    trajectory = _trajectory(
        s, t, p, q, w, V, W, tau_s, clearance_s, stop, contacts, min_W, min_clearance, saturated
    )
    return replace(trajectory, law_notes=notes)


def _simulate_compiled(
    s: _Setup, table: tuple[Array, Array, Array, Array], observer: Observer | None
) -> Trajectory:
    model, data, inverse, controller = s.model, s.data, s.inverse, s.controller
    A, c, beta, law_table = table
    k, m = len(controller.names), len(s.queries.clearance_names)
    rows = s.n_steps // s.stride + 2
    samples = np.zeros((rows, 10))
    sample_W = np.zeros((rows, k))
    sample_clearance = np.zeros((rows, m))
    ints = np.zeros(5, np.int64)
    tau, scratch, out = np.zeros(2), np.zeros(6), np.zeros(4)
    W, gp, gq = np.zeros(k), np.zeros((k, 2)), np.zeros((k, 2))
    min_W, min_clearance = np.full(k, np.inf), np.full(m, np.inf)
    stress = s.options.stress
    addresses = np.array(
        [model._address, data._address, inverse.model._address, inverse.data._address],
        np.uint64,
    )
    # A contact is active below its margin minus gap (`includemargin`); the largest
    # margin bounds that from above.
    watch = float(np.max(model.geom_margin, initial=0.0)) + compiled.CONTACT_WATCH
    settings = np.array((s.options.dt, controller.geometry.l1, controller.geometry.l2, watch))
    flags = np.array(
        (
            s.n_steps,
            s.stride,
            stress.control_every,
            s.rk4,
            s.limit is not None,
            s.noise is not None,
            observer is not None,
            compiled.STEPS_PER_CALL,
        ),
        np.int64,
    )
    limit = np.zeros(2) if s.limit is None else s.limit
    noise = np.zeros((1, 4)) if s.noise is None else s.noise
    contacts: list[Contact] = []
    while True:
        code = compiled.advance(
            addresses,
            data.qpos,
            data.qvel,
            data.ctrl,
            data.sensordata[:m],
            data.warning.number,
            inverse.data.qpos,
            inverse.data.qvel,
            inverse.data.qacc,
            inverse.data.qfrc_inverse,
            inverse.dofs,
            inverse.gear,
            law_table,
            A,
            c,
            beta,
            settings,
            flags,
            limit,
            noise,
            ints,
            tau,
            min_W,
            min_clearance,
            scratch,
            W,
            gp,
            gq,
            out,
            samples,
            sample_W,
            sample_clearance,
        )
        if code != compiled.PAUSE:
            break
        if not ints[compiled.STEP1_DONE]:
            continue  # a long run handing back so that Ctrl-C is seen
        now = s.queries.contacts(data)
        contacts += now
        if observer is not None:
            observer(model, data, now)
    stop = None
    n = int(ints[compiled.SAMPLES])
    if code in (compiled.STOP, compiled.WARN):
        stop = why_stop(controller.names, W, float(scratch[5]), data, warnings=True)
        q, w = data.qpos, data.qvel
        samples[n] = (
            ints[compiled.K] * s.options.dt,
            scratch[0],
            scratch[1],
            q[0],
            q[1],
            w[0],
            w[1],
            scratch[5],
            np.nan,
            np.nan,
        )
        sample_W[n] = W
        sample_clearance[n] = s.queries.clearances(data)
        n += 1
    rec = samples[:n]
    return _trajectory(
        s,
        rec[:, 0],
        rec[:, 1:3],
        rec[:, 3:5],
        rec[:, 5:7],
        rec[:, 7],
        sample_W[:n],
        rec[:, 8:10],
        sample_clearance[:n],
        stop,
        contacts,
        min_W,
        min_clearance,
        int(ints[compiled.SATURATED]),
    )


def _trajectory(
    s: _Setup,
    t: Array,
    p: Array,
    q: Array,
    w: Array,
    V: Array,
    W: Array,
    tau: Array,
    clearance: Array,
    stop: Stop | None,
    contacts: list[Contact],
    min_W: Array,
    min_clearance: Array,
    saturated: int,
) -> Trajectory:
    names, clearance_names = s.controller.names, s.queries.clearance_names
    return Trajectory(
        t=t,
        p=p,
        q=q,
        w=w,
        V=V,
        W=W,
        names=names,
        tau=tau,
        stop=stop,
        min_W={name: float(v) for name, v in zip(names, min_W, strict=True)},
        contacts=contacts,
        contact_episodes=contact_episodes(contacts, s.options.dt),
        clearance=clearance,
        clearance_names=clearance_names,
        saturated_steps=saturated,
        min_clearance={
            name: float(v) for name, v in zip(clearance_names, min_clearance, strict=True)
        },
    )


def _command(
    controller: ControlLaw,
    inverse: InverseDynamics,
    q: Array,
    w: Array,
    u: Array,
    noise: Array | None,
    limit: Array | None,
    t: float,
) -> tuple[Array, str | None]:
    """Motor torques the controller asks for, from the state it measures, and the law's
    note. A law that `uses_dynamics` answers through `command`, so that what it gives up is
    always reported, and gets M and b of its model of the arm under a limit."""
    bounded = limit is not None and controller.uses_dynamics
    if noise is None and not controller.uses_dynamics:
        return inverse.torques(q, w, u), None
    q_m, w_m = (q, w) if noise is None else (q + noise[0:2], w + noise[2:4])
    torque = None
    if bounded:
        M, b = inverse.dynamics(q_m, w_m)
        torque = TorqueBounds(M, b, limit)  # type: ignore[arg-type]
    p_m = forward_kinematics(controller.geometry, q_m)
    command = controller.command(p_m, q_m, w_m, torque, t=t)
    return inverse.torques(q_m, w_m, command.u), command.note
