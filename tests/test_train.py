"""Training and evaluation from the command line: configurations, OU noise, run directories, baselines."""

import json
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

from auv_mujoco import cli
from auv_mujoco.tasks.seafloor_following.task import SEAFLOOR_K
from auv_mujoco.train import config, evaluate, metrics
from auv_mujoco.train.noise import DecayingOUNoise
from auv_mujoco.train.rundir import RunDir

COMMON = ["--set", "task_kwargs.time_limit=20", "--set", "eval_episodes=1", "--no-progress"]
SHORT = COMMON + ["--set", "learning_starts=50"]


@pytest.mark.parametrize("lib", ["sb3", "sbx"])
def test_a_seeded_run_trained_again_is_the_same_bit_for_bit(lib, tmp_path):
    """Same seed, same trajectory on one machine: one command run twice gives the same weights and the same
    evaluations, and another seed other weights. (A resumed run is not the same: its checkpoint keeps the model and
    the replay buffer, not the worlds' states or the generators; README, Training.)"""
    if lib == "sbx":
        pytest.importorskip("sbx", reason="sbx-rl (the [sbx] extra) is not installed")
    runs = []
    for k, seed in (("a", 0), ("b", 0), ("c", 1)):
        out = tmp_path / k
        assert cli.main(["train", "seafloor_following/fast", "--algo", "ddpg", "--arch", "16-16", "--n-envs", "2",
                         "--timesteps", "300", "--seed", str(seed), "--out", str(out), "--set", f"lib={lib}",
                         "--set", "eval_freq=150", *SHORT]) == 0
        evals = [{k: e[k] for k in ("timesteps", "mean_return", "std_return", "success_rate")}
                 for e in json.loads((out / "evaluations.json").read_text())]
        runs.append(((RunDir(out).latest_checkpoint() / "policy.safetensors").read_bytes(), evals))
    assert len(runs[0][1]) == 2 and runs[0] == runs[1] and runs[2][0] != runs[0][0]


def test_paper001_configuration_is_table_1():
    c = config.resolve("ddpg", "seafloor_following/paper", "paper001-ddpg", arch="100-50-25")
    assert (c["learning_rate"], c["critic_learning_rate"], c["weight_decay"], c["tau"]) == (1e-4, 1e-3, 1e-4, 1e-3)
    assert (c["batch_size"], c["buffer_size"], c["gamma"], c["train_freq"]) == (64, 1_000_000, 0.99, 1)
    assert c["noise"] == dict(type="decaying_ou", sigma=0.3, theta=0.15, decay=1e-6, sigma_min=0.02)
    assert (c["net_arch"], c["activation"]) == ("100-50-25", "relu")
    p = config.resolve("ppo", "seafloor_following/fast", "paper002-ppo")
    assert (p["learning_rate"], p["clip_range"], p["gamma"], p["n_steps"], p["batch_size"]) == (1e-5, 0.2, 0.99,
                                                                                              1024, 256)
    assert (p["net_arch"], p["activation"]) == ("128-128-64", "tanh")
    assert "paper000-ddpg" in config.named_configs("ddpg")


@pytest.mark.parametrize("kwargs, message", [
    (dict(algo="a2c"), "unknown algorithm 'a2c'; valid: ddpg, td3, sac, ppo"),
    (dict(config="paper999"), "unknown configuration 'paper999'"),
    (dict(overrides=["learning_rat=1"]), r"unknown configuration key\(s\) \['learning_rat'\]"),
    (dict(overrides=["noise.kind=ou"]), "unknown noise key"),
    (dict(arch="100-x"), "bad architecture '100-x'"),
])
def test_bad_configuration_names_the_problem(kwargs, message):
    args = dict(algo="ddpg", task="seafloor_following/fast") | kwargs
    with pytest.raises(ValueError, match=message):
        config.resolve(args.pop("algo"), args.pop("task"), **args)


def test_overrides_are_parsed_and_nested():
    c = config.resolve("ddpg", "seafloor_following/fast", overrides=["batch_size=32", "noise.sigma=0.2"])
    assert c["batch_size"] == 32 and c["noise"]["sigma"] == 0.2


def test_decaying_ou_noise_statistics_decay_reset_and_seed():
    sigma, theta, dt = 0.6, 0.15, 1.0
    n = DecayingOUNoise(np.zeros(1), [sigma], theta=theta, dt=dt, decay=0.0, rng=0)
    x = np.array([n()[0] for _ in range(200_000)])
    stationary = sigma * np.sqrt(dt / (1 - (1 - theta * dt) ** 2))
    assert abs(x.mean()) < 0.05 and x[1000:].std() == pytest.approx(stationary, rel=0.03)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(1 - theta * dt, abs=0.01)
    d = DecayingOUNoise(np.zeros(2), [0.6, 0.6], decay=1e-3, sigma_min=0.1, rng=1)
    for _ in range(1000):
        d()
    assert np.allclose(d.sigma, 0.6 * (1 - 1e-3) ** 1000)
    for _ in range(5000):
        d()
    assert np.allclose(d.sigma, 0.1)
    d.reset()
    assert np.allclose(d.x, 0) and np.allclose(d.sigma, 0.1)
    a, b = DecayingOUNoise(np.zeros(1), [0.3], rng=5), DecayingOUNoise(np.zeros(1), [0.3], rng=5)
    assert [a()[0] for _ in range(5)] == [b()[0] for _ in range(5)]
    state = a.state_dict()
    c = DecayingOUNoise(np.zeros(1), [0.3], rng=99)
    c.load_state_dict(state)
    assert a()[0] == c()[0]
    with pytest.raises(ValueError):
        DecayingOUNoise(np.zeros(1), [0.3], decay=1.5)


def test_smoothness_metrics():
    t = np.arange(0, 100, 0.1)
    smooth = 0.2 + 0.5 * np.sin(2 * np.pi * 0.05 * t + 1.0)
    m = metrics.smoothness(t, smooth)
    assert m["mse_to_smooth"] < 1e-4 and m["high_freq_power_fraction"] < 0.01
    noisy = smooth + 0.3 * np.sign(np.sin(2 * np.pi * 2.0 * t))
    n = metrics.smoothness(t, noisy)
    assert n["mse_to_smooth"] > 0.05 and n["high_freq_power_fraction"] > 0.3
    assert n["total_variation"] > 10 * m["total_variation"]
    from auv_mujoco.tasks.seafloor_following.task import seafloor_criterion

    assert seafloor_criterion([0, 100, 200, 300, 400], [1, 0.05, 0.05, 0.2, 0.0], [0] * 5) == 0.75


@pytest.mark.parametrize("seed_start", [None, 400_000])
def test_validation_episodes_are_the_same_at_every_evaluation(seed_start, tmp_path):
    """With ``eval_seed_start`` every evaluation runs the episodes of seeds ``eval_seed_start..``: a model that does
    not change (DDPG before ``learning_starts``) scores the same each time; without it each evaluation has new
    episodes (other random starts) and other returns."""
    out = tmp_path / "run"
    extra = [] if seed_start is None else ["--set", f"eval_seed_start={seed_start}"]
    assert cli.main(["train", "seafloor_following/fast", "--algo", "ddpg", "--timesteps", "300", "--out", str(out),
                     "--set", "task_kwargs.time_limit=5", "--set", "eval_episodes=2", "--set", "eval_freq=100",
                     "--set", "learning_starts=100000", "--no-progress", *extra]) == 0
    returns = [(e["mean_return"], e["std_return"]) for e in json.loads((out / "evaluations.json").read_text())]
    assert len(returns) == 3
    if seed_start is None:
        assert len(set(returns)) == 3
    else:
        assert len(set(returns)) == 1


SEAFLOOR_HZ = SEAFLOOR_K * 1.2566 / (2 * np.pi)  # paper 001's seafloor passed at the 1.2566 m/s cruise: 0.0042 Hz


@pytest.mark.parametrize("window_s, dt", [(600.0, 0.1), (300.0, 0.1), (600.0, 1.0), (300.0, 1.0)])
def test_fit_sinusoid_leaves_the_noise_of_a_sinusoid_at_the_seafloor_frequency(window_s, dt):
    """A sinusoid at the seafloor's 0.0042 Hz (1.3 to 2.5 periods in the window) plus noise: the residual is the
    noise's variance (within its sampling spread), the frequency is found; a fixed 400-point grid up to Nyquist (a
    0.0125 Hz step at dt = 0.1 s, as before) left nearly the whole signal."""
    rng = np.random.default_rng(7)
    t = np.arange(dt, window_s + dt / 2, dt)
    u = 0.5 + 8.6 * np.sin(2 * np.pi * SEAFLOOR_HZ * t + 3.366) + rng.normal(0.0, 0.1, len(t))
    fit, f = metrics.fit_sinusoid(t, u)
    # the residual's variance estimate has a relative spread of sqrt(2 / n): held to 4 of those
    assert np.mean((u - fit) ** 2) == pytest.approx(0.01, rel=4 * np.sqrt(2 / len(t)))
    assert f == pytest.approx(SEAFLOOR_HZ, rel=0.01)
    coarse, _ = metrics.fit_sinusoid(t, u, frequencies=np.linspace(0.0, 0.5 / dt, 400))
    assert np.mean((u - coarse) ** 2) > 10 * np.mean((u - fit) ** 2)


def test_fit_sinusoid_bang_bang_and_short_records():
    """Bang-bang between +-20 deg around a smooth command stays far from any sinusoid; degenerate records give
    their mean."""
    t = np.arange(0.1, 300.05, 0.1)
    smooth = 8.6 * np.sin(2 * np.pi * SEAFLOOR_HZ * t)
    bang = 20.0 * np.sign(np.sin(2 * np.pi * 0.05 * t))
    assert np.mean((bang - metrics.fit_sinusoid(t, bang)[0]) ** 2) > 0.15 * 400
    assert np.mean((smooth - metrics.fit_sinusoid(t, smooth)[0]) ** 2) < 1e-8
    fit, f = metrics.fit_sinusoid([0.0, 1.0], [1.0, 3.0])
    assert list(fit) == [2.0, 2.0] and f == 0.0
    assert metrics.fit_sinusoid(t, smooth, band=(0.5 * SEAFLOOR_HZ, 2 * SEAFLOOR_HZ))[1] == pytest.approx(
        SEAFLOOR_HZ, rel=1e-4)
    with pytest.raises(ValueError, match=r"band must be \(lo, hi\) with 0 <= lo < hi \(Hz\)"):
        metrics.fit_sinusoid(t, smooth, band=(0.01, 0.001))


@pytest.mark.parametrize("algo", ["ddpg", "td3", "sac", "ppo"])
def test_train_smoke_run_is_evaluable(algo, tmp_path):
    out = tmp_path / algo
    extra = COMMON + ["--set", "n_steps=64", "--set", "batch_size=32"] if algo == "ppo" else SHORT
    args = ["train", "seafloor_following/fast", "--algo", algo, "--timesteps", "300", "--out", str(out)]
    assert cli.main(args + extra) == 0
    for f in ("config.yaml", "command.txt", "meta.json", "checkpoints/latest.json", "best/model.zip",
              "best/policy.safetensors", "best/manifest.json", "logs/progress.csv", "evaluations.json"):
        assert (out / f).exists(), f
    assert (RunDir(out).latest_checkpoint() / "model.zip").exists()
    meta = json.loads((out / "meta.json").read_text())
    assert meta["package_version"] and meta["git_commit"] and meta["task"] == "seafloor_following/fast"
    assert list((out / "monitor").glob("*.monitor.csv"))
    res = evaluate.evaluate(str(out), episodes=1, seed_start=500)
    assert res["task"] == "seafloor_following/fast" and "altitude_error_mse" in res["summary"]


def test_resume_continues_steps_and_replay_buffer(tmp_path):
    out = tmp_path / "run"
    base = ["train", "seafloor_following/fast", "--algo", "ddpg", "--out", str(out)] + SHORT
    assert cli.main(base + ["--timesteps", "200"]) == 0
    assert RunDir(out).steps_done() == 200
    assert cli.main(["train", "seafloor_following/fast", "--resume", str(out), "--timesteps", "350",
                     "--no-progress"]) == 0
    from stable_baselines3.common.save_util import load_from_pkl

    assert RunDir(out).steps_done() == 350
    assert load_from_pkl(RunDir(out).latest_checkpoint() / "replay_buffer.pkl").size() == 350
    assert len((out / "command.txt").read_text().splitlines()) == 2


@pytest.mark.heavy
def test_ctrl_c_leaves_a_usable_checkpoint(tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen([sys.executable, "-m", "auv_mujoco.cli", "train", "seafloor_following/fast",
                             "--timesteps", "100000", "--out", str(out)] + SHORT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "logs").exists():
        time.sleep(0.5)
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)  # it lands inside mj_step's callback most of the time: must still stop
    proc.wait(timeout=120)
    assert proc.returncode == 130, proc.stdout.read().decode()[-2000:]
    latest = RunDir(out).latest_checkpoint() / "model.zip"
    assert latest.exists() and zipfile.is_zipfile(latest)
    steps = RunDir(out).steps_done()
    assert 0 < steps < 100000
    assert evaluate.evaluate(str(out), episodes=1)["episodes"] == 1


def test_task_criterion_scores_crashes_as_failures():
    from auv_mujoco.tasks.seafloor_following.task import paper001_criterion

    t = np.arange(1.0, 601.0)
    ok = {"altitude_error": np.full(600, 0.05), "pitch_error": np.zeros(600), "crash": np.zeros(600)}
    assert paper001_criterion(t, ok) == {"paper001_criterion_fraction": 1.0, "success": True}
    crashed = dict(ok, crash=np.r_[np.zeros(599), 1.0])
    assert paper001_criterion(t, crashed) == {"paper001_criterion_fraction": 0.0, "success": False}
    late = dict(ok, altitude_error=np.r_[np.zeros(540), np.full(60, 0.5)])  # 60 of the last 300 s off
    assert paper001_criterion(t, late)["paper001_criterion_fraction"] == pytest.approx(0.8, abs=0.005)
    assert paper001_criterion(t, {"clearance": np.ones(600)}) == {}


def test_checkpoints_rank_by_success_then_criterion_then_return():
    from auv_mujoco.train.callback import score as _score

    reached = dict(mean_return=10.0, success_rate=0.6)  # obstacle course: success, no criterion
    assert _score(reached) > _score(dict(mean_return=900.0, success_rate=0.4))
    assert _score(reached) < _score(dict(mean_return=11.0, success_rate=0.6))
    assert _score(dict(mean_return=1.0, success_rate=1.0, criterion_fraction=0.95)) > \
        _score(dict(mean_return=5.0, success_rate=1.0, criterion_fraction=0.9))
    assert _score(dict(mean_return=3.0)) > _score(dict(mean_return=2.0))


def test_normalize_setting_is_validated():
    assert config.normalize_options(True) == dict(norm_obs=True, norm_reward=True)
    assert config.normalize_options({"norm_reward": False}) == dict(norm_obs=True, norm_reward=False)
    with pytest.raises(ValueError, match="bad normalize setting"):
        config.resolve("ddpg", "seafloor_following/fast", overrides=["normalize={norm_rew: false}"])


def test_stop_on_success_ends_training_at_the_first_successful_evaluation(tmp_path, monkeypatch):
    from auv_mujoco.tasks.seafloor_following.task import SeafloorFollowing

    calls = []

    def criterion(self, t, signals):  # the real criterion is tested above; here: "met" from the second evaluation
        calls.append(len(t))
        return {"paper001_criterion_fraction": 1.0, "success": len(calls) > 1}

    monkeypatch.setattr(SeafloorFollowing, "criterion", criterion)
    out = tmp_path / "run"
    args = ["train", "seafloor_following/fast", "--timesteps", "2000", "--out", str(out),
            "--set", "eval_freq=100", "--set", "stop_on_success=true",
            "--set", "normalize={norm_obs: true, norm_reward: false}"] + SHORT
    assert cli.main(args) == 0
    history = json.loads((out / "evaluations.json").read_text())
    assert [e["success_rate"] for e in history] == [0.0, 1.0] and history[-1]["timesteps"] == 200
    assert RunDir(out).steps_done() == 200
    assert (out / "best" / "vecnormalize.pkl").exists()
    assert evaluate.evaluate(str(out), episodes=1)["episodes"] == 1


def test_corrupt_checkpoint_is_a_clear_error_and_nothing_is_overwritten(tmp_path):
    out = tmp_path / "run"
    assert cli.main(["train", "seafloor_following/fast", "--timesteps", "100", "--out", str(out)] + SHORT) == 0
    best = out / "best" / "policy.safetensors"
    best.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="cannot read|SHA-256 differs"):
        evaluate.evaluate(str(out), episodes=1)
    assert best.read_bytes() == b"not a zip"
    assert cli.main(["train", "seafloor_following/fast", "--timesteps", "100", "--out", str(out)] + SHORT) == 2


def test_bad_names_on_the_command_line(capsys):
    assert cli.main(["train", "nope/task"]) == 2
    assert "unknown task 'nope/task'; valid tasks:" in capsys.readouterr().err
    assert cli.main(["evaluate", "/nonexistent/run"]) == 2
    assert "neither a run directory" in capsys.readouterr().err


def test_pid_baseline_keeps_altitude_within_half_a_metre(tmp_path):
    js = tmp_path / "pid.json"
    assert cli.main(["evaluate", "--policy", "pid", "--task", "seafloor_following/paper", "--episodes", "2",
                     "--json", str(js), "--plots", str(tmp_path / "plots")]) == 0
    res = json.loads(js.read_text())
    for ep in res["per_episode"]:
        assert ep["paper001_criterion_fraction"] >= 0.9 and not ep["crash"]
    for f in ("trajectory.png", "controls.png", "reward_terms.png"):
        assert (tmp_path / "plots" / f).stat().st_size > 5000


def test_pid_altitude_error_after_the_initial_offset():
    import gymnasium

    from auv_mujoco.train.baselines import SeafloorPID

    env = gymnasium.make("auv_mujoco/SeafloorFollowing-v0")
    hist = evaluate.run_episode(env, SeafloorPID(1.0), seed=7)
    dz = np.abs(np.asarray(hist["signals"]["altitude_error"]))
    t = np.asarray(hist["t"])
    assert dz[t > 100].max() <= 0.5
    env.close()


def test_training_prints_progress_lines_when_not_on_a_terminal(tmp_path, monkeypatch, capsys):
    from auv_mujoco.train import runner

    monkeypatch.setattr(runner, "PROGRESS_SECONDS", 0.5)
    assert cli.main(["train", "seafloor_following/fast", "--timesteps", "400", "--out", str(tmp_path / "run"),
                     *COMMON[:-1], "--set", "learning_starts=50"]) == 0  # no --no-progress; stderr is no terminal
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "steps (" in ln]
    assert lines and all("/400 steps (" in ln and "steps/s" in ln for ln in lines)


def test_the_demo_films_the_released_policy_and_shows_its_training():
    """``make demo``: the video is of the released paper-001 policy (which meets the criterion, see
    test_reproduce), the PID baseline and the short run are printed beside it, and the training is not silent."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    make = (root / "Makefile").read_text()
    recipe = make.split("\ndemo:", 1)[1].split("\n\n", 1)[0]
    released = make.split("RELEASED     := ", 1)[1].split()[0]
    assert (root / released / "policy.json").exists()
    assert "render --task $(DEMO_TASK) --policy $(RELEASED)" in recipe
    assert "compare demo/eval_released.json demo/eval_pid.json" in recipe
    train_line = next(ln for ln in recipe.splitlines() if "auv-mujoco train" in ln)
    assert "--no-progress" not in train_line


def test_evaluate_runs_the_task_the_policy_was_trained_on(tmp_path, capsys):
    """A run trained with task arguments is evaluated with them unless told otherwise; ``--task-kwarg`` overrides
    one (a YAML value), and a malformed one is refused before anything runs."""
    out = tmp_path / "run"
    assert cli.main(["train", "seafloor_following/fast", "--algo", "ddpg", "--timesteps", "100", "--out", str(out),
                     "--set", "task_kwargs.time_limit=3", "--set", "eval_freq=1000", "--set", "learning_starts=1000",
                     "--no-progress"]) == 0
    res = evaluate.evaluate(str(out), episodes=1)
    assert res["task_kwargs"] == {"time_limit": 3} and res["per_episode"][0]["length"] == 30
    longer = tmp_path / "e.json"
    assert cli.main(["evaluate", str(out), "--episodes", "1", "--task-kwarg", "time_limit=5",
                     "--json", str(longer)]) == 0
    saved = json.loads(longer.read_text())
    assert saved["task_kwargs"] == {"time_limit": 5} and saved["per_episode"][0]["length"] == 50
    assert cli.main(["evaluate", str(out), "--task-kwarg", "time_limit"]) == 2
    assert "--task-kwarg expects key=value, got 'time_limit'" in capsys.readouterr().err
