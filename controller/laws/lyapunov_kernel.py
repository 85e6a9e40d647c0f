"""The paper's law through the kernel door (`controller.kernel`): its table as one array.

The formulas are `controller.compiled`'s (`avoidance_one`, `law`); this module lays the
law's `LawTable` out as the door's `data`,

    (ka, kd, gains (2 + 2n), beta (k), A (ka, 4n), c (ka), D (kd, 9))   k = ka + kd,

gains as `LawTable.gains`, and its work space as

    (trig (n, 2), ends (n, 2), J (2, n), gp (k, 2), gq (k, n), wt (kd), out (2n), Wm (k)),

`out` holding u and G at the state last watched, `Wm` the W_i at a measured one. The
avoidance functions alone, (ka, kd, lengths (n), order (k), A, c, D), are what a user's
kernel reads to keep the scenario's own avoidance functions as its barriers
(`avoidance_data`, `avoidance_one_of`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from controller.avoidance import AvoidanceFunction, affine_arrays
from controller.compiled import (
    DISC_COLUMNS,
    angles_one,
    avoidance_one,
    feature_count,
)
from controller.kernel import ANSWERED, Kernel, matrix
from controller.laws.base import LawTable
from controller.laws.lyapunov_compiled import law
from controller.obstacles import CompiledFamilies, disc_table
from controller.params import ArmGeometry, ParameterError
from controller.types import Array


def kernel(table: LawTable) -> Kernel:
    """The paper's law of `table` as a kernel."""
    n = (len(table.gains) - 2) // 2
    k, kd = len(table.beta), len(table.D)
    sizes = np.array((len(table.A), kd), np.float64)
    data = np.concatenate(
        (sizes, table.gains, table.beta, table.A.ravel(), table.c, table.D.ravel())
    )
    work = 6 * n + 3 * k + k * n + kd + 2 * n
    return Kernel(watch, command, data, work, label="the paper's law")


@numba.njit(cache=True, error_model="numpy", inline="always")
def _table(data: Array, n: int) -> tuple[Array, Array, Array, Array, Array, Array]:
    """gains, beta, A, c, D and the lengths, views of `data`."""
    ka, kd = int(data[0]), int(data[1])
    k, f = ka + kd, 4 * n  # feature_count(n)
    o = 2
    gains = data[o : o + 2 + 2 * n]
    o += 2 + 2 * n
    beta = data[o : o + k]
    o += k
    A = matrix(data, o, ka, f)
    o += ka * f
    c = data[o : o + ka]
    o += ka
    D = matrix(data, o, kd, DISC_COLUMNS)
    return gains, beta, A, c, D, gains[2 + n : 2 + 2 * n]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _work(
    work: Array, n: int, k: int, kd: int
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
    wt = work[o : o + kd]
    o += kd
    out = work[o : o + 2 * n]
    o += 2 * n
    return trig, ends, J, gp, gq, wt, out, work[o : o + k]


@numba.njit(cache=True, error_model="numpy")
def watch(t: float, p: Array, q: Array, w: Array, data: Array, work: Array, W: Array) -> float:
    """W_i and V at the true state; u and G there into the work space."""
    n, k = q.shape[0], W.shape[0]
    gains, beta, A, c, D, lengths = _table(data, n)
    trig, ends, J, gp, gq, wt, out, _ = _work(work, n, k, D.shape[0])
    angles_one(q, trig)
    avoidance_one(A, c, D, lengths, p, q, t, trig, ends, W, gp, gq, wt)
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
    gains, beta, A, c, D, lengths = _table(data, n)
    k = beta.shape[0]
    trig, ends, J, gp, gq, wt, out, Wm = _work(work, n, k, D.shape[0])
    if not watched:
        angles_one(q, trig)
        avoidance_one(A, c, D, lengths, p, q, t, trig, ends, Wm, gp, gq, wt)
        law(p, q, w, gains, beta, trig, Wm, gp, gq, J, out)
    for j in range(n):
        u[j] = out[j]
    return ANSWERED


def avoidance_data(geometry: ArmGeometry, functions: Sequence[AvoidanceFunction]) -> Array:
    """(ka, kd, lengths (n), order (k), A (ka, 4n), c (ka), D (kd, 9)) of avoidance
    functions that are each affine or a disc, in any order, for `avoidance_one_of`.

    Raises:
        ParameterError: One is of neither class (a subclass may change its values).
    """
    families = CompiledFamilies.of(functions)
    if families.others:
        raise ParameterError(
            f"compiled avoidance functions are affine or discs; '{families.others[0].name}' "
            f"is a {type(families.others[0]).__name__}"
        )
    A, c = affine_arrays(list(families.affine))
    A = A.reshape(-1, feature_count(geometry.joints))
    D = disc_table(families.discs) if families.discs else np.zeros((0, DISC_COLUMNS))
    head = np.array((len(A), len(D), *geometry.lengths, *families.order), np.float64)
    return np.concatenate((head, A.ravel(), c, D.ravel()))


def avoidance_work(joints: int, functions: int) -> int:
    """The work space `avoidance_one_of` takes for an arm and a number of functions."""
    return 4 * joints + functions * (4 + joints)


@numba.njit(cache=True, error_model="numpy")
def avoidance_one_of(t: float, p: Array, q: Array, data: Array, work: Array, W: Array) -> None:
    """Each avoidance function of `avoidance_data`'s `data` at one state and time t [s],
    in the order they were given, into W (k,); `work` of `avoidance_work`'s length."""
    n = q.shape[0]
    ka, kd = int(data[0]), int(data[1])
    k, f = ka + kd, 4 * n  # feature_count(n)
    lengths = data[2 : 2 + n]
    order = data[2 + n : 2 + n + k]
    o = 2 + n + k
    A = matrix(data, o, ka, f)
    c = data[o + ka * f : o + ka * f + ka]
    o += ka * f + ka
    D = matrix(data, o, kd, DISC_COLUMNS)
    trig = matrix(work, 0, n, 2)
    ends = matrix(work, 2 * n, n, 2)
    o = 4 * n
    gp = matrix(work, o, k, 2)
    gq = matrix(work, o + 2 * k, k, n)
    o += 2 * k + k * n
    wt, rows = work[o : o + k], work[o + k : o + 2 * k]
    angles_one(q, trig)
    avoidance_one(A, c, D, lengths, p, q, t, trig, ends, rows, gp, gq, wt[:kd])
    for i in range(k):
        W[i] = rows[int(order[i])]
