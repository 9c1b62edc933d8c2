"""Reproductions of the papers the suite is built from (``auv-mujoco reproduce``) and their sweep files."""
