"""A run directory never loses or mixes data: resumes append, budgets persist, flags cannot change the run, kills
lose at most the checkpoint interval, checkpoints are consistent, and one training holds the directory."""

import json
import os
import random
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from auv_mujoco import cli
from auv_mujoco.train import trust
from auv_mujoco.train.rundir import RunDir, RunLockedError

TASK = "seafloor_following/fast"
SHORT = ["--set", "task_kwargs.time_limit=20", "--set", "eval_episodes=1", "--set", "learning_starts=50",
         "--no-progress"]


def _train(out, *extra):
    return cli.main(["train", TASK, "--algo", "ddpg", "--out", str(out), *SHORT, *extra])


def _rows(path: Path, header: int) -> list[str]:
    return path.read_text().splitlines()[header:]


def _spawn(out, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "auv_mujoco.cli", "train", TASK, "--algo", "ddpg", "--out", str(out),
                             *SHORT, *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def _wait_for(predicate, timeout=120.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def check_consistent(run: RunDir) -> dict:
    """The latest checkpoint is one set: every file its manifest names is intact, the model, the replay buffer and
    the manifest agree on the step count, no temporary file is left over. Returns the manifest."""
    from stable_baselines3.common.save_util import load_from_pkl

    folder = run.latest_checkpoint()
    manifest = trust.read_manifest(folder)
    assert trust.verified(manifest)
    assert sorted(manifest["files"]) == sorted(p.name for p in folder.iterdir() if p.name != "manifest.json")
    for name, sha in manifest["files"].items():
        assert trust.digest(folder / name) == sha, name
    with zipfile.ZipFile(folder / "model.zip") as z:
        assert json.loads(z.read("data"))["num_timesteps"] == manifest["num_timesteps"]
    assert load_from_pkl(folder / "replay_buffer.pkl").size() == manifest["num_timesteps"]
    return manifest


def test_the_wall_clock_cap_stops_a_run_only_past_its_minimum_steps(tmp_path):
    """``--min-timesteps N``: a cap already passed stops the run at N steps, not before (whichever comes later);
    without it the cap stops it at once."""
    fast = ["--set", "learning_starts=100000", "--timesteps", "5000", "--max-minutes", "1e-6"]
    assert _train(tmp_path / "capped", *fast) == 0
    assert RunDir(tmp_path / "capped").steps_done() < 50
    assert _train(tmp_path / "floor", *fast, "--min-timesteps", "300") == 0
    run = RunDir(tmp_path / "floor")
    assert run.steps_done() == 300 and run.meta()["sessions"][0]["min_timesteps"] == 300


def test_resume_appends_history_and_keeps_the_original_budget(tmp_path):
    out = tmp_path / "run"
    # no learning (learning_starts past the budget): fast steps; wall-clock caps stop the first two sessions
    fast = ["--set", "learning_starts=100000", "--max-minutes", "0.02"]
    assert _train(out, "--timesteps", "50000", *fast[:2], *fast[2:]) == 0
    run = RunDir(out)
    first_steps = run.steps_done()
    assert 0 < first_steps < 50000, first_steps
    monitor = out / "monitor" / "worker0.monitor.csv"
    before, progress_before = _rows(monitor, 2), _rows(out / "logs" / "progress.csv", 1)
    assert cli.main(["train", "--resume", str(out), "--max-minutes", "0.02", "--no-progress"]) == 0
    second_steps = run.steps_done()
    assert first_steps < second_steps < 50000 and run.meta()["budget"]["timesteps"] == 50000  # not the config's
    sessions = run.meta()["sessions"]
    assert [(s["resumed_from"], s["timesteps"], s["max_minutes"]) for s in sessions] == [
        (None, 50000, 0.02), (first_steps, 50000, 0.02)]
    assert sessions[1]["command"] == f"auv-mujoco train --resume {out} --max-minutes 0.02 --no-progress"
    assert (out / "command.txt").read_text().splitlines()[1] == sessions[1]["command"]
    # a budget given on resume is the new budget, and is recorded; 1050 steps: five 200-step episodes, so that SB3
    # (a progress row every 4 episodes) logs in this session however few steps the capped sessions made on a loaded
    # machine
    final = second_steps + 1050
    assert cli.main(["train", "--resume", str(out), "--timesteps", str(final), "--no-progress"]) == 0
    assert run.steps_done() == final and run.meta()["budget"]["timesteps"] == final
    after = _rows(monitor, 2)
    # 200-step episodes, none lost or repeated (the one unfinished at a checkpoint starts again after it)
    assert after[:len(before)] == before
    assert len(after) == first_steps // 200 + (second_steps - first_steps) // 200 + 1050 // 200
    times = [float(r.split(",")[2]) for r in after]
    assert times == sorted(times)  # the monitor's clock continues over the resumes
    progress = (out / "logs" / "progress.csv").read_text().splitlines()
    # a key first logged later widens the header and pads the earlier rows with empty cells (SB3's CSV format)
    kept = [row.rstrip(",") for row in progress[1:len(progress_before) + 1]]
    assert kept == [row.rstrip(",") for row in progress_before] and len(progress) > len(progress_before) + 1
    steps = [int(float(r.split(",")[progress[0].split(",").index("time/total_timesteps")])) for r in progress[1:]]
    assert steps == sorted(steps) and steps[-1] > first_steps


@pytest.mark.parametrize("flags, named", [
    (["obstacle_course/paper"], "--task 'obstacle_course/paper'"), (["--algo", "sac"], "--algo 'sac'"),
    (["--set", "gamma=0.5"], "--set ['gamma=0.5']"), (["--seed", "3"], "--seed 3"), (["--arch", "8-8"], "--arch"),
    (["--config", "paper001-ddpg"], "--config"), (["--n-envs", "2"], "--n-envs 2"), (["--out", "x"], "--out 'x'")])
def test_flags_that_conflict_with_the_run_are_errors_on_resume(flags, named, tmp_path, capsys):
    out = tmp_path / "run"
    assert _train(out, "--timesteps", "60") == 0
    before = sorted(p.name for p in out.rglob("*"))
    argv = ["train", *(flags[:1] if not flags[0].startswith("-") else []), "--resume", str(out),
            *(flags if flags[0].startswith("-") else [])]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert named in err and "only --timesteps, --max-minutes and --min-timesteps may change" in err
    assert sorted(p.name for p in out.rglob("*")) == before
    assert cli.main(["train", TASK, "--resume", str(out), "--timesteps", "80", "--no-progress"]) == 0  # the same task


@pytest.mark.heavy
def test_wall_time_checkpoints_and_a_sigkill_loses_at_most_the_interval(tmp_path):
    out = tmp_path / "run"
    proc = _spawn(out, "--timesteps", "100000", "--set", "checkpoint_seconds=2", "--set", "checkpoint_freq=1000000",
                  "--set", "eval_freq=1000000")
    try:
        assert _wait_for(lambda: RunDir(out).steps_done() > 0), "no wall-time checkpoint"
        first = RunDir(out).steps_done()
        assert _wait_for(lambda: RunDir(out).steps_done() > first, 30), "no second wall-time checkpoint"
        time.sleep(random.Random(0).uniform(0.0, 2.0))
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    run = RunDir(out)
    manifest = check_consistent(run)
    assert killed_at - manifest["saved_at"] < 2.0 + 1.5  # the interval, plus the time one checkpoint takes
    # started as `python -m auv_mujoco.cli`: recorded as a user types it
    assert (out / "command.txt").read_text().startswith(f"auv-mujoco train {TASK} --algo ddpg --out {out} ")
    assert run.lock_holder() is None  # the kernel released the dead process's lock
    (run.checkpoints / ".stale.tmp99999").write_bytes(b"x" * 1000)
    assert cli.main(["train", "--resume", str(out), "--timesteps", str(manifest["num_timesteps"] + 100),
                     "--no-progress"]) == 0
    assert not list(out.rglob("*.tmp*"))
    check_consistent(run)


def test_a_second_training_in_the_same_directory_is_refused_naming_the_holder(tmp_path, capsys):
    out = tmp_path / "run"
    proc = _spawn(out, "--timesteps", "100000")
    try:
        assert _wait_for(lambda: RunDir(out).lock_holder() is not None)
        assert RunDir(out).lock_holder() == proc.pid
        assert cli.main(["train", TASK, "--out", str(out), "--timesteps", "50", "--no-progress"]) == 2
        assert cli.main(["train", "--resume", str(out), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count(f"is being trained by process {proc.pid}") == 2
        with pytest.raises(RunLockedError), RunDir(out).locked():
            pass
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
    assert proc.returncode == 130, proc.stdout.read().decode(errors="replace")[-4000:]


def test_an_out_directory_that_is_not_a_run_is_refused_unless_empty(tmp_path, capsys):
    mine = tmp_path / "photos"
    mine.mkdir()
    (mine / "holiday.jpg").write_bytes(b"precious")
    assert _train(mine, "--timesteps", "50") == 2
    assert "is not a run of auv-mujoco train and is not empty (holiday.jpg)" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["holiday.jpg"]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _train(empty, "--timesteps", "50") == 0


def test_checkpoint_files_from_a_half_written_save_are_ignored_and_removed(tmp_path):
    """A kill while writing a checkpoint leaves a temporary folder: resume uses only what the manifest names."""
    out = tmp_path / "run"
    assert _train(out, "--timesteps", "100") == 0
    run = RunDir(out)
    half = run.checkpoints / ".step-000000150.tmp4242"
    half.mkdir()
    (half / "model.zip").write_bytes(b"half")
    (run.checkpoints / "step-000000140").mkdir()  # renamed but never made the latest
    assert run.steps_done() == 100 and run.latest_checkpoint().name == "step-000000100"
    assert cli.main(["train", "--resume", str(out), "--timesteps", "120", "--no-progress"]) == 0
    assert sorted(p.name for p in run.checkpoints.iterdir() if p.is_dir()) == ["step-000000120"]
    check_consistent(run)


def test_a_checkpoint_edited_after_it_was_written_needs_trust_to_resume(tmp_path, capsys):
    out = tmp_path / "run"
    assert _train(out, "--timesteps", "60") == 0
    folder = RunDir(out).latest_checkpoint()
    with open(folder / "replay_buffer.pkl", "ab") as f:
        f.write(b"\0")
    assert cli.main(["train", "--resume", str(out), "--timesteps", "80", "--no-progress"]) == 2
    assert "did not write (or that changed since)" in capsys.readouterr().err


def _kill_trial(out: Path, rng: random.Random, interval: float = 10.0) -> dict:
    """Train, SIGKILL at a random moment, resume: returns what was lost and what was kept."""
    proc = _spawn(out, "--timesteps", "1000000", "--set", f"checkpoint_seconds={interval}", "--set",
                  "checkpoint_freq=1000000", "--set", "eval_freq=1000000")
    # the random moment counts from the run's record, not from the process start (imports take seconds on a
    # loaded machine: a kill before the record exists leaves nothing to resume)
    assert _wait_for(lambda: (out / "config.yaml").exists() and (out / "meta.json").exists(), timeout=120.0)
    time.sleep(rng.uniform(2.0, 2.0 + 3 * interval))
    killed_at = time.time()
    proc.kill()
    proc.wait(timeout=30)
    run = RunDir(out)
    manifest = run.checkpoint_state()
    monitor = out / "monitor" / "worker0.monitor.csv"
    kept = {}
    if manifest is not None:
        check_consistent(run)
        kept = {k: _rows(out / k, 2 if k.startswith("monitor") else 1)[:v] for k, v in manifest["history"].items()}
        lost_s = killed_at - manifest["saved_at"]
    else:  # nothing saved yet: lost is the whole run since it took its directory (the lock file's time)
        lost_s = killed_at - (out / ".lock").stat().st_mtime
    steps = run.steps_done()
    assert cli.main(["train", "--resume", str(out), "--timesteps", str(steps + 250), "--no-progress"]) == 0
    check_consistent(run)
    assert run.steps_done() == steps + 250
    for k, rows in kept.items():  # the resumed run appended to the history its checkpoint ended
        assert _rows(out / k, 2 if k.startswith("monitor") else 1)[:len(rows)] == rows
    assert len(_rows(monitor, 2)) == steps // 200 + 250 // 200
    assert not list(out.rglob("*.tmp*"))
    return dict(lost_s=lost_s, steps=steps, checkpointed=manifest is not None)


@pytest.mark.heavy
def test_kill_and_resume_at_random_points():
    """Three kills in CI; ``test_kill_test_twenty_trials`` (slow) runs the twenty of the issue."""
    _kill_trials(3, interval=3.0)


@pytest.mark.slow
def test_kill_test_twenty_trials():
    _kill_trials(20, interval=10.0)


def _kill_trials(n: int, interval: float):
    import tempfile

    rng, lost = random.Random(1234), []
    for k in range(n):
        with tempfile.TemporaryDirectory() as tmp:
            r = _kill_trial(Path(tmp) / f"run{k}", rng, interval)
            lost.append(r)
            # the interval, plus one checkpoint's write (and, before the first, building the environments)
            assert r["lost_s"] <= interval + (3.0 if r["checkpointed"] else 8.0), r
    if os.environ.get("AUV_MUJOCO_KILL_REPORT"):
        Path(os.environ["AUV_MUJOCO_KILL_REPORT"]).write_text(json.dumps(lost, indent=1))


def test_ctrl_c_while_the_environments_are_built_still_stops_cleanly(tmp_path):
    """The stop handler is installed before the run is locked: a SIGINT that lands while the run is set up stops
    it there (nothing trained: a new run's --out is removed, free again); one that lands later stops at the next
    step, with a checkpoint."""
    out = tmp_path / "run"
    proc = _spawn(out, "--timesteps", "100000")
    try:
        assert _wait_for(lambda: RunDir(out).lock_holder() is not None)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
    finally:
        proc.kill()
    if "stopped while setting up" in proc.stdout.read().decode():
        assert not out.exists()
    else:
        check_consistent(RunDir(out))
