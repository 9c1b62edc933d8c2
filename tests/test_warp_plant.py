"""The Fossen plant in MuJoCo Warp (Warp's CPU device) against the CPU path: kernels, one evaluation, 10 s runs,
the current, per-world isolation, refusals. MuJoCo Warp's state is float32, so whole runs are held to a float32
tolerance; the plant's own arithmetic (float64) is held to the numba kernels exactly."""

import importlib.util

import mujoco
import numpy as np
import pytest

from auv_mujoco import hydro
from auv_mujoco.hydro.model import packed, params
from auv_mujoco.hydro.plugin import damping as damping_kernels
from auv_mujoco.hydro.plugin import tau as kernels
from auv_mujoco.vehicles import MODELS_DIR

pytestmark = pytest.mark.skipif(importlib.util.find_spec("mujoco_warp") is None,
                                reason="MuJoCo Warp is not installed: pip install -e '.[warp]'")
VEHICLES = ("nps_auv", "eca_a9")
#: 10 s free runs, Warp against C: max |qpos| difference (m, rad). Measured on the 2-core x86 VM with warp-lang
#: 1.20.1: 1.4e-5 (NPS AUV) and 4.5e-5 (ECA A9), the float32 floor of the plain models (1.2e-5, 6.0e-5; the design
#: note, section 6.3). One evaluation: the hull's qacc within 1e-5 of its scale (measured 1.5e-7 to 4.3e-7).
RUN_ATOL, QACC_RTOL = 3e-4, 1e-5


@pytest.fixture(scope="module")
def wp():
    import warp

    warp.config.quiet = True
    with warp.ScopedDevice("cpu"):
        yield warp


def _start(vehicle, integrator=None, plugin=True, speed=1.0, timestep_scale=1.0):
    """(CPU model with the plugin or hook, its data and handle; plain model for Warp; start data): from the keyframe
    at ``speed`` (m/s) with half controls and a 0.22 m/s current."""
    spec = mujoco.MjSpec.from_file(str(MODELS_DIR / vehicle / "scene.xml"))
    spec.option.timestep *= timestep_scale
    if integrator is not None:
        spec.option.integrator = integrator
    plain = spec.copy().compile()
    mc = hydro.compile_spec(spec) if plugin else spec.compile()
    dc = mujoco.MjData(mc)
    mujoco.mj_resetDataKeyframe(mc, dc, 0)
    dc.qvel[0] = speed
    dc.ctrl[:] = 0.5 * mc.actuator_ctrlrange[:, 1]
    dc.act[:] = dc.ctrl[mc.actuator_actadr >= 0]
    start = mujoco.MjData(plain)
    for f in ("qpos", "qvel", "act", "ctrl"):
        getattr(start, f)[:] = getattr(dc, f)
    handle = hydro.attach(mc, dc, hydro.OceanCurrent(mean=(0.1, -0.2, 0.0)))
    return mc, dc, handle, plain, start


def _warp(plain, start, nworld=1, **kw):
    from auv_mujoco.hydro.mjwarp.handle import WarpHydrodynamics

    w = WarpHydrodynamics(plain, nworld=nworld, data=start, **kw)
    w.set_current(mean=(0.1, -0.2, 0.0), gm=(0.0, 0.0, 0.0))
    return w


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_warp_kernels_equal_the_numba_kernels(wp, vehicle):
    """tau and the implicit damping of 500 random states (and the edge cases u = 0, u below U_MIN, reversing), in
    float64: equal to rounding (measured: bit for bit)."""
    from auv_mujoco.hydro.mjwarp.damping import damping
    from auv_mujoco.hydro.mjwarp.tau import f64, tau, vec6d, vec8d

    @wp.kernel
    def run(p: wp.array2d(dtype=f64), nu: wp.array2d(dtype=f64), down: wp.array2d(dtype=f64),
            act: wp.array2d(dtype=f64), dvc: wp.array2d(dtype=f64), out: wp.array2d(dtype=f64)):
        i = wp.tid()
        nu_r = vec6d(nu[i, 0], nu[i, 1], nu[i, 2], nu[i, 3], nu[i, 4], nu[i, 5])
        a = vec8d()
        for j in range(8):
            a[j] = act[i, j]
        t = tau(p, 0, nu_r, wp.vec3d(down[i, 0], down[i, 1], down[i, 2]), a, wp.vec3d(dvc[i, 0], dvc[i, 1], dvc[i, 2]))
        d = damping(p, 0, nu_r, a)
        for j in range(6):
            out[i, j] = t[j]
            out[i, 6 + j] = d[j]

    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / vehicle / f"{vehicle}.xml"))
    plant, ids = params.build_plant(m, params.hull(m).body_id)
    p = packed.pack(plant)
    rng = np.random.default_rng(7)
    n = 500
    nu = rng.normal(size=(n, 6)) * [1.5, 0.3, 0.3, 0.2, 0.2, 0.2] + [1.0, 0, 0, 0, 0, 0]
    nu[:4, 0] = [0.0, 1e-12, -0.5, 3.0]
    down = rng.normal(size=(n, 3))
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    act = np.zeros((n, 8))
    act[:, :len(ids)] = rng.uniform(*m.actuator_ctrlrange[ids].T, (n, len(ids)))
    dvc = rng.normal(size=(n, 3)) * 0.01
    out = wp.zeros((n, 12), dtype=wp.float64)
    wp.launch(run, dim=n, inputs=[wp.array(x, dtype=wp.float64) for x in (p[None], nu, down, act, dvc)],
              outputs=[out])
    ref = np.zeros((n, 12))
    for i in range(n):
        a = act[i, :len(ids)].copy()
        kernels.tau(p, nu[i], down[i], a, dvc[i], ref[i, :6])
        damping_kernels.damping(p, nu[i], a, ref[i, 6:])
    assert np.abs(ref).max() > 1e3  # the states load the plant
    np.testing.assert_allclose(out.numpy(), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("integrator", ["IMPLICITFAST", "EULER", "RK4"])
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_one_evaluation_matches_the_cpu_path(wp, vehicle, integrator):
    """After one forward: qfrc_passive, the mass matrix (added mass; implicit damping off RK4) and qacc of C with
    the plugin, to float32; the plant's force is a real part of it (the plain model's qacc differs). At 4 m/s and
    10x the timestep (10 m/s), where the implicit damping is on."""
    import mujoco_warp as mjw

    mc, dc, handle, plain, start = _start(vehicle, getattr(mujoco.mjtIntegrator, f"mjINT_{integrator}"), speed=10.0,
                                          timestep_scale=10.0)
    w = _warp(plain, start)
    mjw.forward(w.m, w.d)
    mujoco.mj_forward(mc, dc)
    hull = slice(0, 6)  # the fins' dofs dominate qacc's scale: the hull's are held to their own
    for field, part, rtol in (("qfrc_passive", hull, 1e-6), ("M", slice(0, 21), 1e-6), ("qacc", hull, QACC_RTOL)):
        ours, ref = getattr(w.d, field).numpy()[0, part], getattr(dc, field)[part]
        assert np.abs(ours - ref).max() <= rtol * np.abs(ref).max(), field
    bare = mujoco.MjData(plain)
    for f in ("qpos", "qvel", "act", "ctrl"):
        getattr(bare, f)[:] = getattr(start, f)
    mujoco.mj_forward(plain, bare)  # MuJoCo's own fluid model instead of the plant
    assert np.abs(bare.qacc[hull] - dc.qacc[hull]).max() > 1e3 * QACC_RTOL * np.abs(dc.qacc[hull]).max()
    no_damping = mujoco.MjData(mc)  # the same state with the implicit damping off (RK4 skips it)
    for f in ("qpos", "qvel", "act", "ctrl"):
        getattr(no_damping, f)[:] = getattr(start, f)
    second = hydro.attach(mc, no_damping, hydro.OceanCurrent(mean=(0.1, -0.2, 0.0)))  # the hook serves one data
    rk4 = integrator == "RK4"
    mc.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    mujoco.mj_forward(mc, no_damping)
    assert rk4 == np.array_equal(no_damping.M, dc.M)  # the damping is in M, except under RK4
    second.detach()
    handle.detach()


def _captured(wp, w, nstep):
    with wp.ScopedCapture() as capture:
        w.control_step(nstep)
    return capture.graph


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_ten_seconds_match_the_cpu_path(wp, vehicle):
    """10 s in control steps of 10 physics steps (a captured graph), against C stepping as the tasks do."""
    mc, dc, handle, plain, start = _start(vehicle)
    w = _warp(plain, start)
    graph = _captured(wp, w, 10)
    wp.synchronize()
    w.d.qpos.assign(start.qpos[None])
    w.d.qvel.assign(start.qvel[None])
    worst = 0.0
    for _ in range(int(round(10.0 / mc.opt.timestep)) // 10):
        wp.capture_launch(graph)
        with handle.stepping(11):
            mujoco.mj_step(mc, dc, 10)
            mujoco.mj_forward(mc, dc)
        worst = max(worst, float(np.abs(w.d.qpos.numpy()[0] - dc.qpos).max()))
    assert np.linalg.norm(dc.qpos[:3] - start.qpos[:3]) > 5.0  # it went somewhere
    assert worst < RUN_ATOL
    assert not w.diverged.numpy().any()
    handle.detach()


def test_a_gauss_markov_current_on_host_draws_follows_the_cpu_path(wp):
    """The ECA A9 in a 0.3 m/s current with a Gauss-Markov part (sigma 0.2 m/s, mu 0.5 1/s), the Warp current fed the
    same generator's draws per control step: the current and the run match the CPU's."""
    import copy

    mc, dc, handle, plain, start = _start("eca_a9")
    current = hydro.OceanCurrent(mean=(0.3, 0.0, 0.0), sigma=(0.2, 0.2, 0.0), mu=0.5, rng=np.random.default_rng(5))
    handle.current = current
    draws = copy.deepcopy(current.rng)  # the generator after the stationary draw: what the steps take next
    w = _warp(plain, start, noise="host")
    w.set_current(mean=current.mean, sigma=current.sigma, mu=current.mu, gm=current.gm)
    graph = _captured(wp, w, 10)
    w.d.qpos.assign(start.qpos[None])
    w.d.qvel.assign(start.qvel[None])
    w.set_current(mean=current.mean, sigma=current.sigma, mu=current.mu, gm=current.gm)
    worst = 0.0
    for _ in range(100):  # 10 s
        w.supply_noise(draws.standard_normal((10, 3))[None, None])
        wp.capture_launch(graph)
        with handle.stepping(11):
            mujoco.mj_step(mc, dc, 10)
            mujoco.mj_forward(mc, dc)
        worst = max(worst, float(np.abs(w.d.qpos.numpy()[0] - dc.qpos).max()))
    np.testing.assert_allclose(w.current_velocity()[0, 0], current.velocity, atol=1e-6)
    assert np.abs(np.asarray(current.velocity) - current.mean).max() > 0.05  # the noise moved it
    assert worst < RUN_ATOL
    assert not w.starved.numpy().any()
    w.supply_noise(np.zeros((1, 1, 5, 3)))  # fewer draws than steps: counted, never read past the block
    w.control_step(7)
    assert int(w.starved.numpy()[0, 0]) == 2
    handle.detach()


def test_device_draws_are_seeded_per_world_and_stationary(wp):
    """Warp's draws: world w's current is the same whatever the number of worlds, another seed gives another one,
    and over 4096 worlds the Gauss-Markov part keeps its stationary sigma."""
    _, _, handle, plain, start = _start("nps_auv")
    handle.detach()
    sigma, mu = 0.2, 0.5

    def run(nworld, seed, nsteps=50):
        w = _warp(plain, start, nworld=nworld, seed=seed)
        w.set_current(mean=(0.1, 0.0, 0.0), sigma=sigma, mu=mu)
        for _ in range(nsteps):
            w.advance_current()
        return w.current_velocity()[:, 0]

    few, many = run(2, 0), run(4096, 0)
    assert np.array_equal(few, many[:2])
    assert not np.allclose(run(2, 1), few)
    gm = many - [0.1, 0.0, 0.0]
    assert np.abs(gm.mean(axis=0)).max() < 5 * sigma / np.sqrt(len(gm))
    assert np.abs(gm.std(axis=0) / sigma - 1).max() < 0.06  # 5 standard errors of a std over 4096 worlds


def test_worlds_are_isolated_and_a_diverging_one_is_flagged(wp):
    """Three worlds with other controls: a NaN control in world 1 flags world 1 only and leaves worlds 0 and 2 bit
    for bit as without it; a NaN velocity is flagged by the state check."""
    _, _, handle, plain, start = _start("eca_a9")
    handle.detach()

    def run(poison):
        w = _warp(plain, start, nworld=3)
        act = np.repeat(start.act[None], 3, axis=0)
        act[:, 0] *= [1.0, -1.0, 0.5]
        if poison:
            act[1, 1] = np.nan
        w.d.act.assign(act)
        for _ in range(3):
            w.control_step(5)
        return w

    clean, poisoned = run(False), run(True)
    q, p = clean.d.qpos.numpy(), poisoned.d.qpos.numpy()
    assert not np.array_equal(q[0], q[2])
    assert np.array_equal(p[[0, 2]], q[[0, 2]])
    assert poisoned.diverged.numpy().tolist() == [0, 1, 0] and not clean.diverged.numpy().any()
    qvel = clean.d.qvel.numpy()
    qvel[2, 0] = np.inf
    clean.d.qvel.assign(qvel)
    clean.check_finite()
    assert clean.diverged.numpy().tolist() == [0, 0, 1]


def test_bad_set_ups_are_refused_with_their_reason(wp):
    from auv_mujoco.hydro.mjwarp.handle import WarpHydrodynamics

    mc, _, handle, plain, start = _start("nps_auv")
    handle.detach()
    if mc.nplugin:
        with pytest.raises(params.ParameterError, match="MuJoCo Warp cannot load"):
            WarpHydrodynamics(mc)
    with pytest.raises(ValueError, match="noise must be"):
        WarpHydrodynamics(plain, noise="gpu")
    with pytest.raises(ValueError, match="nworld must be >= 1"):
        WarpHydrodynamics(plain, nworld=0)
    off = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "nps_auv" / "scene.xml"))
    off.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER
    with pytest.raises(ValueError, match="skips the passive callback"):
        WarpHydrodynamics(off)
    bare = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='1'/></body>"
                                          "</worldbody></mujoco>")
    with pytest.raises(params.ParameterError):
        WarpHydrodynamics(bare)
    w = _warp(plain, start, nworld=2)
    with pytest.raises(ValueError, match="needs mu > 0"):
        w.set_current(sigma=0.1, mu=0.0)
    with pytest.raises(ValueError, match="finite"):
        w.set_current(mean=(np.nan, 0, 0))
    with pytest.raises(ValueError, match=r"noise must have shape \(2, 1"):
        w.supply_noise(np.zeros((1, 1, 4, 3)))
    with pytest.raises(ValueError, match="noise must be finite"):
        w.supply_noise(np.full((2, 1, 4, 3), np.nan))
    with pytest.raises(ValueError, match="gm must be finite"):
        w.set_current(gm=(np.inf, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"vehicle must be in \[0, 1\), got 3"):
        w.set_current(vehicle=3)
    with pytest.raises(ValueError, match="nstep must be a positive integer, got 0"):
        w.control_step(0)


#: the equivalence table's rows run here: one per vehicle, the obstacle course in its strong Gauss-Markov current with
#: the sonar; ``benchmarks/warp_equivalence.py`` runs every task (and the slow test below)
TABLE_HERE = (("seafloor_following", "fast"), ("obstacle_course", "current"))


def _table_rows(wp, rows):
    """The equivalence table (``benchmarks/warp_equivalence.py``): 10 s of seeded actions from the task's own start,
    the obstacle courses' current on the CPU generator's draws. Measured over every task: positions within 1.1e-4 m,
    sonar ranges within 3.1e-4 m where both engines hit, no beam hit by one engine only."""
    from benchmarks.warp_equivalence import equivalence

    for domain, task in rows:
        row = equivalence(domain, task, seconds=10.0)
        assert row["seconds"] == 10.0 and not row["diverged"], row
        assert row["pos"] < RUN_ATOL and row["quat"] < 1e-4, row
        if row["beams"]:
            assert row["sonar_range"] < 1e-3 and row["sonar_hit_mismatch"] == 0, row


def test_tasks_run_in_mujoco_warp_as_on_the_cpu_path(wp):
    _table_rows(wp, TABLE_HERE)


@pytest.mark.slow
def test_every_task_runs_in_mujoco_warp_as_on_the_cpu_path(wp):
    from auv_mujoco import tasks

    _table_rows(wp, tasks.ALL_TASKS)
