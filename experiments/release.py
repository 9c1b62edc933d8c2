"""Releasing a trained run as a folder anyone can re-evaluate with ``auv-mujoco evaluate``.

The folder holds the policy in the safe format of :mod:`auv_mujoco.train.policy` (``policy.safetensors``, the
actor's weights, at most 1 MB, and ``policy.json``: architecture, observation normalisation, action scaling), which
``evaluate`` and ``render`` load without unpickling anything; the run's record (resolved configuration,
``meta.json``, ``command.txt``, evaluation curve and its plot); the held-out evaluations its table row comes from
and a README with that row and the command that reproduces it. No pickle (SB3 zip, ``.pkl``) is released.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from auv_mujoco.train import policy_format
from auv_mujoco.train.commands import user_command
from auv_mujoco.train.rundir import RunDir

MAX_MODEL_BYTES = 1_000_000
# Where released folders are committed (a reproduction writes them under its results directory first).
PUBLISHED = "experiments/policies"
RUN_FILES = ("config.yaml", "meta.json", "command.txt", "evaluations.json")
FILES_NOTE = ("`policy.safetensors` and `policy.json` (the actor as trained: its weights, and its architecture, "
              "observation normalisation and action scaling; `auv-mujoco evaluate` and `render` load them without "
              "unpickling anything)")


def _config(folder: Path) -> dict:
    from auv_mujoco.train import yamlio

    return yamlio.load(folder / "config.yaml", "configuration") or {}


def _export_best(run_dir: Path, dest: Path, trust: bool) -> None:
    """The run's best model as ``dest/policy.*``: the safe export training wrote beside it, else an export of the
    pickled model (loaded only when this machine wrote it, or ``trust``)."""
    from auv_mujoco.train import policy

    best = run_dir / "best"
    if (best / policy.SPEC).is_file() and (best / policy.WEIGHTS).is_file():
        policy.load_exported(best)  # a complete, consistent pair
        for name in (policy.WEIGHTS, policy.SPEC):
            shutil.copy(best / name, dest / name)
        return
    model, norm, _ = policy.load_run_model(run_dir, trust=trust)
    policy.export(model, dest, **norm)


def upgrade(folder, *, trust: bool = False) -> Path:
    """Convert a folder released before the safe format (``best/best_model.zip``, optional
    ``best/vecnormalize.pkl``) in place: ``policy.*`` written at its top, ``best/`` removed (the README is left to
    edit). Unpickles the old model: only with ``trust`` (you made it, or trust its source)."""
    from auv_mujoco.train import policy
    from auv_mujoco.train import trust as trustmod

    folder = Path(folder)
    old = folder / "best" / "best_model.zip"
    if not old.is_file():
        raise ValueError(f"'{folder}' has no best/best_model.zip to convert")
    if not trust:
        raise trustmod.UntrustedFileError(f"converting '{folder}' unpickles '{old}', which could run any code it "
                                          "holds: pass trust=True if you trust its source")
    algo = json.loads((folder / "meta.json").read_text())["algo"]
    vn = folder / "best" / policy.VECNORMALIZE
    normalize = _config(folder).get("normalize")
    model, norm = policy.load_sb3(old, algo, vn if normalize and vn.is_file() else None)
    policy.export(model, folder, **norm)
    policy.load_exported(folder)
    shutil.rmtree(folder / "best")
    return folder


def _command(dest: Path, result: dict) -> str:
    """The ``auv-mujoco evaluate`` command of a stored evaluation of the policy released in ``dest`` (a baseline's
    with ``--policy``), with the task arguments it recorded."""
    import yaml

    from auv_mujoco.train.policy import BASELINES

    who = f"--policy {result['policy']} --task {result['task']}" if result["policy"] in BASELINES \
        else f"{PUBLISHED}/{dest.name}"
    def value(v):  # YAML in one line: a plain scalar's dump ends its document with "...", not part of the value
        text = yaml.safe_dump(v, default_flow_style=True).strip()
        return text[:-3].strip() if text.endswith("\n...") else text
    args = "".join(f" --task-kwarg '{k}={value(v)}'" for k, v in (result.get("task_kwargs") or {}).items())
    return f"auv-mujoco evaluate {who} --episodes {result['episodes']} --seed-start {result['seed_start']}{args}"


def _fmt(s) -> str:
    if isinstance(s, dict):
        return f"{s['mean']:.3g} ± {s['std']:.2g}"
    return "–" if s is None else f"{s:.3g}"


def release(run_dir, dest, title: str, evaluations: dict, metrics, notes: str = "", trust: bool = False,
            model: str = "best", extra: dict | None = None, study: dict | None = None) -> Path:
    """Write the release folder ``dest`` of ``run_dir``'s best model (``model="final"``: its latest checkpoint).

    ``evaluations``: ``{label: evaluate() result}`` (the first is this policy's; others, e.g. PID on the same
    seeds, are shown beside it); ``metrics``: ``[(summary key, row label)]`` for the README table. ``trust``: export
    a best model this machine did not write (see :func:`_export_best`). ``extra``: ``{file stem: evaluate()
    result}`` stored beside them (other seeds or sensor settings), listed in the README. ``command.txt`` is copied
    with each command as a user types it (:func:`user_command`). ``study``: the study's record of the run (the plan
    it was made under, its steps and training clock), stored as ``study.json``.
    """
    from auv_mujoco.train.policy import WEIGHTS

    run_dir, dest = Path(run_dir), Path(dest)
    if model not in ("best", "final"):
        raise ValueError(f"model must be 'best' or 'final', got {model!r}")
    final = RunDir(run_dir).latest_checkpoint() if model == "final" else None
    if model == "best" and not (run_dir / "best").is_dir():
        raise ValueError(f"'{run_dir}' has no best model (best/) to release")
    if model == "final" and (final is None or not (final / policy_format.SPEC).is_file()):
        raise ValueError(f"'{run_dir}' has no latest checkpoint with a safe export to release")
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    meta = json.loads((run_dir / "meta.json").read_text())
    if final is not None:
        policy_format.load_exported(final)  # a complete, consistent pair
        for name in (policy_format.WEIGHTS, policy_format.SPEC):
            shutil.copy(final / name, dest / name)
    else:
        _export_best(run_dir, dest, trust)
    size = (dest / WEIGHTS).stat().st_size
    if size > MAX_MODEL_BYTES:
        raise ValueError(f"the released model of '{run_dir}' is {size} bytes, over the {MAX_MODEL_BYTES}-byte limit")
    for name in RUN_FILES:
        if (run_dir / name).exists():
            shutil.copy(run_dir / name, dest / name)
    if (dest / "command.txt").exists():
        lines = (dest / "command.txt").read_text().splitlines()
        (dest / "command.txt").write_text("".join(user_command(ln) + "\n" for ln in lines if ln.strip()))
    from auv_mujoco.train import plots

    plots.training_curves(run_dir, dest)
    first = next(iter(evaluations.values()))
    n, start = first["episodes"], first["seed_start"]
    files = {}
    for label, res in evaluations.items():
        files[label] = f"eval_{label.split()[0].lower()}_{start}_{n}.json"
        (dest / files[label]).write_text(json.dumps(res, indent=1, default=float))
    extra_files = {stem: f"{stem}.json" for stem in extra or {}}
    for stem, res in (extra or {}).items():
        (dest / extra_files[stem]).write_text(json.dumps(res, indent=1, default=float))
    if study is not None:
        (dest / "study.json").write_text(json.dumps(study, indent=1, default=float))
    evals = json.loads((run_dir / "evaluations.json").read_text()) if (run_dir / "evaluations.json").exists() else []
    steps = max((e["timesteps"] for e in evals), default=0)
    cmd = f"auv-mujoco evaluate {PUBLISHED}/{dest.name} --episodes {n} --seed-start {start}"
    md = [f"# {title}", "", f"Task `{first['task']}`, {meta['algo'].upper()}, seed {meta['seed']}, trained at commit "
          f"`{meta['git_commit'][:7]}` (auv_mujoco {meta['package_version']}), started {meta['started']}; last "
          f"evaluation during training at {steps} steps. Training command(s), from `command.txt`:", "", "```",
          *(dest / "command.txt").read_text().strip().splitlines(), "```", "",
          f"Held-out evaluation, mean ± std over the {n} episodes of seeds {start}..{start + n - 1}:", "", "```",
          cmd, "```", "", "| metric | " + " | ".join(evaluations) + " |", "|---|" + "---|" * len(evaluations)]
    for key, label in metrics:
        md.append(f"| {label} | " + " | ".join(_fmt(r["summary"].get(key)) for r in evaluations.values()) + " |")
    md += ["", f"Files: {FILES_NOTE}, `config.yaml` (resolved configuration), "
           "`meta.json`, `command.txt`, `evaluations.json` and `training_curves.png` (the evaluation curve of the "
           "run), " + ", ".join(f"`{f}` ({label}, every metric per episode)" for label, f in files.items())
           + (", `study.json` (the study's plan for this run, its steps and training clock)" if study else "") + "."]
    if extra_files:
        md += ["", "Further evaluations, every metric per episode, each from the command beside it:", ""]
        md += [f"- `{f}`: `{_command(dest, extra[stem])}`" for stem, f in extra_files.items()]
    if notes:
        md += ["", notes]
    (dest / "README.md").write_text("\n".join(md) + "\n")
    return dest
