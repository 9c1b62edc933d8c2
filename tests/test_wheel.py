"""The package as a user installs it: a wheel built from the checkout's tracked files in a clean folder, installed
into a fresh venv outside the checkout, imports, builds every task (every task package is in the wheel), steps a
plugin model, a model saved with the plugin loads and steps the same in a new process, and the released policies are
there by name (``auv-mujoco policies``, ``evaluate NAME``)."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

USE = """
import sys, mujoco, numpy as np
import auv_mujoco
from auv_mujoco import hydro, tasks
from auv_mujoco.tasks import registry
assert auv_mujoco.__file__.startswith(sys.prefix), auv_mujoco.__file__  # the wheel's, not the checkout's
for domain, task in tasks.ALL_TASKS:
    tasks.load(domain, task, {"random": 0}).reset()
for entry in registry.TASKS:
    registry.constructor(entry.batch)
m = hydro.plugin_model("nps_auv")
d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, 0)
mujoco.mj_step(m, d, 100)
mujoco.mj_saveModel(m, sys.argv[1], None)
np.save(sys.argv[2], d.qpos)
"""

LOAD = """
import sys, mujoco, numpy as np
import auv_mujoco.hydro  # registers the plugin
m = mujoco.MjModel.from_binary_path(sys.argv[1])
assert m.nplugin == 1
d = mujoco.MjData(m)
mujoco.mj_resetDataKeyframe(m, d, 0)
mujoco.mj_step(m, d, 100)
assert np.array_equal(d.qpos, np.load(sys.argv[2])), (d.qpos, np.load(sys.argv[2]))
"""


def _tracked_files(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in filter(None, files.decode().split("\0")):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


@pytest.mark.heavy
def test_a_wheel_of_a_clean_tree_installs_imports_and_runs_outside_the_checkout(tmp_path):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("needs the git checkout (the tracked files make the clean tree)")
    tree, wheels, venv = tmp_path / "tree", tmp_path / "wheels", tmp_path / "venv"
    tree.mkdir()
    _tracked_files(tree)
    built = subprocess.run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "--no-build-isolation", "-w",
                            str(wheels), str(tree)], check=True, capture_output=True, text=True, cwd=tmp_path)
    # every data folder is a listed package (setuptools would warn, and a later setuptools drop its files)
    assert "absent from the `packages` configuration" not in built.stdout + built.stderr
    (wheel,) = wheels.glob("auv_mujoco-*.whl")
    # a venv without its own pip (ensurepip costs seconds): this interpreter's pip installs into it
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, capture_output=True)
    python = venv / "bin" / "python"
    site = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], check=True,
                          capture_output=True, text=True).stdout.strip()
    # the dependencies from this interpreter's environment (no download); the package itself only from the wheel
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True)
    # The checkout's kernels are in the user's numba cache (compiled now if they are not yet): the wheel's are the
    # same sources elsewhere, and its import loads them from there without compiling.
    from auv_mujoco import hydro
    from auv_mujoco.hydro import jit

    assert hydro.available()
    imported = subprocess.run([python, "-P", "-c", "from auv_mujoco import hydro; assert hydro.available()"],
                              capture_output=True, text=True, cwd=tmp_path, env=dict(os.environ, NUMBA_DEBUG_CACHE="1"))
    assert imported.returncode == 0, imported.stderr[-3000:]
    assert f"[cache] index loaded from '{os.path.join(jit.cache_dir(), jit.fingerprint())}" in imported.stdout
    assert "[cache] data saved" not in imported.stdout, [ln for ln in imported.stdout.splitlines() if "saved" in ln]
    model, qpos = tmp_path / "plugin.mjb", tmp_path / "qpos.npy"
    for code in (USE, LOAD):
        out = subprocess.run([python, "-P", "-c", code, str(model), str(qpos)], capture_output=True, text=True,
                             cwd=tmp_path)
        assert out.returncode == 0, out.stderr[-3000:]
    # the released policies by name, from the wheel alone
    cli = venv / "bin" / "auv-mujoco"
    listed = subprocess.run([cli, "policies", "--json"], capture_output=True, text=True, cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr[-3000:]
    assert "paper001-ddpg-100-50-25-fast-s3" in {r["name"] for r in json.loads(listed.stdout)}
    ev = subprocess.run([cli, "evaluate", "paper001-ddpg-100-50-25-fast-s3", "--episodes", "1", "--task-kwarg",
                         "time_limit=20", "--json", "ev.json"], capture_output=True, text=True, cwd=tmp_path)
    assert ev.returncode == 0, ev.stderr[-3000:]
    assert json.loads((tmp_path / "ev.json").read_text())["task"] == "seafloor_following/fast"
