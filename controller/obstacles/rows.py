"""Obstacle tables evaluated in compiled code, whatever their kinds: each row's kind
called through its compiled functions (`controller.obstacles.kind`).

A table Ob (k, `OBSTACLE_COLUMNS`) holds one row per avoidance function of a link and an
obstacle; `kinds` (K, 2) is `controller.obstacles.kind.addresses(Ob)` of the process that
runs the code: row i is evaluated by the functions at kinds[Ob[i, KIND]]. The laws'
compiled code, the batched integrator and the physics loop's laws call these.
"""

from __future__ import annotations

import numba
import numpy as np

from controller.compiled import affine_one, angles_one, ends_one
from controller.obstacles.kind import KIND, curvature_at, value_at
from controller.types import Array


@numba.njit(cache=True, error_model="numpy")
def _kind(Ob: Array, i: int, kinds: Array) -> int:
    """Row i's kind, one of `kinds`: a row of a kind this process has not registered, or
    has not compiled for this table, would call an address of no function, so it raises
    instead."""
    k = int(Ob[i, KIND])
    if not 0 <= k < kinds.shape[0] or kinds[k, 0] == 0.0:
        raise ValueError("an obstacle row of a kind not compiled in this process for it")
    return k


@numba.njit(cache=True, error_model="numpy")
def obstacle_one(
    Ob: Array,
    kinds: Array,
    lengths: Array,
    ends: Array,
    t: float,
    W: Array,
    gp: Array,
    gq: Array,
    wt: Array,
) -> None:
    """W, dW/dp (zero), dW/dq and dW/dt at fixed q of the rows of Ob at one state (ends:
    `ends_one` of its joint angles) and time t [s], into W (k,), gp (k, 2), gq (k, n),
    wt (k,)."""
    for i in range(Ob.shape[0]):
        value = value_at(int(kinds[_kind(Ob, i, kinds), 0]))
        W[i] = value(Ob[i], lengths, ends, t, gq[i], wt[i : i + 1])
        gp[i, 0] = gp[i, 1] = 0.0


@numba.njit(cache=True, error_model="numpy")
def avoidance_one(
    A: Array,
    c: Array,
    Ob: Array,
    kinds: Array,
    lengths: Array,
    p: Array,
    q: Array,
    t: float,
    trig: Array,
    ends: Array,
    W: Array,
    gp: Array,
    gq: Array,
    wt: Array,
) -> None:
    """Every compiled avoidance function at one state: the affine ones
    (`controller.compiled.affine_one`, A (ka, 4n), c (ka,)) into W[:ka], then the
    obstacles' (`obstacle_one`, Ob (ko, 16)) after them.

    Args:
        trig: `angles_one` of q (n, 2).
        ends: Work space: the links' far ends (n, 2), computed here when there are
            obstacles.
        wt: Out: dW/dt of the obstacles' functions (ko,).
    """
    ka = A.shape[0]
    affine_one(A, c, p, q, trig, W[:ka], gp[:ka], gq[:ka])
    if Ob.shape[0]:
        ends_one(lengths, trig, ends)
        obstacle_one(Ob, kinds, lengths, ends, t, W[ka:], gp[ka:], gq[ka:], wt)


@numba.njit(cache=True, error_model="numpy")
def obstacle_rows(
    Ob: Array, kinds: Array, lengths: Array, Q: Array, T: Array, W: Array, GQ: Array, WT: Array
) -> None:
    """`obstacle_one` at r states Q (r, n), times T (r,) into W (r, k), GQ (r, k, n),
    WT (r, k)."""
    n = Q.shape[1]
    trig, ends, gp = np.empty((n, 2)), np.empty((n, 2)), np.empty((Ob.shape[0], 2))
    for j in range(Q.shape[0]):
        angles_one(Q[j], trig)
        ends_one(lengths, trig, ends)
        obstacle_one(Ob, kinds, lengths, ends, T[j], W[j], gp, GQ[j], WT[j])


@numba.njit(cache=True, error_model="numpy")
def obstacle_barriers_one(
    Ob: Array,
    kinds: Array,
    lengths: Array,
    q: Array,
    w: Array,
    t: float,
    h: Array,
    a: Array,
    ht: Array,
    c: Array,
) -> None:
    """The CBF filter's terms of the rows of Ob at one state: h = W (k,), a = dW/dq
    (k, n), h_t = dW/dt at fixed q (k,) and the curvature c_h (k,), the second
    derivative of tau -> W(q + tau w, t + tau) at tau = 0 (`controller.laws.cbf`).

    Args:
        lengths: Link lengths (n,) [m].
        q: Joint angles (n,) [rad].
        w: Joint rates (n,) [rad/s].
        t: Time [s].
    """
    n = q.shape[0]
    trig, ends, gp = np.empty((n, 2)), np.empty((n, 2)), np.empty((Ob.shape[0], 2))
    angles_one(q, trig)
    ends_one(lengths, trig, ends)
    obstacle_one(Ob, kinds, lengths, ends, t, h, gp, a, ht)
    # The kinds' functions take C-ordered arrays (a view's copy, where it is one).
    qc, wc = np.ascontiguousarray(q), np.ascontiguousarray(w)
    for i in range(Ob.shape[0]):
        curvature = curvature_at(int(kinds[_kind(Ob, i, kinds), 1]))
        c[i] = curvature(Ob[i], lengths, qc, wc, t, trig, ends)
