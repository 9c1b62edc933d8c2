"""The C interface of the plugin: byte offsets of the ``mjModel`` / ``mjData`` fields its kernels read (from the
wheel's headers, :mod:`auv_mujoco.hydro.plugin.layout`), and the ``mjpPlugin`` struct it registers, checked against
``mjplugin.h``."""

from __future__ import annotations

import ctypes
import os
import re

import mujoco

from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.plugin import layout

NAME = "auv_mujoco.fossen"
ATTRIBUTES = ("body", "controls", "params")
MAX_ACT = packed.MAX_ACT
NOISE_BLOCK = 128  # standard-normal triples held in the state (refilled before every step call)

# -- plugin state (mjtNum; part of mjSTATE_INTEGRATION, so anything a state vector may carry: no addresses) ----
S_T = 0  # time of the last current update (s)
S_MEAN, S_SIGMA, S_MU, S_GM = 1, 4, 7, 8  # world frame, m/s, 1/s
S_AVAIL, S_READ, S_STARVED = 11, 12, 13  # noise triples left, next one, steps without one
S_SYNCED = 14  # 1 once Python wrote the current; a reset of the data zeroes it
S_NOISE = 15
NSTATE = S_NOISE + 3 * NOISE_BLOCK

# -- the block per (MjData, instance) that init allocates (data.py), int64 ---------------------------------
# What the config resolves to, checked against the model it names (its address and signature), and the switches.
R_MODEL, R_SIGNATURE, R_STATUS, R_OFF, R_WARNED = 0, 1, 2, 3, 4  # status: 1 checked and valid, 0 not, <0 refused
R_BODY, R_DOF, R_NACT, R_NUMERIC, R_STATEADR = 5, 6, 7, 8, 9  # R_STATEADR: the instance's checked state address
# The parameter vector as last checked: its address and size in numeric_data, the digest of its words, and 1 if it
# passed (it is checked again whenever the digest changes: numeric_data may be written after init)
R_PARAMS_ADR, R_PARAMS_SIZE, R_PARAMS_DIGEST, R_PARAMS_OK = 10, 11, 12, 13
R_ACT = 14  # MAX_ACT act addresses
R_MADR = R_ACT + MAX_ACT  # 21 addresses of the hull's lower-triangular 6x6 block of M, in tril order
R_WORD = R_MADR + 21  # a name of the config (NUL-terminated), for messages and lookups
WORD_BYTES = 256
NRESOLVED = R_WORD + WORD_BYTES // 8
NSCRATCH = 24 + MAX_ACT  # float64 work space after the resolved part: nu_r, down, dVc, tau, damping, act
BLOCK_BYTES = 8 * (NRESOLVED + NSCRATCH)
# The causes of a missing force, each warned once per MjData until a force is applied again (bit 1 << cause of
# R_WARNED)
W_FLUID, W_FOREIGN, W_CHANGED = 0, 1, 2

#: Fields read through raw pointers; :func:`layout.check` holds each offset to the bindings before registering.
MODEL_FIELDS = ("signature", "body_jntadr", "body_jntnum", "body_parentid", "body_pos", "body_quat", "body_plugin",
                "jnt_type", "jnt_dofadr", "M_rowadr", "M_rownnz", "M_colind", "actuator_actadr", "numeric_adr",
                "numeric_size", "numeric_data", "plugin", "plugin_stateadr", "plugin_attr", "plugin_attradr",
                "name_pluginadr", "names", "nbody", "njnt", "nv", "na", "nC", "nnumeric", "nnumericdata",
                "nplugin", "npluginattr", "npluginstate", "nnames")
DATA_FIELDS = ("qvel", "xmat", "act", "qfrc_passive", "M", "plugin_state", "plugin_data", "nefc", "nplugin")


def _m(name):
    return layout.offset("mjModel", name)


def _d(name):
    return layout.offset("mjData", name)


# Offsets are compile-time constants of the kernels (read from the headers at import).
M_SIGNATURE, M_BODY_JNTADR, M_BODY_JNTNUM, M_BODY_PARENTID = _m("signature"), _m("body_jntadr"), \
    _m("body_jntnum"), _m("body_parentid")
M_BODY_POS, M_BODY_QUAT, M_BODY_PLUGIN = _m("body_pos"), _m("body_quat"), _m("body_plugin")
M_JNT_TYPE, M_JNT_DOFADR = _m("jnt_type"), _m("jnt_dofadr")
M_ROWADR, M_ROWNNZ, M_COLIND, M_ACTADR = _m("M_rowadr"), _m("M_rownnz"), _m("M_colind"), _m("actuator_actadr")
M_NUMADR, M_NUMSIZE, M_NUMDATA = _m("numeric_adr"), _m("numeric_size"), _m("numeric_data")
M_PLUGIN, M_STATEADR, M_ATTR, M_ATTRADR = _m("plugin"), _m("plugin_stateadr"), _m("plugin_attr"), \
    _m("plugin_attradr")
M_NAME_PLUGINADR, M_NAMES = _m("name_pluginadr"), _m("names")
# sizes (mjtSize: int64)
M_NBODY, M_NJNT, M_NV, M_NA, M_NC = _m("nbody"), _m("njnt"), _m("nv"), _m("na"), _m("nC")
M_NNUMERIC, M_NNUMERICDATA, M_NPLUGIN = _m("nnumeric"), _m("nnumericdata"), _m("nplugin")
M_NPLUGINATTR, M_NPLUGINSTATE, M_NNAMES = _m("npluginattr"), _m("npluginstate"), _m("nnames")
M_TIMESTEP = _m("opt") + layout.offset("mjOption", "timestep")
M_DENSITY = _m("opt") + layout.offset("mjOption", "density")
M_VISCOSITY = _m("opt") + layout.offset("mjOption", "viscosity")
M_INTEGRATOR = _m("opt") + layout.offset("mjOption", "integrator")  # int (mjtIntegrator)
D_QVEL, D_XMAT, D_ACT, D_QFRC, D_M, D_STATE, D_NEFC, D_TIME = _d("qvel"), _d("xmat"), _d("act"), \
    _d("qfrc_passive"), _d("M"), _d("plugin_state"), _d("nefc"), _d("time")
D_PLUGIN_DATA, D_NPLUGIN = _d("plugin_data"), _d("nplugin")


_CALLBACKS = ("nstate", "nsensordata", "init", "destroy", "copy", "reset", "compute", "advance", "visualize",
              "actuator_act_dot", "sdf_distance", "sdf_gradient", "sdf_staticdistance", "sdf_attribute", "sdf_aabb")


class Plugin(ctypes.Structure):
    _fields_ = [("name", ctypes.c_char_p), ("nattribute", ctypes.c_int),
                ("attributes", ctypes.POINTER(ctypes.c_char_p)), ("capabilityflags", ctypes.c_int),
                ("needstage", ctypes.c_int)] + [(name, ctypes.c_void_p) for name in _CALLBACKS]


def check_plugin_struct() -> None:
    """LayoutError unless ``mjplugin.h`` declares the members :class:`Plugin` lays out, in that order."""
    with open(os.path.join(layout.HEADERS, "mjplugin.h")) as f:
        body = re.search(r"typedef struct mjpPlugin_ \{(.*?)\} mjpPlugin;", f.read(), re.S).group(1)
    body = re.sub(r"//[^\n]*", "", body)
    names = [hit[0] or hit[1] for hit in re.findall(r"\(\*(\w+)\)|(\w+)\s*;", body)]
    expected = [name for name, _ in Plugin._fields_]
    if names != expected:
        raise layout.LayoutError(f"mjpPlugin in {layout.HEADERS} has members {names}, expected {expected}")


def check_layout(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """The offsets the kernels use, held to the bindings on a live pair (LayoutError on a mismatch)."""
    layout.check(model, data, {"mjModel": MODEL_FIELDS, "mjData": DATA_FIELDS})
    for name, at in (("timestep", M_TIMESTEP), ("density", M_DENSITY), ("viscosity", M_VISCOSITY)):
        got = ctypes.c_double.from_address(model._address + at).value
        if got != getattr(model.opt, name):
            raise layout.LayoutError(f"mjModel.opt.{name} at offset {at} reads {got}, expected "
                                     f"{getattr(model.opt, name)}: the headers do not match the loaded library")
    got = ctypes.c_int.from_address(model._address + M_INTEGRATOR).value
    if got != int(model.opt.integrator):
        raise layout.LayoutError(f"mjModel.opt.integrator at offset {M_INTEGRATOR} reads {got}, expected "
                                 f"{int(model.opt.integrator)}: the headers do not match the loaded library")
