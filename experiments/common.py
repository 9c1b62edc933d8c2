"""What the reproductions share: training a run to a budget (or continuing it), versions, copying results."""

from __future__ import annotations

import json
import platform
import shutil
import time
from pathlib import Path


def start(out, plan: dict) -> tuple[Path, dict]:
    """The results directory (created) and a copy of the budget; plots go to files (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return out, dict(plan)


def steps_done(run_dir: Path) -> int:
    try:
        return int(json.loads((Path(run_dir) / "checkpoints" / "state.json").read_text())["num_timesteps"])
    except (OSError, ValueError, KeyError):
        return 0


def train_to_budget(task: str, algo: str, config: str, run_dir: Path, plan: dict, seed: int = 0) -> float:
    """Train ``run_dir`` to ``plan["timesteps"]`` (continuing an earlier run there); returns the seconds spent."""
    from auv_mujoco.train.runner import train

    t0 = time.time()
    if (Path(run_dir) / "checkpoints" / "latest.zip").exists():
        if steps_done(run_dir) < plan["timesteps"]:
            train(task, timesteps=plan["timesteps"], resume=str(run_dir), progress_bar=False,
                  max_minutes=plan.get("max_minutes"))
    else:
        train(task, algo, config, None, seed, plan.get("n_envs", 1), plan["timesteps"], str(run_dir), None,
              plan.get("overrides", ()), progress_bar=False, max_minutes=plan.get("max_minutes"))
    return time.time() - t0


def training_episodes(run_dir: Path) -> int:
    """Episodes finished in training (the monitor files: a JSON line and a header, then one line each)."""
    return sum(max(0, len(f.read_text().splitlines()) - 2) for f in (Path(run_dir) / "monitor").glob("*.csv"))


def versions() -> str:
    import mujoco
    import stable_baselines3
    import torch

    import auv_mujoco

    return (f"auv_mujoco {auv_mujoco.__version__}, mujoco {mujoco.__version__}, stable-baselines3 "
            f"{stable_baselines3.__version__}, torch {torch.__version__}, Python {platform.python_version()}, "
            f"{platform.machine()}; {time.strftime('%Y-%m-%d')}")


def how_made(paper: str, quick: bool, extra: str = "") -> list[str]:
    """The closing section of a results page: the command, the versions and ``extra``."""
    return ["", "## How this was made", "", "```", f"auv-mujoco reproduce {paper}" + (" --quick" if quick else ""),
            "```", "", f"{versions()}.{' ' + extra if extra else ''}", ""]


def copy_to(docs, files) -> None:
    if docs is None:
        return
    docs = Path(docs)
    docs.mkdir(parents=True, exist_ok=True)
    for f in files:
        shutil.copy(f, docs / Path(f).name)
