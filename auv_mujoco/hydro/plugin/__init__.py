"""Engine 2, a MuJoCo engine plugin (``mjpPlugin`` ``auv_mujoco.fossen``, passive stage) in numba ``cfunc`` s: the
hydrodynamics in every ``MjData`` of a model that declares it (``rollout``, ``Batch``, copies, saved files). Modules as
in every engine: :mod:`tau`, :mod:`damping`, :mod:`mass`, :mod:`current`, :mod:`handle`; and :mod:`apply` (one
evaluation), :mod:`engine` (the plugin's callbacks and registration), :mod:`config` and :mod:`data` (its instance
config and per-data block), :mod:`abi`, :mod:`layout`, :mod:`native` (MuJoCo's structs from compiled code),
:mod:`spec` (declaring it in an ``MjSpec``) and :mod:`entry_point` (``mujoco.plugins``)."""
