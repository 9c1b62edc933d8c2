"""Names of the MJCF elements a sensor adds: ``<name>_<suffix>`` (``sonar_beam_07_07``, ``sonar_mount``, ``nav_dvl``).

The one place that spells the separator. Models written before the rename used ``<name>/<suffix>``, which PyMJCF
(``dm_control.mjcf``) refuses: it reserves ``/`` for attachment prefixes (issue #17, as the ``hydro_`` customs of
:mod:`hydro.model.params`). Readers that find no sensor call :func:`check_not_renamed`, so such a model gets an
error naming the rename rather than "no sensor".
"""

from __future__ import annotations

import mujoco

from auv_mujoco.hydro.model.params import ParameterError

SEPARATOR = "_"
OLD_SEPARATOR = "/"


def check_name(name) -> str:
    """``name`` if it can prefix sensor elements: a non-empty string without '/' (PyMJCF's scope separator)."""
    if not isinstance(name, str) or not name or OLD_SEPARATOR in name:
        raise ValueError(f"name must be a non-empty string without '{OLD_SEPARATOR}', got {name!r}")
    return name


def element_name(name: str, suffix: str) -> str:
    """The element ``suffix`` of the sensor ``name``: ``element_name("sonar", "mount") == "sonar_mount"``."""
    return f"{name}{SEPARATOR}{suffix}"


def check_not_renamed(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str, suffix: str, what: str) -> None:
    """Raise :class:`ParameterError` naming the rename when ``model`` has the old ``<name>/<suffix>`` element of
    type ``objtype`` (``what``: the sensor, for the message); return quietly otherwise."""
    old = f"{name}{OLD_SEPARATOR}{suffix}"
    if mujoco.mj_name2id(model, objtype, old) >= 0:
        raise ParameterError(
            f"{what} '{name}': the model has the old element names ('{old}'); sensor elements were renamed "
            f"'<name>{OLD_SEPARATOR}<suffix>' -> '<name>{SEPARATOR}<suffix>' ('{old}' -> "
            f"'{element_name(name, suffix)}') because PyMJCF identifiers cannot contain '{OLD_SEPARATOR}'; rebuild "
            "the scene with auv_mujoco.sensors or rename them in the MJCF") from None  # not the failed lookup
