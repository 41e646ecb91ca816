"""Calls of C functions by address from numba kernels.

Numba types a ``ctypes`` function passed to a kernel in about 2 us per argument per call, and
bakes a global one's address into the cached machine code (wrong in the next process). A
kernel takes the function's address as an int instead (typed in nanoseconds) and calls it
through :func:`c_function`'s intrinsic: ``call(address, (arg, ...))``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic


def c_function(restype: types.Type, *argtypes: types.Type) -> Callable[..., Any]:
    """An intrinsic ``call(address, args)`` calling the C function at ``address`` (an int)
    with the arguments of the tuple ``args``, converted to ``argtypes``; it returns
    ``restype`` (``types.void`` for none). Pointers are passed as ``types.uintp``."""

    @intrinsic
    def call(typingctx: Any, address: Any, args: Any) -> Any:
        if not isinstance(address, types.Integer):
            return None
        if not isinstance(args, types.BaseTuple) or len(args) != len(argtypes):
            return None

        def codegen(context: Any, builder: Any, signature: Any, llargs: Any) -> Any:
            fnty = ir.FunctionType(
                context.get_value_type(restype), [context.get_value_type(t) for t in argtypes]
            )
            target = context.cast(builder, llargs[0], signature.args[0], types.uintp)
            pointer = builder.inttoptr(target, fnty.as_pointer())
            values = [
                context.cast(builder, builder.extract_value(llargs[1], i), signature.args[1][i], t)
                for i, t in enumerate(argtypes)
            ]
            result = builder.call(pointer, values)
            return context.get_dummy_value() if restype == types.void else result

        return restype(address, args), codegen

    return call
