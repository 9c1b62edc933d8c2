"""The hydrodynamic model, engine-free: the plants (:mod:`plant`, :mod:`healey` for the NPS AUV, :mod:`uuvsim` for the
ECA A9), their parameters read from a model's ``<custom>`` (:mod:`params`, :mod:`limits`), the ocean current
(:mod:`current`), Fossen's frames and terms (:mod:`fossen`), and the packed parameter vector every engine reads
(:mod:`packed`, checked by :mod:`param_check`). The Python plants are the reference every engine is held to."""
