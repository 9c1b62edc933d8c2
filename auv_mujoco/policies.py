"""The released policies, by name: the pickle-free folders of ``experiments/policies/`` shipped inside the package.

Each release is a folder named for what it is (``paper001-ddpg-100-50-25-fast-s3``): the actor in the safe format
(``policy.safetensors`` + ``policy.json``), the run's record (``config.yaml``, ``meta.json``, ``command.txt``,
``evaluations.json``), its held-out evaluations (``eval_*.json``) and a README with its table row. They are package
data of ``auv_mujoco.experiments`` (about 8 MB), so a wheel carries the same files as a clone, versioned with the code
that defines their tasks' observations.

    >>> from auv_mujoco import policies
    >>> policies.names()[:1]
    ['paper000-ddpg-position-s0']
    >>> actor = policies.load("paper002-ppo-s0")         # an ExportedActor: actor.predict(flat_observation)

Every command that takes a run directory or a release folder takes a release's name too (``resolve``).
"""

from __future__ import annotations

import importlib.resources
import re
from pathlib import Path

from auv_mujoco.train import safeio
from auv_mujoco.train.policy_format import SPEC, load_exported

#: A release's name: what :func:`names` lists, and all that :func:`resolve` takes for one (no path separators).
NAME = re.compile(r"^paper\d{3}-[a-z0-9]+(-[a-z0-9]+)*$")


def folder() -> Path:
    """Where the installed releases are (``experiments/policies`` in a clone, inside the package in a wheel)."""
    return Path(str(importlib.resources.files("auv_mujoco.experiments") / "policies"))


def names() -> list[str]:
    """The released policies' names, sorted."""
    root = folder()
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir() if NAME.match(p.name) and (p / SPEC).is_file())


def path(name: str) -> Path:
    """The folder of release ``name``; ValueError listing the names."""
    if isinstance(name, str) and NAME.match(name) and (folder() / name / SPEC).is_file():
        return folder() / name
    raise ValueError(f"no released policy named {name!r}; released: {', '.join(names()) or '(none installed)'}")


def is_name(source) -> bool:
    """Whether ``source`` reads as a release's name rather than a path (no path of that name exists here)."""
    return isinstance(source, str) and bool(NAME.match(source)) and not Path(source).exists()


def resolve(source):
    """``source`` with a release's name replaced by its folder (ValueError listing the names for a name that is
    none); a path, or anything else, unchanged."""
    return path(source) if is_name(source) else source


def load(name: str):
    """The actor of release ``name`` (:class:`~auv_mujoco.train.policy_format.ExportedActor`; nothing unpickled)."""
    return load_exported(path(name))


def evaluation(name_or_folder) -> Path:
    """The release's own held-out evaluation (``eval_*.json`` of the policy, not a baseline's, on the task it was
    trained on: its configuration's task arguments, a corrected task's included): the one over most episodes.
    ValueError where it has none."""
    from auv_mujoco.train import yamlio

    root = Path(resolve(name_or_folder))
    cfg = yamlio.load(root / "config.yaml", "configuration") if (root / "config.yaml").is_file() else None
    own = (cfg.get("task_kwargs") if isinstance(cfg, dict) else None) or {}
    best, most = None, -1
    for f in sorted(root.glob("eval*.json")):
        doc = safeio.load_json(f, "evaluation")
        if not isinstance(doc, dict) or str(doc.get("policy")) in ("pid", "zero", "random") or \
                (doc.get("task_kwargs") or {}) != own:
            continue  # a baseline's, or one under other task arguments (a robustness row)
        n = doc.get("episodes") if isinstance(doc.get("episodes"), int) else -1
        if n > most:
            best, most = f, n
    if best is None:
        raise ValueError(f"release '{root.name}' has no evaluation of its policy (eval_*.json)")
    return best


def info(name: str) -> dict:
    """What a release is: its task, algorithm and architecture (its record), its README's title, and its own held-out
    evaluation (episodes, first seed, success rate, mean return)."""
    root = path(name)
    meta = safeio.load_json(root / "meta.json", "release record")
    from auv_mujoco.train import yamlio

    cfg = yamlio.load(root / "config.yaml", "configuration") or {}
    for label, record in (("meta.json", meta), ("config.yaml", cfg)):
        if not isinstance(record, dict):
            raise ValueError(f"{root / label} is not a mapping (a {type(record).__name__})")
    try:
        lines = (root / "README.md").read_text().splitlines() if (root / "README.md").is_file() else []
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read {root / 'README.md'}: {exc}") from None
    title = lines[0].lstrip("# ").strip() if lines else ""
    out = {"name": name, "task": meta.get("task"), "algo": meta.get("algo"), "arch": cfg.get("net_arch"),
           "seed": meta.get("seed"), "title": title}
    try:
        ev = safeio.load_json(evaluation(root), "evaluation")
    except ValueError:
        return {**out, "episodes": None, "seed_start": None, "success_rate": None, "return": None}
    s = ev.get("summary", {})
    ret = s.get("return")
    return {**out, "episodes": ev.get("episodes"), "seed_start": ev.get("seed_start"),
            "success_rate": s.get("success_rate"), "return": ret.get("mean") if isinstance(ret, dict) else ret}


def evaluation_file(arg):
    """An evaluation JSON's path, or a release (its name or folder) as its own stored held-out evaluation
    (``auv-mujoco compare`` takes both)."""
    if is_name(arg) or Path(arg, SPEC).is_file():
        return evaluation(arg)
    return arg


def catalog() -> tuple[list[dict], dict[str, str]]:
    """``(rows, damaged)``: :func:`info` of every release that reads, and for each one that does not, why."""
    rows, damaged = [], {}
    for n in names():
        try:
            rows.append(info(n))
        except ValueError as exc:
            damaged[n] = str(exc)
    return rows, damaged


def print_catalog(as_json: bool = False) -> dict[str, str]:
    """``auv-mujoco policies``: every release's :func:`info`, as a table or JSON; returns the damaged ones (name ->
    why), which are left out."""
    import json

    rows, damaged = catalog()
    if as_json:
        print(json.dumps(rows, indent=1))
        return damaged
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"released policies ({folder()}); evaluate one: auv-mujoco evaluate NAME")
    for col in ("name", "task", "algo", "arch", "held-out evaluation", "success", "return", "what"):
        t.add_column(col, justify="right" if col in ("success", "return") else "left")
    for r in rows:
        seeds = (f"{r['episodes']} episodes, seeds {r['seed_start']}..{r['seed_start'] + r['episodes'] - 1}"
                 if r["episodes"] else "-")
        t.add_row(r["name"], str(r["task"]), str(r["algo"]), str(r["arch"] or "-"), seeds,
                  "-" if r["success_rate"] is None else f"{r['success_rate']:.0%}",
                  "-" if r["return"] is None else f"{r['return']:.0f}", r["title"])
    Console(width=200).print(t)
    return damaged
