"""``auv-mujoco reproduce paper001 --quick``: the whole pipeline (sweep, PID row, Table 2, Figures 7-8, page)."""

import json
from pathlib import Path

import pytest

from auv_mujoco import cli


def test_reproduce_paper001_quick_writes_the_results_page(tmp_path):
    out, docs = tmp_path / "paper001", tmp_path / "docs"
    assert cli.main(["reproduce", "paper001", "--quick", "--out", str(out), "--docs", str(docs)]) == 0
    lines = json.loads((out / "table2.json").read_text())
    assert [ln["policy"] for ln in lines] == ["DDPG 64-64", "DDPG 100-50-25", "DDPG 256-256", "DDPG 400-300",
                                              "PID (altitude/pitch cascade)"]
    for ln in lines:
        assert ln["altitude_error_mse"]["mean"] >= 0 and ln["stern_planes_mse_to_smooth"] is not None
    assert lines[-1]["paper001_criterion_fraction"]["mean"] > 0.5  # PID holds the band for most of a 120 s episode
    page = (out / "paper001.md").read_text()
    assert "| DDPG 100-50-25 |" in page and "| 100-50-25 | 0.021 | 0.02 | 0.001 |" in page
    for name in ("paper001.md", "paper001_figure7.png", "paper001_figure8.png"):
        assert (docs / name).stat().st_size > 1000, name
    # every trial is released, and its line in the per-trial table names the folder
    assert sorted(p.name for p in (out / "policies").iterdir()) == sorted(
        f"paper001-ddpg-{a}-s0" for a in ("64-64", "400-300", "256-256", "100-50-25"))
    assert "| 64-64 seed 0 |" in page and "`experiments/policies/paper001-ddpg-64-64-s0` |" in page
    _check_release(out / "sweep" / "trials" / "arch=64-64_s0", out / "policies" / "paper001-ddpg-64-64-s0",
                   "eval_ddpg_100000_1.json")
    # Re-running continues: every trial is finished, nothing is trained again.
    assert cli.main(["reproduce", "paper001", "--quick", "--out", str(out)]) == 0


def test_reproduce_paper002_quick_writes_the_results_page(tmp_path):
    out = tmp_path / "paper002"
    assert cli.main(["reproduce", "paper002", "--quick", "--out", str(out)]) == 0
    rows = json.loads((out / "table.json").read_text())
    assert [(r["policy"].split()[0], r["courses"]) for r in rows] == [("PPO", 1), ("PPO", 2), ("PID", 1), ("PID", 2)]
    pid = [r for r in rows if r["policy"].startswith("PID")]
    assert all(r["success_rate"] == 1.0 and r["collision_rate"] == 0.0 for r in pid)  # PID reaches these targets
    page = (out / "paper002.md").read_text()
    assert "95%" in page and "| PPO | 2 |" in page
    for name in ("paper002_training.png", "paper002_fig8.png", "paper002_fig9.png"):
        assert (out / name).stat().st_size > 1000, name
    _check_release(out / "ppo", out / "policies" / "paper002-ppo-s0", "eval_ppo_300000_2.json")
    # the obstacle course signals success: training ranked its checkpoints by it
    assert all("success_rate" in e for e in json.loads((out / "ppo" / "evaluations.json").read_text()))


def test_reproduce_paper000_quick_writes_the_results_page(tmp_path):
    out = tmp_path / "paper000"
    assert cli.main(["reproduce", "paper000", "--quick", "--out", str(out)]) == 0
    lines = json.loads((out / "table.json").read_text())
    assert [(ln["task"], ln["policy"]) for ln in lines] == [(t, p) for t in ("eca_a9/posture", "eca_a9/position",
                                                                          "eca_a9/trajectory") for p in ("DDPG", "PID")]
    pid = {ln["task"]: ln for ln in lines if ln["policy"] == "PID"}
    assert pid["eca_a9/position"]["success_rate"] == 1.0 and pid["eca_a9/trajectory"]["path_error_mean_abs"] < 1.0
    page = (out / "paper000.md").read_text()
    assert "## `eca_a9/trajectory`" in page and "| PID |" in page
    for name in ("paper000_posture.png", "paper000_position.png", "paper000_trajectory.png"):
        assert (out / name).stat().st_size > 1000, name
    _check_release(out / "position", out / "policies" / "paper000-ddpg-position-s0", "eval_ddpg_400000_1.json")


def _check_release(run_dir, rel, eval_file):
    """A released folder: under 1 MB, acts exactly as the run's best model, and `evaluate` on it gives the
    evaluation stored next to it."""
    import numpy as np

    from auv_mujoco.experiments.release import MAX_MODEL_BYTES
    from auv_mujoco.train.evaluate import evaluate
    from auv_mujoco.train.runner import ALGO_CLASSES

    assert (rel / "best" / "best_model.zip").stat().st_size <= MAX_MODEL_BYTES
    saved = json.loads((rel / eval_file).read_text())
    assert f"auv-mujoco evaluate experiments/policies/{rel.name} --episodes {saved['episodes']}" in \
        (rel / "README.md").read_text()
    algo = ALGO_CLASSES[json.loads((run_dir / "meta.json").read_text())["algo"]]
    a, b = algo.load(run_dir / "best" / "best_model.zip"), algo.load(rel / "best" / "best_model.zip")
    x = np.random.default_rng(0).normal(size=(64, *a.observation_space.shape)).astype(np.float32)
    assert np.array_equal(a.predict(x, deterministic=True)[0], b.predict(x, deterministic=True)[0])
    again = evaluate(str(rel), episodes=saved["episodes"], seed_start=saved["seed_start"],
                     task_kwargs=saved["task_kwargs"])
    assert json.loads(json.dumps(again["per_episode"], default=float)) == saved["per_episode"]


def test_released_paper001_policy_still_meets_the_criterion():
    """The released DDPG policy (trained to the criterion, see its README) on a held-out seed: a change to the
    hydrodynamics or the task that breaks it shows here."""
    from pathlib import Path

    from auv_mujoco.train.evaluate import evaluate

    policy = Path(__file__).resolve().parents[1] / "experiments" / "policies" / "paper001-ddpg-100-50-25-fast-s3"
    res = evaluate(str(policy), episodes=1, seed_start=100_000)
    ep = res["per_episode"][0]
    assert res["task"] == "seafloor_following/fast" and ep["success"] and not ep["crash"]
    assert ep["paper001_criterion_fraction"] == 1.0 and ep["altitude_error_mse"] < 0.05


def test_reproduce_max_minutes_is_checked():
    import pytest

    with pytest.raises(SystemExit, match="budget.max_minutes in experiments/sweeps"):
        cli.main(["reproduce", "paper001", "--max-minutes", "10"])
    with pytest.raises(SystemExit, match="--max-minutes must be positive, got 0"):
        cli.main(["reproduce", "paper000", "--max-minutes", "0"])
    with pytest.raises(SystemExit, match="--workers must be at least 1, got 0"):
        cli.main(["reproduce", "paper002", "--workers", "0"])


def test_start_records_the_budget_and_the_command(tmp_path):
    from auv_mujoco.experiments import common

    out, plan = common.start(tmp_path / "r", {"timesteps": 10, "max_minutes": 55.0}, "paper000", False, 24)
    assert out.is_dir() and plan["max_minutes"] == 24.0
    assert plan["command"] == "auv-mujoco reproduce paper000 --max-minutes 24"
    _, plan = common.start(tmp_path / "r", {"timesteps": 10, "max_minutes": 55.0}, "paper002", True)
    assert plan["max_minutes"] == 55.0 and plan["command"] == "auv-mujoco reproduce paper002 --quick"


def test_evaluate_all_in_processes_matches_one_process(tmp_path):
    """The pool gives each job the result a single ``evaluate`` call gives, in the order the jobs were given."""
    from auv_mujoco.experiments import common

    jobs = {name: dict(policy="pid", task="eca_a9/posture", episodes=n, seed_start=s, task_kwargs={"time_limit": 5})
            for name, n, s in (("one", 1, 500), ("two", 2, 600))}
    pooled = common.evaluate_all(jobs, workers=2)
    alone = common.evaluate_all(jobs, workers=1)
    assert list(pooled) == list(alone) == ["one", "two"]
    for k in jobs:
        assert pooled[k]["per_episode"] == alone[k]["per_episode"]
        assert pooled[k]["task_kwargs"] == {"time_limit": 5}
        assert all(e["length"] == 50 for e in pooled[k]["per_episode"])  # 5 s at the 0.1 s control step


def test_published_page_keeps_its_discussion(tmp_path):
    from auv_mujoco.experiments import common

    page, docs = tmp_path / "p.md", tmp_path / "docs"
    page.write_text("# Results\n\n| a | 1 |\n\n## How this was made\n\n```\ncmd\n```\n")
    common.copy_to(docs, [page])
    assert (docs / "p.md").read_text() == page.read_text()
    (docs / "p.md").write_text((docs / "p.md").read_text() + "\n## Discussion\n\nWhy 1 and not 2.\n")
    page.write_text(page.read_text().replace("| a | 1 |", "| a | 3 |"))
    common.copy_to(docs, [page])
    text = (docs / "p.md").read_text()
    assert "| a | 3 |" in text and text.count("## Discussion") == 1 and "Why 1 and not 2." in text
    assert text.index("## Discussion") < text.index("## How this was made")
    common.copy_to(docs, [page])  # the discussion, now before "How this was made", is kept once
    assert (docs / "p.md").read_text() == text


POLICIES = Path(__file__).resolve().parents[1] / "experiments" / "policies"
# paper001's sweep: seed 0 of each architecture (a 600 s episode each; the other seeds are evaluated the same way)
RELEASED = sorted(p.parent for pattern in ("paper00[02]-*/README.md", "paper001-ddpg-*-s0/README.md")
                  for p in POLICIES.glob(pattern))


@pytest.mark.parametrize("rel", RELEASED, ids=[p.name for p in RELEASED])
def test_released_policy_reproduces_its_first_evaluated_episode(rel):
    """The first episode of each released policy's stored evaluation, re-run: a change to the hydrodynamics, the
    tasks or the policy loading that would move its table row shows here (the whole row: the README's command)."""
    from auv_mujoco.train.evaluate import evaluate

    algo = json.loads((rel / "meta.json").read_text())["algo"]
    saved = json.loads(next(rel.glob(f"eval_{algo}_*.json")).read_text())
    again = evaluate(str(rel), episodes=1, seed_start=saved["seed_start"], task_kwargs=saved["task_kwargs"])
    assert json.loads(json.dumps(again["per_episode"], default=float))[0] == saved["per_episode"][0]
