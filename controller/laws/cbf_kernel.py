"""The CBF law through the kernel door (`controller.kernel`): its table as one array.

The maths is `controller.laws.cbf_compiled`'s; this module lays the law's `CbfTable` out as
the door's `data`,

    (ka, ko, K, gains (3n + 4), order (k), A (ka, 4n), offset (ka), Ob (ko, 16), kinds (K, 2))

k = ka + ko barriers, kinds the obstacle kinds' compiled functions in the process that
builds the kernel (`controller.obstacles.kind.addresses`), and its work space as

    (trig (n, 2), J (2, n), h_watched (k), h (k), ht (k), c (k), G (k + 2n, n),
     g (k + 2n), u_nom (n), lam (k + 2n)).

`watch` leaves the watched state's terms there (J, h, h_t, c and a = dh/dq in G[:k]), so
that an update at that state builds its QP from them. An update whose QP is not solved
with every row is handed back to Python (`CbfFilter.command`), which says which rows
contradict.
"""

from __future__ import annotations

import numba
import numpy as np

from controller.kernel import ANSWERED, HAND_BACK, Kernel, matrix
from controller.laws.cbf_compiled import (
    SOLVED,
    cbf_rows_one,
    cbf_watch_one,
    rows_from_terms_one,
    solve_rows_one,
)
from controller.laws.cbf_table import CbfTable
from controller.obstacles import OBSTACLE_COLUMNS, addresses
from controller.types import Array


def kernel(table: CbfTable) -> Kernel:
    """The CBF law of `table` as a kernel, which takes M and b under a torque limit."""
    n = (len(table.gains) - 4) // 3
    k, rows = len(table.order), len(table.order) + 2 * n
    kinds = addresses(table.Ob)
    sizes = np.array((len(table.A), len(table.Ob), len(kinds)), np.float64)
    parts = (sizes, table.gains, table.order, table.A.ravel(), table.offset, table.Ob.ravel())
    data = np.concatenate([*(np.asarray(a, np.float64) for a in parts), kinds.ravel()])
    work = 4 * n + 4 * k + rows * n + 2 * rows + n
    return Kernel(watch, command, data, work, uses_dynamics=True, label="the CBF law")


@numba.njit(cache=True, error_model="numpy", inline="always")
def _table(data: Array, n: int) -> CbfTable:
    """The law's table, its arrays views of `data` (its order as float64)."""
    ka, ko, kinds = int(data[0]), int(data[1]), int(data[2])
    k, f = ka + ko, 4 * n  # feature_count(n)
    o = 3
    gains = data[o : o + 3 * n + 4]
    o += 3 * n + 4
    order = data[o : o + k]
    o += k
    A = matrix(data, o, ka, f)
    o += ka * f
    offset = data[o : o + ka]
    o += ka
    Ob = matrix(data, o, ko, OBSTACLE_COLUMNS)
    o += ko * OBSTACLE_COLUMNS
    K = matrix(data, o, kinds, 2)
    return CbfTable(A, offset, Ob, K, order, gains)  # type: ignore[arg-type]  # float64 order


@numba.njit(cache=True, error_model="numpy", inline="always")
def _work(
    work: Array, n: int, k: int
) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array, Array, Array]:
    """trig, J, h_watched, h, ht, c, G, g, u_nom and lam, views of `work`."""
    rows = k + 2 * n
    trig = matrix(work, 0, n, 2)
    J = matrix(work, 2 * n, 2, n)
    o = 4 * n
    hw, h, ht, c = (
        work[o : o + k],
        work[o + k : o + 2 * k],
        work[o + 2 * k : o + 3 * k],
        work[o + 3 * k : o + 4 * k],
    )
    o += 4 * k
    G = matrix(work, o, rows, n)
    o += rows * n
    g = work[o : o + rows]
    o += rows
    u_nom = work[o : o + n]
    o += n
    return trig, J, hw, h, ht, c, G, g, u_nom, work[o : o + rows]


@numba.njit(cache=True, error_model="numpy")
def watch(t: float, p: Array, q: Array, w: Array, data: Array, work: Array, W: Array) -> float:
    """Every h_i into W and the nominal attractor's energy V, returned; the terms kept."""
    n, k = q.shape[0], W.shape[0]
    table = _table(data, n)
    trig, J, hw, _, ht, c, G, _, _, _ = _work(work, n, k)
    V = cbf_watch_one(table, p, q, w, t, trig, J, W, G[:k], ht, c)
    for i in range(k):
        hw[i] = W[i]
    return V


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
    """u of the QP at the measured state (its rows from the watch's terms where it is the
    watched one); HAND_BACK where it is not solved with every row."""
    n = q.shape[0]
    table = _table(data, n)
    k = table.order.shape[0]
    _, J, hw, h, ht, c, G, g, u_nom, lam = _work(work, n, k)
    if watched:
        rows_from_terms_one(table, p, w, J, hw, ht, c, M, b, limit, G, g, u_nom)
    else:
        cbf_rows_one(table, p, q, w, t, M, b, limit, h, G, g, u_nom)
    status = solve_rows_one(k, limit.shape[0], G, g, u_nom, u, lam)
    return ANSWERED if status == SOLVED else HAND_BACK
