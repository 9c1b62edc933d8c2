"""What happens during ``learn``: checkpoints (on steps and on wall time), evaluations with the best model kept,
stop requests, the wall-clock budget, and progress lines."""

from __future__ import annotations

import json
import signal
import sys
import time
from contextlib import contextmanager

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from auv_mujoco.train import checkpoint
from auv_mujoco.train.rundir import RunDir, atomic_write


class StopRequest:
    """SIGINT / SIGTERM turned into a flag that the next training step honours. Installed for a whole session:
    most of the time goes to MuJoCo's C-level hydrodynamics callback, where a KeyboardInterrupt is swallowed, so a
    signal while the environments are stepped would otherwise be lost. While the session is set up
    (:meth:`setting_up`: nothing trained yet, nothing to save) a signal raises KeyboardInterrupt at once instead."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)
    MESSAGE = "stopped while setting up, before any training step"

    def __init__(self):
        self.requested = False
        self._at_once = False

    def __call__(self, signum, frame):
        self.requested = True
        if self._at_once:
            self._at_once = False  # one KeyboardInterrupt: the clean-up after it runs undisturbed
            raise KeyboardInterrupt(self.MESSAGE)

    @contextmanager
    def setting_up(self):
        """Signals stop the block at once; one swallowed by a C callback inside it stops it at its end."""
        if self.requested:
            raise KeyboardInterrupt(self.MESSAGE)
        self._at_once = True
        try:
            yield self
        finally:
            self._at_once = False
        if self.requested:
            raise KeyboardInterrupt(self.MESSAGE)

    @contextmanager
    def installed(self):
        previous = {s: signal.signal(s, self) for s in self.SIGNALS}
        try:
            yield self
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)


def score(entry: dict) -> tuple:
    """Ranking of an evaluation: success rate, criterion fraction, return where the task has them."""
    if "success_rate" in entry:
        return entry["success_rate"], entry.get("criterion_fraction", 0.0), entry["mean_return"]
    return (entry["mean_return"],)


class RunCallback(BaseCallback):
    """Periodic atomic checkpoints, evaluation on held-out seeds with the best model kept, and progress.

    ``checkpoint_seconds``: the latest checkpoint is also written this often in wall time, so a kill loses at most
    that much training. ``progress_s``: a progress line on ``stream`` this often (None: silent).
    """

    def __init__(self, run: RunDir, cfg: dict, eval_env, *, total: int, noise=None, wall_limit_s=None,
                 min_timesteps: int | None = None, checkpoint_seconds: float = 60.0, clock_start: float | None = None,
                 history=(), best=None, progress_s: float | None = None, stream=None, stop: StopRequest | None = None):
        super().__init__()
        self.run, self.cfg, self.eval_env, self.noise, self.total = run, cfg, eval_env, noise, int(total)
        self.history, self.best = list(history), best
        self.t0 = time.time() if clock_start is None else clock_start  # training time continues over resumes
        self.session_t0 = time.time()
        self.eval_dt = None if eval_env is None else float(eval_env.get_attr("control_dt")[0])
        self.succeeded = False  # stop_on_success: every evaluation episode met the task's criterion
        self.deadline = None if wall_limit_s is None else time.time() + wall_limit_s
        self.min_timesteps = int(min_timesteps or 0)  # the deadline stops the run only past these steps
        self.stop = stop if stop is not None else StopRequest()
        self.checkpoint_seconds = float(checkpoint_seconds)
        self.last_checkpoint = time.time()
        self.progress_s, self.stream = progress_s, stream or sys.stdout
        self.last_progress = time.time()
        self._steps_at_start = None
        self._due = None  # a checkpoint to write at the end of this rollout: "periodic", "latest" or None
        self.interrupted = False  # _on_step returned False: SB3 left that step unstored

    @property
    def elapsed_s(self) -> float:
        return time.time() - self.t0

    @property
    def stop_requested(self) -> bool:
        return self.stop.requested

    def save_checkpoint(self, periodic: bool = False) -> None:
        checkpoint.save(self.run, self.model, noise=self.noise, elapsed_s=self.elapsed_s, periodic=periodic)
        self.last_checkpoint = time.time()

    def _on_training_start(self) -> None:
        self._steps_at_start = self.num_timesteps

    def _on_step(self) -> bool:
        n, n_envs = self.num_timesteps, self.training_env.num_envs
        if self.stop_requested or (self.deadline is not None and time.time() > self.deadline
                                   and n >= self.min_timesteps):
            self.interrupted = True  # Ctrl-C / SIGTERM / the wall-clock budget: the final checkpoint follows
            return False
        if n % int(self.cfg.get("checkpoint_freq", 10000)) < n_envs:
            self._due = "periodic"
        elif time.time() - self.last_checkpoint >= self.checkpoint_seconds and self._due is None:
            self._due = "latest"
        if self.eval_env is not None and n % int(self.cfg.get("eval_freq", 5000)) < n_envs:
            self.evaluate()
        if self.progress_s is not None and time.time() - self.last_progress >= self.progress_s:
            self.print_progress()
        self.interrupted = self.succeeded
        return not self.succeeded

    def _on_rollout_end(self) -> None:
        # Here, not in _on_step: SB3 stores the step's transition after _on_step, so a checkpoint taken there would
        # hold a replay buffer one transition behind its step count.
        if self._due is not None:
            self.save_checkpoint(periodic=self._due == "periodic")
            self._due = None

    def finish_interrupted_step(self) -> None:
        """After ``_on_step`` stopped training: do what SB3 would have done next with that step (store its
        transition, count its episode, reset the noise), so the final checkpoint is one consistent state."""
        m, loc = self.model, self.locals
        if not self.interrupted or getattr(m, "replay_buffer", None) is None or "buffer_actions" not in loc:
            return
        self.interrupted = False
        m._update_info_buffer(loc["infos"], loc["dones"])
        m._store_transition(m.replay_buffer, loc["buffer_actions"], loc["new_obs"], loc["rewards"], loc["dones"],
                            loc["infos"])
        for idx, done in enumerate(loc["dones"]):
            if done:
                m._episode_num += 1
                if loc.get("action_noise") is not None:
                    loc["action_noise"].reset(**(dict(indices=[idx]) if len(loc["dones"]) > 1 else {}))

    def print_progress(self) -> None:
        self.last_progress = now = time.time()
        n = self.num_timesteps
        rate = (n - (self._steps_at_start or 0)) / max(now - self.session_t0, 1e-9)
        eta = (self.total - n) / rate / 60 if rate > 0 else float("nan")
        text = (f"[{self.elapsed_s:7.0f} s] {n:,}/{self.total:,} steps ({100 * n / max(self.total, 1):.1f} %), "
                f"{rate:.0f} steps/s, ~{eta:.1f} min left")
        if self.deadline is not None:
            text += f" (wall-clock cap in {(self.deadline - now) / 60:.1f} min)"
        if self.history:
            last = self.history[-1]
            text += f"; evaluation at {last['timesteps']:,}: return {last['mean_return']:.1f}"
            if "success_rate" in last:
                text += f", success {last['success_rate']:.2f}"
        print(text, file=self.stream, flush=True)

    def evaluate(self):
        """Deterministic episodes on the held-out evaluation environment (the same seeds every time with
        ``eval_seed_start``: validation episodes); the best model is kept.

        Where the task defines the paper's success criterion (seafloor following) or signals reaching its goal
        (obstacle course, position), models are ranked by success rate, then mean criterion fraction (where
        defined), then return; otherwise by return. ``stop_on_success`` ends training once every evaluation
        episode succeeds.
        """
        if isinstance(self.model.get_env(), VecNormalize):
            self.eval_env.obs_rms = self.model.get_env().obs_rms
        start = self.cfg.get("eval_seed_start")
        rows = [self._episode(None if start is None else int(start) + k)
                for k in range(int(self.cfg.get("eval_episodes", 3)))]
        returns = np.array([r["return"] for r in rows])
        entry = dict(timesteps=self.num_timesteps, mean_return=float(returns.mean()), std_return=float(returns.std()),
                     wall_s=time.time(), elapsed_s=self.elapsed_s)
        if "success" in rows[0]:
            entry["success_rate"] = float(np.mean([r["success"] for r in rows]))
            self.logger.record("eval/success_rate", entry["success_rate"])
        if "paper001_criterion_fraction" in rows[0]:
            entry["criterion_fraction"] = float(np.mean([r["paper001_criterion_fraction"] for r in rows]))
            self.logger.record("eval/criterion_fraction", entry["criterion_fraction"])
        self.history.append(entry)
        self.logger.record("eval/mean_return", entry["mean_return"])
        atomic_write(self.run.evaluations_path, json.dumps(self.history, indent=1))
        s = score(entry)
        if self.best is None or s > tuple(self.best):
            self.best = s
            checkpoint.save_best(self.run, self.model, s, entry)
        if self.cfg.get("stop_on_success") and entry.get("success_rate") == 1.0:
            self.succeeded = True

    def _episode(self, seed: int | None = None) -> dict:
        """One deterministic evaluation episode (of ``seed``; None: the evaluation environment's next): its return
        and, where defined, the task's criterion or success."""
        env, dt = self.eval_env, self.eval_dt
        if seed is not None:
            env.seed(seed)  # applied by the reset below
        obs, done, total, t, signals = env.reset(), False, 0.0, [], {}
        while not done:
            action, _ = self.model.predict(obs, deterministic=True)
            obs, reward, dones, infos = env.step(action)
            done, total = bool(dones[0]), total + float(reward[0])
            t.append(len(t) * dt + dt)
            for key, value in infos[0].items():
                if isinstance(value, (float, int, np.floating)) and not isinstance(value, bool) \
                        and not key.startswith("reward/"):
                    signals.setdefault(key, []).append(float(value))
        criterion = env.env_method("criterion", t, signals, indices=0)[0]  # the task's own (AUVEnv.criterion)
        out = dict(criterion, **{"return": total})
        if "success" not in out and "success" in signals:  # the task signals reaching its goal
            out["success"] = bool(max(signals["success"]) > 0)
        return out
