"""The closed loop compiled: physics steps, the law and inverse dynamics in one numba loop.

`advance` is the loop's semantics, written once for every law: mj_step1, the law's W, V
and stops, the measured state under noise, u, qacc = u on the controller's own data,
mj_inverse, ctrl = qfrc_inverse / gear (clipped to the torque limits, held between
control updates), the samples, mj_step2 (mj_step for RK4). The paper's law
(`controller.compiled.law`) and the CBF filter (`controller.cbf_compiled`) are
evaluated inside it; any other law is evaluated by Python at two hand-backs per step, so
that it runs the same steps, not a copy of them.

`advance` calls MuJoCo's C functions (`sim.physics.capi`); MjData's arrays (qpos, qvel,
ctrl, sensordata, the warning counters, the controller data's qacc and qfrc_inverse)
are NumPy views of the structs, which the compiled code reads and writes directly.

It records each step's contacts itself, from MjData's memory (`sim.physics.contacts`).
It hands back to Python (`PAUSE`) whenever Python must act: an observer wants every step
(renders), a law is evaluated in Python (`PAUSE` for W and V, `COMMAND` for u), the CBF
filter's QP at an update was not solved with every row (`COMMAND`: Python's u and note), the
contact records are full (Python makes room and reads that step's), or, where the
contact layout is not the one checked, a distance sensor reads within `CONTACT_WATCH`
of contact (Python reads MjData.contact); and it stops at a barrier crossing, a
non-finite state (`STOP`) or a MuJoCo warning (`WARN`), which Python turns into a
`Stop`. Samples, contacts, smallest W and clearances, held torques and saturation are
recorded in arrays the caller owns.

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

import mujoco
import numba
import numpy as np

from controller.cbf_compiled import (
    SOLVED,
    CbfTable,
    CbfWork,
    cbf_rows_one,
    cbf_watch_one,
    rows_from_terms_one,
    solve_rows_one,
)
from controller.compiled import angles_one, avoidance_one, ends_one, law, path_one
from sim.common import Array
from sim.physics.capi import full_inertia, inverse, step, step1, step2
from sim.physics.contacts import record_contacts

# Where the loop cannot read contacts itself, a distance sensor within this of a
# contact's margin hands the step to Python [m]. The sensors and the contacts come from
# the same colliders (in the paper variant the deepest contact equals the smallest
# sensor reading to 1e-6 relative), so 1 mm is ample.
CONTACT_WATCH = 1e-3

DONE, PAUSE, STOP, WARN, COMMAND = 0, 1, 2, 3, 4
# Which law `advance` evaluates (flags[8]): the paper's from its `LawTable`, the CBF
# filter from its `CbfTable`, or any law in Python at the hand-backs.
LYAPUNOV, CBF, IN_PYTHON = 0, 1, 2
# Steps the compiled loop runs before it hands back to Python anyway, so that Ctrl-C is
# seen within a second or so (Python checks for signals only between calls). Passed to
# `advance` in its flags, not read as a global, which numba would freeze into the cache.
STEPS_PER_CALL = 100_000

# Indices of the integer state `ints` that `advance` reads and updates.
K, SAMPLES, SATURATED, PHASE, SATURATING, CONTACTS, UNREAD = 0, 1, 2, 3, 4, 5, 6
# Where step K stands: mj_step1 not yet called; called and handed to Python; its
# measured state handed to Python for u.
STEPPING, OBSERVED, COMMANDED = 0, 1, 2


@numba.njit(cache=True, error_model="numpy")
def advance(
    addresses: np.ndarray,
    qpos: Array,
    qvel: Array,
    ctrl: Array,
    sensordata: Array,
    warnings: np.ndarray,
    contact_count: np.ndarray,
    contact_time: Array,
    contact_dist: Array,
    contact_margin: Array,
    contact_geom: np.ndarray,
    geom_kinds: np.ndarray,
    iqpos: Array,
    iqvel: Array,
    iqacc: Array,
    iqfrc: Array,
    dofs: np.ndarray,
    gear: Array,
    table: Array,
    A: Array,
    c: Array,
    D: Array,
    beta: Array,
    cbf: CbfTable,
    work: CbfWork,
    full: Array,
    mocap_pos: Array,
    mocap_paths: Array,
    settings: Array,
    flags: np.ndarray,
    limit: Array,
    noise: Array,
    ints: np.ndarray,
    tau: Array,
    min_W: Array,
    min_clearance: Array,
    scratch: Array,
    trig: Array,
    ends: Array,
    J: Array,
    W: Array,
    gp: Array,
    gq: Array,
    wt: Array,
    out: Array,
    samples: Array,
    sample_W: Array,
    sample_clearance: Array,
    sample_mocap: Array,
    contact_ids: np.ndarray,
    contact_values: Array,
) -> int:
    """Steps k = ints[K] .. n_steps of the closed loop, until done or Python must act.

    The loop's semantics, for every law and an arm of any number n of joints: at each
    step t_k = k dt, the moving obstacles (mocap bodies) put where their paths are at
    t_k; the state after mj_step1; W and V of that true state (a stop if some W_i <= 0
    or V is not finite; a MuJoCo warning checked at sample steps); at each control
    update, the measured state (the true one plus its row of `noise`), u of the law at
    it, qacc = u on the controller's data, mj_inverse, the torques clipped to the limits
    and held until the next update; the sample; mj_step2 (mj_step for RK4). The active
    contacts after mj_step1 are recorded (`sim.physics.contacts.record_contacts`).

    The paper's law (flags[8] = LYAPUNOV) is evaluated here from its table (affine and
    disc functions, `controller.compiled.avoidance_one`, the discs where they are at t_k).
    So is the CBF filter (flags[8] = CBF): its h_i as W and its V at the true state
    (`controller.cbf_compiled.cbf_watch_one`), and at a control update its QP at the
    measured state (`cbf_one`'s steps; without noise from the watch's own terms), under a
    limit with M and b as `InverseDynamics.dynamics`
    computes them (mj_inverse at qacc = 0, mj_fullM); where the QP is not solved with
    every row, Python evaluates that update (`COMMAND`: the law's note names the rows
    that contradict). For a law numba cannot call (flags[8] = IN_PYTHON) Python evaluates
    it, at two hand-backs: after mj_step1 (`PAUSE`, phase OBSERVED) it writes W (k,) and
    V (scratch[2]) of the true state; at a control update (`COMMAND`, phase COMMANDED)
    it reads the measured state from iqpos, iqvel and writes u to out[0:n]. Either way
    it calls again.

    Args:
        addresses: Plant model, plant data, controller model, controller data (4,).
        qpos: Plant joint angles (n,) [rad] (a view of MjData).
        qvel: Plant joint rates (n,) [rad/s].
        ctrl: Plant motor commands (n,).
        sensordata: Distance sensors, one per arm-obstacle pair (m,) [m].
        warnings: MuJoCo's warning counters (number of each warning).
        contact_count: MjData's number of contacts (1,) (`ContactMemory`).
        contact_time: MjData's time (1,) [s].
        contact_dist: Each contact's distance (capacity,) [m].
        contact_margin: Each contact's includemargin (capacity,) [m].
        contact_geom: Each contact's geom ids (capacity, 2).
        geom_kinds: Each geom's bits, ARM and OBSTACLE (ngeom,).
        iqpos: Controller data's qpos (n,): the measured angles at a control update.
        iqvel: Controller data's qvel (n,): the measured rates.
        iqacc: Controller data's qacc (n,).
        iqfrc: Controller data's qfrc_inverse (nv,).
        dofs: DOF of each motor's joint (n,).
        gear: Each motor's gear (n,).
        table: (target x, target y, alpha (n), lengths (n)) of a compiled law.
        A: Affine avoidance coefficients (ka, 4n) of a compiled law.
        c: Affine avoidance offsets (ka,).
        D: Disc avoidance rows (kd, 9) of a compiled law, after the affine ones.
        beta: Control parameters (k,), k = ka + kd.
        cbf: The CBF filter's table, of k barriers, when flags[8] = CBF.
        work: Its work space (`controller.cbf_compiled.CbfWork.of`).
        full: Work space: the controller model's dense inertia (nv, nv) (mj_fullM).
        mocap_pos: The plant's mocap body positions (mocaps, 3) [m] (a view of MjData).
        mocap_paths: The path of each mocap body (mocaps, 7) (`controller.paths`).
        settings: (dt [s], contact watch threshold [m], l_1..l_n [m]).
        flags: (n_steps, stride, control_every, rk4, limited, noisy, pause_each_step,
            steps_per_call, law, read_contacts): without read_contacts the
            contact views are not read, and Python reads step K's contacts at each
            pause in phase OBSERVED.
        limit: Torque limits (n,) [N m], used when limited.
        noise: Measurement noise per control update (updates, 2n): on q, then on omega.
        ints: Loop state, updated: K (next step), SAMPLES (recorded), SATURATED (steps),
            PHASE (where step K stands: STEPPING, OBSERVED, COMMANDED), SATURATING,
            CONTACTS (records), UNREAD (1 when Python is to record step K's contacts).
        tau: Torques held over the steps (n,) [N m], updated.
        min_W: Smallest W per function so far (k,), updated.
        min_clearance: Smallest clearance per pair so far (m,), updated.
        scratch: On return, the true end-effector p (scratch[0:2]) and V (scratch[2])
            at step K (3,).
        trig: Work space: cosines and sines of the links' angles, true and measured
            (2, n, 2).
        ends: Work space: the links' far ends (n, 2).
        J: Work space: the law's Jacobian (2, n).
        W: Work space and, on return, W at step K (k,).
        gp: Work space (k, 2).
        gq: Work space (k, n).
        wt: Work space (kd,).
        out: Work space and, on return, u (out[0:n]) of the last control update and, for
            the paper's law, G (out[n:2n]) (2n,).
        samples: Out: per sample (t, p, q, w, V, tau) (rows, 4 + 3n).
        sample_W: Out: W per sample (rows, k).
        sample_clearance: Out: clearance per sample (rows, m).
        sample_mocap: Out: each mocap body's (x, y) per sample (rows, mocaps, 2) [m].
        contact_ids: Out: per contact record (arm geom, other geom) (records, 2).
        contact_values: Out: per contact record (time [s], depth [m]) (records, 2).

    Returns:
        DONE (k reached n_steps, sampled), PAUSE (in phase OBSERVED: Python records
        contacts if UNREAD, observes, evaluates a Python law, then calls again; in phase
        STEPPING:
        flags[7] steps ran, call again), COMMAND (a Python law's u is due, or the CBF
        filter's where its QP gave up rows: Python writes it to out[0:n]), STOP
        (W_i <= 0 or V not finite at step K, not sampled) or WARN (MuJoCo warned, at a
        sample step, not sampled).
    """
    m, d, mi, di = addresses[0], addresses[1], addresses[2], addresses[3]
    n = qpos.shape[0]
    dt, watch, lengths = settings[0], settings[1], settings[2 : 2 + n]
    n_steps, stride, control_every = flags[0], flags[1], flags[2]
    rk4, limited, noisy, pause_each_step = flags[3] != 0, flags[4] != 0, flags[5] != 0, flags[6]
    kind, read_contacts = flags[8], flags[9] != 0
    in_python = kind == IN_PYTHON
    cbf_limit = limit if limited else limit[:0]  # no torque rows without a limit
    p, true_trig, measured_trig = scratch[0:2], trig[0], trig[1]
    centre = np.empty((3, 2))
    k = ints[K]
    stop_at = k + flags[7]
    while True:
        phase = ints[PHASE]
        if phase == STEPPING:
            if k >= stop_at:
                ints[K] = k
                return PAUSE
            for i in range(mocap_paths.shape[0]):
                path_one(mocap_paths[i], k * dt, centre)
                mocap_pos[i, 0], mocap_pos[i, 1] = centre[0, 0], centre[0, 1]
            step1(m, d)
            python_reads = not read_contacts  # Python records step k's contacts
            if read_contacts:
                listed = min(contact_count[0], contact_dist.shape[0])
                if ints[CONTACTS] + listed <= contact_ids.shape[0]:
                    ints[CONTACTS] = record_contacts(
                        listed,
                        contact_time[0],
                        contact_dist,
                        contact_margin,
                        contact_geom,
                        geom_kinds,
                        contact_ids,
                        contact_values,
                        ints[CONTACTS],
                    )
                else:  # no room left: Python makes it and records them
                    python_reads = True
                for_contacts = python_reads
            else:  # at the steps near contact
                nearest = np.inf
                for i in range(sensordata.shape[0]):
                    nearest = min(nearest, sensordata[i])
                for_contacts = nearest < watch
            if pause_each_step != 0 or for_contacts:
                ints[K] = k
                ints[PHASE] = OBSERVED
                ints[UNREAD] = 1 if python_reads else 0
                return PAUSE
        angles_one(qpos, true_trig)
        ends_one(lengths, true_trig, ends)
        p[0], p[1] = ends[n - 1, 0], ends[n - 1, 1]
        control = k % control_every == 0
        if phase != COMMANDED:
            for i in range(sensordata.shape[0]):
                min_clearance[i] = min(min_clearance[i], sensordata[i])
            if kind == LYAPUNOV:
                avoidance_one(A, c, D, lengths, p, qpos, k * dt, true_trig, ends, W, gp, gq, wt)
                scratch[2] = law(p, qpos, qvel, table, beta, true_trig, W, gp, gq, J, out)
            elif kind == CBF:
                # a = dh/dq into the QP's first rows: an update at this state reuses them
                rows = work.G[: W.shape[0]]
                scratch[2] = cbf_watch_one(
                    cbf, p, qpos, qvel, k * dt, true_trig, J, W, rows, work.ht, work.c
                )
            smallest = np.inf
            for i in range(W.shape[0]):
                min_W[i] = min(min_W[i], W[i])
                smallest = min(smallest, W[i])
            ints[K] = k
            ints[PHASE] = STEPPING
            if not (smallest > 0 and math.isfinite(scratch[2])):
                return STOP
            if k % stride == 0:
                for i in range(warnings.shape[0]):
                    if warnings[i] != 0:
                        return WARN
            if control:
                for j in range(n):
                    iqpos[j], iqvel[j] = qpos[j], qvel[j]
                if noisy:
                    row = k // control_every
                    for j in range(n):
                        iqpos[j] += noise[row, j]
                        iqvel[j] += noise[row, n + j]
                if in_python:
                    ints[PHASE] = COMMANDED
                    return COMMAND
                measured_p = p
                if noisy:  # the law at the measured state; W sampled at the true one below
                    angles_one(iqpos, measured_trig)
                    ends_one(lengths, measured_trig, ends)
                    measured_p = ends[n - 1]
                if noisy and kind == LYAPUNOV:
                    avoidance_one(
                        A,
                        c,
                        D,
                        lengths,
                        measured_p,
                        iqpos,
                        k * dt,
                        measured_trig,
                        ends,
                        W,
                        gp,
                        gq,
                        wt,
                    )
                    law(measured_p, iqpos, iqvel, table, beta, measured_trig, W, gp, gq, J, out)
                if kind == CBF:
                    if limited:  # tau = M u + b at the measured state, in motor units
                        for j in range(iqacc.shape[0]):
                            iqacc[j] = 0.0
                        inverse(mi, di)
                        full_inertia(mi, di, full)
                        for j in range(n):
                            work.b[j] = iqfrc[dofs[j]] / gear[j]
                            for i in range(n):
                                work.M[j, i] = full[dofs[j], dofs[i]] / gear[j]
                    if noisy:  # the QP at the measured state, its terms computed there
                        cbf_rows_one(
                            cbf,
                            measured_p,
                            iqpos,
                            iqvel,
                            k * dt,
                            work.M,
                            work.b,
                            cbf_limit,
                            work.h,
                            work.G,
                            work.g,
                            work.u_nom,
                        )
                    else:  # the true state's: the watch's terms, in W and the rows
                        rows_from_terms_one(
                            cbf,
                            p,
                            qvel,
                            J,
                            W,
                            work.ht,
                            work.c,
                            work.M,
                            work.b,
                            cbf_limit,
                            work.G,
                            work.g,
                            work.u_nom,
                        )
                    k_cbf, rows_limited = W.shape[0], cbf_limit.shape[0]
                    status = solve_rows_one(
                        k_cbf, rows_limited, work.G, work.g, work.u_nom, out[:n], work.lam
                    )
                    if status != SOLVED:  # Python says what was given up, or raises
                        ints[PHASE] = COMMANDED
                        return COMMAND
        ints[PHASE] = STEPPING
        if control:
            for j in range(n):
                iqacc[j] = out[j]
            inverse(mi, di)
            saturating = False
            for j in range(n):
                tau[j] = iqfrc[dofs[j]] / gear[j]
                if limited:
                    saturating = saturating or abs(tau[j]) > limit[j]
                    tau[j] = min(max(tau[j], -limit[j]), limit[j])
            if limited:
                ints[SATURATING] = 1 if saturating else 0
        if k % stride == 0 or k == n_steps:
            row = ints[SAMPLES]
            samples[row, 0], samples[row, 1], samples[row, 2] = k * dt, p[0], p[1]
            for j in range(n):
                samples[row, 3 + j] = qpos[j]
                samples[row, 3 + n + j] = qvel[j]
                samples[row, 4 + 2 * n + j] = tau[j]
            samples[row, 3 + 2 * n] = scratch[2]
            if kind != LYAPUNOV:
                for i in range(W.shape[0]):
                    sample_W[row, i] = W[i]
            else:  # W at the true state: a noisy update reused W for the measured one
                avoidance_one(
                    A, c, D, lengths, p, qpos, k * dt, true_trig, ends, sample_W[row], gp, gq, wt
                )
            for i in range(sensordata.shape[0]):
                sample_clearance[row, i] = sensordata[i]
            for i in range(mocap_paths.shape[0]):
                sample_mocap[row, i, 0] = mocap_pos[i, 0]
                sample_mocap[row, i, 1] = mocap_pos[i, 1]
            ints[SAMPLES] = row + 1
        if k == n_steps:
            return DONE
        ints[SATURATED] += ints[SATURATING]
        for j in range(n):
            ctrl[j] = tau[j]
        if rk4:  # mj_step2 would fall back to Euler; RK4 needs the whole step
            step(m, d)
        else:
            step2(m, d)
        k += 1


def interpreted(
    models: dict[int, mujoco.MjModel], datas: dict[int, mujoco.MjData]
) -> Callable[..., int]:
    """`advance`'s own code run by the interpreter, its MuJoCo calls made through the
    bindings (`models` and `datas` by address): the loop where the compiled one may not
    run (a MuJoCo version it is not declared for), slower, with the same steps."""

    def bound(f: Callable[[mujoco.MjModel, mujoco.MjData], None]) -> Callable[[int, int], None]:
        return lambda m, d: f(models[m], datas[d])

    source = advance.py_func
    calls = {
        "step1": bound(mujoco.mj_step1),
        "step2": bound(mujoco.mj_step2),
        "step": bound(mujoco.mj_step),
        "inverse": bound(mujoco.mj_inverse),
        "full_inertia": lambda m, d, full: mujoco.mj_fullM(models[m], datas[d], full),
    }
    return FunctionType(source.__code__, {**source.__globals__, **calls}, source.__name__)


@numba.njit(cache=True, error_model="numpy")
def replay(addresses: np.ndarray, ctrl: Array, torques: Array) -> None:
    """mj_step with the given torques (steps, n), open loop: the benchmark's compiled floor."""
    m, d = addresses[0], addresses[1]
    for k in range(torques.shape[0]):
        for j in range(torques.shape[1]):
            ctrl[j] = torques[k, j]
        step(m, d)
