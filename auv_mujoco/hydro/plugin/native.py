"""What compiled code needs to work on MuJoCo's structs: raw loads and array views at byte addresses, libmujoco's
functions by name, and MuJoCo's warning handler with a formatted message.

libmujoco's functions are declared as numba ``ExternalFunction`` s and their addresses handed to LLVM with
``llvmlite.binding.add_symbol``: calling them through ctypes objects would bake the addresses into the code as
"dynamic globals", which numba refuses to cache.
"""

from __future__ import annotations

import ctypes
import os

import llvmlite.binding as llvm
import mujoco
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from auv_mujoco.hydro.jit import njit

#: The signatures (numba types) of the libmujoco functions the plugin calls.
_EXTERNAL = {
    "mj_factorM": types.void(types.intp, types.intp),
    "mj_projectConstraint": types.void(types.intp, types.intp),
    "mj_name2id": types.int32(types.intp, types.int32, types.intp),
    "mju_malloc": types.intp(types.uintp),
    "mju_free": types.void(types.intp),
}


def _libmujoco() -> ctypes.CDLL:
    path = os.path.join(os.path.dirname(mujoco.__file__), f"libmujoco.so.{mujoco.__version__}")
    return ctypes.CDLL(path if os.path.exists(path) else "libmujoco.so", mode=ctypes.RTLD_GLOBAL)


LIB = _libmujoco()
for _name in (*_EXTERNAL, "mju_warning"):
    llvm.add_symbol(_name, ctypes.cast(getattr(LIB, _name), ctypes.c_void_p).value)

mj_factorM = types.ExternalFunction("mj_factorM", _EXTERNAL["mj_factorM"])
mj_projectConstraint = types.ExternalFunction("mj_projectConstraint", _EXTERNAL["mj_projectConstraint"])
mj_name2id = types.ExternalFunction("mj_name2id", _EXTERNAL["mj_name2id"])
mju_malloc = types.ExternalFunction("mju_malloc", _EXTERNAL["mju_malloc"])
mju_free = types.ExternalFunction("mju_free", _EXTERNAL["mju_free"])


def _load(typ):
    @intrinsic
    def load(typingctx, address):
        def codegen(context, builder, sig, args):
            ptr = builder.inttoptr(args[0], context.get_value_type(typ).as_pointer())
            return builder.load(ptr)
        return typ(types.intp), codegen
    return load


load_u8 = _load(types.uint8)
load_i32 = _load(types.int32)
load_i64 = _load(types.int64)
load_f64 = _load(types.float64)


@njit(cache=True, nogil=True)
def element_i32(base, field, index):
    """``s->field[index]`` of the ``int*`` field at byte offset ``field`` of the struct at ``base``."""
    return load_i32(load_i64(base + field) + 4 * index)


@njit(cache=True, nogil=True)
def element_f64(base, field, index):
    """``s->field[index]`` of an ``mjtNum*`` field."""
    return load_f64(load_i64(base + field) + 8 * index)


def _pointer(typ):
    @intrinsic
    def pointer(typingctx, address):
        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], context.get_value_type(typ).as_pointer())
        return types.CPointer(typ)(types.intp), codegen
    return pointer


#: ``double*`` / ``int64_t*`` / ``uint8_t*`` at an integer address (``numba.carray(f64_ptr(a), n)`` views n there).
f64_ptr = _pointer(types.float64)
i64_ptr = _pointer(types.int64)
u8_ptr = _pointer(types.uint8)


@intrinsic
def warning(typingctx, fmt, s1, s2, s3, i, x):
    """``mju_warning(fmt, s1, s2, s3, i, x)``: MuJoCo's warning handler (a compiler collecting messages, the Python
    bindings, the log) gets the message; ``fmt`` and ``s*`` are addresses of NUL-terminated strings (the format one
    of the package's own, never a model's), ``i`` an int, ``x`` a double (a format may use fewer: C ignores the
    rest). The call is variadic in LLVM, so it follows the platform's varargs convention."""
    def codegen(context, builder, sig, args):
        char_p = ir.IntType(8).as_pointer()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [char_p], var_arg=True),
                                            "mju_warning")
        strings = [builder.inttoptr(a, char_p) for a in args[:4]]
        builder.call(fn, [*strings, builder.trunc(args[4], ir.IntType(32)), args[5]])
        return context.get_dummy_value()
    return types.none(types.intp, types.intp, types.intp, types.intp, types.int64, types.float64), codegen


def c_strings(texts) -> tuple[np.ndarray, np.ndarray]:
    """``texts`` as one NUL-separated byte array (numba freezes it into the compiled code) and each one's offset,
    for :func:`warning`'s string arguments: :func:`c_string` ``(TEXT, OFFSETS, k)``."""
    blobs = [t.encode() + b"\0" for t in texts]
    offsets = np.cumsum([0] + [len(b) for b in blobs[:-1]]).astype(np.int64)
    return np.frombuffer(b"".join(blobs), np.uint8).copy(), offsets


@njit(cache=True, nogil=True)
def address_of(array):
    """The address of an array's data, signed (``ctypes.data`` is unsigned: sums with it would become floats)."""
    return np.int64(array.ctypes.data)


@njit(cache=True, nogil=True)
def c_string(text, offsets, k):
    """The address of string ``k`` of a :func:`c_strings` table."""
    return address_of(text) + offsets[k]


@intrinsic
def address(typingctx, pointer):
    """The integer address of a pointer argument (a cfunc's ``const mjModel*``)."""
    if not isinstance(pointer, types.CPointer) and pointer != types.voidptr:
        return None

    def codegen(context, builder, sig, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)
    return types.intp(pointer), codegen
