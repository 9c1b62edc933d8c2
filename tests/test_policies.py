"""Released policies by name (:mod:`auv_mujoco.policies`): the catalog, the names every command takes, and the errors
that list them."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from auv_mujoco import policies
from auv_mujoco.train import policy as policy_mod
from auv_mujoco.train.evaluate import evaluate

ROOT = Path(__file__).resolve().parents[1]
RELEASED = ROOT / "experiments" / "policies"


def test_the_catalog_is_every_released_folder():
    on_disk = sorted(p.name for p in RELEASED.iterdir() if (p / "policy.json").is_file())
    assert policies.names() == on_disk and len(on_disk) >= 18
    assert policies.folder().resolve() == RELEASED.resolve()
    for name in on_disk:
        assert policies.path(name) == policies.folder() / name
        info = policies.info(name)
        assert info["task"] and info["algo"] in ("ddpg", "td3", "sac", "ppo"), info
        assert info["episodes"] >= 10 and info["seed_start"] >= 100_000, info  # held-out seeds, not training ones


@pytest.mark.parametrize("bad", ["paper001-ddpg-nonexistent-s9", "paper999-x", "../experiments", "", None, 3])
def test_an_unknown_name_is_refused_listing_the_released_ones(bad):
    with pytest.raises(ValueError, match="paper002-ppo-s0"):
        policies.path(bad)


def test_a_local_path_of_a_release_s_name_takes_precedence(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert policies.resolve("paper002-ppo-s0") == policies.folder() / "paper002-ppo-s0"
    (tmp_path / "paper002-ppo-s0").mkdir()  # the user's own folder of that name: theirs is meant
    assert policies.resolve("paper002-ppo-s0") == "paper002-ppo-s0"
    with pytest.raises(ValueError, match="neither a run directory"):
        policy_mod.source_kind("paper002-ppo-s0")


def test_source_errors_list_the_names():
    with pytest.raises(ValueError, match="released policy's name: ") as err:
        policy_mod.source_kind("no-such-run")
    listed = str(err.value).split("released policy's name: ", 1)[1].split(", ")
    assert listed == sorted(policies.names()) and {"paper000-ddpg-position-s0", "paper002-ppo-s0"} <= set(listed)
    with pytest.raises(ValueError, match="no released policy named 'paper002-ppo-s7'"):
        policy_mod.source_kind("paper002-ppo-s7")


def test_a_name_evaluates_as_its_folder():
    kwargs = dict(episodes=1, seed_start=400_000, task_kwargs={"time_limit": 3.0})
    by_name = evaluate("paper002-ppo-s0", **kwargs)
    by_folder = evaluate(str(RELEASED / "paper002-ppo-s0"), **kwargs)
    assert by_name["task"] == by_folder["task"] == "obstacle_course/paper"
    assert by_name["per_episode"] == by_folder["per_episode"]


def test_load_gives_the_exported_actor():
    actor = policies.load("paper001-ddpg-100-50-25-fast-s3")
    import numpy as np

    assert np.asarray(actor.predict(np.zeros(actor.observation_shape))).shape == actor.action_shape


def test_a_release_s_own_evaluation_is_its_policy_s_not_a_baseline_s():
    f = policies.evaluation("paper002-ppo-s0")
    doc = json.loads(f.read_text())
    assert doc["policy"] != "pid" and not doc.get("task_kwargs") and doc["episodes"] == 100
    with pytest.raises(ValueError, match="no evaluation"):
        policies.evaluation(Path(__file__).parent)


def test_a_corrected_task_s_release_evaluates_on_its_own_task_arguments(tmp_path):
    """A release trained on a corrected task (its configuration's ``task_kwargs``) has its own evaluation under those
    arguments; one under other arguments is a robustness row, not its own."""
    import shutil

    import yaml

    rel = Path(shutil.copytree(RELEASED / "paper002-ppo-s0", tmp_path / "rel"))
    cfg = yaml.safe_load((rel / "config.yaml").read_text())
    (rel / "config.yaml").write_text(yaml.safe_dump({**cfg, "task_kwargs": {"corrections": ["fin_range"]}}))
    assert pytest.raises(ValueError, policies.evaluation, rel).match("no evaluation")  # its files are uncorrected
    own = json.loads((rel / "eval_ppo_300000_100.json").read_text())
    own["task_kwargs"], own["episodes"] = {"corrections": ["fin_range"]}, 7
    (rel / "eval_ppo_own_7.json").write_text(json.dumps(own))
    assert policies.evaluation(rel) == rel / "eval_ppo_own_7.json"


def test_the_command_lists_and_compares_by_name():
    run = [sys.executable, "-m", "auv_mujoco.cli"]
    out = subprocess.run([*run, "policies", "--json"], capture_output=True, text=True, cwd=ROOT, check=True)
    assert [r["name"] for r in json.loads(out.stdout)] == policies.names()
    out = subprocess.run([*run, "compare", "paper001-ddpg-100-50-25-fast-s3", "paper001-ddpg-64-64-s0"],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "paper001_criterion_fraction" in out.stdout
    out = subprocess.run([*run, "evaluate", "paper001-ddpg-nope-s0", "--episodes", "1"], capture_output=True,
                         text=True, cwd=ROOT)
    assert out.returncode == 2 and "paper001-ddpg-100-50-25-fast-s3" in out.stderr, out.stderr


@pytest.mark.parametrize("damage", [
    ("meta.json", "{not json"), ("meta.json", "[1, 2]"), ("config.yaml", "- a list\n"), ("README.md", b"\xff\xfe\xfa")])
def test_a_damaged_release_is_named_and_the_others_still_listed(damage, tmp_path, monkeypatch, capsys):
    import shutil

    from auv_mujoco import cli

    good, bad = "paper001-ddpg-64-64-s0", "paper001-ddpg-400-300-s0"
    for name in (good, bad):
        shutil.copytree(RELEASED / name, tmp_path / name)
    file, content = damage
    target = tmp_path / bad / file
    target.write_bytes(content) if isinstance(content, bytes) else target.write_text(content)
    monkeypatch.setattr(policies, "folder", lambda: tmp_path)
    for flags in (["--json"], []):
        assert cli.main(["policies", *flags]) == 1
        out, err = capsys.readouterr()
        assert good in out and bad not in out
        assert f"release {bad} is damaged" in err and file in err and "Traceback" not in err
    assert policies.names() == sorted([good, bad])  # nothing was removed
