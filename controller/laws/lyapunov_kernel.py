"""The paper's law through the kernel door (`controller.kernel`): its table as one array.

The formulas are `controller.compiled`'s and the obstacle kinds' (`avoidance_one`,
`law`); this module lays the law's `LawTable` out as the door's `data`,

    (ka, ko, K, gains (2 + 2n), beta (k), A (ka, 4n), c (ka), Ob (ko, 16), kinds (K, 2)),

k = ka + ko, gains as `LawTable.gains`, kinds the obstacle kinds' compiled functions in
the process that builds the kernel (`controller.obstacles.kind.addresses`), and its work
space as

    (trig (n, 2), ends (n, 2), J (2, n), gp (k, 2), gq (k, n), wt (ko), out (2n), Wm (k)),

`out` holding u and G at the state last watched, `Wm` the W_i at a measured one. The
avoidance functions alone, (ka, ko, K, lengths (n), order (k), A, c, Ob, kinds), are what
a user's kernel reads to keep the scenario's own avoidance functions as its barriers
(`avoidance_data`, `avoidance_one_of`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from controller.avoidance import AvoidanceFunction, affine_arrays
from controller.compiled import angles_one, feature_count
from controller.kernel import ANSWERED, Kernel, matrix
from controller.laws.base import LawTable
from controller.laws.lyapunov_compiled import law
from controller.obstacles import OBSTACLE_COLUMNS, CompiledFamilies, addresses
from controller.obstacles.rows import avoidance_one
from controller.params import ArmGeometry, ParameterError
from controller.types import Array


def kernel(table: LawTable) -> Kernel:
    """The paper's law of `table` as a kernel."""
    n = (len(table.gains) - 2) // 2
    k, ko, kinds = len(table.beta), len(table.Ob), addresses(table.Ob)
    sizes = np.array((len(table.A), ko, len(kinds)), np.float64)
    parts = (sizes, table.gains, table.beta, table.A.ravel(), table.c, table.Ob.ravel())
    data = np.concatenate((*parts, kinds.ravel()))
    work = 6 * n + 3 * k + k * n + ko + 2 * n
    return Kernel(watch, command, data, work, label="the paper's law")


@numba.njit(cache=True, error_model="numpy", inline="always")
def _table(data: Array, n: int) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
    """gains, beta, A, c, Ob, kinds and the lengths, views of `data`."""
    ka, ko = int(data[0]), int(data[1])
    k, f = ka + ko, 4 * n  # feature_count(n)
    o = 3
    gains = data[o : o + 2 + 2 * n]
    o += 2 + 2 * n
    beta = data[o : o + k]
    o += k
    A = matrix(data, o, ka, f)
    o += ka * f
    c = data[o : o + ka]
    o += ka
    Ob = matrix(data, o, ko, OBSTACLE_COLUMNS)
    o += ko * OBSTACLE_COLUMNS
    kinds = matrix(data, o, int(data[2]), 2)
    return gains, beta, A, c, Ob, kinds, gains[2 + n : 2 + 2 * n]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _work(
    work: Array, n: int, k: int, ko: int
) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """trig, ends, J, gp, gq, wt, out and Wm, views of `work`."""
    o = 0
    trig = matrix(work, o, n, 2)
    o += 2 * n
    ends = matrix(work, o, n, 2)
    o += 2 * n
    J = matrix(work, o, 2, n)
    o += 2 * n
    gp = matrix(work, o, k, 2)
    o += 2 * k
    gq = matrix(work, o, k, n)
    o += k * n
    wt = work[o : o + ko]
    o += ko
    out = work[o : o + 2 * n]
    o += 2 * n
    return trig, ends, J, gp, gq, wt, out, work[o : o + k]


@numba.njit(cache=True, error_model="numpy")
def watch(t: float, p: Array, q: Array, w: Array, data: Array, work: Array, W: Array) -> float:
    """W_i and V at the true state; u and G there into the work space."""
    n, k = q.shape[0], W.shape[0]
    gains, beta, A, c, Ob, kinds, lengths = _table(data, n)
    trig, ends, J, gp, gq, wt, out, _ = _work(work, n, k, Ob.shape[0])
    angles_one(q, trig)
    avoidance_one(A, c, Ob, kinds, lengths, p, q, t, trig, ends, W, gp, gq, wt)
    return law(p, q, w, gains, beta, trig, W, gp, gq, J, out)


@numba.njit(cache=True, error_model="numpy")
def command(
    t: float,
    p: Array,
    q: Array,
    w: Array,
    watched: bool,
    M: Array,
    b: Array,
    limit: Array,
    data: Array,
    work: Array,
    u: Array,
) -> int:
    """u at the measured state: the watched state's, or computed at this one."""
    n = q.shape[0]
    gains, beta, A, c, Ob, kinds, lengths = _table(data, n)
    k = beta.shape[0]
    trig, ends, J, gp, gq, wt, out, Wm = _work(work, n, k, Ob.shape[0])
    if not watched:
        angles_one(q, trig)
        avoidance_one(A, c, Ob, kinds, lengths, p, q, t, trig, ends, Wm, gp, gq, wt)
        law(p, q, w, gains, beta, trig, Wm, gp, gq, J, out)
    for j in range(n):
        u[j] = out[j]
    return ANSWERED


def avoidance_data(geometry: ArmGeometry, functions: Sequence[AvoidanceFunction]) -> Array:
    """(ka, ko, K, lengths (n), order (k), A (ka, 4n), c (ka), Ob (ko, 16), kinds (K, 2))
    of avoidance functions that are each affine or an obstacle's, in any order, for
    `avoidance_one_of` in this process (kinds: `controller.obstacles.kind.addresses`).

    Raises:
        ParameterError: One is of neither class (a subclass may change its values).
    """
    families = CompiledFamilies.of(functions)
    if families.others:
        raise ParameterError(
            f"compiled avoidance functions are affine or obstacles'; "
            f"'{families.others[0].name}' is a {type(families.others[0]).__name__}"
        )
    A, c = affine_arrays(list(families.affine))
    A = A.reshape(-1, feature_count(geometry.joints))
    Ob = families.table
    kinds = addresses(Ob)
    head = (len(A), len(Ob), len(kinds), *geometry.lengths, *families.order)
    parts = (np.array(head, np.float64), A.ravel(), c, Ob.ravel(), kinds.ravel())
    return np.concatenate(parts)


def avoidance_work(joints: int, functions: int) -> int:
    """The work space `avoidance_one_of` takes for an arm and a number of functions."""
    return 4 * joints + functions * (4 + joints)


@numba.njit(cache=True, error_model="numpy")
def avoidance_one_of(t: float, p: Array, q: Array, data: Array, work: Array, W: Array) -> None:
    """Each avoidance function of `avoidance_data`'s `data` at one state and time t [s],
    in the order they were given, into W (k,); `work` of `avoidance_work`'s length."""
    n = q.shape[0]
    ka, ko = int(data[0]), int(data[1])
    k, f = ka + ko, 4 * n  # feature_count(n)
    lengths = data[3 : 3 + n]
    order = data[3 + n : 3 + n + k]
    o = 3 + n + k
    A = matrix(data, o, ka, f)
    c = data[o + ka * f : o + ka * f + ka]
    o += ka * f + ka
    Ob = matrix(data, o, ko, OBSTACLE_COLUMNS)
    kinds = matrix(data, o + ko * OBSTACLE_COLUMNS, int(data[2]), 2)
    trig = matrix(work, 0, n, 2)
    ends = matrix(work, 2 * n, n, 2)
    o = 4 * n
    gp = matrix(work, o, k, 2)
    gq = matrix(work, o + 2 * k, k, n)
    o += 2 * k + k * n
    wt, rows = work[o : o + k], work[o + k : o + 2 * k]
    angles_one(q, trig)
    avoidance_one(A, c, Ob, kinds, lengths, p, q, t, trig, ends, rows, gp, gq, wt[:ko])
    for i in range(k):
        W[i] = rows[int(order[i])]
