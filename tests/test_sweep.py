"""``auv-mujoco sweep``: sweep files, the local backend (resume, a killed worker, a failing trial) and Ray Tune on a
real local cluster, with the same table from both backends."""

import csv
import io
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest
import yaml

from auv_mujoco import cli
from auv_mujoco.train import sweep as sweepmod
from auv_mujoco.train.rundir import RunDir

PAPER_SWEEP = Path(__file__).resolve().parents[1] / "experiments" / "sweeps" / "paper001-architectures.yaml"
# 2 settings x 2 seeds, a few hundred steps each, 20 s training episodes, one held-out evaluation episode.
TINY = dict(name="tiny", task="seafloor_following/paper", algo="ddpg", config="paper001-ddpg",
            set={"task_kwargs.time_limit": 20, "eval_episodes": 1, "learning_starts": 50},
            grid={"arch": ["8-8", "16-16"]}, seeds=[0, 1], budget={"timesteps": 200},
            evaluation={"episodes": 1, "seed_start": 100_000}, report={"metrics": ["return", "altitude_error_mse"]})
TINY_IDS = ["arch=8-8_s0", "arch=8-8_s1", "arch=16-16_s0", "arch=16-16_s1"]


def _write(tmp_path, spec, name="sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _main(argv) -> int:
    """``auv-mujoco sweep ...`` through the real command line."""
    return cli.main(["sweep"] + argv)


def _table(sweep_dir) -> list[dict]:
    with open(Path(sweep_dir) / "results.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def local_sweep(build_once, tmp_path_factory):
    """The TINY sweep on the local backend, run once for the session; each module gets a copy to rerun in."""
    def build(folder):
        out = io.StringIO()
        report = sweepmod.run_sweep(_write(folder, TINY), backend="local", out=folder / "sweep", workers=2,
                                    stream=out)
        (folder / "report.json").write_text(json.dumps({"failed": report["failed"], "log": out.getvalue()}))

    tmp = Path(shutil.copytree(build_once("local-sweep", build), tmp_path_factory.mktemp("local") / "copy"))
    built = json.loads((tmp / "report.json").read_text())
    return dict(path=tmp / "sweep.yaml", dir=tmp / "sweep", report={"failed": built["failed"]}, log=built["log"])


def test_sweep_file_expands_to_deterministic_trials_and_quick_keeps_the_structure(capsys):
    full = sweepmod.load_sweep(PAPER_SWEEP)
    quick = sweepmod.load_sweep(PAPER_SWEEP, quick=True)
    archs = ["64-64", "400-300", "256-256", "100-50-25"]
    seeds = [0, 10, 20, 30, 40]  # ten apart: the 8 worlds of one trial share no training episode with another's
    assert [t.trial_id for t in full.trials] == [f"arch={a}_s{s}" for a in archs for s in seeds]
    assert [t.trial_id for t in quick.trials] == [f"arch={a}_s0" for a in archs]
    assert [t.trial_id for t in sweepmod.load_sweep(PAPER_SWEEP).trials] == [t.trial_id for t in full.trials]
    f, q = full.trials[0].spec, quick.trials[0].spec
    assert (f["timesteps"], f["max_minutes"], f["n_envs"], f["evaluation"], f["config"], f["algo"]) == (
        300_000, None, 8, dict(episodes=10, seed_start=100_000, task_kwargs={}), "paper001-ddpg", "ddpg")
    assert "lib=sbx" in f["overrides"]
    assert (q["timesteps"], q["evaluation"]) == (300, dict(episodes=1, seed_start=100_000,
                                                           task_kwargs={"time_limit": 120}))
    assert "task_kwargs.time_limit=20" in q["overrides"] and "task_kwargs.time_limit=20" not in f["overrides"]
    # seed-major schedule: every architecture gets seed 0 first
    assert [t.trial_id for t in sweepmod.schedule_order(full)][:4] == [f"arch={a}_s0" for a in archs]
    assert sweepmod.trial_id({"arch": "64-64", "noise.sigma": 0.2}, 3) == "arch=64-64_noise.sigma=0.2_s3"
    assert _main([str(PAPER_SWEEP), "--dry-run"]) == 0
    assert "20 trials (4 settings x 5 seeds)" in capsys.readouterr().out


@pytest.mark.parametrize("change, message", [
    (dict(gird={"arch": ["8-8"]}), r"unknown key\(s\) \['gird'\] in sweep file"),
    (dict(grid={"learning_rat": [1e-3]}), r"unknown configuration key\(s\) \['learning_rat'\]"),
    (dict(set={"batch_sise": 3}), r"unknown configuration key\(s\) \['batch_sise'\]"),
    (dict(budget={"timestep": 5}), r"unknown key\(s\) \['timestep'\] in budget"),
    (dict(budget={"timesteps": 200, "max_minutes": -1}), r"budget.max_minutes must be a number > 0 \(or null\)"),
    (dict(budget={"timesteps": 200, "min_timesteps": 100}), "budget.min_timesteps sets when budget.max_minutes"),
    (dict(budget={"timesteps": 200, "max_minutes": 5, "min_timesteps": 300}),
     "budget.min_timesteps 300 exceeds budget.timesteps 200"),
    (dict(budget={"timesteps": 200, "max_minutes": 5, "min_timesteps": 1.5}),
     "budget.min_timesteps must be a positive integer, got 1.5"),
    (dict(budget={"timesteps": True}), "budget.timesteps must be a positive integer, got True"),
    (dict(grid={"arch": []}), "grid key 'arch' is empty"),
    (dict(grid={}), "grid is empty"),
    (dict(task="seafloor_following/nope"), "unknown task 'seafloor_following/nope'; valid tasks: .*"
                                           "seafloor_following/paper"),
    (dict(algo="a2c"), "unknown algorithm 'a2c'"),
    (dict(grid={"arch": ["8-x"]}), "bad architecture '8-x'"),
    (dict(seeds=[]), "seeds is empty"),
    (dict(evaluation={"episodes": 1, "seed_start": 1}), "overlap the training seeds"),
    (dict(evaluation={"task_kwargs": [60]}), r"evaluation.task_kwargs must be a mapping, got \[60\]"),
    (dict(evaluation={"task_kwargs": {"time_limt": 60}}), "evaluation.task_kwargs: .*'time_limt'"),
])
def test_bad_sweep_file_is_an_error_naming_it_and_nothing_is_launched(change, message, tmp_path, capsys):
    path = _write(tmp_path, TINY | change)
    out = tmp_path / "sweep"
    with pytest.raises(ValueError, match=message):
        sweepmod.run_sweep(path, out=out)
    assert _main([str(path), "--out", str(out)]) == 2
    assert "auv-mujoco sweep: error:" in capsys.readouterr().err
    assert not out.exists()


def test_a_minimum_of_steps_past_the_wall_clock_cap_reaches_each_trial_and_its_command(tmp_path):
    """``budget.min_timesteps``: the cap or these steps, whichever comes later; in every trial's record and in the
    ``auv-mujoco train`` commands it runs (new and resumed). A sweep without it records no such key."""
    from auv_mujoco.train.sweep.trial import _train_argv

    sweep = sweepmod.load_sweep(_write(tmp_path, TINY | dict(budget={"timesteps": 200, "max_minutes": 1.5,
                                                                      "min_timesteps": 150})))
    spec = sweep.trials[0].spec
    assert (spec["max_minutes"], spec["min_timesteps"]) == (1.5, 150)
    for resume in (False, True):
        assert " --max-minutes 1.5 --min-timesteps 150" in " ".join(_train_argv(spec, tmp_path, resume))
    assert "min_timesteps" not in sweepmod.load_sweep(_write(tmp_path, TINY)).trials[0].spec


def test_ray_backend_without_ray_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ValueError, match=r"needs Ray Tune: pip install 'auv_mujoco\[ray\]'"):
        sweepmod.run_sweep(_write(tmp_path, TINY), backend="ray", out=tmp_path / "sweep")
    assert not (tmp_path / "sweep").exists()


@pytest.mark.heavy
def test_local_sweep_writes_runs_table_and_plots(local_sweep):
    d, report = local_sweep["dir"], local_sweep["report"]
    rows = _table(d)
    assert [r["trial_id"] for r in rows] == TINY_IDS and not report["failed"]
    assert all(r["status"] == "ok" and r["timesteps"] == "200" and r["return"] != "" for r in rows)
    assert [r["arch"] for r in rows] == ["8-8", "8-8", "16-16", "16-16"] and [r["seed"] for r in rows] == list("0101")
    for tid in TINY_IDS:  # each trial is an ordinary run directory, evaluated on the held-out seeds
        t = d / "trials" / tid
        for f in ("config.yaml", "meta.json", "command.txt", "checkpoints/latest.json", "best/model.zip",
                  "evaluations.json", "eval.json", "result.json", "trial.json"):
            assert (t / f).exists(), (tid, f)
        assert json.loads((t / "eval.json").read_text())["seed_start"] == 100_000
    with open(d / "summary.csv") as f:
        summary = list(csv.DictReader(f))
    assert [s["setting"] for s in summary] == ["arch=8-8", "arch=16-16"] and {s["seeds_ok"] for s in summary} == {"2"}
    md = (d / "results.md").read_text()
    assert "## Per setting (mean ± std over seeds)" in md and all(tid in md for tid in TINY_IDS)
    for metric in ("return", "altitude_error_mse"):
        assert (d / "plots" / f"{metric}.png").stat().st_size > 5_000
    assert "4/4 done, 0 running, 0 failed" in local_sweep["log"] and "best return" in local_sweep["log"]
    progress = json.loads((d / "progress.json").read_text())
    assert progress["counts"]["done"] == 4 and progress["best"]["trial"] in TINY_IDS


def test_rerun_skips_finished_trials_and_a_changed_sweep_is_refused(local_sweep, tmp_path):
    d = local_sweep["dir"]
    stamps = {tid: (d / "trials" / tid / "result.json").stat().st_mtime_ns for tid in TINY_IDS}
    before = (d / "results.csv").read_text()
    report = sweepmod.run_sweep(local_sweep["path"], out=d, quiet=True)
    assert (report["ran"], report["skipped"]) == (0, 4)
    assert stamps == {tid: (d / "trials" / tid / "result.json").stat().st_mtime_ns for tid in TINY_IDS}
    assert (d / "results.csv").read_text() == before
    changed = _write(tmp_path, TINY | dict(budget={"timesteps": 400}))
    with pytest.raises(ValueError, match="holds trials of a different sweep: arch=8-8_s0 \\(timesteps\\)"):
        sweepmod.run_sweep(changed, out=d, quiet=True)


@pytest.mark.heavy
def test_failing_trial_records_its_error_and_the_others_finish(tmp_path, capsys):
    # a replay buffer of 10^13 transitions passes the checks (an integer >= 1) and fails when it is allocated
    spec = {k: v for k, v in TINY.items() if k != "grid"}
    spec.update(settings=[{"arch": "8-8"}, {"arch": "8-8", "buffer_size": 10**13}], seeds=[0])
    out = tmp_path / "sweep"
    assert _main([str(_write(tmp_path, spec)), "--out", str(out), "--workers", "2"]) == 1  # finished, with failures
    rows = {r["trial_id"]: r for r in _table(out)}
    bad_id = "arch=8-8_buffer_size=10000000000000_s0"
    assert list(rows) == ["arch=8-8_s0", bad_id]
    ok, bad = rows["arch=8-8_s0"], rows[bad_id]
    assert ok["status"] == "ok" and ok["return"] and not ok["error"]
    assert bad["status"] == "failed" and "allocate" in bad["error"] and not bad["return"]
    assert "Traceback" in (out / "trials" / bad_id / "error.txt").read_text()
    assert f"failed {bad_id}" in capsys.readouterr().out


@pytest.mark.heavy
def test_killed_worker_is_retried_from_its_checkpoint(tmp_path):
    # 400 steps, a checkpoint every 100; gradient steps from step 250 on, so the kill lands well before the end
    spec = TINY | dict(grid={"arch": ["8-8"]}, budget={"timesteps": 400},
                       set=TINY["set"] | {"checkpoint_freq": 100, "eval_freq": 100_000, "learning_starts": 250})
    out = tmp_path / "sweep"
    box = {}

    def target():
        try:
            box["report"] = sweepmod.run_sweep(_write(tmp_path, spec), out=out, workers=2, quiet=True)
        except BaseException as exc:  # noqa: BLE001
            box["error"] = exc

    thread = threading.Thread(target=target)
    thread.start()
    victim = out / "trials" / "arch=8-8_s0"
    killed = None
    deadline = time.time() + 240
    while time.time() < deadline and thread.is_alive():  # kill the worker right after its first checkpoint
        try:
            steps = RunDir(victim).steps_done()
            pid = int((victim / "worker.pid").read_text().split()[0])
            if steps == 0:
                raise ValueError("no checkpoint yet")
        except (OSError, ValueError, KeyError, IndexError):
            time.sleep(0.05)
            continue
        if 0 < steps < 400:
            os.kill(pid, signal.SIGKILL)
            killed = steps
        break
    thread.join(timeout=400)
    assert not thread.is_alive() and "error" not in box, box.get("error")
    assert killed is not None, "the trial finished before it could be killed"
    rows = _table(out)
    assert [r["trial_id"] for r in rows] == ["arch=8-8_s0", "arch=8-8_s1"]
    assert all(r["status"] == "ok" and r["timesteps"] == "400" for r in rows)
    result = json.loads((victim / "result.json").read_text())
    assert result["attempts"] == 2 and result["resumed_from"] >= killed
    commands = (victim / "command.txt").read_text().splitlines()
    assert len(commands) == 2 and "--resume" in commands[1]
    assert "died (killed by SIGKILL)" in (victim / "trial.log").read_text()


def test_a_live_worker_is_one_process_by_pid_and_start_time(tmp_path):
    """worker.pid names one process: its PID and start time (a PID is reused, the pair is not); an older sweep's
    file without the start time is judged by the worker's command line."""
    from auv_mujoco.train.sweep.dirs import live_worker, process_start

    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    pid = sleeper.pid
    try:
        started = process_start(pid)
        for text, alive in ((f"{pid} host {started}", True), (f"{pid} host {int(started) + 1}", False),
                            (f"{pid} host", False),  # the old format: not a trial worker's command line
                            (f"{os.getpid()} host {process_start(os.getpid())}", False), ("garbage", False)):
            (tmp_path / "worker.pid").write_text(text + "\n")
            assert live_worker(tmp_path) == (pid if alive else None), text
    finally:
        sleeper.kill()
        sleeper.wait()
    (tmp_path / "worker.pid").write_text(f"{pid} host {started}\n")
    assert live_worker(tmp_path) is None  # ended
    assert process_start(pid) == "-"
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])  # ended, not yet reaped: not a live worker either
    try:
        deadline = time.time() + 60
        while (stat := Path(f"/proc/{zombie.pid}/stat").read_text()).split(") ")[1][0] != "Z":
            assert time.time() < deadline
            time.sleep(0.05)
        (tmp_path / "worker.pid").write_text(f"{zombie.pid} host {stat.split(') ')[1].split()[19]}\n")
        assert live_worker(tmp_path) is None
    finally:
        zombie.wait()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forked workers are Linux's")
def test_a_forked_worker_logs_to_the_trial_and_exits_as_a_process_does(tmp_path):
    """The preloaded server's worker: its output appended to trial.log, its exit status as Popen gives it (a
    signal's negative), and a wait that times out as Popen's does."""
    from auv_mujoco.train.sweep import workers

    (tmp_path / "trial.log").write_text("earlier attempt\n")
    (tmp_path / "trial.json").write_text("{not json")
    worker = workers.Worker(tmp_path, tmp_path / "trial.log", dict(os.environ))
    assert worker.wait(timeout=120) == 1 and worker.poll() == 1
    log = (tmp_path / "trial.log").read_text()
    assert log.startswith("earlier attempt\n") and "JSONDecodeError" in log
    (tmp_path / "trial.json").write_text(json.dumps(dict(trial_id="t")))
    hold = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:  # a live earlier attempt keeps the new one waiting: long enough to time out, then to be killed
        from auv_mujoco.train.sweep.dirs import process_start

        (tmp_path / "worker.pid").write_text(f"{hold.pid} host {process_start(hold.pid)}\n")
        waiting = workers.Worker(tmp_path, tmp_path / "trial.log", dict(os.environ))
        with pytest.raises(subprocess.TimeoutExpired):
            waiting.wait(timeout=1.0)
        waiting.kill()
        assert waiting.wait(timeout=60) == -signal.SIGKILL
    finally:
        hold.kill()
        hold.wait()


@pytest.mark.heavy
def test_sigterm_stops_a_background_sweep_as_ctrl_c_does(tmp_path):
    """Started as ``nohup ... &`` starts it (SIGINT ignored), the command stops on SIGTERM: its worker saves a
    checkpoint and exits, and the command exits 143."""
    spec = TINY | dict(grid={"arch": ["8-8"]}, seeds=[0], budget={"timesteps": 100_000},
                       set=TINY["set"] | {"checkpoint_freq": 100, "eval_freq": 100_000})
    path, out = _write(tmp_path, spec), tmp_path / "sweep"
    trial = out / "trials" / "arch=8-8_s0"
    argv = [sys.executable, "-m", "auv_mujoco.cli", "sweep", str(path), "--out", str(out)]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        deadline = time.time() + 240
        while time.time() < deadline and proc.poll() is None:
            try:
                if RunDir(trial).steps_done() > 0:
                    break
            except (OSError, ValueError, KeyError):
                pass
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)  # ignored, as in the background
        time.sleep(0.5)
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=180)
    finally:
        proc.kill()
        holder = RunDir(trial).lock_holder() if trial.exists() else None
        if holder is not None:  # a worker the command left behind (it runs in its own session)
            os.kill(holder, signal.SIGKILL)
    assert holder is None, "the worker outlived the command"
    assert proc.returncode == 143, err[-2000:]
    assert "sweep interrupted: the trials saved their checkpoints" in err
    assert "(checkpoint saved)" in (trial / "trial.log").read_text()
    assert not (trial / "result.json").exists()  # unfinished: the same command continues it, as after Ctrl-C


# --------------------------------------------------------------------------------------------------------- Ray
# Ray replaces 127.0.0.1 / localhost by the machine's routable address (services.resolve_ip_for_localhost); any
# other address of the loopback range stays as it is, so the whole cluster lives on loopback.
LOOPBACK = "127.0.0.2"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


@pytest.fixture
def ray_cluster(monkeypatch):
    """A real two-node Ray cluster on loopback (head + one worker node, one CPU each), stopped afterwards: its own
    processes only (``ray stop`` would stop every Ray of the machine, another test session's among them)."""
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.tune")
    exe = Path(sys.executable).with_name("ray")
    exe = str(exe) if exe.exists() else shutil.which("ray")
    if exe is None:
        pytest.skip("the ray command is not installed")
    port = _free_port()
    token = secrets.token_hex(32)  # Ray's token authentication, on every node and the driver
    monkeypatch.setenv("RAY_AUTH_TOKEN", token)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    env = dict(os.environ, RAY_AUTH_TOKEN=token, RAY_USAGE_STATS_ENABLED="0")
    temp = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))  # short: Ray's socket paths must fit 107 bytes
    node = ["--node-ip-address", LOOPBACK, "--num-cpus", "1", "--disable-usage-stats",
            "--object-store-memory", str(100 * 2**20), f"--temp-dir={temp}"]
    try:
        subprocess.run([exe, "start", "--head", "--port", str(port), "--include-dashboard=false"] + node, env=env,
                       check=True, timeout=120, capture_output=True)
        subprocess.run([exe, "start", f"--address={LOOPBACK}:{port}"] + node, env=env, check=True, timeout=120,
                       capture_output=True)
        ray.init(address=f"{LOOPBACK}:{port}", log_to_driver=False, logging_level="warning")
        deadline = time.time() + 60
        while sum(n["Alive"] for n in ray.nodes()) < 2 and time.time() < deadline:
            time.sleep(0.5)
        assert sum(n["Alive"] for n in ray.nodes()) == 2
        ray.shutdown()
        yield f"{LOOPBACK}:{port}"
    finally:
        if ray.is_initialized():
            ray.shutdown()
        subprocess.run(["pkill", "-9", "-f", str(temp)], timeout=60, capture_output=True)  # this cluster's
        shutil.rmtree(temp, ignore_errors=True)


@pytest.mark.heavy
@pytest.mark.ray
def test_ray_backend_on_a_local_cluster_gives_the_same_table(ray_cluster, local_sweep, tmp_path):
    out = tmp_path / "sweep"
    log = io.StringIO()
    report = sweepmod.run_sweep(local_sweep["path"], backend="ray", address=ray_cluster, out=out, stream=log)
    assert not report["failed"], report["failed"]
    rows, local_rows = _table(out), _table(local_sweep["dir"])
    assert [r["trial_id"] for r in rows] == TINY_IDS and list(rows[0]) == list(local_rows[0])
    assert all(r["status"] == "ok" for r in rows)
    # the same seeds give the same numbers: the whole table is identical to the local backend's
    assert (out / "results.csv").read_text() == (local_sweep["dir"] / "results.csv").read_text()
    assert (out / "results.md").read_text() == (local_sweep["dir"] / "results.md").read_text()
    assert all(RunDir(out / "trials" / tid).latest_checkpoint() is not None for tid in TINY_IDS)
    assert "4/4 done" in log.getvalue()
    assert json.loads((out / "progress.json").read_text())["backend"] == "ray"
