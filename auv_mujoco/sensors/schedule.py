"""Sensors at control steps only, via MuJoCo's sensor-disable flag (``mjDSBL_SENSOR``).

A 225-beam sonar costs far more than the physics it rides on (``benchmarks/bench_sonar.py``), and a controller
reads it once per control step, not at every physics substep. Two ways to pay for it once per control step:

* :class:`SensorSchedule` ``.step``: the first ``substeps - 1`` physics steps run with sensors disabled and the
  last with them enabled, so ``sensordata`` is bit-identical to computing sensors at every step (MuJoCo evaluates
  them at the start of ``mj_step``, i.e. for the state one substep before the new ``qpos``). Extra cost: nothing
  beyond one sensor evaluation.
* :func:`compute_sensors`: evaluate the sensors for the *current* state (after a reset, or for a reading aligned
  with ``qpos``). Costs one ``mj_forward`` (stage ``"acc"``) or less for position-only sensors (``"pos"``: the
  sonar, altimeter, depth, heading), on top of the sensors themselves.

The disable flag lives in ``model.opt`` and so applies to every ``MjData`` of that model; both helpers restore
the flag as they found it.
"""

from __future__ import annotations

import mujoco

_FLAG = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_STAGES = ("pos", "vel", "acc")


def disable_sensors(model: mujoco.MjModel) -> None:
    """Stop MuJoCo computing sensors (``mj_step`` / ``mj_forward`` leave ``sensordata`` as it was)."""
    model.opt.disableflags |= _FLAG


def enable_sensors(model: mujoco.MjModel) -> None:
    """Let MuJoCo compute sensors again."""
    model.opt.disableflags &= ~_FLAG


def sensors_disabled(model: mujoco.MjModel) -> bool:
    return bool(model.opt.disableflags & _FLAG)


def compute_sensors(model: mujoco.MjModel, data: mujoco.MjData, stage: str = "acc") -> None:
    """Compute ``data.sensordata`` for the current state, whatever the disable flag says.

    stage: ``"pos"`` evaluates position sensors only (``mj_fwdPosition`` + ``mj_sensorPos``), ``"vel"`` adds
    velocity sensors, ``"acc"`` all of them through ``mj_forward``. Sensors of a later stage keep old values.
    """
    if stage not in _STAGES:
        raise ValueError(f"stage must be one of {_STAGES}, got {stage!r}")
    was_disabled = sensors_disabled(model)
    enable_sensors(model)
    try:
        if stage == "acc":
            mujoco.mj_forward(model, data)
        else:
            mujoco.mj_fwdPosition(model, data)
            mujoco.mj_sensorPos(model, data)
            if stage == "vel":
                mujoco.mj_fwdVelocity(model, data)
                mujoco.mj_sensorVel(model, data)
    finally:
        if was_disabled:
            disable_sensors(model)


class SensorSchedule:
    """``substeps`` physics steps per control step, with the sensors computed in the last one only.

    substeps: physics steps (of ``model.opt.timestep`` s each) per control step, a positive integer.
    """

    def __init__(self, model: mujoco.MjModel, substeps: int):
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps <= 0:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        self.model, self.substeps = model, substeps

    @property
    def control_dt(self) -> float:
        """Control period (s)."""
        return self.substeps * self.model.opt.timestep

    def step(self, data: mujoco.MjData) -> None:
        """Advance one control step; afterwards ``data.sensordata`` equals that of an always-on simulation."""
        m = self.model
        was_disabled = sensors_disabled(m)
        try:
            disable_sensors(m)
            for _ in range(self.substeps - 1):
                mujoco.mj_step(m, data)
            enable_sensors(m)
            mujoco.mj_step(m, data)
        finally:
            if was_disabled:
                disable_sensors(m)
            else:
                enable_sensors(m)

    def refresh(self, data: mujoco.MjData, stage: str = "acc") -> None:
        """Sensors for the current state (e.g. right after a reset): :func:`compute_sensors`."""
        compute_sensors(self.model, data, stage)
