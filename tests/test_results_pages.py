"""The published results pages quote only stored numbers: each table in ``docs/results`` against the files it was
made from (the page's JSON record and the releases' evaluation files)."""

import json
from pathlib import Path

import pytest
from test_reproduce import check_paper001_table2, check_paper002_page

ROOT = Path(__file__).resolve().parents[1]
DOCS, POLICIES = ROOT / "docs" / "results", ROOT / "experiments" / "policies"


def test_paper002_page_matches_its_record_and_the_released_evaluations():
    check_paper002_page((DOCS / "paper002.md").read_text(), json.loads((DOCS / "paper002.json").read_text()),
                        POLICIES)


def test_paper001_table2_matches_its_record_and_the_releases():
    data = json.loads((DOCS / "paper001_table2.json").read_text())
    releases = {p.name: json.loads(next(p.glob("table2_*.json")).read_text())
                for p in POLICIES.iterdir()
                if p.name.startswith("paper001-ddpg-") and "-fast-" not in p.name and "-mss-" not in p.name}
    assert len(releases) == 20
    check_paper001_table2((DOCS / "paper001.md").read_text(), data, releases)


def test_paper001_trial_tables_match_their_record_and_the_releases():
    """The per-trial table and the MSS-form section are the ones their record (``paper001_trials.json``) makes; its
    held-out metrics are those of the episodes each release stores, and its steps to the criterion those of the
    release's training evaluations."""
    from auv_mujoco.experiments import paper001, paper001_mss
    from auv_mujoco.train.sweep.metrics import flatten_summary

    record, page = json.loads((DOCS / "paper001_trials.json").read_text()), (DOCS / "paper001.md").read_text()
    study, mss = record["study"], record["mss"]

    def released(rows, prefix):
        return {r["trial_id"]: POLICIES / f"{prefix}{r['setting']['arch']}-s{r['seed']}" for r in rows}

    lines = paper001._trial_rows(study["rows"], released(study["rows"], "paper001-ddpg-"), study["progress"],
                                 study["budget"])
    lines += paper001_mss.section(mss["spec"], mss["rows"], mss["progress"], mss["pid"],
                                  released(mss["rows"], "paper001-ddpg-mss-"), mss["best"])
    missing = [ln for ln in lines if ln.strip() and ln not in page]
    assert not missing, missing
    assert len(study["rows"]) == 20 and len(mss["rows"]) == 3
    for rows, progress, prefix in ((study["rows"], study["progress"], "paper001-ddpg-"),
                                   (mss["rows"], mss["progress"], "paper001-ddpg-mss-")):
        for r, folder in zip(rows, released(rows, prefix).values()):
            stored = json.loads(next(folder.glob("eval_ddpg_*.json")).read_text())
            assert flatten_summary(stored["summary"]) == r["metrics"], folder.name
            evals = json.loads((folder / "evaluations.json").read_text())
            first = next((e["timesteps"] for e in evals if e.get("success_rate") == 1.0), None)
            assert progress[r["trial_id"]]["criterion_steps"] == first, folder.name
    pid = json.loads(next((POLICIES / "paper001-ddpg-mss-400-300-s0").glob("eval_pid_*.json")).read_text())
    assert pid["summary"] == mss["pid"] and pid["task"] == mss["spec"]["task"]


def test_paper000_diagnosis_quoted_in_the_page_is_the_stored_one():
    """The figures the paper-000 page quotes for why DDPG fails are those of ``benchmarks/paper000_diagnosis.json``."""
    page = (DOCS / "paper000.md").read_text()
    d = json.loads((ROOT / "benchmarks" / "paper000_diagnosis.json").read_text())
    sat = d["saturation"]
    assert sat["posture"]["ddpg"]["state_independent"] and sat["posture"]["ddpg"]["fins_saturated_fraction"] == 1.0
    assert "(+1, +1, -1, -1, -1) (fins at ±0.35 rad, rotor 0) on 100 % of steps" in page
    assert all(sat[t]["pid"]["fins_saturated_fraction"] == 0.0 for t in sat)
    assert f"{sat['position']['ddpg']['fins_saturated_fraction']:.0%} of position" in page.replace(" %", "%")
    assert f"{sat['trajectory']['ddpg']['fins_saturated_fraction']:.0%} of trajectory" in page.replace(" %", "%")
    before, after = d["collapse"][0], d["collapse"][1]
    assert (before["n_updates"], before["fins_saturated_fraction"]) == (0, 0.0)
    assert (after["n_updates"], after["fins_saturated_fraction"]) == (1000, 1.0)
    rewards = {r["yaw_error"]: r["reward"] for r in d["reward_vs_yaw_error"]["rows"]}
    assert f"{rewards['pi']:.3f} at a yaw error of pi, {rewards['pi/2']:.3f} at pi/2" in page
    pos = d["position_returns"]
    assert f"the 15 that\n  reach the target return {pos['ddpg']['reached']['return_mean']:.0f}" in page
    assert f"the 5 that miss {pos['ddpg']['missed']['return_mean']:.0f}" in page
    assert f"returns {pos['pid']['reached']['return_mean']:.0f}" in page
    zero = d["baselines"]["zero_output"]
    assert f"zero output ({zero['return_mean']:.0f}, mean\n  attitude error " \
        f"{zero['attitude_error_mean_deg']:.0f} deg" in page


def test_paper000_ablation_table_is_the_stored_one():
    """The page's ablation table is ``benchmarks/paper000_ablation.py``'s table of its stored JSON, and each
    configuration's comparison rows are the released policy's and PID's stored evaluations."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("paper000_ablation", ROOT / "benchmarks" / "paper000_ablation.py")
    ablation = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ablation)
    data = json.loads((ROOT / "benchmarks" / "paper000_ablation.json").read_text())
    page = (DOCS / "paper000.md").read_text()
    assert "\n".join(ablation.table(data)) in page
    for c in data["configs"].values():
        assert c["released"] == ablation._summary(ablation._stored(c["task"], "ddpg"), c["task"])
        assert c["pid"] == ablation._summary(ablation._stored(c["task"], "pid"), c["task"])
    pos = data["configs"]["position-success300"]["ablation"]
    assert f"{round(pos['success_rate'] * 20)} of 20 reached" in page
    traj = data["configs"]["trajectory-fin015"]["ablation"]
    assert f"{round(traj['failure_rate'] * 20)} of 20 episodes leaving" in page


def test_paper002_sonar_robustness_table_is_the_stored_evaluations():
    """The page's table of the released policies and PID under the echo model's presets is
    ``benchmarks/sonar_robustness.py``'s table of the release folders' evaluation files, each made on the 100 held-out
    courses with the preset it is filed under."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("sonar_robustness", ROOT / "benchmarks" / "sonar_robustness.py")
    robustness = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(robustness)
    results = robustness.stored()
    for (who, preset), r in results.items():
        assert (r["episodes"], r["seed_start"], r["task"]) == (100, 300000, "obstacle_course/paper"), (who, preset)
        assert (r.get("task_kwargs") or {}).get("sonar") == (None if preset == "ideal" else preset), (who, preset)
        assert [e["seed"] for e in r["per_episode"]] == list(range(300000, 300100))
    assert "\n".join(robustness.table(results)) in (DOCS / "paper002.md").read_text()


def test_paper000_page_matches_its_record_and_the_releases():
    """The paper-000 page's bar, verdict and per-task tables are those its record (``paper000_table.json``) makes; its
    lines are the held-out evaluations the study's releases store (its 15 runs and those trained from other seeds),
    made under the record's plan, and its training figures their ``study.json``."""
    import numpy as np

    from auv_mujoco.experiments import paper000, paper000_page

    record, page = json.loads((DOCS / paper000.RECORD).read_text()), (DOCS / "paper000.md").read_text()
    plan = record["plan"]
    runs = paper000.study(plan["quick"])
    again = paper000.seed_runs(runs, record["lines"], plan["quick"])
    assert not plan["quick"] and len(runs) == 15 and set(record["releases"]) == {r.name for r in runs + again}
    folders = {r.name: POLICIES / record["releases"][r.name] for r in runs + again}
    for r in runs + again:
        assert folders[r.name].name == r.release_name(plan)
        assert json.loads((folders[r.name] / paper000.STUDY_FILE).read_text())["plan"] == paper000.plan_record(r, plan)
        # PID is evaluated once per task: every release of the task stores the same episodes (to the last bits of
        # the machine that evaluated it)
        first = next(x for x in runs if x.task == r.task)
        pid = [np.mean(paper000.judged(r.task, paper000.release_evaluation(folders[x.name], "pid", plan)))
               for x in (first, r)]
        assert pid[1] == pytest.approx(pid[0], rel=1e-9), r.name
    lines, trained = paper000.table(runs, folders, plan)
    assert lines == record["lines"] and trained == record["runs"]
    assert paper000.verdicts(lines) == record["verdicts"]
    seeds = paper000.seed_table(again, folders, plan)
    assert seeds == record["seeds"] and {s["seed"] for s in seeds} == {0, *(r.seed for r in again)}
    figures = [f"paper000_{t.split('/')[1]}.png" for t in paper000.TASKS]
    made = paper000_page.markdown(lines, runs, trained, record["verdicts"], False, figures, plan, paper000, seeds)
    missing = [ln for ln in made.split("\n## How this was made\n")[0].splitlines() if ln.strip() and ln not in page]
    assert not missing, missing
    assert all((DOCS / f).stat().st_size > 1000 for f in figures)


def test_paper000_trajectory_analysis_quoted_in_the_page_is_the_stored_one():
    """The figures the paper-000 page gives for why no learned policy follows the trajectory as PID does are those of
    ``benchmarks/paper000_trajectory.json`` (whitespace aside: the page wraps lines anywhere)."""
    page = " ".join((DOCS / "paper000.md").read_text().split())
    d = json.loads((ROOT / "benchmarks" / "paper000_trajectory.json").read_text())
    rows = {r["label"]: r for r in d["rows"]}
    pid, ppo, bare, narrow = (rows[k] for k in ("PID", "PPO + fin_range", "PID without integrals", "PID + fin_range"))
    assert (d["seeds"][0], d["seeds"][-1], d["settle_s"]) == (400000, 400019, 30.0)
    assert all(r["episodes"] == 20 for r in rows.values())
    learned = [r for r in d["rows"] if r["source"] != "pid"]
    assert len(learned) == 5
    quoted = [f"PID holds the reference point to {pid['path_error_mean']:.3f} m",
              *(f"{a} {rows[a + ' + fin_range']['path_error_mean']:.3f} m" for a in ("TD3", "SAC")),
              f"DDPG {rows['DDPG + fin_range']['path_error_mean']:.3f} m with the fin range and "
              f"{rows['DDPG (paper)']['path_error_mean']:.2f} m without it",
              f"PPO to {ppo['path_error_mean']:.3f} m",
              f"{ppo['cross_mean']:.3f} m across and {ppo['along_mean_abs']:.3f} m along",
              f"holds the same {narrow['path_error_mean']:.3f} m",
              f"PID without its three integrals, memoryless too, holds {bare['path_error_mean']:.3f} m",
              f"{bare['path_error_mean'] / pid['path_error_mean']:.0f} times PID's error",
              f"for circles ({ppo['path_error_mean_by_kind']['circle']['path_error_mean']:.3f} m, against "
              f"{bare['path_error_mean_by_kind']['circle']['path_error_mean']:.3f} m for PID without integrals)",
              f"(helix {ppo['path_error_mean_by_kind']['helix']['path_error_mean']:.3f} m, line "
              f"{ppo['path_error_mean_by_kind']['line']['path_error_mean']:.3f} m; PID "
              f"{pid['path_error_mean_by_kind']['helix']['path_error_mean']:.3f} and "
              f"{pid['path_error_mean_by_kind']['line']['path_error_mean']:.3f})",
              f"PID earns {pid['reward_per_step']:.3f} of the task's reward per step",
              f"PPO {ppo['reward_per_step']:.3f}",
              f"change by {ppo['fin_change_mean_rad']:.3f} rad per step on average (PID's by "
              f"{pid['fin_change_mean_rad']:.4f})",
              f"± {ppo['rotor_std']:.0f} rad/s around {ppo['rotor_mean']:.0f} (PID ± {pid['rotor_std']:.0f} around "
              f"{pid['rotor_mean']:.0f})"]
    ddpg = (rows["DDPG + fin_range"], rows["DDPG (paper)"])
    quoted.append(f"limit on {ddpg[0]['fin_saturated_fraction']:.0%} of steps with the ±0.15 rad range and on "
                  f"{ddpg[1]['fin_saturated_fraction']:.0%} with ±0.35 rad")
    missing = [q for q in quoted if q not in page.replace(" %", "%")]
    assert not missing, missing


def test_paper000_discussion_quotes_the_study_s_record():
    """The ratios to PID and the counts the paper-000 Discussion gives for each algorithm are those of its record."""
    page = " ".join((DOCS / "paper000.md").read_text().split())
    lines = json.loads((DOCS / "paper000_table.json").read_text())["lines"]

    def line(task, policy):
        return next(ln for ln in lines if ln["task"] == f"eca_a9/{task}" and ln["policy"] == policy)

    def ratio(task, policy):
        return line(task, policy)["judged"] / line(task, "PID")["judged"]

    def hits(policy):
        return round(line("position", policy)["success_rate"] * line("position", policy)["episodes"])

    assert all(line("position", f"{a} + arrival_bonus")["success_rate"] == 1.0 for a in ("PPO", "TD3", "SAC"))
    quoted = [f"at {ratio('posture', 'SAC + progress_reward'):.2f} of its mean attitude error",
              f"PPO with the same correction is at {ratio('posture', 'PPO + progress_reward'):.2f} and TD3 at "
              f"{ratio('posture', 'TD3 + progress_reward'):.2f}",
              f"({line('posture', 'DDPG + progress_reward')['judged']:.0f} and "
              f"{line('posture', 'DDPG (paper)')['judged']:.0f} deg, against PID's "
              f"{line('posture', 'PID')['judged']:.1f})",
              f"in {ratio('position', 'PPO + arrival_bonus'):.2f} of PID's time",
              f"TD3 ({ratio('position', 'TD3 + arrival_bonus'):.2f}) and SAC "
              f"({ratio('position', 'SAC + arrival_bonus'):.2f}) reach all 100 too",
              f"DDPG reaches {hits('DDPG + arrival_bonus')} of 100 with the bonus and {hits('DDPG (paper)')} without",
              f"has {ratio('trajectory', 'PPO + fin_range'):.1f} times PID's mean path error; SAC "
              f"{ratio('trajectory', 'SAC + fin_range'):.1f}, TD3 {ratio('trajectory', 'TD3 + fin_range'):.1f}, DDPG "
              f"{ratio('trajectory', 'DDPG + fin_range'):.0f} with the fin range and "
              f"{ratio('trajectory', 'DDPG (paper)'):.0f} without it"]
    record = json.loads((DOCS / "paper000_table.json").read_text())["seeds"]

    def seeds(task, policy):
        return [s["judged"] / line(task, "PID")["judged"] for s in record
                if (s["task"], s["policy"]) == (f"eca_a9/{task}", policy)]

    sac, ppo = seeds("posture", "SAC + progress_reward"), seeds("position", "PPO + arrival_bonus")
    assert len(sac) == len(ppo) == 3 and all(r < 1 for r in sac) and sum(r < 1 for r in ppo) == 2
    quoted += [f"SAC's win on posture holds: {sac[0]:.2f}, {sac[1]:.2f} and {sac[2]:.2f} of PID's error, "
               f"{sum(sac) / 3:.2f} on average",
               f"seeds 0 and 1 take {ppo[0]:.2f} of PID's time, seed 2 takes {ppo[2]:.2f}. The mean, "
               f"{sum(ppo) / 3:.2f}, is within 10 % of PID but no better"]
    assert f"{ppo[0]:.2f}" == f"{ppo[1]:.2f}" and 1 <= sum(ppo) / 3 <= 1.1
    missing = [q for q in quoted if q not in page]
    assert not missing, missing
