"""Sensors on MuJoCo rangefinders and frame sensors: the paper-002 multibeam sonar and navigation sensors.

``add_multibeam(spec, Multibeam())`` / ``add_navigation_sensors(spec)`` write the sensors into a vehicle's
``mujoco.MjSpec``; ``MultibeamReader`` / ``NavigationReader`` read them from a compiled model's data, the sonar
through its echo model (:mod:`~auv_mujoco.sensors.echo`: noise, detection, clutter, quantisation); the
:mod:`~auv_mujoco.sensors.processing` functions turn range images into the paper's observation; the
:mod:`~auv_mujoco.sensors.schedule` helpers compute sensors at control steps only. Every element they add is named
``<name>_<suffix>`` by :mod:`~auv_mujoco.sensors.naming` (``sonar_beam_07_07``, ``nav_dvl``), which PyMJCF loads.
"""

from auv_mujoco.sensors import echo
from auv_mujoco.sensors.multibeam import Multibeam, MultibeamReader, add_multibeam, beam_angles, beam_directions
from auv_mujoco.sensors.navigation import NavigationReader, NavigationSensors, NavReading, add_navigation_sensors
from auv_mujoco.sensors.processing import beam_influence, max_pool, normalise, pooled_size
from auv_mujoco.sensors.schedule import (
                                         SensorSchedule,
                                         compute_sensors,
                                         disable_sensors,
                                         enable_sensors,
                                         sensors_disabled,
)

__all__ = [
    "Multibeam", "MultibeamReader", "add_multibeam", "beam_angles", "beam_directions",
    "NavigationSensors", "NavigationReader", "NavReading", "add_navigation_sensors",
    "normalise", "max_pool", "pooled_size", "beam_influence", "echo",
    "SensorSchedule", "compute_sensors", "disable_sensors", "enable_sensors", "sensors_disabled",
]
