"""The engine a model carries, and its handle: :func:`attach`."""

from __future__ import annotations

import mujoco

from auv_mujoco.hydro.callback.handle import Hydrodynamics
from auv_mujoco.hydro.handles import HydrodynamicsHandle
from auv_mujoco.hydro.model.params import vehicle_prefix
from auv_mujoco.hydro.plugin import spec
from auv_mujoco.hydro.plugin.handle import PluginHydrodynamics


def attach(model: mujoco.MjModel, data: mujoco.MjData, current=None, prefix: str | None = None, *,
           reference: bool = False) -> HydrodynamicsHandle:
    """Attach the hydrodynamics of the vehicle under ``prefix`` (None: the model's only one; ``"auv1/"`` for one
    attached so with PyMJCF) to ``(model, data)``: a handle (also a context manager), one per vehicle of a data,
    whose ``ENGINE`` says which engine the model carries:

    * ``"plugin"``: the model declares the compiled plugin for the vehicle (:func:`auv_mujoco.hydro.add_plugin`);
      the engine computes the forces in every ``MjData`` of the model, and the handle binds the current;
    * ``"callback"``: a plain model; MuJoCo's passive callback computes them for this data alone, and holds the
      handle weakly (dropping its last reference detaches it, so keep it while stepping). Its ``evaluator`` is
      ``"kernels"`` (compiled) where numba runs, or the readable Python plant (``"plant"``) with ``reference=True``
      or where numba cannot run.

    MuJoCo Warp worlds take :class:`~auv_mujoco.hydro.mjwarp.handle.WarpHydrodynamics` (batched, the same protocol).
    """
    prefix = vehicle_prefix(model, prefix)
    if spec.instance(model, prefix) >= 0:
        return PluginHydrodynamics(model, data, current, prefix).attach()
    return Hydrodynamics(model, data, current, prefix, reference=reference).attach()
