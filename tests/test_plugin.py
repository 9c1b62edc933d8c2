"""The compiled engine plugin gives the Python plant's trajectories, everywhere MuJoCo steps a model.

The Python plant in the passive callback (``hydro.attach(..., reference=True)`` on a plain model) is the reference.
Tolerances: 1e-9 relative over 60 s, the issue's bar; measured differences are ~1e-15 (sums in another order) and 0
where the arithmetic is the same.
"""

import copy
import os
import pickle
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import batch, rollout

import auv_mujoco
from auv_mujoco import hydro, validation
from auv_mujoco.hydro.plugin import spec as compiled

pytestmark = pytest.mark.skipif(not hydro.available(), reason="the compiled plugin is unavailable here")
INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "rk4": mujoco.mjtIntegrator.mjINT_RK4}


def _plugin_model(vehicle="nps_auv"):
    spec = auv_mujoco.load_spec(vehicle)
    assert hydro.add_plugin(spec)
    return spec.compile()


def _rel(a, b):
    return float(np.abs(a - b).max() / max(1.0, np.abs(a).max()))


@pytest.mark.parametrize("integrator", sorted(INTEGRATORS))
@pytest.mark.parametrize("vehicle", sorted(auv_mujoco.VEHICLES))
def test_every_validation_manoeuvre_matches_the_python_plant(vehicle, integrator):
    for man in validation.manoeuvres(vehicle):
        ref = validation.run(vehicle, man, integrator=INTEGRATORS[integrator], model=auv_mujoco.load_model(vehicle),
                             reference=True)
        got = validation.run(vehicle, man, integrator=INTEGRATORS[integrator], model=_plugin_model(vehicle))
        assert _rel(ref[1], got[1]) <= 1e-9 and _rel(ref[2], got[2]) <= 1e-9, man.name
        assert np.abs(ref[1][-1, :3] - ref[1][0, :3]).max() > 1.0  # it moved: the comparison is not vacuous


def _start(m, d, ctrl):
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[0] = 1.2
    d.ctrl[:] = ctrl


CTRL = {"nps_auv": [0.1, 0.05, -0.05, -0.05, 1300.0], "eca_a9": [0.05, -0.03, 0.02, -0.04, 800.0]}


@pytest.mark.parametrize("vehicle", sorted(auv_mujoco.VEHICLES))
def test_a_gauss_markov_current_follows_the_same_draws(vehicle):
    """Draws come from the current's generator in blocks; one per physics step, as on the Python path."""
    out = []
    for m in (auv_mujoco.load_model(vehicle), _plugin_model(vehicle)):
        d = mujoco.MjData(m)
        _start(m, d, CTRL[vehicle])
        current = hydro.OceanCurrent(mean=(0.3, -0.1, 0.0), sigma=0.2, mu=0.05, rng=7)
        with hydro.attach(m, d, current, reference=True) as h:
            for n in (1, 7, 300, 129, 1000):  # block boundaries on both sides of NOISE_BLOCK
                h.step(n)
            out.append((d.qpos.copy(), np.array(h.current.velocity)))
    assert _rel(out[0][0], out[1][0]) <= 1e-9
    assert np.allclose(out[0][1], out[1][1], rtol=0, atol=1e-12)


def _reference(m, ctrl, n):
    d = mujoco.MjData(m)
    _start(m, d, ctrl)
    with hydro.attach(m, d, reference=True) as h:
        h.step(n)
    return d


def test_rollout_with_two_threads_gets_the_forces():
    """``mujoco.rollout`` steps MjData it is given with no handle attached: the engine computes the forces."""
    m = _plugin_model()
    ref = _reference(m, CTRL["nps_auv"], 500)
    d = mujoco.MjData(m)
    _start(m, d, CTRL["nps_auv"])
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, d, x0, kind)
    states, _ = rollout.rollout([m] * 4, [mujoco.MjData(m) for _ in range(2)], np.tile(x0, (4, 1)),
                                np.tile(CTRL["nps_auv"], (4, 500, 1)))
    qpos = states[:, -1, 1:1 + m.nq]
    assert np.array_equal(qpos, np.tile(ref.qpos, (4, 1)))
    plain = _reference(auv_mujoco.load_model("nps_auv"), CTRL["nps_auv"], 500)  # the Python path, same answer
    assert _rel(plain.qpos, ref.qpos) <= 1e-9


def test_batch_gets_the_forces_even_from_a_zeroed_plugin_state():
    m = _plugin_model()
    ref = _reference(m, CTRL["nps_auv"], 300)
    b = batch.Batch(m, nsim=3, nthread=2)
    b.reset()
    key = m.key(0)
    b.qpos = key.qpos
    b.act = key.act
    qvel = b.bind("qvel")
    qvel[:] = 0.0
    qvel[:, 0] = 1.2
    b.ctrl = np.asarray(CTRL["nps_auv"])
    b.bind("plugin_state")[1] = 0.0  # a hand-made state row: the plugin resolves its indices again
    for _ in range(300):
        b.step()
    assert np.array_equal(b.bind("qpos"), np.tile(ref.qpos, (3, 1)))


def test_copies_pickles_dm_control_and_saved_xml_get_the_forces():
    from dm_control import mujoco as dm_mujoco

    m = _plugin_model()
    ref = _reference(m, CTRL["nps_auv"], 400)
    d = mujoco.MjData(m)
    _start(m, d, CTRL["nps_auv"])
    mujoco.mj_step(m, d, 200)
    for other in (copy.copy(d), pickle.loads(pickle.dumps(d))):
        mujoco.mj_step(m, other, 200)
        assert np.array_equal(other.qpos, ref.qpos)
    physics = dm_mujoco.Physics.from_model(dm_mujoco.wrapper.MjModel(m))
    _start(physics.model.ptr, physics.data.ptr, CTRL["nps_auv"])
    physics.forward()  # dm_control's legacy step begins with mj_step2: the first stage must have run
    physics.step(400)
    assert np.array_equal(physics.data.qpos, ref.qpos)
    spec = auv_mujoco.load_spec("nps_auv")
    hydro.add_plugin(spec)
    reloaded = mujoco.MjModel.from_xml_string(spec.to_xml())  # the config and parameters live in the MJCF
    # MuJoCo's writer keeps 6 significant digits of every number: close, not equal
    assert _rel(_reference(reloaded, CTRL["nps_auv"], 400).qpos, ref.qpos) <= 1e-4


def test_detach_switches_the_plugin_off_for_that_data_only_and_mujocos_fluid_model_is_never_added_to_it():
    m = _plugin_model()
    d1, d2 = mujoco.MjData(m), mujoco.MjData(m)
    for d in (d1, d2):
        _start(m, d, CTRL["nps_auv"])
    h1, h2 = hydro.attach(m, d1), hydro.attach(m, d2)
    h1.detach()
    mujoco.mj_step(m, d1, 200)
    h2.step(200)
    assert d1.qpos[2] < d2.qpos[2] - 0.5  # d1: no hydrodynamics (it sinks), d2 unaffected
    with pytest.raises(RuntimeError, match="detached"):
        h1.step()
    m.opt.density = 1025.0  # MuJoCo's fluid model switched on by hand: the plugin stands aside
    d3 = mujoco.MjData(m)
    _start(m, d3, CTRL["nps_auv"])
    mujoco.mj_forward(m, d3)
    assert np.array_equal(d3.qfrc_passive, d3.qfrc_fluid)


def test_edited_parameters_after_packing_are_refused():
    m = _plugin_model()
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "hydro_buoyancy")
    m.numeric_data[m.numeric_adr[i]] *= 1.1
    with pytest.raises(hydro.ParameterError, match="no longer matches"):
        hydro.attach(m, mujoco.MjData(m))


def test_a_config_naming_what_the_model_lacks_fails_to_compile_naming_it():
    spec = auv_mujoco.load_spec("nps_auv")
    hydro.add_plugin(spec)
    spec.plugins[0].config = {**spec.plugins[0].config, "controls": "rudder no_such_actuator"}
    with pytest.raises(ValueError, match="config 'controls' names an actuator the model does not have: "
                                         "'no_such_actuator'"):
        spec.compile()


def test_a_spec_takes_the_plugin_once_and_a_stochastic_current_warns_when_its_draws_run_out():
    spec = auv_mujoco.load_spec("nps_auv")
    hydro.add_plugin(spec)
    with pytest.raises(ValueError, match="already declares"):
        hydro.add_plugin(spec)
    m = spec.compile()
    d = mujoco.MjData(m)
    _start(m, d, CTRL["nps_auv"])
    h = hydro.attach(m, d, hydro.OceanCurrent(sigma=0.1, mu=0.1, rng=0))
    mujoco.mj_step(m, d, 10)  # not through the handle: no draws supplied
    with pytest.warns(hydro.CompiledUnavailable, match=r"ran out for \d+ steps"):
        h.after_steps()


def test_task_scenes_carry_the_plugin_and_the_switch_turns_it_off(monkeypatch):
    from auv_mujoco import tasks

    env = tasks.load("seafloor_following", "fast", {"random": 0})
    assert compiled.instance(env.physics.model.ptr) >= 0
    monkeypatch.setenv("AUV_MUJOCO_PURE_PYTHON", "1")
    with pytest.warns(hydro.CompiledUnavailable, match="AUV_MUJOCO_PURE_PYTHON"):
        compiled._warn_once.cache_clear()
        plain = tasks.load("seafloor_following", "fast", {"random": 0})
    assert compiled.instance(plain.physics.model.ptr) < 0


@pytest.mark.parametrize("task", ["seafloor_following/fast", "obstacle_course/current"])
def test_task_episodes_agree_on_both_paths(task, monkeypatch):
    """Fixed seed, fixed actions: the same flags and lengths, and values within 1e-9, on the two paths."""
    from auv_mujoco import tasks

    runs = []
    for pure in ("0", "1"):
        monkeypatch.setenv("AUV_MUJOCO_PURE_PYTHON", pure)
        env = tasks.load(*task.split("/"), {"random": 3})
        spec = env.action_spec()
        actions = np.random.default_rng(0).uniform(spec.minimum, spec.maximum, (300,) + spec.shape)
        ts = env.reset()
        obs, rewards = [np.concatenate([np.ravel(v) for v in ts.observation.values()])], []
        for a in actions:
            ts = env.step(a)
            rewards.append(ts.reward)
            obs.append(np.concatenate([np.ravel(v) for v in ts.observation.values()]))
            if ts.last():
                break
        runs.append((np.array(obs), np.array(rewards), env.physics.diverged))
        env.physics.free()
    (o0, r0, dv0), (o1, r1, dv1) = runs
    assert o0.shape == o1.shape and dv0 == dv1
    assert _rel(o0, o1) <= 1e-9 and _rel(r0, r1) <= 1e-9


@pytest.mark.parametrize("how", ["NUMBA_DISABLE_JIT", "numba missing"])
def test_without_numba_the_python_path_runs_and_says_so_once(how):
    block = "import sys; sys.modules['numba'] = None\n" if how == "numba missing" else ""
    code = (block + "import warnings, auv_mujoco; from auv_mujoco import hydro, tasks\n"
            "with warnings.catch_warnings(record=True) as w:\n"
            "    warnings.simplefilter('always')\n"
            "    env = tasks.load('eca_a9', 'posture', {'random': 0}); env.reset(); env.step([0.0] * 5)\n"
            "    tasks.load('eca_a9', 'posture', {'random': 1})\n"
            "print(type(env.physics.hydro).__name__, sum('compiled hydrodynamics unavailable' in str(x.message)"
            " for x in w))\n")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"} if how == "NUMBA_DISABLE_JIT" else dict(os.environ)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["Hydrodynamics", "1"]


TINY_KERNELS = """
from auv_mujoco.hydro.jit import cfunc, njit

@njit(cache=True, nogil=True)
def twice(x):
    return 2.0 * x

@cfunc("float64(float64)", cache=True)
def thrice(x):
    return 3.0 * x
"""


def test_every_kernel_is_in_the_users_cache_keyed_by_what_it_froze_and_an_unwritable_one_still_runs(
        tmp_path, monkeypatch):
    """Every compiled function of the package (njit and cfunc) is cached in the user's folder named by the sources'
    fingerprint, its index written there (by this process's compile, or the one it loaded). Where the cache cannot be
    written, the package's decorators still compile and run (numba's next locator, or none): two small functions
    through the same decorators, since compiling every kernel again from nothing costs ~40 s of CPU here."""
    from numba.core.caching import Cache, _Cache

    from auv_mujoco import hydro
    from auv_mujoco.hydro import jit

    assert hydro.available()
    root = Path(jit.cache_dir()) / jit.fingerprint()
    caches = {}  # every dispatcher and cfunc defined in the package: numba's cache, or its NullCache
    for name, module in list(sys.modules.items()):
        for obj in vars(module).values() if name.startswith("auv_mujoco.hydro") else ():
            fn = getattr(obj, "py_func", None) or getattr(obj, "_pyfunc", None)
            if isinstance(getattr(obj, "_cache", None), _Cache) and getattr(fn, "__module__", None) == name:
                caches[f"{name}.{fn.__name__}"] = obj._cache
    assert "auv_mujoco.hydro.plugin.engine._compute" in caches and "auv_mujoco.hydro.plugin.tau.tau" in caches
    uncached = [k for k, c in caches.items() if not isinstance(c, Cache)]
    elsewhere = [k for k, c in caches.items() if k not in uncached and not (
        Path(c._cache_file._index_path).is_relative_to(root) and Path(c._cache_file._index_path).is_file())]
    assert not uncached and not elsewhere, (uncached, elsewhere)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert jit.cache_dir() == str(tmp_path / "auv_mujoco" / "numba")
    (tmp_path / "mod").mkdir()
    (tmp_path / "mod" / "tiny_kernels.py").write_text(TINY_KERNELS)
    code = "import tiny_kernels as k; print(k.twice(2.0), k.thrice.ctypes(2.0))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path,
                         env={**os.environ, "NUMBA_CACHE_DIR": "/dev/null/not-a-directory",
                              "PYTHONPATH": str(tmp_path / "mod")})
    assert out.returncode == 0 and out.stdout.split() == ["4.0", "6.0"], out.stderr


def test_an_offset_that_disagrees_with_the_bindings_is_caught(monkeypatch):
    """The plugin registers only after its header-derived offsets read what the bindings hold."""
    from auv_mujoco.hydro.plugin import abi as plugin_abi
    from auv_mujoco.hydro.plugin import layout

    m = auv_mujoco.load_model("nps_auv")
    d = mujoco.MjData(m)
    plugin_abi.check_layout(m, d)
    offset = layout.offset
    for struct, field in (("mjData", "qvel"), ("mjModel", "nbody")):
        monkeypatch.setattr(layout, "offset", lambda s, f, w=(struct, field): offset(s, f) + 8 * ((s, f) == w))
        with pytest.raises(layout.LayoutError, match=f"{struct}.{field} at offset"):
            plugin_abi.check_layout(m, d)


def test_the_jit_cache_key_covers_every_source_of_the_kernels(tmp_path):
    """A stale kernel is wrong physics: changing any hydrodynamics module (the packed contract among them), in any
    subpackage, or adding one, names another cache folder."""
    import shutil

    from auv_mujoco.hydro import jit

    root = Path(jit.__file__).parent
    tree = tmp_path / "hydro"
    shutil.copytree(root, tree, ignore=shutil.ignore_patterns("__pycache__"))
    assert jit.sources_fingerprint(tree) == jit.fingerprint()
    keys = {jit.fingerprint()}
    for path in ("model/packed.py", "plugin/tau.py", "mjwarp/tau.py", "callback/tau.py"):  # the contract, each engine
        (tree / path).write_text((tree / path).read_text() + "\n# one more line\n")
        keys.add(jit.sources_fingerprint(tree))
    (tree / "plugin" / "extra.py").write_text("OFFSET = 1\n")
    keys.add(jit.sources_fingerprint(tree))
    (tree / "plugin" / "extra.py").write_text("OFFSET = 2\n")
    keys.add(jit.sources_fingerprint(tree))
    assert len(keys) == 7
