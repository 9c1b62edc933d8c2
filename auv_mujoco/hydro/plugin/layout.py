"""Byte offsets of ``mjModel`` and ``mjData`` fields, read from the C headers that the ``mujoco`` wheel ships.

The compiled plugin reads the engine's structs through raw pointers, so it needs each field's offset. They come
from ``mujoco/include/mujoco/mjmodel.h`` and ``mjdata.h``, laid out by ``ctypes`` with the platform's C rules,
and are then checked against the Python bindings (sizes, and the array pointers stored in a live model and
data). A header this parser cannot read, or an offset that fails the check, raises :class:`LayoutError`; the
plugin is then not registered and the Python path runs.
"""

from __future__ import annotations

import ctypes
import functools
import os
import re

import mujoco

HEADERS = os.path.join(os.path.dirname(mujoco.__file__), "include", "mujoco")

_SCALARS = {
    "mjtNum": ctypes.c_double, "float": ctypes.c_float, "int": ctypes.c_int, "mjtSize": ctypes.c_int64,
    "size_t": ctypes.c_size_t, "uintptr_t": ctypes.c_size_t, "uint64_t": ctypes.c_uint64,
    "mjtByte": ctypes.c_ubyte, "mjtBool": ctypes.c_bool, "char": ctypes.c_char,
}
_FIELD = re.compile(r"^\s*(?:const\s+)?(\w+)\s*(\*?)\s*(\w+)\s*((?:\[[^\]]+\])*)\s*;")
_STRUCT = re.compile(r"typedef struct (\w+)_ \{(.*?)\n\} \1;", re.S)


class LayoutError(RuntimeError):
    """The headers could not be read, or their layout does not match the loaded library."""


@functools.cache
def _constants() -> dict[str, int]:
    """Every integer ``#define`` and enum member of the headers (``mjNREF``, ``mjNWARNING``)."""
    out: dict[str, int] = {}
    for header in ("mjtype.h", "mjmodel.h", "mjdata.h"):
        with open(os.path.join(HEADERS, header)) as f:
            source = re.sub(r"//[^\n]*", "", f.read())
        out.update((k, int(v)) for k, v in re.findall(r"#define\s+(mj\w+)\s+(\d+)\s", source))
        for body in re.findall(r"typedef enum \w+\s*\{(.*?)\}", source, re.S):
            value = -1
            for entry in filter(None, (e.strip() for e in body.split(","))):
                name, _, expr = (x.strip() for x in entry.partition("="))
                value = _integer(expr, out) if expr else value + 1
                out[name] = value
    return out


def _integer(expr: str, known: dict[str, int]) -> int:
    """An enum value: a number, a known name, or ``a | b`` and ``a << b`` of those."""
    if "|" in expr:
        return functools.reduce(lambda x, y: x | y, (_integer(e, known) for e in expr.split("|")))
    if "<<" in expr:
        a, b = expr.split("<<")
        return _integer(a, known) << _integer(b, known)
    expr = expr.strip().strip("()")
    if re.fullmatch(r"-?(0x[0-9a-fA-F]+|\d+)", expr):
        return int(expr, 0)
    if expr in known:
        return known[expr]
    raise LayoutError(f"cannot evaluate the enum value '{expr}' in the MuJoCo headers")


def _constant(name: str) -> int:
    try:
        return _constants()[name]
    except KeyError:
        raise LayoutError(f"unknown array size '{name}' in the MuJoCo headers") from None


def _dims(text: str) -> list[int]:
    out = []
    for expr in re.findall(r"\[([^\]]+)\]", text):
        n = 1
        for factor in expr.split("*"):
            factor = factor.strip()
            n *= int(factor) if factor.isdigit() else _constant(factor)
        out.append(n)
    return out


def _fields(body: str, structs: dict) -> list[tuple[str, object]]:
    """ctypes ``_fields_`` of a struct body; nested anonymous ``struct { ... } name;`` blocks included."""
    body = re.sub(r"//[^\n]*", "", body)
    fields, i = [], 0
    nested = re.compile(r"struct\s*\{(.*?)\}\s*(\w+)\s*;", re.S)
    for hit in nested.finditer(body):
        fields += _plain_fields(body[i:hit.start()], structs)
        inner = type(f"anon_{hit.group(2)}", (ctypes.Structure,), {"_fields_": _plain_fields(hit.group(1), structs)})
        fields.append((hit.group(2), inner))
        i = hit.end()
    return fields + _plain_fields(body[i:], structs)


def _plain_fields(body: str, structs: dict) -> list[tuple[str, object]]:
    fields = []
    for line in body.split(";"):
        line = line.strip()
        if not line:
            continue
        hit = _FIELD.match(line + ";")
        if not hit:
            raise LayoutError(f"cannot parse the header field '{line}'")
        type_name, pointer, name, dims = hit.groups()
        if pointer:
            ctype = ctypes.c_void_p
        elif type_name in _SCALARS:
            ctype = _SCALARS[type_name]
        elif type_name in structs:
            ctype = structs[type_name]
        else:
            raise LayoutError(f"unknown field type '{type_name}' of '{name}'")
        for n in reversed(_dims(dims)):
            ctype = ctype * n
        fields.append((name, ctype))
    return fields


@functools.cache
def structs() -> dict[str, type[ctypes.Structure]]:
    """ctypes structures of every ``typedef struct`` in ``mjmodel.h`` and ``mjdata.h``, keyed by C name."""
    out: dict[str, type[ctypes.Structure]] = {}
    for header in ("mjmodel.h", "mjdata.h"):
        with open(os.path.join(HEADERS, header)) as f:
            source = f.read()
        for name, body in _STRUCT.findall(source):
            out[name] = type(name, (ctypes.Structure,), {"_fields_": _fields(body, out)})
    if "mjModel" not in out or "mjData" not in out:
        raise LayoutError(f"no mjModel / mjData struct found in {HEADERS}")
    return out


def offset(struct: str, field: str) -> int:
    """Byte offset of ``field`` in the C struct ``struct`` (``"mjData"``, ``"qvel"``)."""
    try:
        return getattr(structs()[struct], field).offset
    except AttributeError:
        raise LayoutError(f"{struct} has no field '{field}' in these headers") from None


def _pointer_at(address: int, struct: str, field: str) -> int:
    return ctypes.c_void_p.from_address(address + offset(struct, field)).value or 0


def check(model: mujoco.MjModel, data: mujoco.MjData, fields: dict[str, tuple[str, ...]]) -> None:
    """LayoutError unless every listed field reads, through its offset, what the bindings hold: sizes as integers,
    arrays as the pointer of the bindings' numpy view."""
    objects = {"mjModel": model, "mjData": data}
    for struct, names in fields.items():
        obj = objects[struct]
        base = obj._address
        for name in names:
            value = getattr(obj, name)
            if isinstance(value, int):
                ctype = dict(structs()[struct]._fields_)[name]
                got = ctype.from_address(base + offset(struct, name)).value
                expected = value
            elif getattr(value, "size", 0) == 0:
                continue  # an empty array has no pointer to compare
            else:
                got, expected = _pointer_at(base, struct, name), value.ctypes.data
            if got != expected:
                raise LayoutError(f"{struct}.{name} at offset {offset(struct, name)} reads {got}, expected "
                                  f"{expected}: the headers in {HEADERS} do not match the loaded library")
