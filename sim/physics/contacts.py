"""Contact records read from MjData's own memory, so that compiled code records them.

After mj_step1 (and every mj_forward), `d->contact` holds the `d->ncon` contacts that
the collision detector found, an array of `mjContact` at the start of the data's arena.
The compiled loop (`sim.physics.compiled.advance`) reads them through NumPy views of
that memory (`ContactMemory`), at the offsets of MuJoCo 4.0.1's headers below, and
keeps the active ones between an arm geom and an obstacle or another link
(`record_contacts`) in arrays its caller owns; so a run in contact is never handed back
to Python to read `MjData.contact`.

The offsets are those of `LAYOUT_MUJOCO`, and `layout_agrees` checks them once per
process against the bindings, on a small scene in contact: the count, the time, the
array's address and every contact's geoms, distance and margin read through the views
must be what `MjData` says. Where they are not, the loop hands each step near contact
to Python, which reads the same records through the bindings (`GeomQueries.record`);
`record_contacts` picks them, from either source.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass

import mujoco
import numba
import numpy as np

from sim.choices import Array

# The MuJoCo version whose headers gave the offsets below.
LAYOUT_MUJOCO = "4.0.1"
# Offsets in bytes, from MuJoCo 4.0.1's mjdata.h (offsetof and sizeof on x86-64 Linux):
# in mjData, the number of contacts (int), the simulation time (mjtNum) and the pointer
# to the contacts (mjContact*); in mjContact, its size, `dist` and `includemargin`
# (mjtNum) and `geom` (int[2]).
MJDATA_NCON = 160560
MJDATA_TIME = 160648
MJDATA_CONTACT = 161488
CONTACT_SIZE = 608
CONTACT_DIST = 0
CONTACT_INCLUDEMARGIN = 104
CONTACT_GEOM = 564

# What a geom is to the contact records (`record_contacts`), bit by bit.
ARM, OBSTACLE = 1, 2

# Two spheres and a capsule in a box, each within its margin of the box, at their own
# depths: more than one contact, so that the check reads past the first mjContact.
_CHECK_SCENE = """
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <geom name="ground" type="box" size="2 2 0.1" margin="0.004"/>
    <body pos="-1 0 0.197"><freejoint/><geom type="sphere" size="0.1"/></body>
    <body pos="0 0 0.201"><freejoint/><geom type="sphere" size="0.1"/></body>
    <body pos="1 0 0.149"><freejoint/><geom type="capsule" size="0.05 0.3" euler="0 90 0"/></body>
  </worldbody>
</mujoco>
"""


@dataclass(frozen=True)
class ContactMemory:
    """NumPy views of one MjData's contacts, in its own memory (they keep it alive).

    Attributes:
        ncon: The number of contacts (1,).
        time: The simulation time (1,) [s].
        dist: Each contact's distance, negative in penetration (capacity,) [m].
        margin: Each contact's `includemargin` (capacity,) [m].
        geom: Each contact's two geom ids (capacity, 2).
    """

    ncon: np.ndarray
    time: Array
    dist: Array
    margin: Array
    geom: np.ndarray

    @classmethod
    def of(cls, data: mujoco.MjData) -> ContactMemory:
        """The views of `data`'s contacts: as many as its arena can hold."""
        start = ctypes.c_void_p.from_address(data._address + MJDATA_CONTACT).value or 0
        capacity = data.narena // CONTACT_SIZE
        header = _memory(data, data._address, MJDATA_CONTACT)
        return cls._of(
            np.ndarray((1,), np.int32, header, MJDATA_NCON),
            np.ndarray((1,), np.float64, header, MJDATA_TIME),
            _memory(data, start, capacity * CONTACT_SIZE),
            capacity,
        )

    @classmethod
    def empty(cls) -> ContactMemory:
        """Views of the same types over memory of their own that lists no contact: what
        the loop is given where it does not read MjData's (so that numba compiles it
        once for both)."""
        listed = memoryview(bytearray(2 * CONTACT_SIZE))
        return cls._of(np.zeros(1, np.int32), np.zeros(1), listed, 2)

    @classmethod
    def _of(
        cls, ncon: np.ndarray, time: Array, contacts: memoryview, capacity: int
    ) -> ContactMemory:
        """The views of `capacity` mjContacts laid out in `contacts`, from its start."""
        size = CONTACT_SIZE
        return cls(
            ncon=ncon,
            time=time,
            dist=np.ndarray((capacity,), np.float64, contacts, CONTACT_DIST, (size,)),
            margin=np.ndarray((capacity,), np.float64, contacts, CONTACT_INCLUDEMARGIN, (size,)),
            geom=np.ndarray((capacity, 2), np.int32, contacts, CONTACT_GEOM, (size, 4)),
        )


def _memory(data: mujoco.MjData, address: int, size: int) -> memoryview:
    """`size` bytes at `address`, inside `data`, as a buffer that keeps `data` alive."""
    buffer = (ctypes.c_char * size).from_address(address)
    buffer.owner = data  # type: ignore[attr-defined]
    return memoryview(buffer).cast("B")


@functools.cache
def layout_agrees() -> bool:
    """Whether the contacts read through `ContactMemory` are those of the bindings.

    Checked once per process, on `LAYOUT_MUJOCO` only (elsewhere the offsets could point
    past the structs), on a scene in contact after
    a step (time dt, several contacts): the array's address first (the views would read
    elsewhere otherwise), then the count, the time, and each contact's geom ids,
    distance and margin, bit for bit.
    """
    if mujoco.__version__ != LAYOUT_MUJOCO:
        return False
    model = mujoco.MjModel.from_xml_string(_CHECK_SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    n, listed = data.ncon, data.contact
    if n < 2 or listed.dist.strides[0] != CONTACT_SIZE:
        return False
    start = ctypes.c_void_p.from_address(data._address + MJDATA_CONTACT).value
    if start != listed.dist.__array_interface__["data"][0]:
        return False
    memory = ContactMemory.of(data)
    pairs = np.stack((listed.geom1, listed.geom2), axis=1)
    return bool(
        memory.ncon[0] == n
        and memory.time[0] == data.time
        and np.array_equal(memory.geom[:n], listed.geom)
        and np.array_equal(memory.geom[:n], pairs)
        and np.array_equal(memory.dist[:n], listed.dist)
        and np.array_equal(memory.margin[:n], listed.includemargin)
    )


@numba.njit(cache=True, error_model="numpy")
def record_contacts(
    ncon: int,
    time: float,
    dist: Array,
    margin: Array,
    geom: np.ndarray,
    kinds: np.ndarray,
    ids: np.ndarray,
    values: Array,
    count: int,
) -> int:
    """Append the active contacts of an arm geom with an obstacle or another arm geom.

    A contact is active below its margin minus gap (`includemargin`); with a margin set,
    farther ones are listed but exert no force. The arm geom comes first.

    Args:
        ncon: Contacts listed.
        time: Their time [s].
        dist: Each one's distance (at least ncon,) [m].
        margin: Each one's includemargin (at least ncon,) [m].
        geom: Each one's geom ids (at least ncon, 2).
        kinds: Each geom's bits, ARM and OBSTACLE (ngeom,).
        ids: Records, updated: (arm geom, other geom) (rows, 2); room for ncon more.
        values: Records, updated: (time [s], depth -dist [m]) (rows, 2).
        count: Records so far.

    Returns:
        Records now.
    """
    for i in range(ncon):
        g1, g2 = geom[i, 0], geom[i, 1]
        if not (0 <= g1 < kinds.shape[0] and 0 <= g2 < kinds.shape[0]):
            continue  # a flex (-1)
        if kinds[g2] & ARM:
            g1, g2 = g2, g1
        if kinds[g1] & ARM and kinds[g2] != 0 and dist[i] < margin[i]:
            ids[count, 0], ids[count, 1] = g1, g2
            values[count, 0], values[count, 1] = time, -dist[i]
            count += 1
    return count
