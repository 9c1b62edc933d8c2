"""The models in MuJoCo's other engines: the ``scene_mjx.xml`` variants (what MJX accepts, checked with C MuJoCo,
and in MJX where ``mujoco.mjx`` is installed) and MuJoCo Warp on every scene and task scene (the ``warp`` extra).

MJX runs neither our plugin nor MuJoCo's ellipsoid fluid model, so ``<v>_mjx.xml`` uses Euler and the inertia-box
fluid model with a mass layout made for it (its header and the model README, "MJX variant"). MuJoCo Warp runs the
plain models (MuJoCo's fluid model, no plugin): every task scene is taken as the task compiles it, before the
plugin is added, with the episode's obstacles, terrain and start state.
"""

import importlib.util

import mujoco
import numpy as np
import pytest

import auv_mujoco
from auv_mujoco import tasks
from auv_mujoco.vehicles import MODELS_DIR

VEHICLES = sorted(auv_mujoco.VEHICLES)
SCENES = sorted(MODELS_DIR.glob("*/scene*.xml"))
#: Warp (float32) against C (float64), 25 steps from the keyframe or the task's start: qpos within WARP_ATOL (m,
#: rad). Measured on the 2-core x86 VM with warp-lang 1.20.1: at most 3.6e-6 (model scenes) and 2.8e-5 (obstacle
#: course). A cold Warp kernel cache (~/.cache/warp) adds about 40 s of compilation to the first run.
WARP_STEPS, WARP_ATOL = 25, 3e-4
needs_mjx = pytest.mark.skipif(importlib.util.find_spec("mujoco.mjx") is None,
                               reason="MJX (pip install mujoco-mjx) is not installed; not a project dependency")
needs_warp = pytest.mark.skipif(importlib.util.find_spec("mujoco_warp") is None,
                                reason="MuJoCo Warp is not installed: pip install -e '.[warp]'")


def _mjx_model(vehicle):
    return mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / "scene_mjx.xml"))


def _composite(m):
    """Mass, CoG and inertia about the CoG (world = hull frame at ``qpos0``) of the hull's subtree."""
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    bodies = [b for b in range(1, m.nbody) if m.body_rootid[b] == m.body("hull").id]
    mass = sum(m.body_mass[b] for b in bodies)
    com = sum(m.body_mass[b] * d.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        R, r = d.ximat[b].reshape(3, 3), d.xipos[b] - com
        inertia += R @ np.diag(m.body_inertia[b]) @ R.T + m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, com, inertia


def _surge_drag(m):
    """Fluid surge force (N) on the level vehicle at 1 m/s."""
    d = mujoco.MjData(m)
    d.qvel[0] = 1.0
    mujoco.mj_forward(m, d)
    return d.qfrc_passive[0] - d.qfrc_gravcomp[0]


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_mjx_variant_uses_only_what_mjx_supports(vehicle):
    m = _mjx_model(vehicle)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER  # MJX refuses implicitfast with fluid forces
    assert not m.geom_fluid[:, 0].any()  # no ellipsoid fluid geoms: C MuJoCo also uses the inertia box
    assert m.nplugin == 0 and m.ntext == 0 and m.nnumeric == 0  # no auv_mujoco.hydro parameters or plugin
    supported = ((m.actuator_dyntype, {mujoco.mjtDyn.mjDYN_NONE, mujoco.mjtDyn.mjDYN_FILTEREXACT}),
                 (m.actuator_gaintype, {mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtGain.mjGAIN_AFFINE}),
                 (m.actuator_biastype, {mujoco.mjtBias.mjBIAS_NONE, mujoco.mjtBias.mjBIAS_AFFINE}))
    for types, allowed in supported:
        assert {int(t) for t in types} <= {int(a) for a in allowed}, types


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_mjx_variant_is_the_same_vehicle(vehicle):
    """Same joints, actuators, sensors and cameras; the composite mass, CoG and inertia of the plain vehicle (the
    mass layout differs: a drag box and six point masses); the same surge drag, hence the same steady speeds."""
    plain, mjx = auv_mujoco.load_model(vehicle), _mjx_model(vehicle)
    for kind, n in (("joint", "njnt"), ("actuator", "nu"), ("sensor", "nsensor"), ("camera", "ncam")):
        names = [[mujoco.mj_id2name(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), i)
                  for i in range(getattr(m, n))] for m in (plain, mjx)]
        assert names[0] == names[1], kind
    for field in ("jnt_range", "dof_damping", "dof_armature", "actuator_ctrlrange", "actuator_forcerange",
                  "actuator_gainprm", "actuator_biasprm", "actuator_dynprm", "body_gravcomp"):
        a, b = getattr(plain, field), getattr(mjx, field)
        if field == "body_gravcomp":  # the mjx vehicle has the ballast bodies in addition
            a, b = a[a > 0], b[b > 0]
        assert np.array_equal(a, b), field
    (m0, c0, i0), (m1, c1, i1) = _composite(plain), _composite(mjx)
    assert m1 == pytest.approx(m0, rel=1e-8)  # 9 significant digits in the file
    assert np.allclose(c1, c0, atol=1e-8)
    assert np.allclose(i1, i0, atol=2e-5 * np.abs(i0).max())  # measured 9e-6 kg m^2 (the 1e-6 point inertias)
    assert _surge_drag(mjx) == pytest.approx(_surge_drag(plain), rel=1e-5)  # measured 5e-9


#: Surge drag (N) at 1 m/s of scene.xml under the inertia-box model, what MJX applies to it (README, "MJX variant").
INERTIA_BOX_DRAG = {"eca_a9": 26.28, "nps_auv": 2872.8}


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_scene_xml_under_the_inertia_box_model_has_the_drag_the_readme_states(vehicle):
    """Why the variant exists: MJX ignores fluidshape, and the inertia box of scene.xml's hull inertial drags 3 times
    (ECA A9) and 51 times (NPS AUV) the surge drag of the plain model and of the variant."""
    m = auv_mujoco.load_model(vehicle)
    plain = _surge_drag(m)
    m.geom_fluid[:, 0] = 0.0  # what MJX does: every body its inertia box
    assert -_surge_drag(m) == pytest.approx(INERTIA_BOX_DRAG[vehicle], rel=1e-3)
    assert _surge_drag(_mjx_model(vehicle)) == pytest.approx(plain, rel=1e-5)


@needs_mjx
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_mjx_variant_steps_in_mjx_as_in_c_mujoco(vehicle):
    """Menagerie's ``mjx_model_test.py`` (100 steps of random controls, no NaN), and MJX's forces (float32) are C
    MuJoCo's: the variant's fluid model is the one MJX computes. Measured: qacc within 1e-5 of its scale."""
    import jax
    from mujoco import mjx

    m = _mjx_model(vehicle)
    mx = mjx.put_model(m)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[:6] = [1.0, 0.2, -0.1, 0.05, 0.1, -0.2]
    d.ctrl[:] = d.act[:] = 0.5 * m.actuator_ctrlrange[:, 1]
    dx = jax.jit(mjx.forward)(mx, mjx.put_data(m, d))
    mujoco.mj_forward(m, d)
    assert np.allclose(np.asarray(dx.qacc), d.qacc, atol=1e-4 * np.abs(d.qacc).max())
    lo, hi = m.actuator_ctrlrange.T

    def step(carry, _):
        data, key = carry
        key, sub = jax.random.split(key)
        data = mjx.step(mx, data.replace(ctrl=jax.random.uniform(sub, (m.nu,), minval=lo, maxval=hi)))
        return (data, key), ()

    (dx, _), _ = jax.lax.scan(step, (mjx.make_data(mx), jax.random.PRNGKey(0)), (), length=100)
    assert not np.isnan(np.asarray(dx.qpos)).any()


def _task_scenes():
    """(name, plain model, data at the task's start) of every task: the scene as compiled before the plugin."""
    from auv_mujoco.tasks.warp_scene import data_of, free, load_with_plain_model

    out = []
    for domain, task in tasks.ALL_TASKS:
        env, m = load_with_plain_model(domain, task, {"random": 0})
        out.append((f"{domain}/{task}", m, data_of(env, m)))
        free(env)
    return out


def _scenes():
    out = []
    for path in SCENES:
        m = mujoco.MjModel.from_xml_path(str(path))
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.qvel[0] = 1.0
        d.ctrl[:] = 0.5 * m.actuator_ctrlrange[:, 1]
        d.act[:] = d.ctrl[m.actuator_actadr >= 0]
        out.append((f"{path.parent.name}/{path.name}", m, d))
    return out


@needs_warp
def test_mujoco_warp_loads_every_scene_and_task_scene_and_steps_as_c_mujoco():
    import mujoco_warp as mjw
    import warp as wp

    wp.config.quiet = True
    wp.set_device("cpu")
    worst = {}
    # The scenes need kernels (contacts, heightfields) that no other test compiles, and 25 steps of each: at -O0
    # (kept apart in the kernel cache by its key) they compile in half the time (37 s against 74 s of a cold cache
    # here) and run as fast as at Warp's CPU default, -O2.
    level, wp.config.optimization_level = wp.config.optimization_level, 0
    try:
        for name, m, d in _scenes() + _task_scenes():
            mw, dw = mjw.put_model(m), mjw.put_data(m, d)
            for _ in range(WARP_STEPS):
                mjw.step(mw, dw)
            mujoco.mj_step(m, d, WARP_STEPS)
            qpos = dw.qpos.numpy()[0]
            assert np.all(np.isfinite(qpos)), name
            worst[name] = float(np.abs(qpos - d.qpos).max())
    finally:
        wp.config.optimization_level = level
    assert len(worst) == len(SCENES) + len(tasks.ALL_TASKS)
    assert max(worst.values()) < WARP_ATOL, worst
