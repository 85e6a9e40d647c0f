"""The door through which compiled code calls a law: two functions of fixed signature.

Every law reaches the compiled physics loop (`sim.physics.compiled.advance`) the same way,
built in or a user's: as a `Kernel`, two functions and the arrays they read.

    watch(t, p, q, w, data, work, W) -> V
        at the true state of step k: every avoidance value (barrier) W_i the law keeps
        positive into W (k,), and V, the value the run reports (the paper's Lyapunov
        function, or an energy), returned.

    command(t, p, q, w, watched, M, b, limit, data, work, u) -> status
        at a control update, at the measured state: the joint accelerations into u (n,),
        and ANSWERED; or HAND_BACK, and Python answers this update (`ControlLaw.command`).
        `watched` says that the state is the one `watch` was last given (no measurement
        noise), so that a law may reuse what it computed there. Under a torque limit a
        kernel that `uses_dynamics` gets the arm's inertia M (n, n) [N m per rad/s^2] and
        bias torques b (n,) [N m] in motor units, tau = M u + b, and the limits (n,) [N m];
        otherwise M and b are not computed and `limit` is empty.

with t [s], p the end-effector position (2,) [m], q [rad] and w [rad/s] (n,); `data` is
the law's parameters (read only) and `work` its own work space, kept from call to call.
Every array is float64 and C-contiguous.

Each function is compiled on its own (`numba.njit` at that signature, cached on disk
beside its source) and the loop takes it as a first-class function at the address of its
compiled entry point: the loop is compiled once for every law, and a law's kernel once for
every loop (`docs/development.md` says why this mechanism). The entry point keeps numba's
calling convention, so an exception a kernel raises in compiled code (numba's own, or a
`raise` of its own) ends the loop's call and reaches Python, which says it in one line.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.core.imputils import impl_ret_borrowed
from numba.experimental.function_type import _get_jit_address
from numba.extending import intrinsic, overload
from numba.np.arrayobj import make_array, populate_array

from controller.params import ParameterError
from controller.types import Array

T = TypeVar("T")

# command's answers: u written; Python answers this update.
ANSWERED, HAND_BACK = 0, 1

_F, _V, _M = types.float64, types.float64[::1], types.float64[:, ::1]
WATCH = _F(_F, _V, _V, _V, _V, _V, _V)
COMMAND = types.int64(_F, _V, _V, _V, types.boolean, _M, _V, _V, _V, _V, _V)
# The same, as the loop's arguments are typed.
WATCH_TYPE, COMMAND_TYPE = types.FunctionType(WATCH), types.FunctionType(COMMAND)


@dataclass(frozen=True)
class Kernel:
    """A law as compiled code calls it (the module docstring).

    Attributes:
        watch: watch(t, p, q, w, data, work, W) -> V, a plain function numba compiles.
        command: command(t, p, q, w, watched, M, b, limit, data, work, u) -> status.
        data: The law's parameters (d,), float64.
        work: The length of its work space.
        uses_dynamics: Whether command reads M, b and the limits under a torque limit.
        label: The law, for messages.
        cache: Whether the compiled functions are cached on disk (beside their source).
    """

    watch: Callable[..., float]
    command: Callable[..., int]
    data: Array
    work: int = 0
    uses_dynamics: bool = False
    label: str = "the law"
    cache: bool = True

    def __post_init__(self) -> None:
        for name in ("watch", "command"):
            if not callable(getattr(self, name)):
                raise ParameterError(f"{self.label}: kernel {name} must be a function")
        data = np.ascontiguousarray(self.data, dtype=np.float64)
        if data.ndim != 1:
            raise ParameterError(
                f"{self.label}: kernel data must be one-dimensional, got shape {data.shape}"
            )
        if isinstance(self.work, bool) or not isinstance(self.work, int) or self.work < 0:
            raise ParameterError(
                f"{self.label}: kernel work must be an int >= 0 (its length), got {self.work!r}"
            )
        object.__setattr__(self, "data", data)

    @property
    def python_watches(self) -> bool:
        """Whether Python writes W and V at each step (`in_python`'s kernel)."""
        return self.watch is _python_watch

    def addresses(self) -> tuple[int, int]:
        """Where watch and command are compiled (`compiled_one`), for the loop."""
        watch, command = (
            _get_jit_address(self.compiled_one(name), _SIGNATURES[name])
            for name in ("watch", "command")
        )
        return watch, command

    def compiled_one(self, name: str) -> Any:
        """`watch` or `command` compiled at its signature, once per process; numba's
        error, raised as it is, where it does not compile to it."""
        return compiled_at(getattr(self, name), _SIGNATURES[name], self.cache)

    def python_one(self, name: str) -> Callable[..., Any]:
        """`watch` or `command` as the Python code it is written in."""
        function = getattr(self, name)
        return cast(Callable[..., Any], getattr(function, "py_func", function))


_SIGNATURES = {"watch": WATCH, "command": COMMAND}


@functools.cache
def compiled_at(function: Callable[..., Any], signature: Any, cache: bool) -> Any:
    """`function` compiled by numba at `signature`, cached on disk beside its source if
    `cache`; a `numba.njit` function's own code, compiled again with these options."""
    source = getattr(function, "py_func", function)
    dispatcher = numba.njit(cache=cache, error_model="numpy")(source)
    dispatcher.compile(signature)
    return dispatcher


def _python_watch(
    t: float, p: Array, q: Array, w: Array, data: Array, work: Array, W: Array
) -> float:
    """What Python wrote at its hand-back (`in_python`): W as it is, V in work[0]."""
    return work[0]


def _python_command(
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
    """Every update answered by Python."""
    return HAND_BACK


def in_python(label: str) -> Kernel:
    """The kernel of a law that compiled code cannot call: Python writes W and V
    (work[0]) at a hand-back after each step's positions, and answers every update."""
    return Kernel(_python_watch, _python_command, np.zeros(0), work=1, label=label)


@intrinsic
def _matrix(typingctx: Any, flat: Any, start: Any, rows: Any, cols: Any) -> Any:
    """matrix(flat, start, rows, cols): the (rows, cols) C-ordered view of flat[start:],
    in compiled code. A kernel's data and work are flat; their matrices are views of
    them, which NumPy's reshape would make too, at 17 ns each for its checks: this makes
    none (the caller's layout gives the sizes), and costs nothing."""
    view = types.Array(flat.dtype, 2, "C")

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        source = make_array(signature.args[0])(context, builder, args[0])
        target = make_array(view)(context, builder)
        size = context.get_abi_sizeof(context.get_data_type(flat.dtype))
        itemsize = context.get_constant(types.intp, size)
        populate_array(
            target,
            data=builder.gep(source.data, [args[1]]),
            shape=[args[2], args[3]],
            strides=[builder.mul(args[3], itemsize), itemsize],
            itemsize=itemsize,
            meminfo=source.meminfo,
            parent=source.parent,
        )
        return impl_ret_borrowed(context, builder, view, target._getvalue())

    return view(flat, types.intp, types.intp, types.intp), codegen


def function_at(kind: Any) -> Any:
    """An intrinsic: the first-class function of type `kind` whose compiled entry point
    (numba's calling convention, which carries exceptions) is at an address
    (`Kernel.addresses`), so that the loop takes each kernel as a plain integer: Python
    passes ints to compiled code in 0.5 us, where typing a function object at each call
    took 9 us (a law evaluated in Python is called twice a step)."""

    @intrinsic
    def at(typingctx: Any, address: Any) -> Any:
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            function = cgutils.create_struct_proxy(kind)(context, builder)
            function.c_addr = cgutils.get_null_value(cgutils.voidptr_t)
            function.py_addr = cgutils.get_null_value(cgutils.voidptr_t)
            function.jit_addr = builder.inttoptr(args[0], cgutils.voidptr_t)
            return function._getvalue()

        return kind(types.intp), codegen

    return at


@intrinsic
def _borrowed(typingctx: Any, value: Any) -> Any:
    """borrowed(x): x, each array in it (x an array, or tuples of them) without its
    reference count, in compiled code. Every slice or view of a counted array takes and
    drops a reference, an atomic operation: about a hundred a step in the physics loop,
    a tenth of its time. Arrays its caller holds until it returns need none."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return _uncounted(context, builder, signature.args[0], args[0])

    return value(value), codegen


def _uncounted(context: Any, builder: Any, kind: Any, value: Any) -> Any:
    if isinstance(kind, types.Array):
        array = make_array(kind)(context, builder, value)
        array.meminfo = cgutils.get_null_value(array.meminfo.type)
        array.parent = cgutils.get_null_value(array.parent.type)
        return array._getvalue()
    if isinstance(kind, types.BaseTuple):
        members: tuple[Any, ...] = tuple(cast(Any, kind))
        for i, member in enumerate(members):
            item = _uncounted(context, builder, member, builder.extract_value(value, i))
            value = builder.insert_value(value, item, i)
    return value


# The intrinsics as the code that calls them sees them (numba types them itself).
borrowed = cast(Callable[[T], T], _borrowed)
watch_at = cast(Callable[[int], Callable[..., float]], function_at(WATCH_TYPE))
command_at = cast(Callable[[int], Callable[..., int]], function_at(COMMAND_TYPE))


def matrix(flat: Array, start: int, rows: int, cols: int) -> Array:
    """The (rows, cols) view of flat[start : start + rows cols], C-ordered: a kernel's
    matrices in its flat data and work. In compiled code a view made without NumPy
    reshape's checks (17 ns each otherwise), which the caller's layout makes safe; in
    Python (a kernel's check at the start, `LYAPUNOV_ARM_KERNELS=python`) NumPy's."""
    return flat[start : start + rows * cols].reshape(rows, cols)


@overload(matrix)
def _matrix_compiled(flat: Any, start: Any, rows: Any, cols: Any) -> Any:
    def view(flat: Any, start: Any, rows: Any, cols: Any) -> Any:  # numba's: as the typing
        return _matrix(flat, start, rows, cols)  # type: ignore[call-arg]

    return view
