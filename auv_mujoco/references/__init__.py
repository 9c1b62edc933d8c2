"""Literal transcriptions of published vehicle models, used as independent references for the plant.

Each module is a line-by-line port of its source (file and revision in its header) and imports nothing from
``auv_mujoco`` outside this package (``tests/test_validation.py`` parses the imports):

* :mod:`.mss_npsauv` (with :mod:`.mss_gnc`): Fossen's MSS ``npsauv.m``, NPS AUV, with MSS's RK4;
* :mod:`.uuvsim_eca_a9`: the UUV Simulator plugins' equations for the ECA A9.

Interface, the same in every module::

    simulate(command, *, seconds, dt, nu0, eta0=(0,)*6, options=None) -> dict(t=(N,), eta=(N, 6), nu=(N, 6))

``eta`` = NED [x, y, z, phi, theta, psi] (m, rad; ZYX angles), ``nu`` = FRD [u, v, w, p, q, r] (m/s, rad/s), at
every step of the fixed step ``dt`` (s) from ``t = 0`` to ``seconds``; the actuator states start at zero.
``command(t, eta, nu) -> ui`` is called once per step, in time order, with the state at the start of the step
(closed loop: the zig-zag) and returns the source's own input vector, held over the step and passed through the
source's actuator dynamics (MSS: ``ui = [delta_r, delta_s, delta_bp, delta_bs]`` rad and ``n`` rpm, 0.1 s lags;
UUV Simulator: the four fin angles in its order, rad, then the thruster's rotor command, rad/s). ``options`` (a
dict, default: the literal source) switches the documented differences of our plant from the source, each named
in the module's docstring; an unknown name or value raises ``ValueError``.
"""
