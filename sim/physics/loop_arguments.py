"""The compiled loop's arguments laid out for one run (`sim.physics.bundles`): the
plant's addresses and views, the records with room for the run's samples, its settings
and flags, and the kernel's data."""

from __future__ import annotations

import numpy as np

from controller.kernel import Kernel
from sim.physics import bundles, compiled
from sim.physics.contacts import ContactMemory
from sim.physics.setup import RunSetup

# Contact records the loop has room for at first; doubled (at least) whenever full.
CONTACT_RECORDS = 1024


def loop_arguments(
    s: RunSetup, kernel: Kernel, each_step: bool, read_contacts: bool
) -> tuple[
    bundles.Plant,
    bundles.ContactViews,
    bundles.Inverse,
    bundles.Settings,
    bundles.LoopState,
    bundles.Records,
]:
    """The loop's arguments for this run (`sim.physics.bundles`).

    Args:
        s: The run's set-up.
        kernel: The law's kernel (its data copied: a kernel that writes them changes no
            other run).
        each_step: Hand back after each step's positions.
        read_contacts: The compiled loop reads the contacts itself
            (`sim.physics.loop`, where it runs compiled and the layout agrees).
    """
    model, data, inverse, controller = s.model, s.data, s.inverse, s.controller
    k, m = len(controller.names), len(s.queries.clearance_names)
    n = controller.geometry.joints
    paths = s.mocap_paths
    rows = s.n_steps // s.stride + 2
    records = bundles.Records(
        np.zeros((rows, 4 + 3 * n)),  # t, p, q, w, V, tau
        np.zeros((rows, k)),
        np.zeros((rows, m)),
        np.zeros((rows, paths.shape[0], 2)),
        np.zeros((CONTACT_RECORDS, 2), np.int32),
        np.zeros((CONTACT_RECORDS, 2)),
    )
    st = bundles.LoopState(
        np.zeros(8, np.int64),
        np.zeros(n),
        np.full(k, np.inf),
        np.full(m, np.inf),
        np.zeros(3),
        np.zeros((2, n, 2)),
        np.zeros((n, 2)),
        np.zeros(k),
        np.zeros(n),
        np.zeros(kernel.work),
        np.zeros((3, 2)),
    )
    stress = s.options.stress
    plant = bundles.Plant(
        np.array(
            [model._address, data._address, inverse.model._address, inverse.data._address],
            np.uint64,
        ),
        data.qpos,
        data.qvel,
        data.ctrl,
        data.sensordata[:m],
        data.warning.number,
        data.mocap_pos,
        data.mocap_quat,
    )
    memory = ContactMemory.of(data) if read_contacts else ContactMemory.empty()
    contact_views = bundles.ContactViews(
        memory.ncon, memory.time, memory.dist, memory.margin, memory.geom, s.queries.kinds
    )
    inv = bundles.Inverse(
        inverse.data.qpos,
        inverse.data.qvel,
        inverse.data.qacc,
        inverse.data.qfrc_inverse,
        inverse.dofs,
        inverse.gear,
        np.zeros((model.nv, model.nv)),
        np.zeros((n, n)),
        np.zeros(n),
    )
    # A contact is active below its margin minus gap (`includemargin`); the largest
    # margin bounds that from above.
    watch = float(np.max(model.geom_margin, initial=0.0)) + compiled.CONTACT_WATCH
    flags = np.zeros(10, np.int64)
    flags[bundles.N_STEPS], flags[bundles.STRIDE] = s.n_steps, s.stride
    flags[bundles.CONTROL_EVERY], flags[bundles.RK4] = stress.control_every, s.rk4
    flags[bundles.LIMITED], flags[bundles.NOISY] = s.limit is not None, s.noise is not None
    flags[bundles.PAUSE_EACH_STEP] = each_step
    flags[bundles.STEPS_THIS_CALL] = compiled.STEPS_PER_CALL
    flags[bundles.DYNAMICS] = kernel.uses_dynamics and s.limit is not None
    flags[bundles.READ_CONTACTS] = read_contacts
    settings = bundles.Settings(
        np.array((s.options.dt, watch, *controller.geometry.lengths)),
        flags,
        np.zeros(n) if s.limit is None else s.limit,
        np.zeros((1, 2 * n)) if s.noise is None else s.noise,
        paths,
        kernel.data.copy(),  # a kernel that writes its data changes no other run
    )
    return plant, contact_views, inv, settings, st, records
