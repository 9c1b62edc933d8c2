"""Engine 3, MuJoCo Warp: the hydrodynamics as Warp kernels in MuJoCo Warp's passive callback (``Model.callback.
passive``), batched over worlds. Modules as in every engine: :mod:`tau`, :mod:`damping`, :mod:`mass`, :mod:`current`,
:mod:`handle`; and :mod:`passive` (the kernel of one evaluation per world and vehicle). Needs ``mujoco-warp``
(the ``[warp]`` extra): nothing else of :mod:`auv_mujoco.hydro` imports this package."""
