"""A sweep's progress: trials done / running / failed / pending and the best so far, printed on each change and
written to ``progress.json``."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from auv_mujoco.train.rundir import atomic_write
from auv_mujoco.train.sweep.expansion import Sweep


class Progress:
    """Trials done / running / failed / pending and the best so far: one line on each change, and
    ``progress.json`` in the sweep directory."""

    def __init__(self, sweep: Sweep, sweep_dir: Path, backend: str, stream=None, quiet=False):
        self.sweep, self.dir, self.backend = sweep, Path(sweep_dir), backend
        self.stream = stream or sys.stdout
        self.quiet = quiet
        self.state = {t.trial_id: "pending" for t in sweep.trials}
        self.values: dict[str, float] = {}
        self.started = time.time()
        self._last = None

    def record(self, tid: str, state: str, result: dict | None = None) -> None:
        """Note the trial's state (and its metric, from an ``ok`` result) without showing it."""
        self.state[tid] = state
        if result is not None and result.get("status") == "ok":
            v = (result.get("metrics") or {}).get(self.sweep.metric)
            if isinstance(v, (int, float)):
                self.values[tid] = float(v)

    def set(self, tid: str, state: str, result: dict | None = None) -> None:
        self.record(tid, state, result)
        self.show()

    def counts(self) -> dict:
        c = dict(done=0, running=0, failed=0, pending=0, retrying=0)
        for s in self.state.values():
            c[s] = c.get(s, 0) + 1
        return c

    def best(self):
        """``(trial id, value)`` of the best trial so far by the sweep's metric and mode; ``None`` before one."""
        if not self.values:
            return None
        pick = max if self.sweep.mode == "max" else min
        tid = pick(self.values, key=lambda k: self.values[k])
        return tid, self.values[tid]

    def line(self) -> str:
        c = self.counts()
        text = (f"sweep {self.sweep.name}: {c['done']}/{len(self.state)} done, {c['running']} running, "
                f"{c['failed']} failed, {c['pending'] + c['retrying']} pending")
        if c["retrying"]:
            text += f" ({c['retrying']} to retry)"
        b = self.best()
        if b is not None:
            text += f" | best {self.sweep.metric} {b[1]:.4g} ({b[0]})"
        return text

    def show(self) -> None:
        text = self.line()
        if text == self._last:
            return
        self._last = text
        if not self.quiet:
            print(f"[{time.time() - self.started:6.0f} s] {text}", file=self.stream, flush=True)
        b = self.best()
        atomic_write(self.dir / "progress.json", json.dumps(dict(
            backend=self.backend, counts=self.counts(), total=len(self.state), states=self.state,
            metric=self.sweep.metric, mode=self.sweep.mode, best=None if b is None else dict(trial=b[0], value=b[1]),
            elapsed_s=round(time.time() - self.started, 1)), indent=1))
