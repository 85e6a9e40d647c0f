"""The compiled loop's arguments, bundled: named tuples, which numba passes as they are.

The plant's views (`Plant`), the contact memory (`ContactViews`), the controller's data
(`Inverse`), the run's settings (`Settings`), the loop's state (`LoopState`) and what it
records (`Records`); the indices of the settings' flags and of the state's integers.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sim.choices import Array

# Indices of the integer state `LoopState.ints` that `advance` reads and updates.
K, SAMPLES, SATURATED, PHASE, SATURATING, CONTACTS, UNREAD, STATUS = 0, 1, 2, 3, 4, 5, 6, 7
# Where step K stands: mj_step1 not yet called; called and handed to Python; its
# measured state handed to Python for u.
STEPPING, OBSERVED, COMMANDED = 0, 1, 2
# Indices of `Settings.flags`.
N_STEPS, STRIDE, CONTROL_EVERY, RK4, LIMITED, NOISY, PAUSE_EACH_STEP = 0, 1, 2, 3, 4, 5, 6
STEPS_THIS_CALL, DYNAMICS, READ_CONTACTS = 7, 8, 9


class Plant(NamedTuple):
    """The plant's MjData, as views, and the four models' and datas' addresses.

    Attributes:
        addresses: Plant model, plant data, controller model, controller data (4,).
        qpos, qvel: Joint angles [rad] and rates [rad/s] (n,).
        ctrl: Motor commands (n,).
        sensordata: Distance sensors, one per arm-obstacle pair (m,) [m].
        warnings: MuJoCo's warning counters.
        mocap_pos: Mocap body positions (mocaps, 3) [m].
        mocap_quat: Their orientations (mocaps, 4).
    """

    addresses: np.ndarray
    qpos: Array
    qvel: Array
    ctrl: Array
    sensordata: Array
    warnings: np.ndarray
    mocap_pos: Array
    mocap_quat: Array


class ContactViews(NamedTuple):
    """MjData's contact memory (`sim.physics.contacts.ContactMemory`) and the geoms' kinds.

    Attributes:
        ncon: The number of contacts (1,).
        time: MjData's time (1,) [s].
        dist, margin: Each contact's distance and includemargin (capacity,) [m].
        geom: Each contact's geom ids (capacity, 2).
        kinds: Each geom's bits, ARM and OBSTACLE (ngeom,).
    """

    ncon: np.ndarray
    time: Array
    dist: Array
    margin: Array
    geom: np.ndarray
    kinds: np.ndarray


class Inverse(NamedTuple):
    """The controller's own data (views) and what inverse dynamics needs of it.

    Attributes:
        qpos, qvel: The measured angles and rates at a control update (n,).
        qacc: Accelerations (n,) [rad/s^2]; qfrc: mj_inverse's forces (nv,).
        dofs: DOF of each motor's joint (n,); gear: each motor's gear (n,).
        full: Work space: the dense inertia (nv, nv) (mj_fullM).
        M, b: Inertia (n, n) and bias torques (n,) in motor units, for a law's kernel.
    """

    qpos: Array
    qvel: Array
    qacc: Array
    qfrc: Array
    dofs: np.ndarray
    gear: Array
    full: Array
    M: Array
    b: Array


class Settings(NamedTuple):
    """The run's constants.

    Attributes:
        values: (dt [s], contact watch threshold [m], l_1..l_n [m]).
        flags: Indexed by N_STEPS .. READ_CONTACTS: the number of steps, the sample
            stride, the steps between control updates, RK4, a torque limit, noise, a hand
            back after each step's positions, the steps before handing back anyway, M
            and b for the kernel, and whether the loop reads the contacts itself (if
            not, Python reads step K's contacts at each pause in phase OBSERVED).
        limit: Torque limits (n,) [N m], used when limited.
        noise: Measurement noise per control update (updates, 2n): on q, then on omega.
        paths: The motion of each mocap body (mocaps, 9): its path's coefficients
            (`controller.paths`), then its angle at t = 0 [rad] and its rate [rad/s]
            (`sim.physics.mocap`).
        data: The law's kernel data.
    """

    values: Array
    flags: np.ndarray
    limit: Array
    noise: Array
    paths: Array
    data: Array


class LoopState(NamedTuple):
    """What the loop carries from call to call, and its work space.

    Attributes:
        ints: K (next step), SAMPLES (recorded), SATURATED (steps), PHASE (STEPPING,
            OBSERVED, COMMANDED), SATURATING, CONTACTS (records), UNREAD (1 when Python
            is to record step K's contacts), STATUS (a refused kernel's status).
        tau: Torques held over the steps (n,) [N m].
        min_W: Smallest W per function so far (k,); min_clearance: per pair (m,).
        scratch: The true end-effector p (scratch[0:2]) and V (scratch[2]) at step K.
        trig: Cosines and sines of the links' angles, true and measured (2, n, 2).
        ends: The links' far ends (n, 2).
        W: W at step K (k,).
        u: u of the last control update (n,) [rad/s^2].
        work: The law's kernel work space.
        centre: Work space: a path's centre, velocity and acceleration (3, 2).
    """

    ints: np.ndarray
    tau: Array
    min_W: Array
    min_clearance: Array
    scratch: Array
    trig: Array
    ends: Array
    W: Array
    u: Array
    work: Array
    centre: Array


class Records(NamedTuple):
    """The loop's output arrays, which Python grows when full.

    Attributes:
        samples: Per sample (t, p, q, w, V, tau) (rows, 4 + 3n).
        W: W per sample (rows, k); clearance: per sample (rows, m).
        mocap: Each mocap body's (x, y) per sample (rows, mocaps, 2) [m].
        contact_ids: Per contact record (arm geom, other geom) (records, 2).
        contact_values: Per contact record (time [s], depth [m]) (records, 2).
    """

    samples: Array
    W: Array
    clearance: Array
    mocap: Array
    contact_ids: np.ndarray
    contact_values: Array
