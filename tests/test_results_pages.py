"""The published results pages quote only stored numbers: each table in ``docs/results`` against the files it was
made from (the page's JSON record and the releases' evaluation files)."""

import json
from pathlib import Path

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
