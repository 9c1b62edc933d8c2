"""What compiled code needs to work on MuJoCo's structs: raw loads and array views at byte addresses, libmujoco's
functions by name by name.

libmujoco's functions are declared as numba ``ExternalFunction`` s and their addresses handed to LLVM with
``llvmlite.binding.add_symbol``: calling them through ctypes objects would bake the addresses into the code as
"dynamic globals", which numba refuses to cache.
"""

from __future__ import annotations

import ctypes
import os

import llvmlite.binding as llvm
import mujoco
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: The signatures (numba types) of the libmujoco functions the plugin calls.
_EXTERNAL = {
    "mj_factorM": types.void(types.intp, types.intp),
    "mj_projectConstraint": types.void(types.intp, types.intp),
    "mj_name2id": types.int32(types.intp, types.int32, types.intp),
    "mj_markStack": types.void(types.intp),
    "mj_freeStack": types.void(types.intp),
    "mj_stackAllocNum": types.intp(types.intp, types.uintp),
}


def _libmujoco() -> ctypes.CDLL:
    path = os.path.join(os.path.dirname(mujoco.__file__), f"libmujoco.so.{mujoco.__version__}")
    return ctypes.CDLL(path if os.path.exists(path) else "libmujoco.so", mode=ctypes.RTLD_GLOBAL)


LIB = _libmujoco()
for _name in _EXTERNAL:
    llvm.add_symbol(_name, ctypes.cast(getattr(LIB, _name), ctypes.c_void_p).value)

mj_factorM = types.ExternalFunction("mj_factorM", _EXTERNAL["mj_factorM"])
mj_projectConstraint = types.ExternalFunction("mj_projectConstraint", _EXTERNAL["mj_projectConstraint"])
mj_name2id = types.ExternalFunction("mj_name2id", _EXTERNAL["mj_name2id"])
mj_markStack = types.ExternalFunction("mj_markStack", _EXTERNAL["mj_markStack"])
mj_freeStack = types.ExternalFunction("mj_freeStack", _EXTERNAL["mj_freeStack"])
mj_stackAllocNum = types.ExternalFunction("mj_stackAllocNum", _EXTERNAL["mj_stackAllocNum"])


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
load_u64 = _load(types.uint64)
load_f64 = _load(types.float64)


@intrinsic
def f64_ptr(typingctx, address):
    """``double*`` at an integer address (``numba.carray(f64_ptr(a), n)`` views n doubles there)."""
    def codegen(context, builder, sig, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())
    return types.CPointer(types.float64)(types.intp), codegen


@intrinsic
def address(typingctx, pointer):
    """The integer address of a pointer argument (a cfunc's ``const mjModel*``)."""
    if not isinstance(pointer, types.CPointer) and pointer != types.voidptr:
        return None

    def codegen(context, builder, sig, args):
        return builder.ptrtoint(args[0], cgutils.intp_t)
    return types.intp(pointer), codegen
