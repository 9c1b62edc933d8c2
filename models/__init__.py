"""MJCF models shipped with auv_mujoco (installed as ``auv_mujoco.models``)."""
