"""One model, three engines: the layout that shows it, the handle protocol they share, and the callback's two
evaluators held to the plugin and to the Python plant.

* ``hydro/model/``: the plants, parameters, current and the packed vector; ``hydro/callback/``, ``hydro/plugin/``,
  ``hydro/mjwarp/``: each engine with the same modules, ``tau``, ``damping``, ``mass``, ``current``, ``handle``.
* ``hydro.attach`` gives the engine the model carries, and every handle (the Warp one too) follows
  :class:`hydro.HydrodynamicsHandle`.
* The callback's compiled evaluator runs the plugin's arithmetic: the same trajectory, bit for bit; its Python plant
  (``reference=True``) agrees to 1e-9 relative over the validation manoeuvres.
"""

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import hydro, validation

ROOT = Path(hydro.__file__).parent
ENGINES = ("callback", "plugin", "mjwarp")
TERMS = ("tau", "damping", "mass", "current", "handle")
INTEGRATORS = (mujoco.mjtIntegrator.mjINT_EULER, mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               mujoco.mjtIntegrator.mjINT_RK4)
WARP = importlib.util.find_spec("mujoco_warp") is not None


def test_every_term_is_one_hop_away_in_every_engine():
    for engine in ENGINES:
        missing = [t for t in TERMS if not (ROOT / engine / f"{t}.py").is_file()]
        assert not missing, f"hydro/{engine}/ lacks {missing}"
    assert {p.name for p in ROOT.iterdir() if p.is_dir() and p.name != "__pycache__"} == {"model", *ENGINES}
    assert {p.name for p in ROOT.glob("*.py")} == {"__init__.py", "engines.py", "handles.py", "jit.py"}
    assert not {"numba", "warp", "mujoco"} & {p.stem for p in ROOT.rglob("*") if p.is_dir() or p.suffix == ".py"}


def test_the_model_imports_no_engine():
    """``hydro/model`` is the engines' common ground: it imports none of them (numba's jit decorator aside)."""
    for path in (ROOT / "model").glob("*.py"):
        text = path.read_text()
        for engine in ENGINES:
            assert f"auv_mujoco.hydro.{engine}" not in text, f"{path.name} imports hydro.{engine}"


def _model(engine, vehicle="nps_auv"):
    return auv_mujoco.load_model(vehicle) if engine == "callback" else hydro.plugin_model(vehicle)


@pytest.mark.parametrize("engine", ["callback", "plugin"])
def test_attach_gives_the_engine_the_model_carries_and_its_handle_follows_the_protocol(engine):
    m = _model(engine)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    with hydro.attach(m, d) as h:
        assert isinstance(h, hydro.HydrodynamicsHandle) and h.ENGINE == engine and h.attached
        assert f"ENGINE={engine!r}" in repr(h) and "attached" in repr(h)
        assert type(h.plant).__name__ == "HealeyPlant"
        h.set_current(mean=(0.2, -0.1, 0.0))
        np.testing.assert_array_equal(h.current_velocity(), [0.2, -0.1, 0.0])
        h.step(3)
        assert d.time == pytest.approx(3 * m.opt.timestep)
        assert np.allclose(h.body_velocity_relative()[:3], h.body_velocity()[:3] - d.xmat[h.body_id].reshape(3, 3).T
                           @ [0.2, -0.1, 0.0])
    assert not h.attached and "detached" in repr(h)
    with pytest.raises(RuntimeError, match="detached"):
        h.step()


def test_the_callback_says_which_evaluator_it_runs():
    m = auv_mujoco.load_model("eca_a9")
    with hydro.attach(m, mujoco.MjData(m)) as h, hydro.attach(m, mujoco.MjData(m), reference=True) as ref:
        assert (h.evaluator, ref.evaluator) == ("kernels", "plant")
        assert "evaluator='kernels'" in repr(h)


def test_the_plugin_model_ignores_reference_and_the_pure_python_switch_gives_the_plant(monkeypatch):
    """``reference`` asks the callback for its Python plant; a plugin model has no callback to ask. Where the compiled
    code may not run (``AUV_MUJOCO_PURE_PYTHON``), the callback evaluates with the plant."""
    m = hydro.plugin_model("nps_auv")
    with hydro.attach(m, mujoco.MjData(m), reference=True) as h:
        assert h.ENGINE == "plugin"
    monkeypatch.setenv("AUV_MUJOCO_PURE_PYTHON", "1")
    m = auv_mujoco.load_model("nps_auv")
    with pytest.warns(hydro.CompiledUnavailable):
        from auv_mujoco.hydro.plugin import spec
        spec._warn_once.cache_clear()
        with hydro.attach(m, mujoco.MjData(m)) as h:
            assert h.evaluator == "plant"


@pytest.mark.skipif(not WARP, reason="MuJoCo Warp is not installed: pip install -e '.[warp]'")
def test_the_warp_handle_follows_the_protocol():
    import warp as wp

    from auv_mujoco.hydro.mjwarp.handle import WarpHydrodynamics

    wp.config.quiet = True
    with wp.ScopedDevice("cpu"):
        m = auv_mujoco.load_model("nps_auv")
        with WarpHydrodynamics(m, nworld=2) as h:
            assert isinstance(h, hydro.HydrodynamicsHandle) and h.ENGINE == "mjwarp" and h.attached
            assert h.plant is h.plants[0]
            h.set_current(mean=(0.2, 0.0, 0.0))
            assert h.current_velocity().shape == (2, 1, 3)
            h.step(2)
            assert np.allclose(h.d.time.numpy(), 2 * m.opt.timestep)
        assert not h.attached and h.m.callback.passive is None
        with pytest.raises(RuntimeError, match="detached"):
            h.step()


def _manoeuvre(vehicle, integrator, **kw):
    return [validation.run(vehicle, man, integrator=integrator, **kw) for man in validation.manoeuvres(vehicle)]


@pytest.mark.parametrize("integrator", INTEGRATORS, ids=lambda i: mujoco.mjtIntegrator(i).name)
@pytest.mark.parametrize("vehicle", sorted(auv_mujoco.VEHICLES))
def test_the_callbacks_kernels_are_the_plugin_bit_for_bit_and_the_plant_to_rounding(vehicle, integrator):
    kernels = _manoeuvre(vehicle, integrator)
    plugin = _manoeuvre(vehicle, integrator, model=hydro.plugin_model(vehicle))
    plant = _manoeuvre(vehicle, integrator, reference=True)
    for k, p, r in zip(kernels, plugin, plant, strict=True):
        assert np.array_equal(k[1], p[1]) and np.array_equal(k[2], p[2])
        scale = max(1.0, np.abs(r[1]).max())
        assert np.abs(k[1] - r[1]).max() / scale <= 1e-9 and np.abs(k[2] - r[2]).max() / scale <= 1e-9
        assert np.abs(k[1][-1, :3] - k[1][0, :3]).max() > 1.0  # it moved: the comparison is not vacuous


def test_a_stochastic_current_is_the_same_on_both_evaluators():
    """The callback steps the current itself, whichever evaluator reads it: one draw per physics step."""
    out = []
    for reference in (False, True):
        m = auv_mujoco.load_model("eca_a9")
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.ctrl[:] = [0.05, -0.03, 0.02, -0.04, 800.0]
        current = hydro.OceanCurrent(mean=(0.3, -0.1, 0.0), sigma=0.2, mu=0.05, rng=7)
        with hydro.attach(m, d, current, reference=reference) as h:
            h.step(700)
            out.append((d.qpos.copy(), h.current_velocity()))
    assert np.array_equal(out[0][1], out[1][1])
    assert np.abs(out[0][0] - out[1][0]).max() <= 1e-9 * max(1.0, np.abs(out[1][0]).max())
