"""Paper 000's ECA A9 posture, position and trajectory control: the scene and the tasks' common base (:mod:`.base`),
the reference paths (:mod:`.paths`), the dm_control tasks and their factories (:mod:`.task`), their MDP's terms over
worlds (:mod:`.terms`), and those terms on the CPU batched env (:mod:`.batch_cpu`) and on MuJoCo Warp
(:mod:`.batch_warp`).

Every task of the domain is a row of :data:`auv_mujoco.tasks.registry.TASKS`;
``auv_mujoco.tasks.load("eca_a9", task)``
builds one.
"""
