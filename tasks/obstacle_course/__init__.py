"""Paper 002's obstacle course (the ECA A9 and its multibeam sonar): the scene (:mod:`.scene`), the dm_control task and
its factories (:mod:`.task`), its MDP's terms over worlds (:mod:`.terms`), and those terms on the CPU batched env
(:mod:`.batch_cpu`) and on MuJoCo Warp (:mod:`.batch_warp`).

Every task of the domain is a row of :data:`auv_mujoco.tasks.registry.TASKS`;
``auv_mujoco.tasks.load("obstacle_course", task)``
builds one.
"""
