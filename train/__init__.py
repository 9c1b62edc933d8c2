"""Training and evaluation with stable-baselines3 (installed as ``auv_mujoco.train``)."""
