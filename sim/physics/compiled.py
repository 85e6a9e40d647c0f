"""The closed loop compiled: physics steps, the law and inverse dynamics in one numba loop.

`advance` is the loop's semantics, written once for every law: mj_step1, the law's W, V
and stops, the measured state under noise, u, qacc = u on the controller's own data,
mj_inverse, ctrl = qfrc_inverse / gear (clipped to the torque limits, held between
control updates), the samples, mj_step2 (mj_step for RK4). It knows no law: it calls the
law's two kernel functions (`controller.kernel`), taken as first-class functions, so
that it is compiled once for every law; a law compiled code cannot call has a kernel that
hands each step back to Python, which evaluates it there, the same steps, not a copy.

`advance` calls MuJoCo's C functions (`sim.physics.capi`); MjData's arrays (qpos, qvel,
ctrl, sensordata, the warning counters, the mocap poses, the controller data's qacc and
qfrc_inverse) are NumPy views of the structs, which the compiled code reads and writes
directly. Its arguments come in bundles (`sim.physics.bundles`, named tuples).

It records each step's contacts itself, from MjData's memory (`sim.physics.contacts`).
It hands back to Python (`PAUSE`) whenever Python must act: an observer wants every step
(renders), a law is evaluated in Python (`PAUSE` for W and V, `COMMAND` for u), the law's
kernel hands an update back (`COMMAND`: the CBF filter's QP not solved with every row),
the contact records are full (Python makes room and reads that step's), or, where the
contact layout is not the one checked, a distance sensor reads within `CONTACT_WATCH`
of contact (Python reads MjData.contact); and it stops at a barrier crossing, a
non-finite state (`STOP`), a MuJoCo warning (`WARN`) or a kernel's answer outside its
contract (`REFUSED`: a non-finite u, or a status other than the two), which Python
turns into a `Stop` or an error. Samples, contacts, smallest W and clearances, held
torques and saturation are recorded in arrays the caller owns.

Two hazards of calling the C library directly: nothing checks the signatures, and an
`mju_error` inside a compiled call ends the process instead of raising
`mujoco.FatalError`. So the compiled path is declared only for the MuJoCo versions in
`capi.SUPPORTED_MUJOCO` (whose signatures of those functions were checked), and the caller
takes one step of the same model through the bindings first (`sim.physics.loop`). On any
other version the same code runs in the interpreter, MuJoCo called through the bindings
(`interpreted`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import FunctionType
from typing import Any

import mujoco
import numba
import numpy as np

from controller.compiled import angles_one, ends_one
from controller.kernel import ANSWERED, HAND_BACK, borrowed, command_at, watch_at
from sim.choices import Array
from sim.physics.bundles import (
    COMMANDED,
    CONTACTS,
    CONTROL_EVERY,
    DYNAMICS,
    LIMITED,
    N_STEPS,
    NOISY,
    OBSERVED,
    PAUSE_EACH_STEP,
    PHASE,
    READ_CONTACTS,
    RK4,
    SAMPLES,
    SATURATED,
    SATURATING,
    STATUS,
    STEPPING,
    STEPS_THIS_CALL,
    STRIDE,
    UNREAD,
    ContactViews,
    Inverse,
    K,
    LoopState,
    Plant,
    Records,
    Settings,
)
from sim.physics.capi import full_inertia, inverse, step, step1, step2
from sim.physics.contacts import record_contacts
from sim.physics.mocap import place_obstacles

# Where the loop cannot read contacts itself, a distance sensor within this of a
# contact's margin hands the step to Python [m]. The sensors and the contacts come from
# the same colliders (in the paper variant the deepest contact equals the smallest
# sensor reading to 1e-6 relative), so 1 mm is ample.
CONTACT_WATCH = 1e-3

DONE, PAUSE, STOP, WARN, COMMAND, REFUSED = 0, 1, 2, 3, 4, 5
# Steps the compiled loop runs before it hands back to Python anyway, so that Ctrl-C is
# seen within a second or so (Python checks for signals only between calls). Passed to
# `advance` in its flags, not read as a global, which numba would freeze into the cache.
STEPS_PER_CALL = 100_000


@numba.njit(cache=True, error_model="numpy")
def advance(
    watch_address: int,
    command_address: int,
    plant: Plant,
    contacts: ContactViews,
    inv: Inverse,
    s: Settings,
    st: LoopState,
    rec: Records,
) -> int:
    """Steps k = ints[K] .. n_steps of the closed loop, until done or Python must act.

    The loop's semantics, for every law and an arm of any number n of joints: at each
    step t_k = k dt, the moving obstacles (mocap bodies) put where their paths are at
    t_k; the state after mj_step1; W and V of that true state from the law's `watch` (a
    stop if some W_i <= 0 or V is not finite; a MuJoCo warning checked at sample steps);
    at each control update, the measured state (the true one plus its row of `noise`),
    u of the law's `command` at it (with M and b, as `InverseDynamics.dynamics` computes
    them, where the kernel asks for them under a limit), qacc = u on the controller's
    data, mj_inverse, the torques clipped to the limits and held until the next update;
    the sample; mj_step2 (mj_step for RK4). The active contacts after mj_step1 are
    recorded (`sim.physics.contacts.record_contacts`).

    A law evaluated in Python (`controller.kernel.in_python`) is given W and V at the
    hand-back after mj_step1 (`PAUSE`, phase OBSERVED) and u at every update (`COMMAND`,
    phase COMMANDED: from the measured state in inv.qpos, inv.qvel, into st.u).

    Args:
        watch_address, command_address: Where the law's kernel functions are
            (`controller.kernel.Kernel.addresses`: their entry points).
        plant, contacts, inv, s, st, rec: The bundles (module docstring); st and rec are
            updated.

    Returns:
        DONE (k reached n_steps, sampled), PAUSE (in phase OBSERVED: Python records
        contacts if UNREAD, observes, evaluates a Python law, then calls again; in phase
        STEPPING: the steps of one call ran, call again), COMMAND (the law's kernel
        handed the update back: Python writes u to st.u), REFUSED (a non-finite u, or a
        status other than the two, in ints[STATUS]), STOP (W_i <= 0 or V not finite at
        step K, not sampled) or WARN (MuJoCo warned, at a sample step, not sampled).
    """
    watch, command = watch_at(watch_address), command_at(command_address)
    # The caller holds every array until this returns: none need counting references.
    plant, contacts, inv, s, st, rec = borrowed((plant, contacts, inv, s, st, rec))
    m, d = plant.addresses[0], plant.addresses[1]
    mi, di = plant.addresses[2], plant.addresses[3]
    flags, ints = s.flags, st.ints
    n = plant.qpos.shape[0]
    dt, lengths = s.values[0], s.values[2 : 2 + n]
    limit = s.limit if flags[DYNAMICS] != 0 else s.limit[:0]  # the kernel's, if it asks
    p = st.scratch[0:2]
    k = ints[K]
    stop_at = k + flags[STEPS_THIS_CALL]
    while True:
        phase = ints[PHASE]
        if phase == STEPPING:
            if k >= stop_at:
                ints[K] = k
                return PAUSE
            place_obstacles(s.paths, k * dt, plant.mocap_pos, plant.mocap_quat, st.centre)
            step1(m, d)
            if _observed(flags, s.values[1], plant, contacts, st, rec):
                ints[K] = k
                ints[PHASE] = OBSERVED
                return PAUSE
        _end_effector(plant.qpos, lengths, st.trig[0], st.ends, p)
        control = k % flags[CONTROL_EVERY] == 0
        if phase != COMMANDED:
            ints[K] = k  # where an exception in the kernel leaves it
            st.scratch[2] = watch(k * dt, p, plant.qpos, plant.qvel, s.data, st.work, st.W)
            ints[PHASE] = STEPPING
            code = _checked(flags, k, plant, st)
            if code != DONE:
                return code
            if control:
                measured_p = _measure(flags, k, lengths, plant, inv, s.noise, st)
                if flags[DYNAMICS] != 0:  # tau = M u + b at the measured state
                    for j in range(inv.qacc.shape[0]):
                        inv.qacc[j] = 0.0
                    inverse(mi, di)
                    full_inertia(mi, di, inv.full)
                    _motor_dynamics(inv)
                status = command(
                    k * dt,
                    measured_p,
                    inv.qpos,
                    inv.qvel,
                    flags[NOISY] == 0,
                    inv.M,
                    inv.b,
                    limit,
                    s.data,
                    st.work,
                    st.u,
                )
                if status != ANSWERED:
                    ints[PHASE] = COMMANDED
                    ints[STATUS] = status
                    return COMMAND if status == HAND_BACK else REFUSED
                if not _finite(st.u):
                    ints[STATUS] = status
                    return REFUSED
        ints[PHASE] = STEPPING
        if control:
            for j in range(n):
                inv.qacc[j] = st.u[j]
            inverse(mi, di)
            _torques(flags[LIMITED] != 0, s.limit, inv, st)
        if k % flags[STRIDE] == 0 or k == flags[N_STEPS]:
            _sample(k * dt, plant, st, rec)
        if k == flags[N_STEPS]:
            return DONE
        ints[SATURATED] += ints[SATURATING]
        for j in range(n):
            plant.ctrl[j] = st.tau[j]
        if flags[RK4] != 0:  # mj_step2 would fall back to Euler; RK4 needs the whole step
            step(m, d)
        else:
            step2(m, d)
        k += 1


@numba.njit(cache=True, error_model="numpy", inline="always")
def _observed(
    flags: np.ndarray,
    watch: float,
    plant: Plant,
    contacts: ContactViews,
    st: LoopState,
    rec: Records,
) -> bool:
    """This step's contacts recorded, where the loop reads them and has room; whether
    Python must see the step: each step, to record its contacts (UNREAD set), or, where
    it reads them itself, near contact (a sensor within `watch` [m])."""
    ints = st.ints
    python_reads = flags[READ_CONTACTS] == 0
    if not python_reads:
        listed = min(contacts.ncon[0], contacts.dist.shape[0])
        if ints[CONTACTS] + listed <= rec.contact_ids.shape[0]:
            ints[CONTACTS] = record_contacts(
                listed,
                contacts.time[0],
                contacts.dist,
                contacts.margin,
                contacts.geom,
                contacts.kinds,
                rec.contact_ids,
                rec.contact_values,
                ints[CONTACTS],
            )
        else:  # no room left: Python makes it and records them
            python_reads = True
        near = python_reads
    else:
        nearest = np.inf
        for i in range(plant.sensordata.shape[0]):
            nearest = min(nearest, plant.sensordata[i])
        near = nearest < watch
    ints[UNREAD] = 1 if python_reads else 0
    return flags[PAUSE_EACH_STEP] != 0 or near


@numba.njit(cache=True, error_model="numpy", inline="always")
def _end_effector(q: Array, lengths: Array, trig: Array, ends: Array, p: Array) -> None:
    """The end-effector p (2,) [m] of joint angles q (n,), trig and ends work space."""
    angles_one(q, trig)
    ends_one(lengths, trig, ends)
    p[0], p[1] = ends[q.shape[0] - 1, 0], ends[q.shape[0] - 1, 1]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _checked(flags: np.ndarray, k: int, plant: Plant, st: LoopState) -> int:
    """The smallest W and clearances kept; STOP at a W_i not > 0 (NaN included) or a
    non-finite V, WARN at a MuJoCo warning on a sample step, DONE (go on) otherwise."""
    for i in range(plant.sensordata.shape[0]):
        st.min_clearance[i] = min(st.min_clearance[i], plant.sensordata[i])
    inside = math.isfinite(st.scratch[2])
    for i in range(st.W.shape[0]):
        st.min_W[i] = min(st.min_W[i], st.W[i])
        inside = inside and st.W[i] > 0
    if not inside:
        return STOP
    if k % flags[STRIDE] == 0:
        for i in range(plant.warnings.shape[0]):
            if plant.warnings[i] != 0:
                return WARN
    return DONE


@numba.njit(cache=True, error_model="numpy", inline="always")
def _measure(
    flags: np.ndarray,
    k: int,
    lengths: Array,
    plant: Plant,
    inv: Inverse,
    noise: Array,
    st: LoopState,
) -> Array:
    """The measured state into inv.qpos, inv.qvel (the true one plus its row of noise);
    its end-effector position returned (the true p without noise)."""
    n = plant.qpos.shape[0]
    for j in range(n):
        inv.qpos[j], inv.qvel[j] = plant.qpos[j], plant.qvel[j]
    if flags[NOISY] == 0:
        return st.scratch[0:2]
    row = k // flags[CONTROL_EVERY]
    for j in range(n):
        inv.qpos[j] += noise[row, j]
        inv.qvel[j] += noise[row, n + j]
    angles_one(inv.qpos, st.trig[1])
    ends_one(lengths, st.trig[1], st.ends)
    return st.ends[n - 1]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _motor_dynamics(inv: Inverse) -> None:
    """M and b in motor units from mj_inverse at qacc = 0 and mj_fullM."""
    n = inv.b.shape[0]
    for j in range(n):
        inv.b[j] = inv.qfrc[inv.dofs[j]] / inv.gear[j]
        for i in range(n):
            inv.M[j, i] = inv.full[inv.dofs[j], inv.dofs[i]] / inv.gear[j]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _finite(u: Array) -> bool:
    for j in range(u.shape[0]):
        if not math.isfinite(u[j]):
            return False
    return True


@numba.njit(cache=True, error_model="numpy", inline="always")
def _torques(limited: bool, limit: Array, inv: Inverse, st: LoopState) -> None:
    """tau = mj_inverse's forces / gear, clipped to the limits; SATURATING set."""
    saturating = False
    for j in range(st.tau.shape[0]):
        st.tau[j] = inv.qfrc[inv.dofs[j]] / inv.gear[j]
        if limited:
            saturating = saturating or abs(st.tau[j]) > limit[j]
            st.tau[j] = min(max(st.tau[j], -limit[j]), limit[j])
    if limited:
        st.ints[SATURATING] = 1 if saturating else 0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _sample(t: float, plant: Plant, st: LoopState, rec: Records) -> None:
    """One sample at time t [s]: (t, p, q, w, V, tau), W, the clearances, the mocaps."""
    n = plant.qpos.shape[0]
    row = st.ints[SAMPLES]
    samples = rec.samples
    samples[row, 0], samples[row, 1], samples[row, 2] = t, st.scratch[0], st.scratch[1]
    for j in range(n):
        samples[row, 3 + j] = plant.qpos[j]
        samples[row, 3 + n + j] = plant.qvel[j]
        samples[row, 4 + 2 * n + j] = st.tau[j]
    samples[row, 3 + 2 * n] = st.scratch[2]
    for i in range(st.W.shape[0]):
        rec.W[row, i] = st.W[i]
    for i in range(plant.sensordata.shape[0]):
        rec.clearance[row, i] = plant.sensordata[i]
    for i in range(plant.mocap_pos.shape[0]):
        rec.mocap[row, i, 0] = plant.mocap_pos[i, 0]
        rec.mocap[row, i, 1] = plant.mocap_pos[i, 1]
    st.ints[SAMPLES] = row + 1


def interpreted(
    models: dict[int, mujoco.MjModel],
    datas: dict[int, mujoco.MjData],
    kernels: dict[int, Callable[..., Any]],
) -> Callable[..., int]:
    """`advance`'s own code run by the interpreter, its MuJoCo calls made through the
    bindings (`models` and `datas` by address) and its kernels called as the Python
    objects at their addresses (`kernels`): the loop where the compiled one may not run
    (a MuJoCo version it is not declared for), slower, with the same steps."""

    def bound(f: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> Callable[[int, int], None]:
        return lambda m, d: f(models[m], datas[d])

    source = advance.py_func
    calls = {
        "step1": bound(mujoco.mj_step1),
        "step2": bound(mujoco.mj_step2),
        "step": bound(mujoco.mj_step),
        "inverse": bound(mujoco.mj_inverse),
        "full_inertia": lambda m, d, full: mujoco.mj_fullM(models[m], datas[d], full),
        "borrowed": lambda arrays: arrays,
        "watch_at": kernels.__getitem__,
        "command_at": kernels.__getitem__,
    }
    return FunctionType(source.__code__, {**source.__globals__, **calls}, source.__name__)
