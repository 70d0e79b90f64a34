"""The flights of ``benchmarks/jsbsim_flights.py`` and ``tests/test_jsbsim_flights.py``: an
input schedule, JSBSim stepped through it at a given rate, jaxaero's flight from JSBSim's
start through the same schedule, and the comparison against JSBSim's 1 200 Hz flight with
a tolerance from its own 120-vs-1 200 Hz difference (the test flies the c172x 3 s and the
f16 2 s, the benchmark 30 s).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

import jaxaero as ja

FT = 0.3048
R_EARTH = 6378137.0  # m: position differences as metres (the same formula on both sides)
SIGNALS = ("north", "east", "altitude", "airspeed", "alpha", "beta", "phi", "theta", "psi",
           "p", "q", "r")  # fmt: skip
UNITS = ("m", "m", "m", "m/s") + ("rad",) * 5 + ("rad/s",) * 3
FLOORS = np.array([1e-3, 1e-3, 1e-3, 1e-5] + [1e-6] * 8)
_STATE = (
    "position/geod-alt-ft", "position/lat-geod-rad", "position/long-gc-rad", "velocities/vt-fps",
    "aero/alpha-rad", "aero/beta-rad", "attitude/theta-rad", "attitude/phi-rad",
    "attitude/psi-rad", "velocities/pi-rad_sec", "velocities/qi-rad_sec", "velocities/ri-rad_sec",
)  # fmt: skip
C172X_AUTOPILOT = ("Navigation", "Fuel content in volume", "GNCUtilities", "Autopilot", "c172ap")


@dataclasses.dataclass(frozen=True)
class Case:
    """One aircraft's flight: its ``load`` options, the flight condition (ft, kt), the
    input amplitudes (normalised commands) and whether JSBSim can trim it (an engine for
    ``do_simple_trim``'s throttle; otherwise jaxaero's glide trim is the start)."""

    name: str
    altitude_ft: float
    airspeed_kt: float
    amplitudes: tuple  # elevator, aileron, rudder
    load: dict = dataclasses.field(default_factory=dict)
    powered: bool = True


CASES = {
    "SGS": Case("SGS", 5000.0, 60.0, (0.1, 0.2, 0.2), powered=False),
    "c172x": Case(
        "c172x", 3000.0, 100.0, (0.1, 0.2, 0.2), dict(exclude_systems=C172X_AUTOPILOT)
    ),  # fmt: skip
    "737": Case("737", 20000.0, 266.0, (0.05, 0.1, 0.1)),
    "f16": Case(
        "f16", 10000.0, 400.0, (0.05, 0.1, 0.1), dict(exclude_systems=("pushback", "hook"))
    ),
    # The f16 without the rudder doublet: JSBSim's FGKinemat restarts each frame from its
    # output property, which the f16's yaw-load-pid writes too (fcs/rudder-pos-norm), so
    # that JSBSim's rudder follows the pid, not the yaw-scheduler, when the pilot's rudder
    # command is not 0; jaxaero's kinematic follows its input (README.md, jsbsim_flights).
    "f16-norudder": Case(
        "f16", 10000.0, 400.0, (0.05, 0.1, 0.0), dict(exclude_systems=("pushback", "hook"))
    ),
}


def schedule(duration, amplitudes, ramp):
    """Breakpoints and command offsets: a 3-2-1-1 on the elevator from 1/30 of the flight
    (units of 1/30), an aileron doublet from 10/30 and a rudder doublet from 16/30 (halves
    of 1.5/30), each level reached by a ramp of ``ramp`` s."""
    u = duration / 30.0
    names = ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")
    edges = {
        names[0]: [(1 * u, 1), (4 * u, -1), (6 * u, 1), (7 * u, -1), (8 * u, 0)],
        names[1]: [(10 * u, 1), (11.5 * u, -1), (13 * u, 0)],
        names[2]: [(16 * u, 1), (17.5 * u, -1), (19 * u, 0)],
    }
    points = {}
    for (name, steps), amplitude in zip(edges.items(), amplitudes, strict=True):
        level, pts = 0.0, [(0.0, 0.0)]
        for t, new in steps:
            pts += [(t, level), (t + ramp, amplitude * new)]
            level = amplitude * new
        points[name] = pts + [(duration, level)]
    times = np.unique(np.concatenate([[p[0] for p in pts] for pts in points.values()]))
    offsets = {
        name: np.interp(times, [p[0] for p in pts], [p[1] for p in pts])
        for name, pts in points.items()
    }
    return times, offsets


def _fdm(name, rate):
    import jsbsim

    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate)
    if not fdm.load_model(name):
        raise RuntimeError(f"JSBSim could not load {name}")
    return fdm


def _row(fdm):
    return [fdm[n] for n in ("position/lat-geod-rad", "position/long-gc-rad")] + [
        fdm["position/geod-alt-ft"] * FT, fdm["velocities/vt-fps"] * FT, fdm["aero/alpha-rad"],
        fdm["aero/beta-rad"], fdm["attitude/phi-rad"], fdm["attitude/theta-rad"],
        fdm["attitude/psi-rad"], fdm["velocities/pi-rad_sec"], fdm["velocities/qi-rad_sec"],
        fdm["velocities/ri-rad_sec"],
    ]  # fmt: skip


def _engine_properties(model):
    """JSBSim's names of each engine state: a piston's RPM and manifold pressure, a
    turboprop's RPM and N1 (and a constant-speed propeller's blade angle: `state_names`),
    a turbine's N1 and N2."""
    out = []
    for e in model.engines:
        names = getattr(e, "state_names", ("n1", "n2"))
        out.append((e.prefix, tuple(f"{e.prefix}/{q}" for q in names)))
    return out


def fcs_values(model, fdm) -> dict:
    """JSBSim's values of the properties ``model.fcs_from_values`` sets the FCS states from
    (``model.fcs_value_properties``); an input JSBSim does not have (e.g. an excluded
    system's) at the model's default."""
    out = {}
    for n in model.fcs_value_properties if model.dynamic else ():
        try:
            out[n] = fdm[n]
        except KeyError:
            out[n] = dict(model.input_defaults)[n]
    return out


def fly_jsbsim(case, model, rate, ic, commands, times, offsets, duration, sample):
    """JSBSim at ``ic`` (trimmed by ``do_simple_trim`` if ``case.powered``, else with
    ``commands`` set) flown through the schedule; returns the start (one frame after the
    trim or ``run_ic``: flight state, engine states, the values `start_state` sets the FCS
    states from), the start's commands and the samples
    every ``sample`` s. The commands are set before each frame to their value at its end."""
    fdm = _fdm(case.name, rate)
    for k, v in ic.items():
        fdm[k] = v
    if case.powered:
        fdm["propulsion/set-running"] = -1
        fdm["propulsion/fuel_freeze"] = 1
    for k, v in commands.items():
        fdm[k] = v
    if not fdm.run_ic():
        raise RuntimeError(f"JSBSim's run_ic failed for {case.name}")
    if not case.powered and commands.get("propulsion/set-running") == -1:
        fdm["propulsion/set-running"] = -1  # after run_ic too: before it, a c182's does not start
        if any(hasattr(e, "ielu_max_torque") for e in model.engines):
            # A turboprop's set-running spins it up at full throttle, which can leave its
            # torque limiter (IELU, not modelled: jaxaero.jsbsim._turboprop) holding the
            # throttle low; one frame with the throttles at 0 lets it go.
            for k in commands:
                if "throttle" in k:
                    fdm[k] = 0.0
            fdm.run()
            for k, v in commands.items():
                if k != "propulsion/set-running":  # once: it would spin them up again
                    fdm[k] = v
    if case.powered:
        fdm["simulation/do_simple_trim"] = 0
    fdm.run()
    engines = [n for _, names in _engine_properties(model) for n in names]
    start = {n: fdm[n] for n in _STATE + tuple(engines)}
    start.update(fcs_values(model, fdm))
    trim = {}
    for k in model.input_names:
        try:
            trim[k] = fdm[k]
        except KeyError:  # an input JSBSim does not have (e.g. an excluded system's)
            trim[k] = dict(model.input_defaults)[k]
    rows, every = [], int(round(sample * rate))
    for i in range(1, int(round(duration * rate)) + 1):
        t = i / rate
        for k, d in offsets.items():
            fdm[k] = trim[k] + np.interp(t, times, d)
        fdm.run()
        if i % every == 0:
            rows.append(_row(fdm))
    return start, trim, np.array(rows)


def glide_trim(model, case):
    """jaxaero's longitudinal glide trim (α, elevator command, flight-path inclination γ
    for ``V̇ = α̇ = q̇ = 0``, wings level), by Newton steps with forward differences on its
    jitted ``trim_residual``: the common start of an aircraft without engines (JSBSim's
    ``do_simple_trim`` trims the throttle). Returns JSBSim's ``ic/`` properties and the
    commands."""
    airspeed = case.airspeed_kt * 1.6878098571011957 * FT
    altitude = case.altitude_ft * FT

    def residual(x):
        y = model.initial_state(altitude=altitude, airspeed=airspeed, alpha=x[0], inclination=x[2])
        inputs = {"fcs/elevator-cmd-norm": x[1]}
        r = model.trim_residual(0.0, y, inputs, ja.wind.Calm(), 0.0)
        return jnp.stack([r[0], r[1], r[4]])

    f = jax.jit(residual)
    x = np.array([0.05, 0.0, -0.05])
    for _ in range(8):
        r = np.asarray(f(x))
        jac = np.stack([(np.asarray(f(x + 1e-7 * e)) - r) / 1e-7 for e in np.eye(3)], axis=1)
        x = x - np.linalg.solve(jac, r)
    if not np.max(np.abs(np.asarray(f(x)))) < 1e-8:
        raise RuntimeError(f"the glide trim of {case.name} did not converge: {f(x)}")
    ic = {"ic/h-sl-ft": case.altitude_ft, "ic/vt-kts": case.airspeed_kt}
    ic.update({"ic/alpha-rad": float(x[0]), "ic/gamma-rad": float(x[2])})
    return ic, {"fcs/elevator-cmd-norm": float(x[1])}


def ic_of(frame, rates: bool = True) -> dict:
    """The ``ic/`` properties that put an aircraft at JSBSim's ``frame`` (a dict of its
    properties: geodetic position in rad, true airspeed, α, β, Euler angles and, with
    ``rates``, the Earth-relative body rates ``velocities/{p,q,r}-rad_sec``)."""
    ic = {
        "ic/geod-alt-ft": frame["position/geod-alt-ft"],
        "ic/lat-geod-rad": frame["position/lat-geod-rad"],
        "ic/long-gc-rad": frame["position/long-gc-rad"],
        "ic/vt-fps": frame["velocities/vt-fps"],
        "ic/alpha-rad": frame["aero/alpha-rad"],
        "ic/beta-rad": frame["aero/beta-rad"],
        "ic/theta-rad": frame["attitude/theta-rad"],
        "ic/phi-rad": frame["attitude/phi-rad"],
        "ic/psi-true-rad": frame["attitude/psi-rad"],
    }
    if rates:
        ic.update({f"ic/{a}-rad_sec": frame[f"velocities/{a}-rad_sec"] for a in "pqr"})
    return ic


def start_state(model, start, trim):
    """jaxaero's state at JSBSim's start: flight state, inertial body rates, the FCS states
    from JSBSim's component values (``model.fcs_from_values``), the engines' states copied.

    The FCS states are JSBSim's, not at rest for the commands: after ``run_ic`` JSBSim's
    filters and kinematic transitions start from 0 (``FGFilter``'s first frame outputs its
    initial input 0, ``FGKinemat`` moves from its output's 0), so that without a trim its
    FCS is not at rest where the commands or the flight state drive a filter or a
    kinematic away from 0 (the f22's throttle lags and its airspeed-scheduled flaps: at
    rest, 30° of flap and the spools held at half throttle; JSBSim's 0.01° and spools
    running down to idle); and the f16's g-loop has no one-pass rest (``rest_loop``).
    After JSBSim's trim the two agree."""
    y0 = model.initial_state_from_jsbsim(ic_of(start, rates=False), controls=trim)
    if model.dynamic:
        y0 = model.fcs_from_values(y0, start)
    omega = jnp.asarray([start[f"velocities/{a}i-rad_sec"] for a in "pqr"])
    y0 = dataclasses.replace(y0, body_rates=omega)
    engines = {p: jnp.asarray([start[n] for n in names]) for p, names in _engine_properties(model)}
    if engines:
        y0 = dataclasses.replace(y0, engine={**y0.engine, "engines": engines})
    return y0


def fly_jaxaero(model, y0, trim, times, offsets, duration, sample, rtol, max_steps):
    """``ja.simulate`` through the schedule (``ja.controls.Schedule`` on its breakpoints);
    the samples as `_row` orders them (latitude, longitude in rad)."""
    values = {k: jnp.asarray(v) for k, v in trim.items()}
    values.update({k: jnp.asarray(trim[k] + d) for k, d in offsets.items()})
    ts = np.arange(1, int(round(duration / sample)) + 1) * sample
    controls = ja.controls.Schedule(times, values)
    traj = ja.simulate(
        model, y0, t1=duration, ts=ts, controls=controls, rtol=rtol, atol=rtol, max_steps=max_steps
    )
    if not bool(traj.success):
        raise RuntimeError(f"jaxaero's flight of {model.name} ended early: {traj.termination}")
    yaw, pitch, roll = (np.asarray(traj.euler[:, i]) for i in range(3))
    rates = np.asarray(traj.body_rates)
    return np.stack([np.asarray(traj.latitude), np.asarray(traj.longitude),
                     np.asarray(traj.altitude), np.asarray(traj.airspeed),
                     np.asarray(traj.alpha), np.asarray(traj.beta), roll, pitch, yaw,
                     rates[:, 0], rates[:, 1], rates[:, 2]], axis=1)  # fmt: skip


def metric(rows, lat0, lon0):
    """Samples with latitude/longitude as north/east metres from (lat0, lon0)."""
    out = np.array(rows, dtype=float)
    out[:, 0] = (out[:, 0] - lat0) * R_EARTH
    out[:, 1] = (out[:, 1] - lon0) * R_EARTH * np.cos(lat0)
    return out


def unwrapped(samples):
    """The samples with φ, θ, ψ unwrapped in time (for their ranges)."""
    out = np.array(samples)
    out[:, 6:9] = np.unwrap(out[:, 6:9], axis=0)
    return out


def _wrapped(difference):
    difference = np.array(difference)
    difference[:, 6:9] = np.angle(np.exp(1j * difference[:, 6:9]))
    return difference


def compare(ours, fine, coarse, k):
    """Per signal (max over the samples): jaxaero's error against JSBSim's 1 200 Hz flight,
    JSBSim's own |120 − 1 200 Hz| difference, and the bound ``k |120 − 1 200| + floor``
    (angles φ, θ, ψ wrapped to ±π)."""
    error = np.abs(_wrapped(ours - fine)).max(axis=0)
    baseline = np.abs(_wrapped(coarse - fine)).max(axis=0)
    return error, baseline, k * baseline + FLOORS
