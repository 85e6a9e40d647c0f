"""The controller on the rigid-body arm: u -> torques by inverse dynamics -> MuJoCo.

At every physics step: read q and omega from MjData, compute u from the controller, set
qacc = u on the controller's own model, call mj_inverse, map qfrc_inverse to ctrl through
the motors, and let MuJoCo integrate. The arm moves only because MuJoCo integrates those
torques; nothing copies a state in.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import replace

import mujoco
import numpy as np

from controller import forward_kinematics
from controller.cbf_compiled import CbfTable, CbfWork
from controller.compiled import DISC_COLUMNS
from controller.law import CompiledTable, ControlLaw, LawTable, TorqueBounds
from sim.arm import one_line, quiet_warnings
from sim.common import (
    MAX_NOISE_UPDATES,
    MAX_STEPS,
    MAX_T_FINAL,
    Array,
    require_at_most,
    require_positive,
)
from sim.errors import ModelError, OptionError
from sim.physics import capi, compiled, contacts
from sim.physics.contacts import ContactMemory
from sim.physics.inverse import InverseDynamics
from sim.physics.setup import DynamicOptions as DynamicOptions
from sim.physics.setup import RunSetup
from sim.physics.setup import prepare as prepare
from sim.physics.stops import why_stop
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Contact, Trajectory, contact_episodes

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

    The steps are those of `sim.physics.compiled.advance` for every law: the paper's law
    (its avoidance functions affine or discs) and the CBF filter are evaluated inside
    the compiled loop, any other law (the potential field, a user's) by Python at each
    step. The compiled loop records the contacts itself, from MjData's memory
    (`sim.physics.contacts`). On a MuJoCo version the compiled loop is not declared
    for, the same code is interpreted, and Python reads the contacts near contact.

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
        setup = RunSetup.of(scenario, controller, t_final, options)
        table = controller.compiled_table() if COMPILED else None
        if not capi.available():
            _notice_once(
                f"note: the compiled loop is declared for MuJoCo "
                f"{', '.join(capi.SUPPORTED_MUJOCO)}, not {mujoco.__version__}; "
                "running its steps in the interpreter through the bindings (slower, the "
                "same physics)"
            )
        try:
            return _simulate(setup, table, observer)
        except mujoco.FatalError as err:
            raise ModelError(f"MuJoCo failed during the run: {one_line(err)}") from None


# Whether a law with a compiled table is evaluated compiled, in the loop, or in Python
# like any other law (tests compare the two).
COMPILED = True
# Contact records the loop has room for at first; doubled (at least) whenever full.
CONTACT_RECORDS = 1024
_NOTICES: set[str] = set()


def _notice_once(line: str) -> None:
    """One line on stderr, once per process (a sweep of runs says it once)."""
    if line not in _NOTICES:
        _NOTICES.add(line)
        print(line, file=sys.stderr)


def _simulate(
    s: RunSetup, compiled_law: CompiledTable | None, observer: Observer | None
) -> Trajectory:
    """The steps of `compiled.advance`, and what only Python can do at its hand-backs:
    make room for contact records (and read that step's), call the observer, evaluate
    a law that has no compiled table (and the CBF filter's updates whose QP gave up
    rows), and read contacts where the loop cannot."""
    model, data, inverse, controller = s.model, s.data, s.inverse, s.controller
    k, m = len(controller.names), len(s.queries.clearance_names)
    n = controller.geometry.joints
    if model.nq != n or model.nv != n or model.nu != n:
        raise ModelError(
            f"the model has {model.nq} positions, {model.nv} dofs and {model.nu} motors; "
            f"the law's arm has {n} joints, one hinge and one motor each"
        )
    in_python = compiled_law is None
    kind = compiled.IN_PYTHON if in_python else compiled.LYAPUNOV
    # advance is given both tables: the one of the law it evaluates, and an empty other
    zero = np.zeros((0, DISC_COLUMNS))
    table = LawTable(np.zeros((k, 4 * n)), np.zeros(k), zero, np.zeros(k), np.zeros(2 + 2 * n))
    cbf = CbfTable(np.zeros((0, 4 * n)), np.zeros(0), zero, np.zeros(0, np.int64), np.zeros(0))
    if isinstance(compiled_law, LawTable):
        table = compiled_law
    elif isinstance(compiled_law, CbfTable):
        cbf, kind = compiled_law, compiled.CBF
    elif compiled_law is not None:
        raise TypeError(
            f"compiled_table() gave a {type(compiled_law).__name__}; the compiled loop "
            "knows a LawTable, a CbfTable or None (the law evaluated in Python)"
        )
    work, full = CbfWork.of(n, len(cbf.order)), np.zeros((model.nv, model.nv))
    paths = s.mocap_paths
    mocaps = paths.shape[0]
    rows = s.n_steps // s.stride + 2
    samples = np.zeros((rows, 4 + 3 * n))  # t, p, q, w, V, tau
    sample_W = np.zeros((rows, k))
    sample_clearance = np.zeros((rows, m))
    sample_mocap = np.zeros((rows, mocaps, 2))
    ints = np.zeros(7, np.int64)
    tau, scratch, out = np.zeros(n), np.zeros(3), np.zeros(2 * n)
    trig, ends, J = np.zeros((2, n, 2)), np.zeros((n, 2)), np.zeros((2, n))
    W, gp, gq, wt = np.zeros(k), np.zeros((k, 2)), np.zeros((k, n)), np.zeros(len(table.D))
    min_W, min_clearance = np.full(k, np.inf), np.full(m, np.inf)
    stress = s.options.stress
    addresses = np.array(
        [model._address, data._address, inverse.model._address, inverse.data._address],
        np.uint64,
    )
    read_contacts = _reads_contacts()
    memory = ContactMemory.of(data) if read_contacts else ContactMemory.empty()
    contact_ids = np.zeros((CONTACT_RECORDS, 2), np.int32)
    contact_values = np.zeros((CONTACT_RECORDS, 2))
    # A contact is active below its margin minus gap (`includemargin`); the largest
    # margin bounds that from above.
    watch = float(np.max(model.geom_margin, initial=0.0)) + compiled.CONTACT_WATCH
    settings = np.array((s.options.dt, watch, *controller.geometry.lengths))
    flags = np.array(
        (
            s.n_steps,
            s.stride,
            stress.control_every,
            s.rk4,
            s.limit is not None,
            s.noise is not None,
            observer is not None or in_python,
            compiled.STEPS_PER_CALL,
            kind,
            read_contacts,
        ),
        np.int64,
    )
    limit = np.zeros(n) if s.limit is None else s.limit
    noise = np.zeros((1, 2 * n)) if s.noise is None else s.noise
    advance: Callable[..., int] = compiled.advance
    if not capi.available():
        advance = compiled.interpreted(
            {model._address: model, inverse.model._address: inverse.model},
            {data._address: data, inverse.data._address: inverse.data},
        )
    observed = 0  # contact records the observer has been given
    notes: dict[str, tuple[int, float]] = {}  # what the law gave up: (updates, first t)
    u_watched: Array | None = None
    while True:
        code = advance(
            addresses,
            data.qpos,
            data.qvel,
            data.ctrl,
            data.sensordata[:m],
            data.warning.number,
            memory.ncon,
            memory.time,
            memory.dist,
            memory.margin,
            memory.geom,
            s.queries.kinds,
            inverse.data.qpos,
            inverse.data.qvel,
            inverse.data.qacc,
            inverse.data.qfrc_inverse,
            inverse.dofs,
            inverse.gear,
            table.gains,
            table.A,
            table.c,
            table.D,
            table.beta,
            cbf,
            work,
            full,
            data.mocap_pos,
            paths,
            settings,
            flags,
            limit,
            noise,
            ints,
            tau,
            min_W,
            min_clearance,
            scratch,
            trig,
            ends,
            J,
            W,
            gp,
            gq,
            wt,
            out,
            samples,
            sample_W,
            sample_clearance,
            sample_mocap,
            contact_ids,
            contact_values,
        )
        t_k = float(ints[compiled.K]) * s.options.dt
        if code == compiled.COMMAND:
            if u_watched is not None:  # the law at the true state, as watched
                out[:n] = u_watched
                continue
            q_m, w_m = inverse.data.qpos.copy(), inverse.data.qvel.copy()
            out[:n], note = _command(controller, inverse, q_m, w_m, s.limit, t_k)
            if note is not None:
                count, first = notes.get(note, (0, t_k))
                notes[note] = (count + 1, first)
            continue
        if code != compiled.PAUSE:
            break
        if ints[compiled.PHASE] != compiled.OBSERVED:
            continue  # a long run handing back so that Ctrl-C is seen
        recorded = int(ints[compiled.CONTACTS])
        if ints[compiled.UNREAD]:
            if recorded + data.ncon > len(contact_ids):
                room = max(2 * len(contact_ids), recorded + data.ncon)
                contact_ids = _grown(contact_ids, room)
                contact_values = _grown(contact_values, room)
            recorded = ints[compiled.CONTACTS] = s.queries.record(
                data, contact_ids, contact_values, recorded
            )
        if observer is not None:
            now = slice(observed, recorded)  # step K's: the observer sees every step
            observer(model, data, s.queries.as_contacts(contact_ids[now], contact_values[now]))
            observed = recorded
        if in_python:
            q, w = data.qpos.copy(), data.qvel.copy()
            watched = controller.watch(forward_kinematics(controller.geometry, q), q, w, t=t_k)
            W[:], scratch[2] = watched.W, watched.V
            if s.noise is None and not controller.uses_dynamics:
                u_watched = watched.u
    stop = None
    count = int(ints[compiled.SAMPLES])
    if code in (compiled.STOP, compiled.WARN):
        stop = why_stop(controller.names, W, float(scratch[2]), data, warnings=True)
        t_stop = ints[compiled.K] * s.options.dt
        samples[count] = (t_stop, *scratch[0:2], *data.qpos, *data.qvel, scratch[2], *tau * np.nan)
        sample_W[count] = W
        sample_clearance[count] = s.queries.clearances(data)
        sample_mocap[count] = data.mocap_pos[:, :2]
        count += 1
    rec = samples[:count]
    recorded = int(ints[compiled.CONTACTS])
    records = s.queries.as_contacts(contact_ids[:recorded], contact_values[:recorded])
    trajectory = _trajectory(
        s,
        rec[:, 0],
        rec[:, 1:3],
        rec[:, 3 : 3 + n],
        rec[:, 3 + n : 3 + 2 * n],
        rec[:, 3 + 2 * n],
        sample_W[:count],
        rec[:, 4 + 2 * n :],
        sample_clearance[:count],
        stop,
        records,
        min_W,
        min_clearance,
        int(ints[compiled.SATURATED]),
    )
    return replace(
        trajectory,
        law_notes=notes,
        mocap_names=s.mocap_names,
        mocap_positions=sample_mocap[:count],
    )


def _reads_contacts() -> bool:
    """Whether the compiled loop reads the contacts itself: where it runs compiled and
    the contact layout agrees with the bindings (`contacts.layout_agrees`), which
    should not fail on a declared MuJoCo; it says once if it does."""
    if not capi.available():
        return False
    if contacts.layout_agrees():
        return True
    _notice_once(
        f"note: MuJoCo {mujoco.__version__}'s contacts are not where the compiled loop "
        "reads them; reading them through the bindings at each step near contact "
        "(slower, the same records)"
    )
    return False


def _grown(records: np.ndarray, rows: int) -> np.ndarray:
    """`records` with room for `rows` in all, the first ones kept."""
    grown = np.zeros((rows, *records.shape[1:]), records.dtype)
    grown[: len(records)] = records
    return grown


def _trajectory(
    s: RunSetup,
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
    limit: Array | None,
    t: float,
) -> tuple[Array, str | None]:
    """u of a law evaluated in Python at the state it measures [rad/s^2], and its note.
    A law that `uses_dynamics` gets M and b of its model of the arm under a limit."""
    torque = None
    if limit is not None and controller.uses_dynamics:
        M, b = inverse.dynamics(q, w)
        torque = TorqueBounds(M, b, limit)
    command = controller.command(forward_kinematics(controller.geometry, q), q, w, torque, t=t)
    return command.u, command.note
