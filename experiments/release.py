"""Releasing a trained run as a folder anyone can re-evaluate with ``auv-mujoco evaluate``.

The folder holds the model (``best/best_model.zip``, at most 1 MB), the run's record (resolved configuration,
``meta.json``, ``command.txt``, evaluation curve and its plot), the held-out evaluations its table row comes from
and a README with that row and the command that reproduces it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

MAX_MODEL_BYTES = 1_000_000
# Where released folders are committed (a reproduction writes them under its results directory first).
PUBLISHED = "experiments/policies"
RUN_FILES = ("config.yaml", "meta.json", "command.txt", "evaluations.json")


def inference_only(src: Path, dest: Path, algo: str) -> None:
    """Save the model at ``src`` to ``dest`` with what acting does not use emptied: off-policy critics and target
    networks zeroed (they compress to almost nothing) and fresh optimisers. The actor, and so every action, is
    bit-identical; the file evaluates and renders, it does not continue training."""
    import torch

    from auv_mujoco.train.runner import ALGO_CLASSES

    model = ALGO_CLASSES[algo].load(src, device="cpu")
    policy = model.policy
    with torch.no_grad():
        for name in ("critic", "critic_target", "actor_target"):  # DDPG / TD3 / SAC; PPO has none of them
            if hasattr(policy, name):
                for p in getattr(policy, name).parameters():
                    p.zero_()
    for name in ("actor", "critic"):
        net = getattr(policy, name, None)
        if net is not None and getattr(net, "optimizer", None) is not None:
            net.optimizer = type(net.optimizer)(net.parameters(), **net.optimizer.defaults)
    if getattr(policy, "optimizer", None) is not None:  # on-policy: one optimiser for the whole policy
        policy.optimizer = type(policy.optimizer)(policy.parameters(), **policy.optimizer.defaults)
    model.save(dest)
    _deflate(Path(dest))


def _deflate(path: Path) -> None:
    """Rewrite the zip with every member compressed (stable-baselines3 stores them uncompressed; the emptied
    networks then take almost no room)."""
    import zipfile

    with zipfile.ZipFile(path) as z:
        members = [(info, z.read(info)) for info in z.infolist()]
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=9) as z:
        for info, data in members:
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)


def _fmt(s) -> str:
    if isinstance(s, dict):
        return f"{s['mean']:.3g} ± {s['std']:.2g}"
    return "–" if s is None else f"{s:.3g}"


def release(run_dir, dest, title: str, evaluations: dict, metrics, notes: str = "") -> Path:
    """Write the release folder ``dest`` of ``run_dir``'s best model.

    ``evaluations``: ``{label: evaluate() result}`` (the first is this policy's; others, e.g. PID on the same
    seeds, are shown beside it); ``metrics``: ``[(summary key, row label)]`` for the README table.
    """
    run_dir, dest = Path(run_dir), Path(dest)
    model = run_dir / "best" / "best_model.zip"
    if not model.exists():
        raise ValueError(f"'{run_dir}' has no best model (best/best_model.zip) to release")
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "best").mkdir(parents=True)
    meta = json.loads((run_dir / "meta.json").read_text())
    inference_only(model, dest / "best" / "best_model.zip", meta["algo"])
    size = (dest / "best" / "best_model.zip").stat().st_size
    if size > MAX_MODEL_BYTES:
        raise ValueError(f"the released model of '{run_dir}' is {size} bytes, over the {MAX_MODEL_BYTES}-byte limit")
    if (run_dir / "best" / "vecnormalize.pkl").exists():
        shutil.copy(run_dir / "best" / "vecnormalize.pkl", dest / "best")
    for name in RUN_FILES:
        if (run_dir / name).exists():
            shutil.copy(run_dir / name, dest / name)
    from auv_mujoco.train import plots

    plots.training_curves(run_dir, dest)
    first = next(iter(evaluations.values()))
    n, start = first["episodes"], first["seed_start"]
    files = {}
    for label, res in evaluations.items():
        files[label] = f"eval_{label.split()[0].lower()}_{start}_{n}.json"
        (dest / files[label]).write_text(json.dumps(res, indent=1, default=float))
    evals = json.loads((run_dir / "evaluations.json").read_text()) if (run_dir / "evaluations.json").exists() else []
    steps = max((e["timesteps"] for e in evals), default=0)
    cmd = f"auv-mujoco evaluate {PUBLISHED}/{dest.name} --episodes {n} --seed-start {start}"
    md = [f"# {title}", "", f"Task `{first['task']}`, {meta['algo'].upper()}, seed {meta['seed']}, trained at commit "
          f"`{meta['git_commit'][:7]}` (auv_mujoco {meta['package_version']}), started {meta['started']}; last "
          f"evaluation during training at {steps} steps. Training command(s), from `command.txt`:", "", "```",
          *(run_dir / "command.txt").read_text().strip().splitlines(), "```", "",
          f"Held-out evaluation, mean ± std over the {n} episodes of seeds {start}..{start + n - 1}:", "", "```",
          cmd, "```", "", "| metric | " + " | ".join(evaluations) + " |", "|---|" + "---|" * len(evaluations)]
    for key, label in metrics:
        md.append(f"| {label} | " + " | ".join(_fmt(r["summary"].get(key)) for r in evaluations.values()) + " |")
    md += ["", "Files: `best/best_model.zip` (the stable-baselines3 model, inference only: critic, target networks "
           "and optimiser state emptied, the actor as trained), `config.yaml` (resolved configuration), "
           "`meta.json`, `command.txt`, `evaluations.json` and `training_curves.png` (the evaluation curve of the "
           "run), " + ", ".join(f"`{f}` ({label}, every metric per episode)" for label, f in files.items()) + "."]
    if notes:
        md += ["", notes]
    (dest / "README.md").write_text("\n".join(md) + "\n")
    return dest
