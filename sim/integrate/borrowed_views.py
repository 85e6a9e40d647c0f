"""Views of arrays that hold no reference to their memory, for the compiled
integrator's inner loops.

Every read of an array from a named tuple, or a slice of it, takes a reference to the
array's memory in numba and gives it back after: an atomic increment and decrement, on
memory the threads share when the array is shared. In the integrator's loops those cost
more than its arithmetic. A borrowed view has no owner to count: it is valid while the
array it views lives, which its caller guarantees by holding that array across the loop
(`sim.integrate.batch_loop` borrows its arguments and its own work space for its call).
"""

from __future__ import annotations

from typing import Any, Protocol, TypeVar, cast

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _borrow(context: Any, builder: Any, kind: types.Type, value: Any) -> Any:
    """The value with every array in it (itself, or a tuple's members) borrowed."""
    if isinstance(kind, types.Array):
        source = context.make_array(kind)(context, builder, value=value)
        view = context.make_array(kind)(context, builder)
        context.populate_array(
            view,
            data=source.data,
            shape=source.shape,
            strides=source.strides,
            itemsize=source.itemsize,
            meminfo=cgutils.get_null_value(view.meminfo.type),
            parent=cgutils.get_null_value(view.parent.type),
        )
        return view._getvalue()
    if isinstance(kind, types.BaseTuple):
        members: tuple[types.Type, ...] = tuple(cast(Any, kind))
        for i, member in enumerate(members):
            item = _borrow(context, builder, member, builder.extract_value(value, i))
            value = builder.insert_value(value, item, i)
    return value


@intrinsic
def _borrowed(typingctx: Any, value: types.Type) -> Any:
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return _borrow(context, builder, signature.args[0], args[0])

    return value(value), codegen


T = TypeVar("T")


class _Borrowing(Protocol):
    def __call__(self, value: T) -> T:
        """value, of the same type, with every array in it a view that owns nothing: an
        array, or a (named) tuple of arrays and numbers. In compiled code only."""
        ...


borrowed = cast(_Borrowing, _borrowed)  # what the intrinsic is to the code that calls it
