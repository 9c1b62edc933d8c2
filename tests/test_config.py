"""Configuration values parse as a user writes them and are checked before anything starts or is written."""

import pytest
import yaml

from auv_mujoco import cli
from auv_mujoco.train import config, sweep, yamlio

TASK = "seafloor_following/fast"


@pytest.mark.parametrize("text, value", [
    ("1e-3", 1e-3), ("1E5", 1e5), ("-2e+4", -2e4), (".5", 0.5), ("5.", 5.0), ("1.0e-3", 1e-3), ("3", 3),
    ("1_000", 1000), ("true", True), ("abc", "abc"), ("1e", "1e")])
def test_numbers_in_every_notation_are_numbers(text, value):
    assert yamlio.loads(text) == value and type(yamlio.loads(text)) is type(value)


def test_exponent_notation_parses_in_set_in_config_files_and_in_sweep_grids(tmp_path):
    assert config.resolve("ddpg", TASK, overrides=["learning_rate=1e-3"])["learning_rate"] == 1e-3
    f = tmp_path / "mine.yml"
    f.write_text("learning_rate: 1e-3\ncritic_learning_rate: 2E-4\nbuffer_size: 1000\nnoise: {type: normal, "
                 "sigma: 5e-2}\n")
    c = config.resolve("ddpg", TASK, str(f))
    assert (c["learning_rate"], c["critic_learning_rate"], c["noise"]["sigma"]) == (1e-3, 2e-4, 5e-2)
    path = tmp_path / "sweep.yaml"
    path.write_text(f"name: lr\ntask: {TASK}\nalgo: ddpg\ngrid: {{learning_rate: [1e-3, 1e-4]}}\nseeds: [0]\n"
                    f"budget: {{timesteps: 100}}\nevaluation: {{episodes: 1, seed_start: 100000}}\n")
    s = sweep.load_sweep(path)
    assert [t.spec["overrides"] for t in s.trials] == [["learning_rate=0.001"], ["learning_rate=0.0001"]]
    assert config.resolve("ddpg", TASK, overrides=s.trials[1].spec["overrides"])["learning_rate"] == 1e-4


@pytest.mark.parametrize("override, message", [
    ("gamma=5", r"'gamma' = 5: must be a number in \[0, 1\]"),
    ("eval_freq=0", r"'eval_freq' = 0: must be an integer >= 1"),
    ("checkpoint_freq=0", r"'checkpoint_freq' = 0: must be an integer >= 1"),
    ("checkpoint_seconds=-1", r"'checkpoint_seconds' = -1: must be a number > 0"),
    ("learning_rate=-1e-3", r"'learning_rate' = -0.001: must be a number > 0"),
    ("learning_rate=fast", r"'learning_rate' = 'fast': must be a number > 0"),
    ("batch_size=1.5", r"'batch_size' = 1.5: must be an integer >= 1"),
    ("buffer_size=true", r"'buffer_size' = True: must be an integer >= 1"),
    ("tau=0", r"'tau' = 0: must be a number in \(0, 1\]"),
    ("n_timesteps=0", r"'n_timesteps' = 0: must be an integer >= 1"),
    ("eval_episodes=.nan", r"'eval_episodes' = nan"),
    ("eval_seed_start=-1", r"'eval_seed_start' = -1: must be an integer >= 0"),
    ("eval_seed_start=1.5", r"'eval_seed_start' = 1.5: must be an integer >= 0"),
    ("weight_decay=-1", r"'weight_decay' = -1"),
    ("stop_on_success=maybe", r"'stop_on_success' = 'maybe': must be one of True, False"),
    ("noise.sigma=-0.1", r"'noise.sigma' = -0.1"),
    ("noise.decay=1", r"'noise.decay' = 1: must be a number in \[0, 1\)"),
    ("noise={type: normal, sigma: 0.1, sigma_min: 0.5}", "sigma_min = 0.5 exceeds noise.sigma"),
    ("task_kwargs.bogus=1", "task_kwargs: .*bogus"),
    ("task_kwargs=3", "task_kwargs must be a mapping"),
    ("normalize=sometimes", "bad normalize setting"),
    ("learning_rate", "--set expects key=value"),
    ("=3", "--set expects key=value"),
    ("gamma=[1,", "--set gamma is not valid YAML"),
])
def test_every_key_is_checked_for_type_and_range(override, message):
    with pytest.raises(ValueError, match=message):
        config.resolve("ddpg", TASK, overrides=[override])


def test_ppo_and_sac_specific_values():
    with pytest.raises(ValueError, match="PPO needs at least 2"):
        config.resolve("ppo", TASK, overrides=["batch_size=1"])
    with pytest.raises(ValueError, match=r"'gae_lambda' = 2"):
        config.resolve("ppo", TASK, overrides=["gae_lambda=2"])
    assert config.resolve("sac", TASK, overrides=["ent_coef=auto_0.1"])["ent_coef"] == "auto_0.1"
    with pytest.raises(ValueError, match=r"'ent_coef' = 'automatic'"):
        config.resolve("sac", TASK, overrides=["ent_coef=automatic"])


def test_malformed_configuration_files_are_named(tmp_path):
    bad = tmp_path / "bad.yml"
    bad.write_text("learning_rate: [1e-3\n")
    with pytest.raises(ValueError, match=f"configuration file '{bad}' is not valid YAML"):
        config.resolve("ddpg", TASK, str(bad))
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="must be a mapping"):
        config.resolve("ddpg", TASK, str(bad))
    sweep_file = tmp_path / "s.yaml"
    sweep_file.write_text("task: [seafloor\n")
    with pytest.raises(ValueError, match=f"sweep file '{sweep_file}' is not valid YAML"):
        sweep.load_sweep(sweep_file)


@pytest.mark.parametrize("argv, message", [
    (["train", TASK, "--timesteps", "0"], "--timesteps 0: must be an integer >= 1"),
    (["train", TASK, "--timesteps", "-5"], "--timesteps -5: must be an integer >= 1"),
    (["train", TASK, "--n-envs", "0"], "--n-envs 0: must be an integer >= 1"),
    (["train", TASK, "--max-minutes", "0"], "--max-minutes 0.0: must be a number > 0"),
    (["train", TASK, "--max-minutes", "5", "--min-timesteps", "0"], "--min-timesteps 0: must be an integer >= 1"),
    (["train", TASK, "--min-timesteps", "500"], "--min-timesteps sets when --max-minutes may stop a run"),
    (["train", TASK, "--max-minutes", "5", "--min-timesteps", "900", "--timesteps", "800"],
     "--min-timesteps 900 exceeds --timesteps 800"),
    (["train", TASK, "--max-minutes", "5", "--min-timesteps", "90000"], "--min-timesteps 90000 exceeds --timesteps "
                                                                        "60000"),  # the configuration's budget
    (["train", TASK, "--backend", "warp", "--max-minutes", "5", "--min-timesteps", "9"],
     "--min-timesteps is a rule of the CPU runner"),
    (["train", TASK, "--seed", "-1"], "--seed -1: must be an integer >= 0"),
    (["train", TASK, "--set", "gamma=5"], "'gamma' = 5"),
    (["evaluate", "--policy", "pid", "--task", TASK, "--episodes", "0"], "--episodes 0: must be at least 1"),
    (["evaluate", "--policy", "pid", "--task", TASK, "--seed-start", "-3"], "--seed-start -3"),
])
def test_bad_values_on_the_command_line_fail_before_anything_is_written(argv, message, tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no runs/ directory, no file


def test_output_paths_are_checked_before_any_episode(tmp_path, capsys, monkeypatch):
    from auv_mujoco.train import evaluate

    def no_episode(*args, **kwargs):
        raise AssertionError("an episode ran before the output path was checked")

    monkeypatch.setattr(evaluate, "run_episode", no_episode)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    base = ["evaluate", "--policy", "pid", "--task", TASK]
    for extra, message in ((["--json", str(blocker / "x.json")], "cannot create its folder"),
                           (["--json", str(tmp_path)], "is a directory, not a file"),
                           (["--plots", str(blocker)], "is a file, not a directory")):
        assert cli.main(base + extra) == 2
        assert message in capsys.readouterr().err
    # a missing folder is created (nothing is lost), before the episodes
    monkeypatch.undo()
    assert cli.main(base + ["--episodes", "1", "--json", str(tmp_path / "new" / "x.json")]) == 0
    assert (tmp_path / "new" / "x.json").stat().st_size > 100


def test_sweep_metric_that_no_evaluation_produces_is_an_error(tmp_path):
    spec = dict(name="m", task=TASK, algo="ddpg", seeds=[0], budget={"timesteps": 100},
                evaluation={"episodes": 1, "seed_start": 100_000}, metric="altitude_mse")
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(ValueError, match=r"metric\(s\) \['altitude_mse'\] are not produced by evaluating "
                                         r"seafloor_following/fast; available: .*altitude_error_mse"):
        sweep.load_sweep(path)
    path.write_text(yaml.safe_dump(dict(spec, metric="return", report={"metrics": ["succes_rate"]})))
    with pytest.raises(ValueError, match=r"\['succes_rate'\]"):
        sweep.load_sweep(path)
    path.write_text(yaml.safe_dump(dict(spec, metric="paper001_criterion_fraction")))
    assert sweep.load_sweep(path).metric == "paper001_criterion_fraction"


@pytest.mark.parametrize("command", [["train"], ["evaluate", "--policy", "pid", "--episodes", "1", "--task"],
                                     ["render", "--policy", "pid", "--seconds", "0.1", "--task"]])
def test_every_command_names_tasks_the_same_way(command, tmp_path, capsys):
    """A bare domain means its first task everywhere (as dm_control's suite lists them); a bad name gets the same
    message from every command."""
    from auv_mujoco.tasks import resolve

    assert resolve("seafloor_following") == ("seafloor_following", "paper")
    assert resolve("auv_mujoco/Posture-v0") == ("eca_a9", "posture")
    out = ["--out", str(tmp_path / ("v.gif" if command[0] == "render" else "run"))]
    assert cli.main(command + ["seafloor_fallowing"] + (out if command[0] != "evaluate" else [])) == 2
    assert "unknown task 'seafloor_fallowing'; valid tasks: seafloor_following/paper" in capsys.readouterr().err
    if command[0] == "train":
        out += ["--timesteps", "20", "--set", "learning_starts=10", "--set", "task_kwargs.time_limit=2",
                "--set", "eval_episodes=1", "--no-progress"]
    elif command[0] == "evaluate":
        out = []
    assert cli.main(command + ["seafloor_following"] + out) == 0


def test_an_out_that_is_a_file_or_cannot_be_created_is_refused(tmp_path, capsys):
    from auv_mujoco.experiments.paper001 import SWEEP_FILE

    blocker = tmp_path / "file"
    blocker.write_text("keep me")
    for argv in (["train", TASK, "--out", str(blocker)], ["train", TASK, "--out", str(blocker / "run")],
                 ["sweep", str(SWEEP_FILE), "--quick", "--out", str(blocker)],
                 ["sweep", str(SWEEP_FILE), "--quick", "--out", str(blocker / "sweep")],
                 ["reproduce", "paper000", "--quick", "--out", str(blocker / "r")],
                 ["evaluate", "--policy", "pid", "--task", TASK, "--plots", str(blocker / "plots")]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert f"'{blocker}" in err and "Traceback" not in err, err
    assert blocker.read_text() == "keep me" and sorted(p.name for p in tmp_path.iterdir()) == ["file"]
