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
from typing import Any

import mujoco
import numpy as np

from controller import forward_kinematics
from controller.kernel import ANSWERED, HAND_BACK, Kernel, in_python
from controller.laws.base import ControlLaw, TorqueBounds
from sim.choices import Array
from sim.errors import ModelError, OptionError, RunFailed
from sim.kernel_switch import KERNELS, kernels_in_python
from sim.limits import MAX_NOISE_UPDATES, MAX_STEPS, MAX_T_FINAL
from sim.mujoco_messages import one_line, quiet_warnings
from sim.physics import bundles, capi, compiled, contacts
from sim.physics.inverse import InverseDynamics
from sim.physics.loop_arguments import loop_arguments
from sim.physics.setup import DynamicOptions as DynamicOptions
from sim.physics.setup import RunSetup
from sim.physics.setup import prepare as prepare
from sim.physics.stop_checks import why_stop
from sim.scenario import Scenario
from sim.stop import Stop
from sim.trajectory import Contact, Trajectory, contact_episodes
from sim.value_checks import require_at_most, require_positive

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

    The steps are those of `sim.physics.compiled.advance` for every law: a law with a
    kernel (the paper's, the CBF filter, a law file's that gives one) is called through
    it, compiled; any other (the potential field, a law file without one) by Python at
    each step. The compiled loop records the contacts itself, from MjData's memory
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
        kernel = controller.kernel() if COMPILED else None
        if kernels_in_python():
            _notice_once(
                f"note: {KERNELS}=python: the loop's steps in the interpreter, the law's "
                "kernel run as Python code (slower, the same physics)"
            )
        elif not capi.available():
            _notice_once(
                f"note: the compiled loop is declared for MuJoCo "
                f"{', '.join(capi.SUPPORTED_MUJOCO)}, not {mujoco.__version__}; "
                "running its steps in the interpreter through the bindings (slower, the "
                "same physics)"
            )
        try:
            return _simulate(setup, kernel, observer)
        except mujoco.FatalError as err:
            raise ModelError(f"MuJoCo failed during the run: {one_line(err)}") from None


# Whether a law with a kernel is evaluated compiled, in the loop, or in Python like any
# other law (tests compare the two).
COMPILED = True
_NOTICES: set[str] = set()


def _notice_once(line: str) -> None:
    """One line on stderr, once per process (a sweep of runs says it once)."""
    if line not in _NOTICES:
        _NOTICES.add(line)
        print(line, file=sys.stderr)


def _simulate(s: RunSetup, kernel: Kernel | None, observer: Observer | None) -> Trajectory:
    """The steps of `compiled.advance`, and what only Python can do at its hand-backs:
    make room for contact records (and read that step's), call the observer, evaluate
    a law that has no kernel (and the updates a kernel hands back: the CBF filter's
    whose QP gave up rows), and read contacts where the loop cannot."""
    model, data, inverse, controller = s.model, s.data, s.inverse, s.controller
    n = controller.geometry.joints
    if model.nq != n or model.nv != n or model.nu != n:
        raise ModelError(
            f"the model has {model.nq} positions, {model.nv} dofs and {model.nu} motors; "
            f"the law's arm has {n} joints, one hinge and one motor each"
        )
    if kernel is None:
        kernel = in_python(type(controller).__name__)
    python_law = kernel.python_watches
    plant, contact_views, inv, settings, st, records = loop_arguments(
        s, kernel, observer is not None or python_law, _reads_contacts()
    )
    ints, W = st.ints, st.W
    advance: Callable[..., int] = compiled.advance
    if _runs_compiled():
        watch_at, command_at = kernel.addresses()
    else:  # the kernel's Python code, by keys of the interpreter's own
        watch_at, command_at = 1, 2
        advance = compiled.interpreted(
            {model._address: model, inverse.model._address: inverse.model},
            {data._address: data, inverse.data._address: inverse.data},
            {
                watch_at: _reporting(kernel.python_one("watch"), "watch", kernel.label),
                command_at: _reporting(kernel.python_one("command"), "command", kernel.label),
            },
        )
    observed = 0  # contact records the observer has been given
    notes: dict[str, tuple[int, float]] = {}  # what the law gave up: (updates, first t)
    u_watched: Array | None = None
    while True:
        bundled = (plant, contact_views, inv, settings, st, records)
        try:
            code = advance(watch_at, command_at, *bundled)
        except (RunFailed, mujoco.FatalError):
            raise
        except Exception as err:  # raised in a kernel's compiled code, at step K
            t_k = float(ints[bundles.K]) * s.options.dt
            raise RunFailed(
                f"{kernel.label}: its kernel raised {type(err).__name__} at t = {t_k:.4f} s: "
                f"{one_line(err)}"
            ) from None
        t_k = float(ints[bundles.K]) * s.options.dt
        if code == compiled.REFUSED:
            raise RunFailed(_refused(kernel.label, int(ints[bundles.STATUS]), st.u, t_k))
        if code == compiled.COMMAND:
            if u_watched is not None:  # the law at the true state, as watched
                st.u[:] = u_watched
                continue
            q_m, w_m = inverse.data.qpos.copy(), inverse.data.qvel.copy()
            st.u[:], note = _command(controller, inverse, q_m, w_m, s.limit, t_k)
            if note is not None:
                count, first = notes.get(note, (0, t_k))
                notes[note] = (count + 1, first)
            continue
        if code != compiled.PAUSE:
            break
        if ints[bundles.PHASE] != bundles.OBSERVED:
            continue  # a long run handing back so that Ctrl-C is seen
        recorded = int(ints[bundles.CONTACTS])
        if ints[bundles.UNREAD]:
            if recorded + data.ncon > len(records.contact_ids):
                room = max(2 * len(records.contact_ids), recorded + data.ncon)
                records = records._replace(
                    contact_ids=_grown(records.contact_ids, room),
                    contact_values=_grown(records.contact_values, room),
                )
            recorded = ints[bundles.CONTACTS] = s.queries.record(
                data, records.contact_ids, records.contact_values, recorded
            )
        if observer is not None:
            now = slice(observed, recorded)  # step K's: the observer sees every step
            seen = s.queries.as_contacts(records.contact_ids[now], records.contact_values[now])
            observer(model, data, seen)
            observed = recorded
        if python_law:
            q, w = data.qpos.copy(), data.qvel.copy()
            watched = controller.watch(forward_kinematics(controller.geometry, q), q, w, t=t_k)
            W[:], st.work[0] = watched.W, watched.V
            if s.noise is None and not controller.uses_dynamics:
                u_watched = watched.u
    return _finished(s, code, st, records, notes)


def _finished(
    s: RunSetup,
    code: int,
    st: bundles.LoopState,
    records: bundles.Records,
    notes: dict[str, tuple[int, float]],
) -> Trajectory:
    """The run's trajectory from what the loop recorded; at a stop or a warning, why,
    and the state there as the last sample (its torques NaN: none were applied)."""
    data, controller, n = s.data, s.controller, s.controller.geometry.joints
    ints, W, scratch = st.ints, st.W, st.scratch
    stop = None
    count = int(ints[bundles.SAMPLES])
    if code in (compiled.STOP, compiled.WARN):
        stop = why_stop(controller.names, W, float(scratch[2]), data, warnings=True)
        t_stop = ints[bundles.K] * s.options.dt
        nan = st.tau * np.nan
        records.samples[count] = (t_stop, *scratch[0:2], *data.qpos, *data.qvel, scratch[2], *nan)
        records.W[count] = W
        records.clearance[count] = s.queries.clearances(data)
        records.mocap[count] = data.mocap_pos[:, :2]
        count += 1
    rec = records.samples[:count]
    recorded = int(ints[bundles.CONTACTS])
    contacts_seen = s.queries.as_contacts(
        records.contact_ids[:recorded], records.contact_values[:recorded]
    )
    trajectory = _trajectory(
        s,
        rec[:, 0],
        rec[:, 1:3],
        rec[:, 3 : 3 + n],
        rec[:, 3 + n : 3 + 2 * n],
        rec[:, 3 + 2 * n],
        records.W[:count],
        rec[:, 4 + 2 * n :],
        records.clearance[:count],
        stop,
        contacts_seen,
        st.min_W,
        st.min_clearance,
        int(ints[bundles.SATURATED]),
    )
    return replace(
        trajectory,
        law_notes=notes,
        mocap_names=s.mocap_names,
        mocap_positions=records.mocap[:count],
    )


def _reads_contacts() -> bool:
    """Whether the compiled loop reads the contacts itself: where it runs compiled and
    the contact layout agrees with the bindings (`contacts.layout_agrees`), which
    should not fail on a declared MuJoCo; it says once if it does."""
    if not _runs_compiled():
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


def _refused(label: str, status: int, u: Array, t: float) -> str:
    """What a kernel answered outside its contract, one line."""
    if status not in (ANSWERED, HAND_BACK):
        return (
            f"{label}: its kernel's command returned {status} at t = {t:.4f} s; allowed: "
            f"{ANSWERED} (u written) or {HAND_BACK} (Python answers the update)"
        )
    return (
        f"{label}: its kernel's command gave u = {u.tolist()} at t = {t:.4f} s; "
        "allowed: finite values [rad/s^2]"
    )


def _runs_compiled() -> bool:
    """Whether the loop runs compiled: on a declared MuJoCo, its kernels not in Python."""
    return capi.available() and not kernels_in_python()


def _reporting(function: Callable[..., Any], name: str, label: str) -> Callable[..., Any]:
    """A kernel function run as Python code, what it raises as one line with the time."""

    def call(t: float, *args: Any) -> Any:
        try:
            return function(t, *args)
        except Exception as err:  # the law's code: any failure is one line
            raise RunFailed(
                f"{label}: its kernel's {name} raised {type(err).__name__} at t = {t:.4f} s: {err}"
            ) from None

    return call
