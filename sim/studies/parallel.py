"""Independent work in parallel: a local process pool, or a Dask cluster.

An item is plain data (a chunk of runs with its resolved scenario document), so it
pickles to any worker; a worker rebuilds what it needs and returns small results, never
a trajectory. With `scheduler` set, the same items go to `dask.distributed` instead.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.context
import multiprocessing.process
import os
import pickle
import signal
import tempfile
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection, wait
from typing import TypedDict, TypeVar

import numba

from sim.errors import BackendError, RunFailed, SimError
from sim.signals import Interrupted, end_on_signals
from sim.studies.worker_signals import (
    SIGNALS,
    die_with,
    leave_signals_to_the_parent,
    signals_blocked,
    signals_held,
)

LOCAL = "local"  # --scheduler local: a Dask LocalCluster started for the one command
# [s] to reach a scheduler and hear it answer as one, all of it: connecting, Dask's
# handshake and a first request.
SCHEDULER_TIMEOUT = 10.0
T = TypeVar("T")
R = TypeVar("R")


class ClusterPorts(TypedDict):
    """The keyword arguments of a Dask `LocalCluster` that place its HTTP servers: its
    dashboard's address (None: no dashboard) and the scheduler's own (its HTTP server's)."""

    dashboard_address: None
    scheduler_kwargs: dict[str, str]


# A LocalCluster without a dashboard and its HTTP server (health and metrics) on a free
# loopback port: on its default, 8787, another cluster's makes Dask warn on stderr.
FREE_PORTS: ClusterPorts = {
    "dashboard_address": None,
    "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},
}


def map_ordered(
    function: Callable[[T], R],
    items: list[T],
    workers: int | None = None,
    scheduler: str | None = None,
    done: Callable[[T], object] | None = None,
) -> list[R]:
    """`function` of each item on local processes or a Dask cluster, results in item order.

    The results do not depend on who ran them: each item is computed on its own from
    plain data, and they are gathered in the order of `items`.

    Args:
        function: A module-level function (it travels to the workers by name).
        items: Its arguments, plain data.
        workers: Local worker processes (default: the machine's cores); 1 runs here.
        scheduler: Address of a Dask scheduler (tcp://HOST:PORT), or `LOCAL` to start a
            `LocalCluster` of `workers` single-threaded processes here; the items go there.
        done: Called with each item once its result is in (a progress bar).

    Raises:
        BackendError: The scheduler cannot be reached.
    """
    tick = done or (lambda _item: None)
    workers = workers or os.cpu_count() or 1
    if scheduler == LOCAL:
        return _map_on_local_cluster(function, items, workers, tick)
    if scheduler is not None:
        _check_scheduler(scheduler, SCHEDULER_TIMEOUT)
        return _map_on_dask(function, items, scheduler, tick)
    results: list[R] = []
    if workers == 1:
        for item in items:
            results.append(function(item))
            tick(item)
        return results
    context = _context()
    # A forked worker's parent is this process; a forkserver's, the server (which ends
    # when this process does).
    parent = os.getpid() if context.get_start_method() == "fork" else None
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=leave_signals_to_the_parent,
        initargs=(parent,),
    )
    started: list[multiprocessing.process.BaseProcess] = []
    try:
        # Every worker starts in `map`; blocked across the forks, a signal to the
        # process group cannot reach a worker before it has set its handlers.
        with signals_blocked():
            answers = pool.map(function, items)
            started = list((getattr(pool, "_processes", None) or {}).values())
        for item, result in zip(items, answers, strict=True):
            results.append(result)
            tick(item)
        pool.shutdown()  # a signal while the workers wind down still ends them (`_stop`)
    except BaseException as err:
        _stop(pool, started)
        if isinstance(err, BrokenProcessPool):  # a worker killed (MuJoCo's fatal error)
            raise _died(len(results), len(items), str(err)) from None
        raise
    return results


def map_cleaning_up(
    function: Callable[[T], R], items: list[T], workers: int | None = None
) -> list[R]:
    """`function` of each item, each in a process of its own, at most `workers` at once
    (default: the machine's cores), results in item order: for work that writes its own
    files and starts programs of its own (the demo's videos and their ffmpeg).

    Unlike `map_ordered`'s pool workers, which ignore the signals that end a command and
    are killed by the parent, each process here takes Ctrl-C, SIGTERM and SIGHUP itself
    (`sim.signals`) and unwinds, so that its temporary files go and its programs end, as
    in a command run in one process. On any failure or signal of its own the parent
    sends SIGTERM to the processes still running, waits for them to end, and raises.

    Raises:
        The error a process raised (in one line, as there), or `BackendError` for one
        that died without a word.
    """
    workers = min(workers or os.cpu_count() or 1, len(items))
    if workers <= 1:
        return [function(item) for item in items]
    context = _context()
    parent = os.getpid() if context.get_start_method() == "fork" else None
    results: dict[int, R] = {}
    running: dict[int, tuple[multiprocessing.process.BaseProcess, Connection]] = {}
    todo = list(range(len(items)))
    try:
        while todo or running:
            while todo and len(running) < workers:
                i = todo.pop(0)
                reader, writer = context.Pipe(duplex=False)
                process = context.Process(  # type: ignore[attr-defined]
                    target=_clean_up_after_itself, args=(function, items[i], writer, parent)
                )
                # Blocked until it has set its own handlers, and until it is counted here.
                with signals_blocked():
                    process.start()
                    running[i] = (process, reader)
                writer.close()
            ready = wait([reader for _, reader in running.values()])
            for i, (process, reader) in list(running.items()):
                if reader not in ready:
                    continue
                try:
                    ok, value = reader.recv()
                except EOFError:
                    process.join()
                    ok, value = False, _died(len(results), len(items), f"exit {process.exitcode}")
                process.join()
                del running[i]
                if not ok:
                    raise value
                results[i] = value
    except BaseException:
        _end_and_wait([process for process, _ in running.values()])
        raise
    return [results[i] for i in range(len(items))]


def _clean_up_after_itself(
    function: Callable[[T], R], item: T, writer: Connection, parent: int | None
) -> None:
    """A process of `map_cleaning_up`: the result or the error through `writer`; ended by
    a signal while it works, it unwinds (its clean-up runs) and exits with 128 + the
    signal, silent: the parent took the signal too, or sent it. Once the work is done
    the signals wait, unhandled, for the process's end: nothing is left to unwind."""
    die_with(parent)
    end_on_signals(exits_by_os_exit=True)  # multiprocessing ends it by os._exit, as below
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)  # one held since the fork
        result = function(item)
        signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        answer: tuple[bool, object] = (True, result)
    except Interrupted as err:
        os._exit(128 + err.signum)
    except Exception as err:  # the parent raises it, and says it in one line as here
        signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        answer = (False, _portable(err))
    try:
        writer.send(answer)
    except Exception as err:  # a result that does not pickle: its line
        writer.send((False, _portable(err)))


def _portable(err: Exception) -> Exception:
    """`err` as it will arrive in the parent: itself if it survives pickling (an error
    whose constructor takes other arguments than its message does not), else an error
    of the same kind for the command line (its exit code) with the same line."""
    try:
        pickle.loads(pickle.dumps(err))
    except Exception:
        if isinstance(err, RunFailed):
            return RunFailed(str(err))
        if isinstance(err, SimError):
            return SimError(str(err))
        return BackendError(f"{type(err).__name__}: {err}")
    return err


def _end_and_wait(processes: list[multiprocessing.process.BaseProcess]) -> None:
    """SIGTERM to each process still running, then wait for each to have unwound; one
    that a signal reached already ignores this one (`sim.signals`)."""
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join()


def _died(done: int, total: int, reason: str) -> BackendError:
    """A worker ended from inside (MuJoCo's fatal error, a user's law calling os._exit)."""
    return BackendError(f"a worker process died after {done} of {total} items: {reason}")


def _stop(pool: ProcessPoolExecutor, started: list[multiprocessing.process.BaseProcess]) -> None:
    """The pool closed without waiting on work nobody will read: queued items cancelled,
    the workers killed (they ignore the signals that end a command), then reaped. The
    workers are those `started`, and any the pool still lists (its shutdown forgets
    them)."""
    listed = (getattr(pool, "_processes", None) or {}).values()
    processes = list({id(p): p for p in (*started, *listed)}.values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.kill()
    for process in processes:
        process.join()
    pool.shutdown(wait=True)


def _context() -> multiprocessing.context.BaseContext:
    """fork, fast, unless numba's threads have started in this process: a process using
    GNU OpenMP cannot fork safely (a child evaluating a large batch aborts), so then
    forkserver, whose workers start clean but must import the project (about a second)."""
    try:
        numba.threading_layer()
    except ValueError:  # no parallel code has run here
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("forkserver")


@contextlib.contextmanager
def _resource_tracker_silenced() -> Iterator[None]:
    """multiprocessing's resource tracker, which the cluster's processes share, started
    with its stderr on /dev/null, and so restarted if it dies (a user's `kill -9`): the
    restarted one is told to forget semaphores it never knew, a traceback each (40 lines
    of a run that ends well), and the restart itself warns. Neither is the command's to
    say. While the tracker is checked or started, which holds its lock for a moment, this
    process's stderr goes to /dev/null too."""
    from multiprocessing import resource_tracker

    tracker = resource_tracker._resource_tracker
    original = tracker.ensure_running

    def ensure_running() -> None:
        saved = os.dup(2)
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, 2)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "relaunching": said above
                original()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            os.close(null)

    tracker.ensure_running = ensure_running  # type: ignore[method-assign]
    try:
        yield
    finally:
        del tracker.ensure_running  # the class's again


def _map_on_local_cluster(
    function: Callable[[T], R], items: list[T], workers: int, tick: Callable[[T], object]
) -> list[R]:
    """The items on a `LocalCluster` started here, closed when they are done."""
    import logging
    from multiprocessing import resource_tracker

    import dask
    from distributed import LocalCluster

    # Dask's scratch folders go into a folder of this command's, removed however it ends.
    with (
        _resource_tracker_silenced(),
        tempfile.TemporaryDirectory(prefix="lyapunov-arm-dask-") as scratch,
        # A task whose worker dies is not tried again: a law that ends its process would
        # end each restarted worker in turn, for minutes, before Dask gave up.
        dask.config.set(
            {"temporary-directory": scratch, "distributed.scheduler.allowed-failures": 0}
        ),
        contextlib.ExitStack() as started,
    ):
        # Started before the signals are held: starting the tracker unblocks SIGINT and
        # SIGTERM in the thread that does it, and the workers that thread then starts
        # would take them.
        resource_tracker.ensure_running()
        # A signal during the start ends the command once the cluster is in `started`,
        # which closes it.
        with signals_held():
            cluster = started.enter_context(
                LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    **FREE_PORTS,
                    # A worker's heartbeat that races the scheduler's close logs an
                    # ERROR under load; what fails in a task comes back as its result.
                    silence_logs=logging.CRITICAL,
                    local_directory=scratch,
                )
            )
        return _map_on_dask(function, items, cluster.scheduler_address, tick)


def _check_scheduler(scheduler: str, timeout: float) -> None:
    """A Dask scheduler answers at `scheduler` within `timeout`, else one line.

    Dask's own connect timeout leaves out the handshake after the connection (an HTTP
    server kept it waiting for minutes), and it reads a stranger's bytes as frame lengths
    (a MemoryError of exbibytes): so the whole exchange runs under one deadline, and any
    failure of it is the address's.

    Raises:
        BackendError: No Dask scheduler answered in time.
    """
    import asyncio

    from distributed.comm import connect

    async def identity() -> object:
        comm = await connect(scheduler)  # retried on refusal until the deadline below
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        answer = asyncio.run(asyncio.wait_for(identity(), timeout))
    except TimeoutError:
        reason = f"no answer within {timeout:g} s"
    except (OSError, ValueError) as err:  # refused, unresolvable, not an address
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
    except Exception as err:  # whatever a stranger's bytes make of Dask's reader
        reason = f"it does not speak Dask's protocol ({type(err).__name__})"
    else:
        if isinstance(answer, dict) and answer.get("type") == "Scheduler":
            return
        reason = "what answers there is not a Dask scheduler"
    raise BackendError(f"cannot reach the Dask scheduler at {scheduler}: {reason}")


def _map_on_dask(
    function: Callable[[T], R], items: list[T], scheduler: str, tick: Callable[[T], object]
) -> list[R]:
    from distributed import Client, KilledWorker, as_completed

    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as err:
        raise BackendError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
    done = 0
    with client:
        futures = client.map(function, items, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        try:
            for future in as_completed(futures):
                future.result()  # a failed task raises here, before it counts as done
                tick(items[index[future.key]])
                done += 1
            return client.gather(futures)
        except KilledWorker:  # Dask's own line names a log the user never sees
            raise _died(done, len(items), "Dask gave up on the task") from None
