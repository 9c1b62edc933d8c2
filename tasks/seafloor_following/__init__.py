"""Paper 001's seafloor following (the NPS AUV): the dm_control task and its factories (:mod:`.task`), its MDP's terms
over worlds (:mod:`.terms`), and those terms on the CPU batched env (:mod:`.batch_cpu`) and on MuJoCo Warp
(:mod:`.batch_warp`).

Every task of the domain is a row of :data:`auv_mujoco.tasks.registry.TASKS`;
``auv_mujoco.tasks.load("seafloor_following", task)``
builds one.
"""
