"""Bad input to training, policies, run directories and the top command line (issue #27): a clear error naming the
file, key or value, before any work, never a hang or a traceback, and nothing lost."""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from auv_mujoco import cli
from auv_mujoco.train import policy as policy_mod
from auv_mujoco.train import runner, trust
from auv_mujoco.train.evaluate import evaluate
from auv_mujoco.train.policy import PolicyFormatError, load_exported
from auv_mujoco.train.rundir import RunDir

TASK = "seafloor_following/fast"
POLICIES = Path(__file__).resolve().parents[1] / "experiments" / "policies"
RELEASED = POLICIES / "paper001-ddpg-64-64-s0"
DEEP = "[" * 5000 + "]" * 5000  # a RecursionError in every parser (Python allows 1000 frames), were it not refused


@pytest.fixture(scope="module", autouse=True)
def _key_dir(build_once):
    """One signing key for the module in every worker (its shared run is signed with it), never the user's."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("AUV_MUJOCO_KEY_DIR", str(build_once("bad-input-key", lambda folder: None)))
        yield


@pytest.fixture(scope="module")
def trained(build_once, _key_dir) -> Path:
    """A tiny run, trained once for the session: 100 steps of 50-step episodes, no gradient step, one checkpoint,
    one evaluation. Tests damage copies of it (:func:`run`)."""
    def train(folder):
        assert cli.main(["train", TASK, "--algo", "ddpg", "--out", str(folder / "run"), "--timesteps", "100",
                         "--no-progress", "--set", "learning_starts=100", "--set", "buffer_size=1000", "--set",
                         "eval_episodes=1", "--set", "task_kwargs.time_limit=5"]) == 0
    return build_once("bad-input-run", train) / "run"


@pytest.fixture
def run(trained, tmp_path) -> Path:
    """A copy of the tiny run to damage."""
    return Path(shutil.copytree(trained, tmp_path / "run", symlinks=True))


@pytest.fixture
def released(tmp_path) -> Path:
    return Path(shutil.copytree(RELEASED, tmp_path / "policy"))


def _snapshot(path: Path) -> dict:
    """Every file of a directory and its digest (a record to compare: nothing lost, nothing changed)."""
    return {str(p.relative_to(path)): trust.digest(p) for p in sorted(path.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def _no_set_up(monkeypatch):
    """make_envs fails the test: what must be refused before anything is built reaches it otherwise."""
    def refuse(session):
        raise AssertionError("set-up reached")

    monkeypatch.setattr(runner, "make_envs", refuse)


# -- data loss ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("latest", ["", '{"folder": "../..", "num_timesteps": 100}'])
def test_a_damaged_latest_json_resumes_from_the_checkpoint_that_verifies(run, latest):
    folder = run / "checkpoints" / "step-000000100"
    kept = _snapshot(folder)
    (run / "checkpoints" / "latest.json").write_text(latest)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 0
    assert _snapshot(folder) == kept  # the checkpoint itself, not a new one trained from step 0
    assert [s["resumed_from"] for s in RunDir(run).meta()["sessions"]] == [None, 100]
    assert json.loads((run / "checkpoints" / "latest.json").read_text())["folder"] == folder.name  # written again


@pytest.mark.parametrize("damage", ["step folder deleted", "step folder a file", "checkpoints a file"])
def test_checkpoints_without_a_step_folder_are_refused_not_started_over(run, damage, capsys):
    checkpoints = run / "checkpoints"
    if damage == "checkpoints a file":
        shutil.rmtree(checkpoints)
        checkpoints.write_text("not a folder")
    else:
        shutil.rmtree(checkpoints / "step-000000100")
        if damage == "step folder a file":
            (checkpoints / "step-000000100").write_text("not a folder")
    before = _snapshot(run)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "nothing was changed" in capsys.readouterr().err
    assert _snapshot(run) == before  # the monitor CSVs and progress.csv kept, no new run from step 0


def _changed_copy(run: Path, name: str) -> Path:
    """A copy of the run's checkpoint as ``name`` whose replay buffer no longer matches its manifest."""
    folder = Path(shutil.copytree(run / "checkpoints" / "step-000000100", run / "checkpoints" / name))
    with open(folder / "replay_buffer.pkl", "ab") as f:
        f.write(b"\0")
    (run / "checkpoints" / "latest.json").write_text(json.dumps(dict(folder=name, num_timesteps=100)))
    return folder


def test_latest_json_naming_a_changed_checkpoint_resumes_from_the_one_that_verifies(run):
    folder = run / "checkpoints" / "step-000000100"
    kept = _snapshot(folder)
    _changed_copy(run, "step-000000200")
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 0
    assert _snapshot(folder) == kept
    assert [s["resumed_from"] for s in RunDir(run).meta()["sessions"]] == [None, 100]
    assert json.loads((run / "checkpoints" / "latest.json").read_text())["folder"] == folder.name


def test_a_changed_checkpoint_beside_others_that_do_not_verify_removes_none(run, capsys):
    with open(run / "checkpoints" / "step-000000100" / "replay_buffer.pkl", "ab") as f:
        f.write(b"\0")
    _changed_copy(run, "step-000000200")
    before = _snapshot(run / "checkpoints")
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "step-000000200/replay_buffer.pkl' is a pickled file that this machine did not write" in \
        capsys.readouterr().err
    assert _snapshot(run / "checkpoints") == before  # step-000000100 too: --trust may choose either


def test_a_directory_as_latest_json_is_refused_and_nothing_is_removed(run, capsys):
    (run / "checkpoints" / "latest.json").unlink()
    (run / "checkpoints" / "latest.json").mkdir()
    before = _snapshot(run)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "latest.json' is a directory" in err and "nothing was changed" in err and "step-000000100" in err
    assert _snapshot(run) == before and (run / "checkpoints" / "latest.json").is_dir()


def test_a_damaged_trial_records_its_failure(run):
    from auv_mujoco.train.sweep import local, trial
    from auv_mujoco.train.sweep.expansion import Trial

    spec = dict(trial_id="t", setting={}, setting_label="", seed=0)
    (run / "trial.json").write_text(json.dumps(spec))
    (run / "checkpoints" / "step-000000100" / "manifest.json").write_text('{"x": ' + DEEP + "}")
    result = trial.run_trial(run, log=lambda message: None)
    assert (result["status"], result["timesteps"]) == ("failed", None) and "nothing was changed" in result["error"]
    assert json.loads((run / "result.json").read_text()) == result
    # a worker that died on it: the sweep records the trial failed and goes on
    (run / "result.json").unlink()
    states = []
    progress = type("Progress", (), {"set": lambda self, tid, state, result=None: states.append((state, result))})()
    dead = type("Worker", (), {"pid": 1, "returncode": -9})()
    assert not local._record_exit(dead, Trial("t", {}, "", 0, spec), run, progress, launch=3, retries=2)
    assert states[-1][0] == "failed" and states[-1][1]["timesteps"] is None
    assert json.loads((run / "result.json").read_text())["status"] == "failed"


def test_a_nested_manifest_is_refused_and_nothing_is_removed(run, capsys):
    (run / "checkpoints" / "step-000000100" / "manifest.json").write_text('{"x": ' + DEEP + "}")
    before = _snapshot(run)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "step-000000100" in err and "nothing was changed" in err and "latest.json" in err
    assert _snapshot(run) == before


def test_a_manifest_whose_files_is_a_list_is_refused_and_nothing_is_removed(run, capsys):
    for folder in (run / "checkpoints" / "step-000000100", run / "best"):
        manifest = json.loads((folder / "manifest.json").read_text())
        (folder / "manifest.json").write_text(json.dumps(dict(manifest, files=sorted(manifest["files"]))))
    before = _snapshot(run)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "manifest of" in capsys.readouterr().err
    assert _snapshot(run) == before
    for f in (run / "best").glob("policy.*"):
        f.unlink()  # the pickled model is then what a run directory offers: vouched for by nothing
    with pytest.raises(trust.UntrustedFileError, match="model.zip"):
        policy_mod.load_run_model(run)


# -- hangs ----------------------------------------------------------------------------------------------------------
def test_a_fifo_as_policy_weights_is_refused_unread(released):
    weights = released / "policy.safetensors"
    weights.unlink()
    os.mkfifo(weights)
    # A writer that opens and closes the FIFO: code that reads it gets an empty file (and a digest error) instead
    # of blocking forever; code that refuses it never opens it for reading.
    writer = threading.Thread(target=lambda: os.close(os.open(weights, os.O_WRONLY)), daemon=True)
    writer.start()
    try:
        with pytest.raises(PolicyFormatError, match="is a FIFO, not a regular file"):
            load_exported(released)
    finally:
        reader = os.open(weights, os.O_RDONLY | os.O_NONBLOCK)  # lets the writer's open return
        writer.join(60)
        os.close(reader)


def test_dev_zero_as_policy_weights_is_refused_unread(released):
    weights = released / "policy.safetensors"
    weights.unlink()
    weights.symlink_to("/dev/zero")
    code = "import sys; from auv_mujoco.train.policy_format import load_exported; load_exported(sys.argv[1])"
    import resource

    def bounded():  # a read without bound would fail at 8 GiB here instead of filling the machine's memory
        resource.setrlimit(resource.RLIMIT_AS, (8 << 30, 8 << 30))

    proc = subprocess.run([sys.executable, "-c", code, str(released)], capture_output=True, text=True, timeout=300,
                          preexec_fn=bounded)
    assert "PolicyFormatError" in proc.stderr and "is a character device, not a regular file" in proc.stderr


def test_too_many_environments_are_refused_before_anything_is_made(tmp_path, monkeypatch, capsys):
    _no_set_up(monkeypatch)
    for n, extra in (("100000", []), ("100", ["--set", "vec_env=subproc"])):
        out = tmp_path / f"run{n}"
        assert cli.main(["train", TASK, "--out", str(out), "--n-envs", n, "--no-progress", *extra]) == 2
        assert f"--n-envs {n}: at most" in capsys.readouterr().err
        assert not out.exists()


def test_a_run_recording_too_many_environments_is_refused_on_resume(run, monkeypatch, capsys):
    meta = json.loads((run / "meta.json").read_text())
    (run / "meta.json").write_text(json.dumps(dict(meta, n_envs=100_000)))
    _no_set_up(monkeypatch)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "n_envs 100000: at most" in capsys.readouterr().err


def test_a_failed_set_up_leaves_no_run_directory(tmp_path, monkeypatch):
    def out_of_memory(session):
        raise MemoryError

    monkeypatch.setattr(runner, "make_envs", out_of_memory)
    fresh, empty = tmp_path / "fresh", tmp_path / "empty"
    empty.mkdir()
    for out in (fresh, empty):
        with pytest.raises(MemoryError):
            cli.main(["train", TASK, "--out", str(out), "--no-progress"])
    assert not fresh.exists() and list(empty.iterdir()) == []
    runner.check_new_run_dir(fresh)  # both are a new run's --out again
    runner.check_new_run_dir(empty)


def test_sigterm_while_a_resume_sets_up_stops_it_at_once(run, monkeypatch, capsys):
    """The runner's StopRequest serves the set-up too: a signal there stops it (exit 130), not after it."""
    make_envs, finished = runner.make_envs, []

    def slow_make_envs(session):
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(20):  # a long set-up (e.g. many environments) that a stop must interrupt
            time.sleep(0.25)
        finished.append(True)
        return make_envs(session)

    monkeypatch.setattr(runner, "make_envs", slow_make_envs)
    meta = (run / "meta.json").read_text()
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 130
    assert "stopped while setting up" in capsys.readouterr().err
    assert not finished
    assert (run / "meta.json").read_text() == meta  # the session that never started is not recorded


# -- tracebacks where a clear error is due ------------------------------------------------------------------------
def test_a_policy_json_without_obs_normalization_is_named(released):
    spec = json.loads((released / "policy.json").read_text())
    del spec["obs_normalization"]
    (released / "policy.json").write_text(json.dumps(spec))
    with pytest.raises(PolicyFormatError, match="no 'obs_normalization'"):
        load_exported(released)


def test_a_directory_as_policy_weights_is_named(released):
    (released / "policy.safetensors").unlink()
    (released / "policy.safetensors").mkdir()
    with pytest.raises(PolicyFormatError, match="is a directory, not a regular file"):
        load_exported(released)


def test_nested_policy_and_configuration_files_are_named(released, tmp_path, capsys):
    spec = (released / "policy.json").read_text()
    (released / "policy.json").write_text(spec.rstrip().rstrip("}") + ', "extra": ' + DEEP + "}")
    with pytest.raises(PolicyFormatError, match="policy.json' nests deeper than"):
        load_exported(released)
    config = tmp_path / "deep.yaml"
    config.write_text("gamma: " + DEEP + "\n")
    out = tmp_path / "run"
    assert cli.main(["train", TASK, "--config", str(config), "--out", str(out), "--no-progress"]) == 2
    assert "deep.yaml' nests deeper than" in capsys.readouterr().err and not out.exists()
    assert cli.main(["train", TASK, "--set", f"gamma={DEEP}", "--out", str(out), "--no-progress"]) == 2
    assert "--set gamma nests deeper than" in capsys.readouterr().err


def test_unknown_task_kwargs_in_a_runs_config_are_named(run, capsys):
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    (run / "config.yaml").write_text(yaml.safe_dump(dict(cfg, task_kwargs={"bogus": 1})))
    before = _snapshot(run)
    with pytest.raises(ValueError, match=r"config.yaml: task_kwargs: .*'bogus'"):
        evaluate(str(run), episodes=1)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "config.yaml': task_kwargs: " in capsys.readouterr().err
    assert _snapshot(run) == before


def test_a_configuration_naming_another_algorithm_than_its_checkpoint_is_named(run, capsys):
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    (run / "config.yaml").write_text(yaml.safe_dump(dict(cfg, algo="sac")))
    for f in (run / "best").glob("policy.*"):
        f.unlink()  # the pickled model is what is read then
    with pytest.raises(ValueError, match="model.zip holds a ddpg or td3 model, not a sac one"):
        policy_mod.load_run_model(run)
    assert cli.main(["train", "--resume", str(run), "--no-progress"]) == 2
    assert "model.zip holds a ddpg or td3 model, not a sac one" in capsys.readouterr().err


@pytest.mark.parametrize("kwarg, named", [("bogus=1", "'bogus'"), ("time_limit=abc", "'abc'")])
def test_a_bad_task_kwarg_is_named(kwarg, named, capsys):
    argv = ["evaluate", "--policy", "zero", "--task", TASK, "--episodes", "1", "--task-kwarg", kwarg]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "--task-kwarg" in err and named in err


def test_validate_checks_its_output_paths_before_computing(tmp_path, monkeypatch, capsys):
    from auv_mujoco import validation
    from auv_mujoco.validation import report

    computed = []
    monkeypatch.setattr(validation, "validation_table", lambda *a, **k: computed.append(1) or dict(passed=True))
    monkeypatch.setattr(report, "print_table", lambda table: None)
    out = tmp_path / "missing" / "folder" / "v.json"
    assert cli.main(["validate", "eca_a9", "--json", str(out)]) == 0  # a missing folder is made first
    assert json.loads(out.read_text()) == dict(passed=True)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    computed.clear()
    assert cli.main(["validate", "eca_a9", "--json", str(blocker / "v.json")]) == 2
    assert "--json" in capsys.readouterr().err and not computed  # refused before the manoeuvres


@pytest.mark.parametrize("key", ["task", "seed_start", "episodes", "policy"])
def test_compare_names_a_missing_key(key, tmp_path, capsys):
    good = dict(policy="pid", task=TASK, episodes=1, seed_start=0, per_episode=[], task_kwargs={},
                summary={"return": dict(mean=1.0, std=0.0, min=1.0, max=1.0), "success_rate": 1.0})
    paths = [tmp_path / "good.json", tmp_path / "bad.json"]
    paths[0].write_text(json.dumps(good))
    paths[1].write_text(json.dumps({k: v for k, v in good.items() if k != key}))
    assert cli.main(["compare", *map(str, paths)]) == 2
    assert f"bad.json' is not an evaluation (auv-mujoco evaluate --json): no '{key}'" in capsys.readouterr().err
    paths[1].write_text(json.dumps(dict(good, summary={"return": dict(mean=1.0)})))
    assert cli.main(["compare", *map(str, paths)]) == 2
    assert "summary 'return'" in capsys.readouterr().err
    assert cli.main(["compare", str(paths[0]), str(paths[0])]) == 0



# -- YAML aliases and the plots' reads ------------------------------------------------------------------------------
#: Nine levels of ten aliases each: 10**10 values once expanded ("billion laughs"), from a few hundred bytes of YAML.
BOMB = "[&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], " + ", ".join(
    f"&a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)) + "]"


def test_run_cli_fails_a_hang_at_its_timeout(run_cli, monkeypatch):
    """The guard the in-process command tests below rely on: a command that hangs raises, the alarm is cleared."""
    monkeypatch.setattr(cli, "main", lambda argv: time.sleep(60))
    started = time.monotonic()
    with pytest.raises(TimeoutError, match="auv-mujoco list still running"):
        run_cli("list", timeout=0.5)
    assert time.monotonic() - started < 30 and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_yaml_aliases_are_refused_in_task_kwargs_and_run_configurations(run, run_cli):
    proc = run_cli("evaluate", "--policy", "zero", "--task", TASK, "--episodes", "1", "--task-kwarg", f"bogus={BOMB}")
    assert proc.returncode == 2 and "--task-kwarg bogus uses a YAML anchor or alias" in proc.stderr, proc.stderr
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    cfg.pop("task_kwargs", None)
    (run / "config.yaml").write_text(yaml.safe_dump(cfg) + f"task_kwargs: {{time_limit: 5, bogus: {BOMB}}}\n")
    proc = run_cli("evaluate", str(run), "--episodes", "1")
    assert proc.returncode == 2 and "config.yaml' uses a YAML anchor or alias" in proc.stderr, proc.stderr


def _released_fifo(path: Path):
    """A FIFO at ``path`` and a writer that opens and closes it: code that opens it for reading gets an empty file
    instead of blocking forever (the test then fails on its message, not by hanging). Returns the release."""
    path.unlink(missing_ok=True)
    os.mkfifo(path)
    writer = threading.Thread(target=lambda: os.close(os.open(path, os.O_WRONLY)), daemon=True)
    writer.start()

    def release():
        reader = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # lets the writer's open return
        writer.join(60)
        os.close(reader)
    return release


def test_the_training_plots_read_the_runs_files_bounded(run, tmp_path, run_cli):
    from auv_mujoco.train import plots

    out = tmp_path / "plots"
    (run / "evaluations.json").write_text(DEEP)
    with pytest.raises(ValueError, match="evaluations.json' nests deeper than"):
        plots.training_curves(run, out)
    release = _released_fifo(run / "evaluations.json")
    try:
        with pytest.raises(ValueError, match="evaluations.json' is a FIFO, not a regular file"):
            plots.training_curves(run, out)
    finally:
        release()
    (run / "evaluations.json").unlink()
    monitor = next((run / "monitor").glob("*.monitor.csv"))
    release = _released_fifo(monitor)
    try:
        with pytest.raises(ValueError, match="monitor.csv' is a FIFO, not a regular file"):
            plots.monitor_episodes(run)
    finally:
        release()
    monitor.unlink()
    monitor.write_text('#{"t_start": 0}\nr,l,t\nabc,50,1.0\n')
    with pytest.raises(ValueError, match="monitor.csv' is not a monitor CSV"):
        plots.monitor_episodes(run)
    monitor.write_text('#{"t_start": 0}\nr,l,t\n-3.5,50,1.0\n')
    os.mkfifo(run / "evaluations.json")  # the command the review ran: no writer at all, it would block for ever
    proc = run_cli("evaluate", str(run), "--episodes", "1", "--plots", str(out))
    assert proc.returncode == 2 and "evaluations.json' is a FIFO, not a regular file" in proc.stderr, proc.stderr


@pytest.mark.parametrize("name", [".lock", "command.txt"])
def test_a_fifo_in_the_run_directory_is_refused_not_waited_on(run, name, run_cli):
    """The lock and the command log are opened without blocking: a FIFO there (no writer, no reader) is named."""
    (run / name).unlink(missing_ok=True)
    os.mkfifo(run / name)
    proc = run_cli("train", "--resume", run, "--timesteps", "200", "--no-progress")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert f"{name}' is a FIFO, not a regular file" in proc.stderr


@pytest.mark.parametrize("key, value, named", [("budget", 5, "budget must be a JSON object"),
                                               ("sessions", 5, "sessions must be a JSON array"),
                                               ("seed", -1, "seed -1: must be a non-negative integer")])
def test_a_wrongly_typed_run_record_is_named_before_the_set_up(run, monkeypatch, capsys, key, value, named):
    _no_set_up(monkeypatch)
    meta = json.loads((run / "meta.json").read_text())
    meta[key] = value
    (run / "meta.json").write_text(json.dumps(meta))
    kept = _snapshot(run)
    assert cli.main(["train", "--resume", str(run), "--timesteps", "200", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert named in err and "meta.json" in err and "--seed" not in err
    assert _snapshot(run) == kept
