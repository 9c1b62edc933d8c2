"""The table behind ``auv-mujoco validate``: each ITTC manoeuvre (:mod:`.ittc`) and straight run, simulated by our
MuJoCo model (:func:`.runs.trajectory`) and by a literal transcription of the source (``auv_mujoco.references``),
the same metric on both, the error and pass/fail against :data:`TOLERANCES`.

* NPS AUV, form ``standard`` (the default plant, standard Newton-Euler rigid body) against MSS ``npsauv.m`` with
  its form and every documented choice switched on (``mss_npsauv.PLANT_FORM``); form ``mss``
  (``load_model("nps_auv", rigid_body_form="mss")``) against literal MSS: the stern-plane step. Approach at
  1000 rpm and MSS's steady 1.2566 m/s (0.012 n), 30 m deep; rudder and stern planes +-5..20 deg.
* ECA A9 against UUV Simulator's plugins with ``uuvsim_eca_a9.PLANT_OPTIONS``; approach at 808 rad/s, 2 m/s,
  50 m deep; the yaw (rudder) and pitch (plane) commands go through the X-tail mix (``vehicles.eca_fins``).

Positive rudder turns to port, positive planes dive, on both vehicles. The straight runs start at 1 m/s, which is
none of the answers. The reference steps at ``Setup.ref_dt`` (NPS: MSS's own ``h = 0.05`` s of ``SIMnpsauv.m``);
zig-zag and pull-out, whose metrics are times after a command change, run on our grid (the model's timestep, or
``Setup.timesteps``), so that both sides sample the command at the same instants.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import math
from dataclasses import dataclass, field

import numpy as np

from auv_mujoco import vehicles
from auv_mujoco.references import mss_npsauv, uuvsim_eca_a9
from auv_mujoco.validation import ittc
from auv_mujoco.validation.runs import trajectory

#: quantity prefix -> (tolerance, kind, reason). kind "rel": a fraction of |reference|; "abs": in the quantity's unit;
#: "steps": that many of the timestep h our side ran at (s); "travel": the distance run at the approach speed in that
#: many steps (m). After a command step our side lags the reference by one to two steps: MuJoCo advances the
#: actuator lag states after the step's forces (RK4 within the step). Each tolerance is a few times the largest error
#: measured on both vehicles (the maxima quoted include a run with the damping implicit at every speed, which moved
#: some errors up to the quoted values); the wrong models named fail it.
TOLERANCES = {
    "speed": (1e-3, "rel", "straight run; measured <= 3e-7"),
    "advance": (2.5, "travel", "position at 90 deg, early in the turn, shifted by the lag: measured NPS <= 0.012 m, "
                "ECA <= 0.036 m; MSS's heave sign fails by 0.08-0.10 m"),
    "transfer": (2.5, "travel", "as advance; measured <= 0.011 m, MSS's heave sign fails by 0.12-0.14 m"),
    "tactical_diameter": (2.5, "travel", "as advance; measured <= 0.0015 m, MSS's heave sign fails by 0.18-0.27 m"),
    "steady_radius": (1e-3, "rel", "the model's 0.1 % timestep budget (README); measured <= 1.3e-5, MSS's heave "
                      "sign fails by 0.16-0.29 %"),
    "depth_change": (5e-3, "rel", "depth in the turn; measured <= 0.19 %, MSS's heave sign fails by 10-15 %, its "
                     "pitch sign alone by 0.6-1.2 %"),
    "initial_turning_time": (3.0, "steps", "a time after a rudder step, shifted by the lag: measured <= 1.4 steps; "
                             "the ECA's published Izz (35 for 30.5 kg m^2) fails by 3.5-4.5"),
    "overshoot": (0.2, "abs", "deg; each side reverses the rudder at its first step past psi_s (h r_peak): "
                  "measured <= 0.10 deg"),
    "steady_yaw_rate": (5e-3, "rel", "steady; measured <= 0.09 %"),
    "half_life": (3.0, "steps", "as initial_turning_time: measured <= 1.8 steps, the ECA's Izz = 35 fails by 3.3"),
    "residual_yaw_rate": (0.01, "abs", "deg/s; zero for a straight-line stable vehicle; measured <= 5e-5"),
    "pitch": (1e-2, "rel", "the issue's 1 % for the stern-plane step; measured <= 0.12 %, MSS's heave sign fails "
              "by 18-24 %"),
    "depth": (1e-2, "rel", "as pitch; measured <= 0.52 % (ECA at 5 s), MSS's heave sign fails by 6-13 %"),
}


def tolerance(quantity: str):
    """``(tolerance, kind, reason)`` of a quantity (longest matching prefix)."""
    best = max((p for p in TOLERANCES if quantity.startswith(p)), key=len, default=None)
    if best is None:
        raise ValueError(f"no tolerance for quantity '{quantity}'")
    return TOLERANCES[best]


@dataclass(frozen=True)
class Form:
    """A model form checked against a reference: ``load_model`` keywords, reference options, manoeuvre kinds."""

    model_kwargs: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    kinds: tuple = ("speed", "turning_circle", "zigzag", "pull_out", "plane_step")


@dataclass(frozen=True)
class Setup:
    """How one vehicle is validated; ``inputs(rudder, plane, n)`` -> reference ``ui``, ``ctrl(...)`` -> our ctrl."""

    reference: str
    source: str
    n: float
    u0: float
    eta0: tuple
    ref_dt: float
    inputs: object
    ctrl: object
    manoeuvres: tuple
    speeds: tuple
    speed_start: float
    speed_seconds: float
    forms: dict
    timesteps: dict = field(default_factory=dict)  # manoeuvre kind -> our timestep (s) where not the model's


_D = math.radians
NPS = Setup(
    reference="mss_npsauv", source="MSS CRAFT/AUV/models/npsauv.m @ 108ceda (Fossen 2024-06-03, rev. 2025-06-05)",
    n=1000.0, u0=0.012 * 1000.0 * 2 * math.pi / 60, eta0=(0.0, 0.0, 30.0, 0.0, 0.0, 0.0), ref_dt=0.05,
    inputs=lambda rudder, plane, n: [rudder, plane, 0.0, 0.0, n],
    ctrl=lambda rudder, plane, n: [rudder, plane, 0.0, 0.0, n],
    manoeuvres=(ittc.TurningCircle(_D(10), seconds=420.0), ittc.TurningCircle(_D(15), seconds=320.0),
                ittc.TurningCircle(_D(20), seconds=270.0),
                ittc.ZigZag(_D(10), _D(10), seconds=150.0), ittc.ZigZag(_D(20), _D(20), seconds=150.0),
                ittc.PullOut(_D(20), turn=100.0, seconds=180.0), ittc.PlaneStep(_D(5), times=(10.0, 20.0, 30.0))),
    speeds=(500.0, 1000.0, 1500.0), speed_start=1.0, speed_seconds=500.0,
    forms={"standard": Form(options=mss_npsauv.PLANT_FORM),
           "mss": Form(model_kwargs={"rigid_body_form": "mss"}, kinds=("plane_step",))})
ECA = Setup(
    reference="uuvsim_eca_a9", source="UUV Simulator plugins + uuvsimulator/eca_a9 (uuvsim_eca_a9.SOURCES)",
    n=808.0, u0=2.0, eta0=(0.0, 0.0, 50.0, 0.0, 0.0, 0.0), ref_dt=0.02,
    # UUV Simulator's fins are ours (same order and sign); its thruster is mounted turned by pi: -n pushes forward
    inputs=lambda rudder, plane, n: vehicles.eca_fins(pitch=plane, yaw=rudder) + [-n],
    ctrl=lambda rudder, plane, n: vehicles.eca_fins(pitch=plane, yaw=rudder) + [n],
    manoeuvres=(ittc.TurningCircle(_D(1), seconds=200.0, approach=5.0),
                ittc.TurningCircle(_D(2), seconds=110.0, approach=5.0),
                ittc.TurningCircle(_D(4), seconds=60.0, approach=5.0),
                ittc.ZigZag(_D(10), _D(10), seconds=15.0, approach=5.0),
                ittc.ZigZag(_D(20), _D(20), seconds=15.0, approach=5.0),
                ittc.PullOut(_D(4), turn=20.0, seconds=40.0, approach=5.0),
                ittc.PlaneStep(_D(1), times=(5.0, 10.0, 20.0), approach=5.0)),
    speeds=(400.0, 808.0, 1200.0), speed_start=1.0, speed_seconds=60.0,
    # its yaw transients (half-life 0.22 s) are fast for its default 10 ms: there our zig-zag and pull-out differ by up
    # to 0.25 deg, 14 ms and 8 ms (measured), nearer a reference with the published Izz = 35 than the right one; 2 ms:
    # 0.08 deg, 3 ms, 4 ms
    timesteps={"zigzag": 0.002, "pull_out": 0.002},
    forms={"standard": Form(options=uuvsim_eca_a9.PLANT_OPTIONS)})
SETUPS = {"nps_auv": NPS, "eca_a9": ECA}
#: Manoeuvres whose metrics are times after a command change: the reference steps on our grid (the model's timestep),
#: so that both sample the command at the same instants and interpolate crossings alike.
_SAME_GRID = ("zigzag", "pull_out")


def _setup(vehicle: str) -> Setup:
    vehicles.model_path(vehicle)  # an unknown name raises, listing the valid ones
    if vehicle not in SETUPS:
        raise ValueError(f"no literal reference for {vehicle} yet (auv_mujoco.references)")
    return SETUPS[vehicle]


def form_available(form: Form) -> bool:
    """Whether ``vehicles.load_model`` takes this form's keywords (the MSS form is newer than some trees)."""
    params = inspect.signature(vehicles.load_model).parameters
    return all(k in params for k in form.model_kwargs)


def _error(ours: float, ref: float, quantity: str, timestep: float, speed: float):
    tol, kind, _ = tolerance(quantity)
    if kind in ("steps", "travel"):
        tol, kind = tol * timestep * (speed if kind == "travel" else 1.0), "abs"
    err = ours - ref if kind == "abs" else (ours - ref) / abs(ref) if ref else math.inf
    return err, tol, kind, bool(abs(err) <= tol)


def _commands(setup: Setup, spec):
    surfaces, surfaces_ref = ittc.surfaces(spec), ittc.surfaces(spec)

    def ours(t, eta, nu):
        return setup.ctrl(*surfaces(t, eta, nu), setup.n)

    def theirs(t, eta, nu):
        return setup.inputs(*surfaces_ref(t, eta, nu), setup.n)

    return ours, theirs


def _every(traj, points=400):
    return max(1, len(traj["t"]) // points)


def _trace(traj, every):
    eta = np.asarray(traj["eta"])[::every]
    return dict(t=np.asarray(traj["t"])[::every].round(3).tolist(), x=eta[:, 0].round(4).tolist(),
                y=eta[:, 1].round(4).tolist(), z=eta[:, 2].round(4).tolist(),
                theta_deg=np.degrees(eta[:, 4]).round(4).tolist(), psi_deg=np.degrees(np.unwrap(eta[:, 5])).round(3)
                .tolist(), r_deg_s=np.degrees(np.asarray(traj["nu"])[::every, 5]).round(5).tolist())


def _pair(vehicle, setup, form, reference_options, ours_cmd, ref_cmd, seconds, nu0, ref_dt, timestep=None):
    model = vehicles.load_model(vehicle, **form.model_kwargs)
    ours = trajectory(vehicle, ours_cmd, seconds=seconds, nu0=nu0, model=model, timestep=timestep)
    ref_mod = importlib.import_module(f"auv_mujoco.references.{setup.reference}")
    options = {**form.options, **(reference_options or {})}
    ref = ref_mod.simulate(ref_cmd, seconds=seconds, dt=ref_dt, nu0=nu0, eta0=setup.eta0, options=options)
    return ours, ref


def _row(form_name, manoeuvre, quantity, ours, ref, timestep, speed):
    err, tol, kind, ok = _error(ours, ref, quantity, timestep, speed)
    return dict(form=form_name, manoeuvre=manoeuvre, quantity=quantity, unit=ittc.unit(quantity), ours=ours,
                reference=ref, error=err, error_kind=kind, tolerance=tol, passed=ok, timestep=timestep)


def form_rows(vehicle: str, form_name: str, *, reference_options=None, kinds=None, traces=None):
    """Rows of one form of a vehicle (``kinds``: only these manoeuvre kinds); ``traces``: a dict to fill."""
    setup = _setup(vehicle)
    if form_name not in setup.forms:
        raise ValueError(f"{vehicle} has no form '{form_name}'; forms: {', '.join(setup.forms)}")
    form = setup.forms[form_name]
    kinds = tuple(k for k in form.kinds if kinds is None or k in kinds)
    rows = []
    if "speed" in kinds:
        for n in setup.speeds:
            name = f"straight run {n:g} (from {setup.speed_start:g} m/s, {setup.speed_seconds:g} s)"
            ours_cmd = lambda t, eta, nu, n=n: setup.ctrl(0.0, 0.0, n)  # noqa: E731
            ref_cmd = lambda t, eta, nu, n=n: setup.inputs(0.0, 0.0, n)  # noqa: E731
            ours, ref = _pair(vehicle, setup, form, reference_options, ours_cmd, ref_cmd, setup.speed_seconds,
                              [setup.speed_start, 0, 0, 0, 0, 0], setup.ref_dt)
            rows.append(_row(form_name, name, "speed", float(ours["nu"][-1, 0]), float(ref["nu"][-1, 0]),
                             model_timestep(vehicle), setup.u0))
    for spec in setup.manoeuvres:
        if spec.kind not in kinds:
            continue
        ours_cmd, ref_cmd = _commands(setup, spec)
        h = setup.timesteps.get(spec.kind)
        dt = (h or model_timestep(vehicle)) if spec.kind in _SAME_GRID else setup.ref_dt
        ours, ref = _pair(vehicle, setup, form, reference_options, ours_cmd, ref_cmd, spec.seconds,
                          [setup.u0, 0, 0, 0, 0, 0], dt, h)
        mo, mr = ittc.metrics(spec, ours), ittc.metrics(spec, ref)
        rows += [_row(form_name, spec.name, q, mo[q], mr[q], h or model_timestep(vehicle), setup.u0) for q in mo]
        if traces is not None:
            traces[f"{form_name}: {spec.name}"] = dict(kind=spec.kind, ours=_trace(ours, _every(ours)),
                                                      reference=_trace(ref, _every(ref)))
    return rows


@functools.lru_cache
def model_timestep(vehicle: str) -> float:
    """The vehicle model's default timestep (s)."""
    return float(vehicles.load_model(vehicle).opt.timestep)


def validation_table(vehicle: str, *, forms=None, reference_options=None, kinds=None) -> dict:
    """Everything ``auv-mujoco validate`` prints: rows of every (available) form, traces for the plot, ``passed``."""
    setup = _setup(vehicle)
    names = tuple(forms or setup.forms)
    traces, rows, skipped = {}, [], []
    for name in names:
        if name not in setup.forms:
            raise ValueError(f"{vehicle} has no form '{name}'; forms: {', '.join(setup.forms)}")
        if not form_available(setup.forms[name]):
            if forms:
                raise ValueError(f"form '{name}' needs load_model({setup.forms[name].model_kwargs}), which this "
                                 "tree's auv_mujoco.vehicles.load_model does not take")
            skipped.append(name)
            continue
        rows += form_rows(vehicle, name, reference_options=reference_options, kinds=kinds, traces=traces)
    return dict(vehicle=vehicle, reference=setup.source, reference_options=dict(reference_options or {}),
                skipped_forms=skipped, rows=rows, traces=traces, passed=all(r["passed"] for r in rows))
