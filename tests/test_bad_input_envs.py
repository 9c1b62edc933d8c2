"""Bad input to the environments, the sonar and the video writers (issue #27): a named ValueError (a RuntimeError for
use after close) before anything is built or written, and a failed command loses no earlier output."""

import importlib.util
import math
import os
import stat

import gymnasium
import numpy as np
import pytest
from PIL import Image

import auv_mujoco  # noqa: F401 - registers the Gymnasium ids
from auv_mujoco import outputs, tasks
from auv_mujoco.render.video import render_video
from auv_mujoco.sensors import Multibeam
from auv_mujoco.sensors import cli as sonar_cli
from auv_mujoco.sensors.sonar_scenes import random_spheres
from auv_mujoco.tasks.gym_env import AUVEnv
from auv_mujoco.tasks.seafloor_following import task as seafloor_following

FAST = "auv_mujoco/SeafloorFollowingFast-v0"
TINY_SONAR = {"n_horizontal": 2, "n_vertical": 2}


# -- videos: written atomically -----------------------------------------------------------------------------------
def _film(env, out, value):
    return render_video(env, lambda obs: np.full(env.action_space.shape, value), out, seconds=0.3, fps=10,
                        width=64, height=48, snow=False)


def _snapshot(root):
    """Every file's bytes and every folder (None) under ``root``: an output created empty shows too."""
    return {p.relative_to(root).as_posix(): p.read_bytes() if p.is_file() else None for p in sorted(root.rglob("*"))}


@pytest.mark.parametrize("name", ["v.mp4", "v.gif", "frames/"])
def test_a_failed_render_leaves_the_previous_output(tmp_path, name):
    """A policy that returns NaN fails at its first step, after frame 0: the good video (or frame folder, with a file
    of the user's in it) is as it was, no temporary is left, and a missing output is not created."""
    env = AUVEnv("seafloor_following", "fast", {"time_limit": 1.0})
    try:
        out = tmp_path / name
        if name.endswith("/"):
            out.mkdir()
            (out / "notes.txt").write_text("mine")
        assert _film(env, out, 0.0)["frames"] == 3
        before = _snapshot(tmp_path)
        with pytest.raises(ValueError, match="non-finite"):
            _film(env, out, math.nan)
        assert _snapshot(tmp_path) == before
        with pytest.raises(ValueError, match="non-finite"):
            _film(env, tmp_path / ("new_" + name), math.nan)
        assert _snapshot(tmp_path) == before
    finally:
        env.close()
    if name.endswith("/"):  # the good render wrote its frames beside the user's file
        assert sorted(before) == ["frames", "frames/frame_000000.png", "frames/frame_000001.png",
                                  "frames/frame_000002.png", "frames/notes.txt"]
    elif name.endswith(".gif"):
        with Image.open(out) as gif:
            assert gif.n_frames == 3


def test_atomic_output_replaces_on_success_only(tmp_path):
    target = tmp_path / "out.json"
    target.write_text("old")
    os.chmod(target, 0o640)
    with pytest.raises(RuntimeError):
        with outputs.atomic(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("failed half-way")
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]
    with outputs.atomic(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".json" and tmp.name.startswith(".")
        tmp.write_text("new")
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


# -- the sonar ----------------------------------------------------------------------------------------------------
def test_the_sonar_size_is_bounded():
    for field in ("cone_rays", "n_horizontal", "n_vertical"):
        with pytest.raises(ValueError, match=r"n_vertical x n_horizontal x cone_rays = .* rays; at most 16,384"):
            Multibeam(**{field: 100000})
    assert Multibeam(cone_rays=72).cone_rays == 72  # 15 x 15 x 72 = 16,200 rays
    with pytest.raises(ValueError, match="cone_rays = 15 x 15 x 100000"):  # refused before anything is built
        tasks.load("obstacle_course", "paper", {"sonar": {"cone_rays": 100000}})


def test_the_sonar_scene_spheres_are_bounded():
    rng = np.random.default_rng(0)
    for n in (-1, 10**6, 2.5):
        with pytest.raises(ValueError, match=r"number of spheres must be an integer in \[0, 10,000\]"):
            random_spheres(rng, n, (0.0, 0.0, 0.0), Multibeam())


class Scanned(Exception):
    """The sonar command reached its scan."""


@pytest.fixture
def sonar(monkeypatch):
    """``auv-mujoco sonar ARGV`` with the scan replaced by a sentinel: raises :class:`Scanned` once it starts."""
    def scan(*args):
        raise Scanned

    monkeypatch.setattr(sonar_cli, "scan", scan)
    return lambda *argv: sonar_cli.main(["sonar", *argv])


def test_sonar_out_is_checked_before_the_scan(tmp_path, sonar):
    out, js = tmp_path / "missing" / "a" / "scan.png", tmp_path / "other" / "scan.json"
    with pytest.raises(Scanned):
        sonar("--out", str(out), "--json", str(js))
    assert out.parent.is_dir() and js.parent.is_dir()  # made before the scan started
    (tmp_path / "dir").mkdir()
    for bad, message in ((f"{tmp_path}/dir/", "names a folder"), (f"{tmp_path}/dir", "is a directory"),
                         (f"{tmp_path}/new/bare", "must end in a picture format")):
        with pytest.raises(ValueError, match=f"--out '{bad}' {message}"):  # not Scanned: before the scan
            sonar("--out", bad)
    assert not list((tmp_path / "dir").iterdir()) and not (tmp_path / "new").exists()
    with pytest.raises(ValueError, match="--spheres: .* got 1000000"):
        sonar("--out", str(out), "--spheres", "1000000")


# -- the Gymnasium env and the vector env -------------------------------------------------------------------------
def test_reset_refuses_bad_options_and_seeds():
    env = AUVEnv("seafloor_following", "fast")
    try:
        for options, message in (([1, 2], r"options=\.\.\.\) must be None or a dict, got \[1, 2\]"),
                                 ({"bogus": 1}, r"unknown key\(s\) 'bogus'; valid: none")):
            with pytest.raises(ValueError, match=message):
                env.reset(seed=0, options=options)
        for seed in ("abc", 1.5, -1, 2**32, True):
            with pytest.raises(ValueError, match=r"seed must be None or an integer in \[0, 2\*\*32\)"):
                env.reset(seed=seed)
        obs, _ = env.reset(seed=np.int64(3), options={})
        assert np.array_equal(obs, env.reset(seed=3)[0])
    finally:
        env.close()
    with pytest.raises(ValueError, match=r"random \(the task's seed\) must be None or an integer"):
        tasks.load("seafloor_following", "fast", {"random": "abc"})


def test_use_after_close_is_a_runtime_error():
    env = gymnasium.make(FAST)
    env.reset(seed=0)
    env.close()
    env.close()  # twice is fine
    for call in (lambda: env.step(np.zeros(1)), lambda: env.reset(seed=0)):
        with pytest.raises(RuntimeError, match=r"AUVEnv\.(step|reset)\(\) called after close\(\)"):
            call()


@pytest.mark.parametrize("batched, name", [(False, "AUVVectorEnv"), (True, "BatchVectorEnv")])
def test_the_vector_env_refuses_bad_resets_and_use_after_close(batched, name):
    envs = gymnasium.make_vec(FAST, num_envs=2, nthread=1, batched=batched)
    try:
        with pytest.raises(ValueError, match=r"unknown key\(s\) 'bogus'; valid: 'reset_mask'"):
            envs.reset(seed=0, options={"bogus": 1})
        with pytest.raises(ValueError, match=r"must be None or a dict, got \[1, 2\]"):
            envs.reset(seed=0, options=[1, 2])
        with pytest.raises(ValueError, match=r"takes None, an integer or one seed per environment, got 'abc'"):
            envs.reset(seed="abc")
        with pytest.raises(ValueError, match=r"seed\[1\] must be None or an integer"):
            envs.reset(seed=[0, "x"])
        with pytest.raises(ValueError, match=r"seed \+ 1 \(the last environment's seed\)"):
            envs.reset(seed=2**32 - 1)
        envs.reset(seed=0)
    finally:
        envs.close()
    for call in (lambda: envs.step(np.zeros((2, 1))), lambda: envs.reset(seed=0)):
        with pytest.raises(RuntimeError, match=rf"{name}\.(step|reset)\(\) called after close\(\)"):
            call()


# -- task arguments: one check for every task and backend ---------------------------------------------------------
@pytest.mark.parametrize("value", [-1, 0, math.nan, math.inf, "10", True])
def test_a_time_limit_must_be_positive_and_finite(value):
    with pytest.raises(ValueError, match="time_limit \\(s\\) must be positive and finite"):
        AUVEnv("seafloor_following", "fast", {"time_limit": value})
    with pytest.raises(ValueError, match="time_limit \\(s\\) must be positive and finite"):
        gymnasium.make_vec(FAST, num_envs=2, task_kwargs={"time_limit": value})


def test_a_task_factory_called_directly_checks_its_time_limit():
    with pytest.raises(ValueError, match="time_limit .* positive and finite, got -1"):
        seafloor_following.paper(time_limit=-1)


def test_task_constants_must_be_finite_and_in_range():
    cases = [("seafloor_following", {"c": (1.0, math.nan, 10.0, 10.0)}, r"task_kwargs c\[1\] must be finite"),
             ("seafloor_following", {"depth_offset": math.inf}, "task_kwargs depth_offset must be finite"),
             ("eca_a9", {"weights": {"rates": math.nan}}, r"task_kwargs weights\.rates must be finite"),
             ("obstacle_course", {"current_speed": 100}, r"current_speed \(m/s\) must be in \[0, 2.5\], got 100"),
             ("obstacle_course", {"current_sigma": -0.1}, r"current_sigma \(m/s\) must be in \[0, 2.5\]"),
             ("obstacle_course", {"n_obstacles": -1}, "n_obstacles must be a non-negative integer, got -1"),
             ("obstacle_course", {"dt": -0.1}, r"dt \(control step, s\) must be > 0 and finite, got -0.1"),
             ("obstacle_course", {"dt": 0.0}, r"dt \(control step, s\) must be > 0 and finite, got 0.0"),
             ("obstacle_course", {"v_cruise": 0}, r"v_cruise \(m/s\) must be > 0 and finite, got 0"),
             ("obstacle_course", {"v_cruise": -1.5}, r"v_cruise \(m/s\) must be > 0 and finite, got -1.5"),
             ("obstacle_course", {"target_radius": -5}, r"target_radius \(m\) must be > 0 and finite, got -5"),
             ("obstacle_course", {"radius": (8, 2)}, r"radius \(obstacle radii, m\) must be a \(low, high\) pair "
                                                     r"of finite numbers with low <= high, low > 0, got \(8, 2\)"),
             ("obstacle_course", {"radius": 5}, r"radius \(obstacle radii, m\) must be a \(low, high\) pair"),
             ("obstacle_course", {"fin_max": 0}, r"fin_max \(rad\) must be > 0 and finite, got 0"),
             ("obstacle_course", {"thrust_max": -1}, r"thrust_max \(N\) must be > 0 and finite, got -1"),
             ("obstacle_course", {"max_attempts": 0}, "max_attempts must be an integer >= 1, got 0"),
             ("obstacle_course", {"max_distance": 0}, r"max_distance \(m\) must be > 0 and finite, got 0"),
             ("eca_a9", {"fin_limit": 0}, r"fin_limit \(rad\) must be > 0 and finite, got 0"),
             ("eca_a9", {"thrust_range": (1000, -500)}, r"thrust_range \(rad/s\) must be a \(low, high\) pair"),
             ("eca_a9", {"initial_speed": [-1, 2]}, r"initial_speed \(m/s\) .* low >= 0, got \[-1, 2\]"),
             ("eca_a9", {"cruise_speed": 0}, r"cruise_speed \(m/s\) must be > 0 and finite, got 0"),
             ("eca_a9", {"distance": (60, 30)}, r"distance \(to the target, m\) must be a \(low, high\) pair"),
             ("eca_a9", {"success_radius": -2}, r"success_radius \(m\) must be > 0 and finite, got -2"),
             ("eca_a9", {"tracking_scale": math.nan}, r"tracking_scale \(m\) must be > 0 and finite, got nan")]
    for domain, kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            tasks.load(domain, tasks.tasks_of(domain)[0], {**kwargs, "sonar": TINY_SONAR}
                       if domain == "obstacle_course" else kwargs)
    env = tasks.load("obstacle_course", "paper", {"current_speed": 2.5, "sonar": TINY_SONAR})  # the bound itself
    env.physics.free()
    env = tasks.load("obstacle_course", "paper", {"radius": [4, 4], "max_distance": None, "sonar": TINY_SONAR})
    env.physics.free()


def test_task_kwargs_that_contain_themselves_or_share_values_are_checked_once():
    loop = [1.0]
    loop.append(loop)
    with pytest.raises(ValueError, match=r"task_kwargs depth_offset\[1\] contains itself"):
        tasks.load("seafloor_following", "fast", {"depth_offset": loop})
    shared = [1.0] * 9 + [math.nan]
    for _ in range(9):  # 10**10 values when expanded: each shared list is walked once
        shared = [shared] * 10
    with pytest.raises(ValueError, match=r"task_kwargs c(\[0\]){9}\[9\] must be finite, got nan"):
        tasks.load("seafloor_following", "fast", {"c": shared})


def test_environment_kwargs_cannot_set_the_tasks_step():
    for key, value in (("control_timestep", -1.0), ("n_sub_steps", 0), ("time_limit", 0)):
        with pytest.raises(ValueError, match=f"environment_kwargs '{key}': the task sets its time limit and control "
                                             "step .* valid keys: flat_observation, legacy_step"):
            AUVEnv("seafloor_following", "fast", None, {key: value})


@pytest.mark.skipif(importlib.util.find_spec("mujoco_warp") is None, reason="MuJoCo Warp is not installed")
def test_the_warp_env_shares_the_checks():
    import torch
    import warp

    warp.config.quiet = True
    from auv_mujoco.tasks.warp_env import WarpVectorEnv

    for kwargs, message in (({"depth_offset": math.nan}, "task_kwargs depth_offset must be finite"),
                            ({"time_limit": math.nan}, r"time_limit \(s\) must be positive and finite, got nan")):
        with pytest.raises(ValueError, match=message):
            WarpVectorEnv(1, "seafloor_following", "fast", task_kwargs=kwargs)
    env = WarpVectorEnv(1, "seafloor_following", "fast")
    with pytest.raises(ValueError, match=r"unknown key\(s\) 'bogus'; valid: none"):
        env.reset(options={"bogus": 1})
    with pytest.raises(ValueError, match="seed must be None or an integer"):
        env.reset(seed="abc")
    env.reset(seed=0)
    env.close()
    for call in (lambda: env.step(torch.zeros(1, 1)), lambda: env.reset(seed=0)):
        with pytest.raises(RuntimeError, match=r"WarpVectorEnv\.(step|reset)\(\) called after close\(\)"):
            call()
