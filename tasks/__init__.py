"""dm-control tasks and Gymnasium environments (installed as ``auv_mujoco.tasks``)."""
