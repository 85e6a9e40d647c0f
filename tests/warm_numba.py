"""Fill numba's on-disk cache with what the suite compiles: `python tests/warm_numba.py
PART...`, each PART one of `PARTS`, run in order.

On a fresh clone every process of a session (each pytest-xdist worker, each command or
worker process a test starts before the cache holds a function) would compile the same
functions again, a dozen seconds each. The conftest starts two processes when the
session starts, side by side, and the tests run once they have ended: the batch
integrator's part, the longest, and the others in turn. Each function is then compiled
by one of them, and loaded by all the others, but for the one-state kernels of the
laws, which the integrator and the loop both compile inside them: numba writes each
cache file whole (a new file, renamed), so the two only repeat that work.

A warm cache is only read. A call that fails here is not reported: it fails again in the
test that makes it, with its traceback there. Parts that end well leave a stamp: the
SHA-256 of every source file of the project (and of this one) they ran on, so that what
is warm is derived from the code itself, not from a list of its compiled functions; a
session whose every part's stamp is today's starts no warm-up.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
# Run as a script, it has tests/ on its path, not the root the benchmarks' folder is in.
sys.path.insert(0, str(ROOT))
STAMPS = Path(__file__).resolve().parent / "__pycache__"


def sources_digest() -> str:
    """SHA-256 over numba's and the interpreter's versions, the project's sources
    (`sim.compile_cache.sources_digest`) and this file."""
    from sim import compile_cache

    versions = " ".join(importlib.metadata.version(name) for name in ("numba", "llvmlite"))
    digest = hashlib.sha256(f"{versions} {sys.version}".encode())
    digest.update(compile_cache.sources_digest().encode())
    digest.update(Path(__file__).read_bytes())
    return digest.hexdigest()


def _stamp(parts: Sequence[str]) -> Path:
    return STAMPS / f"warm-{'-'.join(parts)}.sha256"


def is_warm(parts: Sequence[str]) -> bool:
    """Whether these parts ran to their end on today's sources and versions. Not whether
    numba's cache files are still there: the stamps live in a `__pycache__` too, which
    whatever clears the others clears."""
    try:
        return _stamp(parts).read_text() == sources_digest()
    except OSError:
        return False


def loop() -> None:
    """The compiled physics loop, with the laws' one-state kernels inside it (the paper's
    and the CBF filter's), and the benchmark's two kernels, each on a step or a state."""
    from benchmarks.physics import _law_each, replay
    from sim import load_scenario, run
    from sim.physics.loop import DynamicOptions, prepare

    scenario = load_scenario("scenario2").with_variant("clearance")
    for law in ("lyapunov", "cbf", "apf"):  # each law's kernel, the loop once
        run(scenario.with_law(law), "dynamic", t_final=0.01)
    model, data = prepare(scenario, DynamicOptions())
    addresses = np.array([model._address, data._address], np.uint64)
    replay(addresses, data.ctrl, np.zeros((1, 2)))
    controller = scenario.controller()
    table = controller.compiled_table()
    assert table is not None
    states = np.array([[1.0, 1.0, 0.0, 0.0]])
    lengths = np.array(controller.geometry.lengths)
    _law_each(states, table.gains, table.A, table.c, table.D, table.beta, lengths)


def integrator() -> None:
    """The compiled batch integrator, which has the paper's one-state kernels inside it,
    with its judge and its right-hand side called from a test (one compiled version for
    every arm and every law, a user's avoidance functions too): the longest to compile,
    so a process of its own."""
    from sim import load_scenario
    from sim.integrate.avoidance_tape import new_tape
    from sim.integrate.batch import integrate_batch, states_at_rest
    from sim.integrate.closed_loop import closed_loop, law_of, scratch
    from sim.integrate.judge import judge
    from sim.integrate.options import BatchOptions

    scenario = load_scenario("scenario2").with_variant("clearance")
    controller = scenario.controller()
    x = states_at_rest(scenario.geometry, np.array([scenario.theta0]))
    integrate_batch(controller, x, BatchOptions(t_final=0.1))
    judge(controller, x, controller.evaluate(x[:, 0:2], x[:, 2:4], x[:, 4:6]).G, BatchOptions())
    k = len(controller.names)
    xdot = np.empty(x.shape[1])
    closed_loop(law_of(controller), new_tape(0, 1, 2, k), 0, scratch(2, k, 0), x[0], 0.0, xdot)


def law() -> None:
    """The paper's law and the avoidance functions on rows of states, in one block and in
    parallel blocks, from contiguous arrays (read-only once broadcast) and from column
    slices of states (copied): the kinds of arrays the runs, the batched integrator and
    the maps give them; the potential-field law's rows; and the CBF law, compiled rows
    and QP, without and with torque rows, and the benchmark's loop of it (`cbf_each`,
    here since it calls the law's functions: one process compiles them)."""
    from dataclasses import replace

    from benchmarks import qp_solvers
    from controller.laws.base import TorqueBounds
    from controller.laws.cbf import CbfFilter
    from controller.obstacles import Disc
    from sim import load_scenario
    from sim.integrate.batch import states_at_rest
    from sim.studies.sweep.domain import random_configurations

    scenario = load_scenario("scenario2")
    controller = scenario.controller()
    for n in (4, 600):  # under and over PARALLEL_FROM (512)
        x = states_at_rest(scenario.geometry, random_configurations(scenario, controller, n, 0))
        p, q, w = x[:, 0:2], x[:, 2:4], x[:, 4:6]
        for args in ((p, q, w), (p.copy(), q.copy(), w.copy()), (p.copy(), q, w)):
            controller.evaluate(*args)
            controller.avoidance_values(*args[:2])
    scenario.with_law("apf").control_law().evaluate(p, q, w)
    pillar = replace(scenario, obstacles=(Disc.fixed("pillar", (1.6, 3.0), 0.25),))
    cbf = pillar.with_law("cbf").control_law()
    assert isinstance(cbf, CbfFilter)
    cbf.evaluate(p[:1], q[:1], w[:1])
    cbf.watch(p[0], q[0], w[0])
    torque = TorqueBounds(np.eye(2), np.zeros(2), np.array([1.0, 1.0]))
    cbf.solve(p[0], q[0], w[0], torque)
    states = np.ascontiguousarray(x[:1, 2:])
    qp_solvers.cbf_each(cbf.table, states, np.zeros(1), np.eye(2)[None], w[:1], torque.limit)


PARTS = {"loop": loop, "integrator": integrator, "law": law}

if __name__ == "__main__":
    digest = sources_digest()
    for name in sys.argv[1:]:
        PARTS[name]()
    STAMPS.mkdir(exist_ok=True)
    _stamp(sys.argv[1:]).write_text(digest)
