"""Episodes drawn on the host by the CPU task itself, for the Warp backend's batched tasks.

World ``i``'s generator is ``RandomState(seed + i)``, as ``SyncVectorEnv`` seeds its env ``i``, and each episode is
the CPU task's ``initialize_episode`` on a CPU physics: so world ``i``'s episodes are the CPU env's. Each world holds
its next episode on the device; a world that ends takes it at once (no host synchronisation), and every
:attr:`REFILL_EVERY` control steps the host draws new ones for the worlds that used theirs (one synchronisation per
refill). A world that ends twice between refills replays its episode, counted in :attr:`starved`.
"""

from __future__ import annotations

import numpy as np
import torch

from auv_mujoco import tasks
from auv_mujoco.tasks.warp_scene import free


class HostEpisodes:
    """Base of a batched task whose episodes the CPU task draws. Subclasses set :attr:`FIELDS` (name -> shape per
    world) and implement :meth:`read` (the CPU env's episode as those fields) and :meth:`started` (apply the fields
    of the restarted worlds)."""

    REFILL_EVERY = 16  # control steps between host refills
    FIELDS: dict = {}

    def __init__(self, num_envs: int, **task_kwargs):
        self.cpu_kwargs = dict(task_kwargs)

    def bind(self, venv) -> None:
        self.env = venv
        dev, n = venv.device, venv.num_envs
        self._cpu = tasks.load(venv.domain, venv.task_name, {"random": 0, **self.cpu_kwargs})
        fields = {"qpos": (venv.qpos.shape[1],), "qvel": (venv.qvel.shape[1],), "act": (venv.act.shape[1],),
                  **self.FIELDS}
        self.fields = fields
        self.live = {k: torch.zeros((n, *s), dtype=torch.float32, device=dev) for k, s in fields.items()}
        self.next = {k: torch.zeros((n, *s), dtype=torch.float32, device=dev) for k, s in fields.items()}
        self.full = torch.zeros(n, dtype=torch.bool, device=dev)
        self.starved = torch.zeros(n, dtype=torch.int64, device=dev)
        self._since_refill = 0
        self._generators: list = []

    def seed(self, seed) -> None:
        base = int(np.random.SeedSequence().generate_state(1)[0] % 2**31) if seed is None else int(seed)
        self._generators = [np.random.RandomState(base + i) for i in range(self.env.num_envs)]
        self.full[:] = False
        self.refill()

    def refill(self) -> None:
        """The next episode of every world that has none (a host synchronisation)."""
        worlds = torch.nonzero(~self.full).flatten().tolist()
        if not worlds:
            return
        rows = {k: np.zeros((len(worlds), *s)) for k, s in self.fields.items()}
        cpu = self._cpu
        for j, w in enumerate(worlds):
            cpu.task._random = self._generators[w]
            cpu.reset()
            d = cpu.physics.data
            values = {"qpos": d.qpos, "qvel": d.qvel, "act": d.act, **self.read(cpu)}
            for k in self.fields:
                rows[k][j] = values[k]
        index = torch.as_tensor(worlds, device=self.env.device)
        for k, value in rows.items():
            self.next[k][index] = torch.as_tensor(value, dtype=torch.float32, device=self.env.device)
        self.full[index] = True

    def restart(self, mask: torch.Tensor) -> None:
        env = self.env
        self.starved += (mask & ~self.full).to(self.starved.dtype)
        for k in self.fields:
            shape = (-1,) + (1,) * (self.live[k].dim() - 1)
            self.live[k] = torch.where(mask.view(shape), self.next[k], self.live[k])
        self.full &= ~mask
        m = mask[:, None]
        env.qpos[:] = torch.where(m, self.live["qpos"], env.qpos)
        env.qvel[:] = torch.where(m, self.live["qvel"], env.qvel)
        env.act[:] = torch.where(m, self.live["act"], env.act)
        self.started(mask)

    def before_step(self) -> None:
        self._since_refill += 1
        if self._since_refill >= self.REFILL_EVERY:
            self._since_refill = 0
            self.refill()

    def close(self) -> None:
        cpu, self._cpu = getattr(self, "_cpu", None), None
        if cpu is not None:
            free(cpu)

    def read(self, cpu_env) -> dict:  # pragma: no cover - every task reads its own
        raise NotImplementedError

    def started(self, mask: torch.Tensor) -> None:  # pragma: no cover - every task applies its own
        raise NotImplementedError
