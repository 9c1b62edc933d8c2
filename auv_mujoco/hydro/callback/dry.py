"""No silent dry physics on the Python path: the models whose hydrodynamics are the passive callback, and the warning
when another ``MjData`` of one of them steps without them (``mujoco.rollout``'s, ``copy.copy()``'s, a new one).

The callback cannot raise (an exception cannot leave a C callback), so it warns, once per data; the remedy it names:
the compiled plugin in the model, or one handle per ``MjData``.
"""

from __future__ import annotations

import warnings

from auv_mujoco.hydro.handles import MujocoWarning

#: address of an mjModel with a handle of the callback attached -> its number of handles
WATCHED: dict[int, int] = {}
_WARNED: set[tuple[int, int]] = set()  # (model, data) addresses already warned of


def watch(model) -> None:
    """One more handle of the callback on ``model``."""
    WATCHED[model._address] = WATCHED.get(model._address, 0) + 1


def unwatch(model) -> None:
    """One handle fewer; with none left, its other data run plain MuJoCo, as wanted, and are forgotten."""
    address = model._address
    WATCHED[address] -= 1
    if not WATCHED[address]:
        del WATCHED[address]
        _WARNED.difference_update({k for k in _WARNED if k[0] == address})


def warn(m_ptr: int, d_ptr: int) -> None:
    """The data ``d_ptr`` of the watched model ``m_ptr`` steps with no handle: say so, once."""
    if (m_ptr, d_ptr) in _WARNED:
        return
    _WARNED.add((m_ptr, d_ptr))
    warnings.warn(MujocoWarning(
        f"an MjData (0x{d_ptr:x}) of a model whose Fossen hydrodynamics are a Python callback is stepping WITHOUT "
        "them: the callback serves only the MjData it was attached to, not mujoco.rollout's, copy.copy()'s or a new "
        "MjData's. Compile the plugin into the model (hydro.plugin_model(name) or hydro.add_plugin) so that every "
        "MjData gets the forces, or attach one handle per MjData (hydro.attach(model, data))"), stacklevel=3)
