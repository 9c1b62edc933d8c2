"""The plugin's memory per ``MjData``: a block for each (data, instance), found through one process-wide table.

A block (:data:`abi.BLOCK_BYTES`, ``mju_malloc``) holds what ``init`` resolved the config to, the switches and
scratch space. ``d->plugin_data[instance]`` holds the index of its table entry, never an address: MuJoCo's Python
bindings pickle an ``MjData`` with its ``plugin_data`` words, so an unpickled data (here or in another process)
carries another data's. An entry is (owner data address, instance, block address): the index is used only when it
is in range and its entry names this data and instance; otherwise the table is searched (once, then the index is
mended). No address a model file, a state vector or a pickle brings is ever dereferenced.

Entries are claimed with a compare-and-swap on the owner, so datas made on several threads at once each get their
own; :data:`CAPACITY` bounds the (data, instance) pairs alive at once, and ``init`` refuses beyond it.
"""

from __future__ import annotations

import ctypes

import llvmlite.binding as llvm
from llvmlite import ir
from numba import carray, types
from numba.core import cgutils
from numba.extending import intrinsic

from auv_mujoco.hydro.jit import njit
from auv_mujoco.hydro.plugin import abi, native
from auv_mujoco.hydro.plugin.native import f64_ptr, i64_ptr, load_i32, load_i64

CAPACITY = 1 << 16  # (data, instance) pairs alive at once: 2 MB of table
ENTRY = 4  # int64 per entry: owner (the mjData's address, 0: free), instance, block address, spare
_OWNER, _INSTANCE, _BLOCK = 0, 1, 2

# The table, and a word holding its address that the compiled code reaches by symbol: a cached kernel keeps the
# name, and each process binds it to its own table.
_TABLE = (ctypes.c_int64 * (CAPACITY * ENTRY))()
_TABLE_ADDRESS = ctypes.c_int64(ctypes.addressof(_TABLE))
_SYMBOL = "auv_mujoco_fossen_data_table"
llvm.add_symbol(_SYMBOL, ctypes.addressof(_TABLE_ADDRESS))


@intrinsic
def _table(typingctx):
    def codegen(context, builder, sig, args):
        word = cgutils.add_global_variable(builder.module, ir.IntType(64), _SYMBOL)
        word.linkage = "external"
        return builder.load(word)
    return types.int64(), codegen


@intrinsic
def _compare_and_swap(typingctx, address, expected, new):
    """``*address`` (int64) set to ``new`` if it is ``expected``, atomically; returns what it was."""
    def codegen(context, builder, sig, args):
        pointer = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
        return builder.extract_value(builder.cmpxchg(pointer, args[1], args[2], "seq_cst", "seq_cst"), 0)
    return types.int64(types.int64, types.int64, types.int64), codegen


_JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**_JIT)
def _entries():
    return carray(i64_ptr(_table()), (CAPACITY, ENTRY))


@njit(**_JIT)
def _slot_word(d, instance):
    return carray(i64_ptr(load_i64(d + abi.D_PLUGIN_DATA) + 8 * instance), (1,))


@njit(**_JIT)
def _find(d, instance):
    """The table index of (``d``, ``instance``), or -1: by ``plugin_data`` when it is right, else by search (the
    index is then mended)."""
    entries, word = _entries(), _slot_word(d, instance)
    k = word[0]
    if 0 <= k < CAPACITY and entries[k, _OWNER] == d and entries[k, _INSTANCE] == instance:
        return k
    for k in range(CAPACITY):
        if entries[k, _OWNER] == d and entries[k, _INSTANCE] == instance:
            word[0] = k
            return k
    return -1


@njit(**_JIT)
def claim(d, instance):
    """A zeroed block for (``d``, ``instance``) with its table entry; its address, or 0 (table full, no memory)."""
    entries = _entries()
    start = (d >> 4) % CAPACITY
    for i in range(CAPACITY):
        k = (start + i) % CAPACITY
        if entries[k, _OWNER] == 0 and _compare_and_swap(native.address_of(entries[k]), 0, d) == 0:
            adr = native.mju_malloc(abi.BLOCK_BYTES)
            if adr == 0:
                entries[k, _OWNER] = 0
                return 0
            carray(i64_ptr(adr), (abi.BLOCK_BYTES // 8,))[:] = 0
            entries[k, _INSTANCE], entries[k, _BLOCK] = instance, adr
            _slot_word(d, instance)[0] = k
            return adr
    return 0


@njit(**_JIT)
def release(d, instance):
    """Free the block of (``d``, ``instance``) and its entry (``destroy``)."""
    k = _find(d, instance)
    if k >= 0:
        entries = _entries()
        native.mju_free(entries[k, _BLOCK])
        entries[k, _BLOCK] = 0
        entries[k, _OWNER] = 0


@njit(**_JIT)
def block(d, instance):
    """``(address, ints, work)`` of the block of (``d``, ``instance``): its resolved int64 part and float64
    scratch; address 0 for a data without one (MuJoCo's compiler steps a data made without ``init``)."""
    adr = 0
    if load_i32(d + abi.D_NPLUGIN) > instance:
        k = _find(d, instance)
        if k >= 0:
            adr = _entries()[k, _BLOCK]
    return adr, carray(i64_ptr(adr), (abi.NRESOLVED,)), carray(f64_ptr(adr + 8 * abi.NRESOLVED), (abi.NSCRATCH,))


def resolved(data, instance: int):
    """The int64 part of the block of (``data``, ``instance``) as a writable numpy view (the data keeps it alive:
    hold the data while using it), or None."""
    import numpy as np
    adr = block(data._address, instance)[0]
    return np.ctypeslib.as_array((ctypes.c_int64 * abi.NRESOLVED).from_address(adr)) if adr else None
