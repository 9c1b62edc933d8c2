"""The numba kernels agree with the Python plants (the reference) to rounding, over states that reach every branch."""

import ctypes
import importlib.util
import sys

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco.hydro import build_plant
from auv_mujoco.hydro import jit as jit_module
from auv_mujoco.hydro.model import packed
from auv_mujoco.hydro.model.params import text
from auv_mujoco.hydro.plugin import tau as kernels


def _plant(vehicle):
    model = auv_mujoco.load_model(vehicle)
    return build_plant(model, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, text(model, "hydro_body")))[0]


PLANTS = {v: _plant(v) for v in ("nps_auv", "eca_a9")}
# (control deflection bound rad, rotor bound rpm or rad/s): the ECA fins stall at 0.17 rad, fold past pi/2.
RANGES = {"nps_auv": (1.0, 1500.0), "eca_a9": (2.0, 2000.0)}
SEEDS = {"nps_auv": 1993, "eca_a9": 2016}


def _states(rng, n, n_act, max_deflection, max_rotor):
    """``n`` rows of (nu_r, down, act, dVc), with the edge cases of each branch written over the first rows."""
    nu = np.concatenate([rng.uniform(-3, 3, (n, 1)), rng.uniform(-2, 2, (n, 2)), rng.normal(0, 2, (n, 3))], axis=1)
    nu[rng.random(n) < 0.1, 3:] *= 15.0  # large angular rates
    nu[:100, 0] = 0.0
    nu[100:200, 0] = rng.uniform(-1e-9, 1e-9, 100)  # inside the propulsion model's |u| floor
    nu[200:210, 0] = -0.0
    nu[210:220, 0] = np.repeat([1e-9, -1e-9], 5)  # exactly the floor
    nu[220:240] = 0.0  # at rest: no fin lift (speed below 1e-9 m/s), prop at u = 0
    nu[240:260] = rng.normal(0, 1e-10, (20, 6))
    down = rng.normal(size=(n, 3))
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    act = np.concatenate([rng.uniform(-max_deflection, max_deflection, (n, n_act - 1)),
                          rng.uniform(-max_rotor, max_rotor, (n, 1))], axis=1)
    act[rng.random(n) < 0.1, -1] = 0.0  # rotor stopped
    act[rng.random(n) < 0.05, :-1] = 0.0
    dVc = rng.normal(0, 0.5, (n, 3))
    dVc[rng.random(n) < 0.2] = 0.0
    return nu, down, act, dVc


def _compare(tau, vehicle, params, n):
    """Largest |kernel - python| per component, over the scale ``max(1, max|python|)`` of that component."""
    plant = PLANTS[vehicle]
    nu, down, act, dVc = _states(np.random.default_rng(SEEDS[vehicle]), n, len(plant.controls), *RANGES[vehicle])
    got, want, out = np.empty((n, 6)), np.empty((n, 6)), np.empty(6)
    for k in range(n):
        assert tau(params, nu[k], down[k], act[k], dVc[k], out) == 0
        got[k] = out
        want[k] = plant.tau(nu[k].tolist(), down[k].tolist(), act[k].tolist(), dVc[k].tolist())
    assert np.all(np.isfinite(want))
    return np.abs(got - want).max(axis=0) / np.maximum(1.0, np.abs(want).max(axis=0))


@pytest.mark.parametrize("vehicle", sorted(PLANTS))
def test_kernel_matches_plant(vehicle):
    rel = _compare(kernels.tau, vehicle, packed.pack(PLANTS[vehicle]), 2400)
    assert rel.max() <= 1e-12, f"{vehicle}: relative differences per component {rel.tolist()}"


def _fresh_module(name, path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_kernel_runs_as_python_without_numba(monkeypatch):
    """With numba missing the same module imports, and ``tau`` (plain Python) still matches."""
    monkeypatch.setitem(sys.modules, "numba", None)  # makes ``import numba`` raise ImportError
    jit = _fresh_module("auv_mujoco.hydro.jit", jit_module.__file__)
    assert jit.numba is None
    monkeypatch.setitem(sys.modules, "auv_mujoco.hydro.jit", jit)
    module = _fresh_module("kernels_without_numba", kernels.__file__)
    assert not hasattr(module.tau, "py_func")  # not a numba dispatcher
    for vehicle, plant in PLANTS.items():
        assert _compare(module.tau, vehicle, packed.pack(plant), 300).max() <= 1e-12


@pytest.mark.parametrize("vehicle", sorted(PLANTS))
def test_pack_header(vehicle):
    plant = PLANTS[vehicle]
    params = packed.pack(plant)
    assert params.dtype == np.float64 and params.ndim == 1 and params[packed.LENGTH] == len(params)
    assert params[packed.KIND] == {"nps_auv": packed.KIND_HEALEY, "eca_a9": packed.KIND_UUVSIM}[vehicle]
    assert params[packed.VERSION] == packed.LAYOUT_VERSION and params[packed.N_ACT] == 5
    assert np.array_equal(params[packed.M_A:packed.B].reshape(6, 6), plant.M_A)
    assert params[packed.B] == plant.B and tuple(params[packed.R_BB:packed.R_BB + 3]) == plant.r_bb


def test_pack_names_an_unknown_plant():
    class Submarine:
        pass

    with pytest.raises(TypeError, match="Submarine"):
        packed.pack(Submarine())


def test_tau_flags_an_unknown_kind():
    params = packed.pack(PLANTS["eca_a9"])
    params[packed.KIND] = 7.0
    out = np.zeros(6)
    assert kernels.tau(params, np.ones(6), np.array([0.0, 0.0, 1.0]), np.zeros(5), np.zeros(3), out) == -1
    assert np.all(np.isnan(out))


def test_tau_runs_inside_a_cfunc():
    """The plugin's way in: a C callback that views raw pointers as arrays and calls ``tau``."""
    numba = pytest.importorskip("numba")
    if numba.config.DISABLE_JIT:
        pytest.skip("NUMBA_DISABLE_JIT=1: no C callbacks")
    double_p = numba.types.CPointer(numba.types.float64)

    @numba.cfunc(numba.types.intc(double_p, numba.types.intc, double_p, double_p))
    def c_tau(params_p, n, state_p, out_p):
        params, s = numba.carray(params_p, (n,)), numba.carray(state_p, (17,))
        return kernels.tau(params, s[0:6], s[6:9], s[9:14], s[14:17], numba.carray(out_p, (6,)))

    c_double_p = ctypes.POINTER(ctypes.c_double)
    call = ctypes.CFUNCTYPE(ctypes.c_int, c_double_p, ctypes.c_int, c_double_p, c_double_p)(c_tau.address)
    for vehicle, plant in PLANTS.items():
        params, state, out = packed.pack(plant), np.random.default_rng(0).normal(size=17), np.empty(6)
        assert call(params.ctypes.data_as(c_double_p), len(params),
                    state.ctypes.data_as(c_double_p), out.ctypes.data_as(c_double_p)) == 0
        want = plant.tau(state[:6].tolist(), state[6:9].tolist(), state[9:14].tolist(), state[14:].tolist())
        assert np.abs(out - want).max() <= 1e-12 * max(1.0, np.abs(want).max()), vehicle
