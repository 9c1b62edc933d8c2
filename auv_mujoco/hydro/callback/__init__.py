"""Engine 1, MuJoCo's passive callback (``mjcb_passive``): the hydrodynamics of one ``MjData`` of a plain model, which
loads in any MuJoCo tool. Its terms are evaluated by the compiled kernels where numba runs, or by the Python plant
(``reference=True``). Modules as in every engine: :mod:`tau`, :mod:`damping`, :mod:`mass`, :mod:`current`,
:mod:`handle`; and :mod:`dry`, the warning for another ``MjData`` stepped without a handle."""
