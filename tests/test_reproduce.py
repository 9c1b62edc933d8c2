"""``auv-mujoco reproduce paper001 --quick``: the whole pipeline (sweep, PID row, Table 2, Figures 7-8, page)."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from auv_mujoco import cli


@pytest.mark.heavy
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
        [f"paper001-ddpg-{a}-s0" for a in ("64-64", "400-300", "256-256", "100-50-25")]
        + ["paper001-ddpg-mss-400-300-s0"])
    # the MSS form: its sweep's trial, PID on its task, and the study's best architecture checked against it
    mss = page.split("## The MSS form at the paper's 1 s step", 1)[1].split("\n## ", 1)[0]
    assert "`seafloor_following/paper_mss`" in mss and "none (no seed of the study reached the criterion)" in mss
    assert "| 400-300 seed 0 | not reached in 300 |" in mss and "| PID |" in mss
    assert "`experiments/policies/paper001-ddpg-mss-400-300-s0` |" in mss
    pid_mss = json.loads((out / "pid_mss.json").read_text())
    assert pid_mss["task"] == "seafloor_following/paper_mss"
    record = json.loads((docs / "paper001_trials.json").read_text())  # what the published page's test reads
    assert len(record["study"]["rows"]) == 4 and len(record["mss"]["rows"]) == 1
    assert record["mss"]["pid"] == pid_mss["summary"] and record["study"]["budget"] == 300
    assert "| 64-64 seed 0 | not reached in 300 |" in page and "`experiments/policies/paper001-ddpg-64-64-s0` |" in page
    assert "| DDPG 64-64 | 1 | 0 of 1 | – |" in page and "none (no seed reached the criterion)" in page
    _check_release(out / "sweep" / "trials" / "arch=64-64_s0", out / "policies" / "paper001-ddpg-64-64-s0",
                   "eval_ddpg_100000_1.json")
    check_paper001_table2(page, json.loads((out / "paper001_table2.json").read_text()),
                          {p.name: json.loads(next(p.glob("table2_*.json")).read_text())
                           for p in (out / "policies").iterdir() if "-mss-" not in p.name})
    # Re-running continues: the sweep it runs finds every trial finished and trains nothing again.
    from auv_mujoco.experiments.paper001 import SWEEP_FILE
    from auv_mujoco.train.sweep import run_sweep

    again = run_sweep(SWEEP_FILE, out=out / "sweep", quick=True, quiet=True)
    assert (again["ran"], again["skipped"]) == (0, 4)


def test_steps_to_the_criterion_and_the_best_architecture_are_read_from_the_run(tmp_path):
    """A trial reached the criterion at its first evaluation with every episode a success; its training clock is
    its last checkpoint's (resumes included); the best architecture has the most seeds at the criterion, then the
    fewest median steps."""
    from auv_mujoco.experiments import paper001

    evals = {"a": [dict(timesteps=6000, success_rate=0.5), dict(timesteps=12000, success_rate=1.0)],
             "b": [dict(timesteps=6000, success_rate=0.9)], "c": []}
    for name, ev in evals.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "evaluations.json").write_text(json.dumps(ev))
    progress = [paper001.trial_progress(tmp_path / n) for n in evals]
    assert [p["criterion_steps"] for p in progress] == [12000, None, None]
    assert paper001.trial_progress(tmp_path / "missing") == dict(criterion_steps=None, training_min=None)
    out = tmp_path / "run"
    assert cli.main(["train", "seafloor_following/fast", "--timesteps", "40", "--no-progress", "--out", str(out),
                     "--set", "learning_starts=20", "--set", "task_kwargs.time_limit=2"]) == 0
    assert cli.main(["train", "--resume", str(out), "--timesteps", "60", "--no-progress"]) == 0
    from auv_mujoco.train.rundir import RunDir

    clock = paper001.trial_progress(out)["training_min"]
    assert clock == RunDir(out).checkpoint_state()["elapsed_s"] / 60 and clock > 0
    rows = [dict(trial_id=f"{arch}_s{seed}", setting={"arch": arch}, seed=seed, status="ok", timesteps=1,
                 wall_s=60.0, metrics={}) for arch in ("64-64", "400-300", "8-8") for seed in (0, 1)]
    steps = {"64-64_s0": 90_000, "64-64_s1": 150_000, "400-300_s0": 144_000, "400-300_s1": 174_000, "8-8_s0": 30_000}
    lines = paper001.table(rows, {}, {r["trial_id"]: dict(criterion_steps=steps.get(r["trial_id"]), training_min=2.0)
                                      for r in rows})
    assert [(ln["arch"], ln["at_criterion"], ln["criterion_steps_median"]) for ln in lines[:3]] == [
        ("8-8", 1, 30_000.0), ("64-64", 2, 120_000.0), ("400-300", 2, 159_000.0)]
    assert lines[0]["training_min"] == dict(mean=2.0, std=0.0, n=2)
    assert paper001.best_architecture(lines) == "64-64"  # two seeds, at fewer median steps than 400-300
    none = {r["trial_id"]: dict(criterion_steps=None, training_min=None) for r in rows}
    assert paper001.best_architecture(paper001.table(rows, {}, none)) is None


def check_paper001_table2(page: str, data: dict, releases: dict) -> None:
    """The page's Table 2 section shows ``data`` (paper001_table2.json), whose trial means are the per-episode
    records stored beside each release (``releases``: folder name -> its table2 file)."""
    import numpy as np

    from auv_mujoco.experiments import paper001_table2 as t2

    assert "## Table 2, measured as the paper measures it" in page
    for name, (arch, seed) in ((n, (n.split("-ddpg-")[1].rsplit("-s", 1))) for n in releases):
        stored = data["trials"][f"{arch} seed {seed}"]["summary"]
        for key, _ in t2.COLUMNS:
            per_episode = [e[key] for e in releases[name]["per_episode"]]
            assert stored[key]["mean"] == pytest.approx(np.mean(per_episode), rel=1e-12), (name, key)
    for ln in data["lines"]:
        cells = [t2._ms(ln[key]) for key, _ in t2.COLUMNS]
        assert f"| {ln['arch']} | {ln['seeds']} | " + " | ".join(cells) + " |" in page
        seeds = sorted(int(k.rsplit(" seed ", 1)[1]) for k in data["trials"] if k.startswith(f"{ln['arch']} seed "))
        assert len(seeds) == ln["seeds"]
        for key, _ in t2.COLUMNS:
            trials = [data["trials"][f"{ln['arch']} seed {s}"]["summary"][key]["mean"] for s in seeds]
            assert ln[key]["per_seed"] == pytest.approx(trials, rel=1e-12)
    pid = data["pid"]["summary"]
    assert "| PID | | " + " | ".join(f"{pid[k]['mean']:.3g} ± {pid[k]['std']:.2g}" for k, _ in t2.COLUMNS) in page
    test = data["oscillation_test"]
    assert f"p = {test['p_one_sided']:.3g} over {test['relabellings']} relabellings" in page


def check_paper002_page(page: str, table: dict, policies: Path) -> None:
    """Every row of the page's table is a row of ``table`` (paper002.json), and each row's numbers are the summary
    of the evaluation file it names in its release (under ``policies``); the validation table is the record's."""
    from auv_mujoco.experiments import paper002

    rows = table["rows"]
    lines = [ln for ln in page.splitlines() if ln.startswith("| PPO (") or ln.startswith("| PID (")]
    assert len(lines) == len(rows)
    for ln, r in zip(lines, rows):
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert cells[:3] == [r["policy"], r["sonar"], str(r["courses"])]
        stored = json.loads((policies / r["release"] / r["file"]).read_text())
        summary = stored["summary"]
        assert stored["episodes"] == r["courses"] and stored["seed_start"] == r["seed_start"]
        assert ("cone" in r["file"]) == (r["sonar"] != "1 ray per beam")
        for (key, _), cell in zip(paper002.COLUMNS, cells[3:]):
            v = summary[key]["mean"] if isinstance(summary[key], dict) else summary[key]
            assert r[key] == v and cell == f"{v:.3g}", (r["file"], key)
    val = table["validation"]
    for e in val["history"]:
        assert f"| {e['timesteps']} | {e['success_rate']:.3g} | {e['mean_return']:.4g} |" in page or \
            f"| **{e['timesteps']}** |" in page
    assert f"the model of {val['selected_steps']} steps" in page


@pytest.mark.heavy
def test_reproduce_paper002_quick_writes_the_results_page(tmp_path):
    out = tmp_path / "paper002"
    assert cli.main(["reproduce", "paper002", "--quick", "--out", str(out)]) == 0
    table = json.loads((out / "paper002.json").read_text())
    rows = table["rows"]
    assert [(r["policy"].split()[0], r["sonar"], r["courses"]) for r in rows] == [
        (p, s, n) for p, cones in (("PPO", ("1 ray per beam", "7-ray cone")), ("PPO", ("1 ray per beam", "7-ray cone")),
                                   ("PID", ("1 ray per beam",))) for s in cones for n in (1, 2)]
    pid = [r for r in rows if r["policy"].startswith("PID")]
    assert all(r["success_rate"] == 1.0 and r["collision_rate"] == 0.0 for r in pid)  # PID reaches these targets
    page = (out / "paper002.md").read_text()
    assert "95%" in page and "| PPO (selected on validation) | 1 ray per beam | 2 |" in page
    check_paper002_page(page, table, out / "policies")
    for name in ("paper002_training.png", "paper002_fig8.png", "paper002_fig9.png"):
        assert (out / name).stat().st_size > 1000, name
    _check_release(out / "ppo", out / "policies" / "paper002-ppo-s0", "eval_ppo_300000_2.json")
    final = out / "policies" / "paper002-ppo-s0-final"
    assert json.loads((final / "eval_ppo_300000_2.json").read_text())["policy"].endswith(
        str(Path("ppo") / "checkpoints" / json.loads((out / "ppo" / "checkpoints" / "latest.json").read_text())[
            "folder"]))
    # the cone's evaluations record the sonar they ran with, in a form task_kwargs reads back
    cone = json.loads((out / "eval_ppo_cone7_300000_2.json").read_text())
    assert cone["task_kwargs"]["sonar"] == {"cone_rays": 7}
    # checkpoints were ranked on the same validation course at every evaluation
    evals = json.loads((out / "ppo" / "evaluations.json").read_text())
    assert all("success_rate" in e for e in evals) and table["validation"]["seed_start"] == 400_000


@pytest.mark.heavy
def test_reproduce_paper000_quick_writes_the_results_page(tmp_path):
    """The quick study: one run per task, each another algorithm (the paper's DDPG, SAC and PPO corrected), PID on
    the same held-out seed, the bar's verdicts from the judged numbers, the page, the figures and the releases."""
    from auv_mujoco.experiments import paper000

    out = tmp_path / "paper000"
    assert cli.main(["reproduce", "paper000", "--quick", "--out", str(out)]) == 0
    table = json.loads((out / paper000.RECORD).read_text())
    lines = table["lines"]
    assert [(ln["task"], ln["policy"]) for ln in lines] == [
        ("eca_a9/posture", "PID"), ("eca_a9/posture", "DDPG (paper)"), ("eca_a9/position", "PID"),
        ("eca_a9/position", "SAC + arrival_bonus"), ("eca_a9/trajectory", "PID"), ("eca_a9/trajectory",
                                                                                 "PPO + fin_range")]
    pid = {ln["task"]: ln for ln in lines if ln["policy"] == "PID"}
    assert pid["eca_a9/position"]["success_rate"] == 1.0 and pid["eca_a9/trajectory"]["judged"] < 1.0
    assert table["verdicts"] == paper000.verdicts(lines)
    # the corrected runs trained on the corrected task, and their held-out episodes ran on it
    sac = json.loads((out / "position-sac-corrected_eval.json").read_text())
    assert sac["task_kwargs"]["corrections"] == ["arrival_bonus"]
    assert lines[3]["judged"] == pytest.approx(np.mean(paper000.judged("eca_a9/position", sac)))
    page = (out / "paper000.md").read_text()
    assert "## `eca_a9/trajectory`" in page and "| PID |" in page and "**Verdict (seed 0): the bar is" in page
    for name in ("paper000_posture.png", "paper000_position.png", "paper000_trajectory.png"):
        assert (out / name).stat().st_size > 1000, name
    rel = out / "policies" / "paper000-ddpg-posture-300-s0"
    _check_release(out / "posture-ddpg", rel, "eval_ddpg_400000_1.json")
    assert (out / "policies" / "paper000-ppo-trajectory-corrected-300-s0" / "policy.safetensors").is_file()
    # each release records the plan it was made under, and the page's training figures are its record's
    record = json.loads((rel / "study.json").read_text())
    assert record["plan"]["timesteps"] == 300 and record["steps"] == table["runs"]["posture-ddpg"]["steps"] >= 300
    assert "`study.json`" in (rel / "README.md").read_text()
    # a second reproduce trains and evaluates nothing: it builds the same page from the releases
    shutil.rmtree(out / "posture-ddpg")
    assert cli.main(["reproduce", "paper000", "--quick", "--out", str(out)]) == 0
    assert not (out / "posture-ddpg").exists()
    assert json.loads((out / paper000.RECORD).read_text())["lines"] == lines


def test_a_paper000_release_is_reused_only_under_its_own_plan(tmp_path, monkeypatch):
    """A study run is skipped when its release (in the results directory, else the published one) was made under
    the same plan; another budget, correction or evaluation makes it train again."""
    from auv_mujoco import policies
    from auv_mujoco.experiments import paper000

    run, plan = paper000.Run("eca_a9/position", "sac", True), dict(paper000.FULL, quick=False)
    published = tmp_path / "published"
    monkeypatch.setattr(policies, "folder", lambda: published)
    out = tmp_path / "out"
    assert paper000.find_release(run, plan, out) is None
    folder = published / run.release_name(plan)
    folder.mkdir(parents=True)
    assert folder.name == "paper000-sac-position-corrected-300k-s0"
    (folder / "study.json").write_text(json.dumps(dict(plan=paper000.plan_record(run, plan), steps=1)))
    assert paper000.find_release(run, plan, out) == folder
    for other in (dict(plan, episodes=20), dict(plan, timesteps=dict(plan["timesteps"], sac=200_000)),
                  dict(plan, max_minutes=30.0)):
        assert paper000.find_release(run, other, out) is None
    assert paper000.find_release(paper000.Run("eca_a9/position", "sac", False), plan, out) is None
    local = out / "policies" / folder.name
    shutil.copytree(folder, local)
    assert paper000.find_release(run, plan, out) == local
    assert paper000.Run("eca_a9/posture", "ppo", True).release_name(plan) == "paper000-ppo-posture-corrected-1m-s0"


def test_a_paper000_run_from_another_seed_is_its_own_run_and_release(tmp_path, monkeypatch):
    """A run trained again from another seed trains in its own directory, with that seed, and is released under its
    own name and plan; seed 0's release is never taken for it (nor it for seed 0's)."""
    from auv_mujoco import policies
    from auv_mujoco.experiments import common, paper000

    plan = dict(paper000.FULL, quick=False)
    runs = paper000.study()
    # only the runs that beat PID train again, from each other seed, every run's first other seed first
    lines = [dict(task="eca_a9/position", policy="PID", judged=10.0),
             dict(task="eca_a9/position", policy="PPO + arrival_bonus", judged=9.0),
             dict(task="eca_a9/position", policy="SAC + arrival_bonus", judged=10.0),
             dict(task="eca_a9/trajectory", policy="PID", judged=1.0),
             dict(task="eca_a9/trajectory", policy="DDPG (paper)", judged=0.5)]
    again = paper000.seed_runs(runs, lines)
    assert [(r.name, r.seed) for r in again] == [
        (f"{n}-s{s}", s) for s in paper000.SEEDS_AGAIN for n in ("trajectory-ddpg", "position-ppo-corrected")]
    assert not paper000.seed_runs(runs, lines, quick=True)
    run = again[1]
    first = paper000.Run(run.task, run.algo, run.corrected)
    assert run.name == first.name + f"-s{run.seed}"
    assert run.release_name(plan) == first.release_name(plan)[:-1] + str(run.seed)
    assert paper000.plan_record(run, plan) == dict(paper000.plan_record(first, plan), seed=run.seed)
    monkeypatch.setattr(policies, "folder", lambda: tmp_path / "published")
    folder = tmp_path / "published" / first.release_name(plan)
    folder.mkdir(parents=True)
    (folder / "study.json").write_text(json.dumps(dict(plan=paper000.plan_record(first, plan), steps=1)))
    assert paper000.find_release(first, plan, tmp_path) == folder and paper000.find_release(run, plan, tmp_path) is None
    seen = {}

    def trained(task, algo, config, run_dir, plan, seed=0):  # records what would train, then stops the run
        seen.update(dir=run_dir, seed=seed)
        raise RuntimeError("stop")

    monkeypatch.setattr(common, "train_to_budget", trained)
    with pytest.raises(RuntimeError, match="stop"):
        paper000._run(run, str(tmp_path / "out"), plan)
    assert seen == dict(dir=tmp_path / "out" / run.name, seed=run.seed)


def _check_release(run_dir, rel, eval_file):
    """A released folder: the safe format only (no pickle at all), under 1 MB, acts as the run's best model (SB3:
    bit for bit by construction; sbx: within float32 rounding), and `evaluate` on it gives the evaluation stored
    next to it (written by the same process on the same machine from the same weights: bit for bit too)."""
    import numpy as np
    import yaml

    from auv_mujoco.experiments.release import MAX_MODEL_BYTES
    from auv_mujoco.train import trust
    from auv_mujoco.train.evaluate import evaluate
    from auv_mujoco.train.policy import load_exported, load_sb3

    assert (rel / "policy.safetensors").stat().st_size <= MAX_MODEL_BYTES and (rel / "policy.json").is_file()
    assert not [p for p in rel.rglob("*") if p.suffix in (".zip", ".pkl")]
    saved = json.loads((rel / eval_file).read_text())
    assert f"auv-mujoco evaluate experiments/policies/{rel.name} --episodes {saved['episodes']}" in \
        (rel / "README.md").read_text()
    best, cfg = run_dir / "best", yaml.safe_load((run_dir / "config.yaml").read_text())
    manifest = trust.read_manifest(best)
    files = [best / "model.zip"] + ([best / "vecnormalize.pkl"] if cfg.get("normalize") else [])
    for f in files:
        trust.check_file(f, manifest)  # written here: its signed manifest vouches for it
    model, norm = load_sb3(files[0], cfg["algo"], files[1] if len(files) > 1 else None, lib=cfg.get("lib", "sb3"))
    x = np.random.default_rng(0).normal(size=(64, *model.observation_space.shape)).astype(np.float32)
    seen = x
    if norm["obs_rms"] is not None:
        rms = norm["obs_rms"]
        seen = np.clip((x - rms.mean) / np.sqrt(rms.var + norm["epsilon"]), -norm["clip_obs"],
                       norm["clip_obs"]).astype(np.float32)
    exported, trained = load_exported(rel).predict(x), model.predict(seen, deterministic=True)[0]
    if cfg.get("lib", "sb3") == "sb3":  # numpy's float32 arithmetic is torch's here: bit for bit
        assert np.array_equal(exported, trained)
    else:  # XLA's fused float32 kernels differ from numpy's in the last bits
        np.testing.assert_allclose(exported, trained, rtol=1e-5, atol=1e-6)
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


def test_reproduce_max_minutes_is_checked(capsys, tmp_path):
    """Bad usage: exit status 2 and one line naming the problem, as every command."""
    cases = ((["paper001", "--max-minutes", "10"], "budget.max_minutes in experiments/sweeps"),
             (["paper000", "--max-minutes", "0"], "--max-minutes must be positive, got 0"),
             (["paper002", "--workers", "0"], "--workers must be at least 1, got 0"),
             (["paper002", "--from-releases"], "--from-releases is an option of paper001 alone"),
             (["paper001", "--from-releases", "--quick"], "--from-releases is an option of paper001 alone"),
             (["paper001", "--from-releases", "--docs", str(tmp_path), "--out", str(tmp_path / "o")],
              "no paper001.md there to update"))
    for argv, message in cases:
        argv = ["reproduce", *argv]
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("auv-mujoco reproduce: error: ") and message in err

def test_start_records_the_budget_and_the_command(tmp_path):
    from auv_mujoco.experiments import common

    out, plan = common.start(tmp_path / "r", {"timesteps": 10, "max_minutes": 55.0}, "paper000", False, 24)
    assert out.is_dir() and plan["max_minutes"] == 24.0
    assert plan["command"] == "auv-mujoco reproduce paper000 --max-minutes 24"
    _, plan = common.start(tmp_path / "r", {"timesteps": 10, "max_minutes": 55.0}, "paper002", True)
    assert plan["max_minutes"] == 55.0 and plan["command"] == "auv-mujoco reproduce paper002 --quick"


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_a_stopped_pool_stops_its_jobs_and_starts_no_other(tmp_path, how):
    """The reproductions' process pool: SIGTERM to the driver, or its death (SIGKILL), reaches both running jobs
    as SIGINT (a training saves its checkpoint there), the third job never starts and no worker is left behind."""
    import os
    import signal
    import subprocess
    import sys
    import time

    code = ("import sys; from auv_mujoco.experiments import common; import pool_jobs\n"
            f"common.run_all(pool_jobs.hold, {{k: dict(folder={str(tmp_path)!r}, key=k) for k in 'abc'}}, workers=2)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]))
    # started with SIGINT ignored, as a background job (and a test runner's worker) passes it down
    driver = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, start_new_session=True,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.time() + 120
    while not all((tmp_path / f"started-{k}").exists() for k in "ab"):
        assert driver.poll() is None and time.time() < deadline, driver.stderr.read().decode()
        time.sleep(0.1)
    workers = [int((tmp_path / f"started-{k}").read_text()) for k in "ab"]
    driver.send_signal(getattr(signal, how))
    driver.wait(timeout=60)
    deadline = time.time() + 60
    while any(Path(f"/proc/{pid}").exists() for pid in workers) and time.time() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in workers if Path(f"/proc/{pid}").exists()]  # no worker left
    assert (tmp_path / "stopped-a").exists() and (tmp_path / "stopped-b").exists()
    time.sleep(1.0)
    assert not (tmp_path / "started-c").exists()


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


FLAGS = ("success", "failure", "crash", "collision", "diverged")
# Closed loops that amplify the last bits of a step into different trajectories (see the test's docstring); every
# other release is a stable loop.
CHAOTIC = ("paper000-ddpg-position-s0", "paper000-ddpg-trajectory-s0")
# |re-run - stored| <= rtol * |stored|, per kind of metric.
RTOL_STABLE = dict(ret=1e-5, time=1e-5, error=1e-5)
RTOL_CHAOTIC = dict(ret=0.5, time=0.25, error=1.2)
CRITERION_ATOL = 2e-3  # paper001's criterion fraction: 6 control steps of the last 300 s


def _kind(key: str) -> str | None:
    """What a per-episode metric is compared as: ``flag`` (exactly), ``ret``, ``time``, ``error``, ``criterion``,
    or None (not compared: the seed, and the control-signal statistics)."""
    if key in FLAGS:
        return "flag"
    if key == "return":
        return "ret"
    if key in ("length", "duration_s", "time_to_success_s"):
        return "time"
    if key == "paper001_criterion_fraction":
        return "criterion"
    if key.endswith(("_mse_to_smooth", "_high_freq_power_fraction", "_total_variation")) or key == "seed":
        return None
    if key.endswith(("_mse", "_mean_abs", "_max_abs")):
        return "error"
    return None


@pytest.mark.parametrize("rel", RELEASED, ids=[p.name for p in RELEASED])
def test_released_policy_reproduces_its_first_evaluated_episode(rel):
    """The first episode of each released policy's stored evaluation, re-run: a change to the hydrodynamics, the
    tasks or the policy loading that would move its table row shows here (the whole row: the README's command).

    Compared is what the release claims: the success / failure / crash / collision / divergence flags exactly, the
    return, the error metrics (``*_mse``, ``*_mean_abs``, ``*_max_abs``), the episode length and time to success
    within a relative tolerance of the stored value, paper001's criterion fraction within 2e-3. The control-signal
    statistics (smoothness, high-frequency power, total variation) are not compared: they are the most sensitive.

    The tolerances are measured. An episode is deterministic on one machine, but torch, MKL and numpy pick their
    kernels by CPU, and a closed loop amplifies the last bits. The first episode of each release was re-run on a
    2-core Xeon (AVX-512) with the kernels of this machine, with ``ATEN_CPU_CAPABILITY=default``, with an AVX2
    machine's (``ATEN_CPU_CAPABILITY=avx2 MKL_ENABLE_INSTRUCTIONS=AVX2 DNNL_MAX_CPU_ISA=AVX2
    NPY_DISABLE_CPU_FEATURES="AVX512_ICL AVX512_SPR X86_V4"``) and with an SSE4.2 one's (``default``, ``SSE4_2``,
    ``SSE41``, also without ``X86_V3``). The largest relative difference between any two of those runs and the
    stored episode (|a - b| / |stored|; ``ATEN_CPU_CAPABILITY=default`` alone changed nothing: 0 on every metric of
    every release, the MLP's products run in MKL):

    ==========================  ========  =============  ==============  ===========
    release                     return    errors         length, time    criterion
    ==========================  ========  =============  ==============  ===========
    paper000 posture            0         0              0               –
    paper000 position           3.3e-2    7.9e-2         8.7e-2          –
    paper000 trajectory         2.1e-1    5.9e-1         0               –
    paper000 posture 300k       0         1.3e-16        0               –
    paper000 position 300k      0         0              0               –
    paper000 trajectory 300k    0         0              0               –
    paper000 posture PPO 1m     0         1.3e-16        0               –
    paper000 position PPO 1m    0         0              0               –
    paper000 trajectory PPO 1m  0         0              0               –
    paper000 posture SAC 300k   0         2.7e-16        0               –
    paper000 position SAC 300k  0         0              0               –
    paper000 trajectory SAC     0         0              0               –
    paper000 posture TD3 300k   0         2.4e-16        0               –
    paper000 position TD3 300k  0         0              0               –
    paper000 trajectory TD3     0         2.1e-16        0               –
    paper000 posture DDPG 300k  0         0              0               –
    paper000 position DDPG      0         0              0               –
    paper000 trajectory DDPG    0         0              0               –
    paper000 position PPO s1    0         0              0               –
    paper000 position PPO s2    0         0              0               –
    paper000 posture SAC s1     1.9e-16   0              0               –
    paper000 posture SAC s2     0         3.9e-16        0               –
    paper001 64-64              0         0              0               0
    paper001 100-50-25          0         0              0               0
    paper001 256-256            0         0              0               0
    paper001 400-300            0         0              0               0
    paper001 MSS form 400-300   0         0              0               0
    paper002 PPO (best)         2.5e-9    8.8e-9         0               –
    paper002 PPO (final)        1.6e-10   5.9e-8         0               –
    ==========================  ========  =============  ==============  ===========

    The paper000 rows after the first three are the study's (its 300k and 1m runs and those from seeds 1 and 2; DDPG,
    SAC and TD3 trained with sbx, PPO with SB3), re-run on a 2-core AMD EPYC (AVX-512) with its own kernels and the
    settings above. The paper001 rows are the releases of the converged
    study (seed 0 of each architecture, trained with sbx, and of the MSS form at its 1 s step), re-run on a 2-core
    AMD EPYC (AVX2, no AVX-512) with its own kernels and the ``default``, AVX2 and SSE4.2 settings above. (The
    stored paper002 episodes are reproduced bit for bit with the SSE4.2 kernels: the machine that made them took
    those paths.) Stable loops (paper001, paper002, paper000 posture and the study's runs): 1e-5, over 100 times the
    largest difference. The first episodes of the 60-minute paper000 position and trajectory releases are chaotic
    (the trajectory's first episode moves by up to 2 standard deviations of its own 20 held-out episodes): return
    0.5, length and times 0.25, errors 1.2, about twice what was measured; there the flags carry the check.
    Bit-exact comparisons are kept where they hold by construction, in one process (``tests/test_policy.py``,
    ``_check_release``).
    """
    from auv_mujoco.train.evaluate import evaluate

    algo = json.loads((rel / "meta.json").read_text())["algo"]
    saved = json.loads(next(rel.glob(f"eval_{algo}_*.json")).read_text())
    again = evaluate(str(rel), episodes=1, seed_start=saved["seed_start"], task_kwargs=saved["task_kwargs"])
    got, want = json.loads(json.dumps(again["per_episode"], default=float))[0], saved["per_episode"][0]
    rtol = RTOL_CHAOTIC if rel.name in CHAOTIC else RTOL_STABLE
    assert set(got) == set(want)
    compared = [k for k in want if _kind(k) is not None]
    assert "return" in compared and any(_kind(k) == "error" for k in compared)
    bad = []
    for key in compared:
        kind, a, b = _kind(key), got[key], want[key]
        if kind == "flag":
            ok = a == b
        elif kind == "criterion":
            ok = abs(a - b) <= CRITERION_ATOL
        else:
            ok = abs(a - b) <= rtol[kind] * abs(b)
        if not ok:
            bad.append(f"{key}: {a!r} re-run, {b!r} stored")
    assert not bad, f"{rel.name} (rtol {rtol}): " + "; ".join(bad)


def test_released_folders_hold_no_pickle_and_user_commands():
    """Every released folder: the safe policy format (no SB3 zip, no .pkl) and its commands as a user types them
    (``auv-mujoco ...``, no virtualenv executable, no machine's absolute path)."""
    from auv_mujoco.train.policy import load_exported

    folders = sorted(p for p in POLICIES.iterdir() if p.is_dir())
    assert len(folders) == 48
    for rel in folders:
        assert not [p for p in rel.rglob("*") if p.suffix in (".zip", ".pkl")], rel.name
        load_exported(rel)
        lines = (rel / "command.txt").read_text().splitlines()
        assert lines and all(ln.startswith("auv-mujoco ") for ln in lines), rel.name
        assert not any(" /" in ln for ln in lines), rel.name
        readme = (rel / "README.md").read_text()
        assert "`policy.safetensors` and `policy.json`" in readme and "best/" not in readme, rel.name


def test_release_records_commands_as_a_user_types_them(tmp_path):
    from auv_mujoco.experiments.release import user_command

    line = f"/tmp/venvtest/bin/auv-mujoco train a/b --out {tmp_path}/results/x --config /etc/c.yml"
    assert user_command(line, tmp_path) == "auv-mujoco train a/b --out results/x --config /etc/c.yml"
    assert user_command("auv-mujoco reproduce paper000 --quick", tmp_path) == "auv-mujoco reproduce paper000 --quick"


def test_a_release_made_before_the_safe_format_is_upgraded_only_with_trust(tmp_path):
    import gymnasium
    import numpy as np
    import yaml
    from stable_baselines3 import DDPG

    from auv_mujoco.experiments.release import upgrade
    from auv_mujoco.train import trust
    from auv_mujoco.train.policy import load_exported

    rel = tmp_path / "old-release"
    (rel / "best").mkdir(parents=True)
    (rel / "meta.json").write_text(json.dumps(dict(algo="ddpg")))
    (rel / "config.yaml").write_text(yaml.safe_dump(dict(algo="ddpg", task="seafloor_following/fast")))
    env = gymnasium.make("auv_mujoco/SeafloorFollowingFast-v0")
    model = DDPG("MlpPolicy", env, device="cpu", policy_kwargs=dict(net_arch=[8, 8]), buffer_size=10)
    env.close()
    model.save(rel / "best" / "best_model.zip")
    with pytest.raises(trust.UntrustedFileError, match="trust=True"):
        upgrade(rel)
    assert upgrade(rel, trust=True) == rel and not (rel / "best").exists()
    x = np.random.default_rng(0).normal(size=(16, 10)).astype(np.float32)
    assert np.array_equal(load_exported(rel).predict(x), model.predict(x, deterministic=True)[0])
