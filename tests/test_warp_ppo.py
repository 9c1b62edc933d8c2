"""PPO (rsl_rl) on the MuJoCo Warp backend, Warp's CPU device: a run directory that trains, stops on time with a
checkpoint, resumes, evaluates, and refuses what it cannot do; the CLI's ``--backend warp``."""

import importlib.util
import json

import pytest

from auv_mujoco import cli

pytestmark = pytest.mark.skipif(importlib.util.find_spec("mujoco_warp") is None
                                or importlib.util.find_spec("rsl_rl") is None,
                                reason="MuJoCo Warp and rsl_rl are not installed: pip install -e '.[warp]'")
SHORT = {"time_limit": 2.0}  # 20 control steps: evaluations stay cheap


@pytest.fixture(autouse=True)
def quiet_warp():
    import warp

    warp.config.quiet = True


def test_train_stop_resume_evaluate(tmp_path):
    from auv_mujoco.train import warp_ppo

    out = tmp_path / "run"
    first = warp_ppo.train("seafloor_following/fast", out, num_envs=8, timesteps=8 * 32 * 2, seed=3,
                           task_kwargs=SHORT, validation_envs=4)
    assert first["iterations"] == 1 and first["episodes"] == 4 and 0.0 <= first["success_rate"] <= 1.0
    assert (out / "model_1.pt").is_file() and json.loads((out / "config.json").read_text())["task_kwargs"] == SHORT
    assert json.loads((out / "evaluation.json").read_text()) == first
    with pytest.raises(FileExistsError, match="pass resume=True"):
        warp_ppo.train("seafloor_following/fast", out, num_envs=8, timesteps=512)
    with pytest.raises(ValueError, match="not seafloor_following/paper"):
        warp_ppo.train("seafloor_following/paper", out, resume=True)
    again = warp_ppo.train("seafloor_following/fast", out, timesteps=8 * 32 * 4, resume=True, validation_envs=4)
    assert again["iterations"] == 3 and (out / "model_3.pt").is_file()
    result = warp_ppo.evaluate_run(out, episodes=3, seed=100)
    assert result["checkpoint"].endswith("model_3.pt") and result["episodes"] == 3
    assert result == warp_ppo.evaluate_run(out, episodes=3, seed=100)  # one machine, one seed: the same episodes


def test_a_time_limit_stops_after_one_iteration_with_a_checkpoint(tmp_path):
    from auv_mujoco.train import warp_ppo

    out = tmp_path / "run"
    result = warp_ppo.train("seafloor_following/fast", out, num_envs=4, timesteps=10**9, max_minutes=0.0,
                            task_kwargs=SHORT, validation_envs=2)
    assert result["iterations"] == 0 and (out / "model_0.pt").is_file()
    with pytest.raises(FileNotFoundError, match="no config.json"):
        warp_ppo.evaluate_run(tmp_path)


def test_cli_backend_warp(tmp_path, capsys):
    out = tmp_path / "cli"
    assert cli.main(["train", "seafloor_following/fast", "--backend", "warp", "--n-envs", "4", "--timesteps", "128",
                     "--out", str(out), "--set", "time_limit=2", "--set", "validation_envs=2"]) == 0
    assert (out / "model_0.pt").is_file()
    path = tmp_path / "eval.json"
    assert cli.main(["evaluate", str(out), "--backend", "warp", "--episodes", "2", "--json", str(path)]) == 0
    assert json.loads(path.read_text())["episodes"] == 2
    capsys.readouterr()
    assert cli.main(["train", "seafloor_following/fast", "--backend", "warp", "--algo", "ddpg", "--out",
                     str(tmp_path / "x")]) == 2
    assert "drop --algo" in capsys.readouterr().err
    assert cli.main(["evaluate", "--policy", "pid", "--backend", "warp"]) == 2
    assert "evaluates a warp run directory" in capsys.readouterr().err
    assert cli.main(["train", "seafloor_following/fast", "--backend", "warp", "--set", "sonar=1"]) == 2
    assert "--set sonar: --backend warp takes time_limit" in capsys.readouterr().err


def test_evaluate_serves_every_task():
    """The evaluation reads each task's success flag (the criterion fraction is seafloor following's only)."""
    import torch

    from auv_mujoco.train import warp_ppo

    def still(obs):
        return torch.zeros(obs["policy"].shape[0], 5)

    result = warp_ppo.evaluate(still, "eca_a9", "position", num_envs=2, seed=0, task_kwargs={"time_limit": 1.0})
    assert result["episodes"] == 2 and result["success_rate"] == 0.0 and "mean_criterion_fraction" not in result


def test_checkpoints_are_atomic_signed_and_refused_when_foreign(tmp_path, monkeypatch, capsys):
    """rsl_rl's checkpoints are pickles: each is written atomically and signed into the run's manifest, and one this
    machine did not write (here: signed under another key) is refused unless trusted; a corrupt config is named."""
    from auv_mujoco.train import trust, warp_ppo

    monkeypatch.setenv("AUV_MUJOCO_KEY_DIR", str(tmp_path / "key"))
    out = tmp_path / "run"
    warp_ppo.train("seafloor_following/fast", out, num_envs=4, timesteps=4 * 32, task_kwargs=SHORT,
                   validation_envs=2)
    manifest = trust.read_manifest(out)
    assert trust.verified(manifest) and set(manifest["files"]) == {"model_0.pt"}
    assert not list(out.glob(".*.tmp"))
    (out / ".model_7.pt.tmp").write_bytes(b"half a checkpoint")  # a kill mid-write: never the latest
    assert warp_ppo.evaluate_run(out, episodes=2)["checkpoint"].endswith("model_0.pt")
    monkeypatch.setenv("AUV_MUJOCO_KEY_DIR", str(tmp_path / "other-machine"))
    with pytest.raises(trust.UntrustedFileError, match="did not write"):
        warp_ppo.evaluate_run(out, episodes=2)
    with pytest.raises(trust.UntrustedFileError):
        warp_ppo.train("seafloor_following/fast", out, timesteps=4 * 32 * 2, resume=True, validation_envs=2)
    assert cli.main(["evaluate", str(out), "--backend", "warp", "--episodes", "2"]) == 2
    assert "did not write" in capsys.readouterr().err
    assert warp_ppo.evaluate_run(out, episodes=2, trust_files=True)["episodes"] == 2
    (out / "config.json").write_text("{not json")
    with pytest.raises(ValueError, match="config.json cannot be read"):
        warp_ppo.evaluate_run(out, episodes=2)
