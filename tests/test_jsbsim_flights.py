"""Issue 15's flights, short: the shipped c172x flown by ``jaxaero.jsbsim`` and by JSBSim
itself, live (pip ``jsbsim``), from JSBSim's trim through the same 3-2-1-1 elevator,
aileron doublet and rudder doublet, 3 s (``benchmarks/jsbsim_flights.py`` flies SGS,
c172x, 737 and the f16 for 30 s with the same rule), and the f16, 2 s (below).

The start is JSBSim's own trim (``do_simple_trim``, longitudinal) at 3 000 ft, 100 kt: the
same state (its 1 200 Hz run's, engine RPM and manifold pressure included) and commands in
both, so that the flights differ only by the dynamics. The inputs are one piecewise-linear
schedule of the commands (ramps of 40 ms between levels): JSBSim sets them before each
frame to their value at the frame's end, jaxaero interpolates the same breakpoints
(``ja.controls.Schedule``). Compared every 0.25 s: north, east and altitude (m), airspeed
(m/s), α, β, φ, θ, ψ (rad) and the inertial body rates p, q, r (rad/s), against JSBSim's
1 200 Hz flight. Tolerance per signal: ``K |x_120 − x_1200|`` (max over the samples) plus
a floor, with ``K = 1``: JSBSim's integrators (rectangular and Adams–Bashforth, first and
second order) leave its 1 200 Hz flight within about a ninth of that difference of the
dt → 0 limit, and jaxaero's continuous-time flight (Tsit5, rtol 1e-9) is that limit up to
its continuous-time FCS (actuator rate limits and hysteresis followed at the tracking gain
``k``, see ``ja.jsbsim.load``), which is what the rest of ``K`` leaves room for. That needs
``k = 10⁴``/s here: the c172x's actuators (hysteresis, rate limits) then follow 0.1 ms
behind JSBSim's per-frame ones; at the default ``k = 100`` (10 ms behind, more than
JSBSim's own 120 Hz frame) the airspeed is off by 0.036 m/s against a JSBSim 120-vs-1 200
Hz difference of 4e-4, at ``k = 1 000`` by 1.5e-3, at ``3 000`` by 5e-4, at ``10⁴`` by
2.5e-4 (measured). Floors: 1e-3 m, 1e-5 m/s, 1e-6 rad, 1e-6 rad/s (the start's own float
noise is far below).

The f16 (10 000 ft, 400 kt, its pushback and hook systems left out) flies 2 s through the
elevator 3-2-1-1 (0.05) and the aileron doublet (0.1), with the same K and floors. Its FCS
reads the calibrated airspeed, the ground speed, the Earth-relative body velocities and the
pilot's load factors; its g-loop (load factor, pid, elevator kinematic, forces) has no
one-pass rest, so its FCS states start at JSBSim's component values after JSBSim's trim
(``fcs_from_values``). Tracking gain 10³/s (its kinematics 1 ms behind; no actuator
hysteresis here): measured ratios ≤ 0.27 of the bound, in about a third of the c172x's
compile-and-run time at 10⁴. No rudder input: JSBSim's FGKinemat restarts each frame from
its output property, which the f16's yaw-load-pid writes too (``fcs/rudder-pos-norm``), so
JSBSim's rudder follows the pid plus one frame's traverse step while the pilot's rudder
command is not 0, where jaxaero's kinematic follows its input (with the rudder doublet the
30-s benchmark's f16 is off by 2.5 times JSBSim's gap in β and r).
"""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

jsbsim = pytest.importorskip("jsbsim")

FT = 0.3048
R_EARTH = 6378137.0  # m: position differences as metres (the same formula on both sides)
C172X_AUTOPILOT = ("Navigation", "Fuel content in volume", "GNCUtilities", "Autopilot", "c172ap")
DURATION, SAMPLE = 3.0, 0.25
K = 1.0
TRACKING_GAIN = 1e4  # 1/s: the actuators' hysteresis followed 0.1 ms behind (docstring)
SIGNALS = ("north", "east", "altitude", "airspeed", "alpha", "beta", "phi", "theta", "psi",
           "p", "q", "r")  # fmt: skip
FLOORS = np.array([1e-3, 1e-3, 1e-3, 1e-5] + [1e-6] * 8)
_STATE = (
    "position/geod-alt-ft", "position/lat-geod-rad", "position/long-gc-rad", "velocities/vt-fps",
    "aero/alpha-rad", "aero/beta-rad", "attitude/theta-rad", "attitude/phi-rad",
    "attitude/psi-rad", "velocities/pi-rad_sec", "velocities/qi-rad_sec", "velocities/ri-rad_sec",
)  # fmt: skip
COMMANDS = ("fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm", "fcs/aileron-cmd-norm",
            "fcs/rudder-cmd-norm", "fcs/throttle-cmd-norm")  # fmt: skip


def schedule(duration, amplitudes, ramp):
    """Breakpoints and command offsets: a 3-2-1-1 on the elevator from 1/30 of the flight
    (units of 1/30), an aileron doublet from 10/30 and a rudder doublet from 16/30 (halves
    of 1.5/30), each level reached by a ramp of ``ramp`` s."""
    u = duration / 30.0
    edges = {
        "fcs/elevator-cmd-norm": [(1 * u, 1), (4 * u, -1), (6 * u, 1), (7 * u, -1), (8 * u, 0)],
        "fcs/aileron-cmd-norm": [(10 * u, 1), (11.5 * u, -1), (13 * u, 0)],
        "fcs/rudder-cmd-norm": [(16 * u, 1), (17.5 * u, -1), (19 * u, 0)],
    }
    points = {name: [(0.0, 0.0)] for name in edges}
    for name, steps in edges.items():
        level = 0.0
        for t, new in steps:
            points[name] += [(t, level), (t + ramp, amplitudes[name] * new)]
            level = amplitudes[name] * new
        points[name].append((duration, level))
    times = np.unique(np.concatenate([[p[0] for p in pts] for pts in points.values()]))
    offsets = {
        name: np.interp(times, [p[0] for p in pts], [p[1] for p in pts])
        for name, pts in points.items()
    }
    return times, offsets


def _fdm(name, rate):
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate)
    assert fdm.load_model(name)
    return fdm


def _row(fdm):
    lat, lon = fdm["position/lat-geod-rad"], fdm["position/long-gc-rad"]
    return [lat, lon, fdm["position/geod-alt-ft"] * FT, fdm["velocities/vt-fps"] * FT,
            fdm["aero/alpha-rad"], fdm["aero/beta-rad"], fdm["attitude/phi-rad"],
            fdm["attitude/theta-rad"], fdm["attitude/psi-rad"], fdm["velocities/pi-rad_sec"],
            fdm["velocities/qi-rad_sec"], fdm["velocities/ri-rad_sec"]]  # fmt: skip


def fly_jsbsim(name, ic, rate, times, offsets, engines, extra=(), duration=DURATION):
    """JSBSim trimmed at ``ic`` then flown through the schedule: the start (state,
    commands, engine states, the properties ``extra``) and the samples (``_row``) every
    ``SAMPLE`` s."""
    fdm = _fdm(name, rate)
    for k, v in ic.items():
        fdm[k] = v
    fdm["propulsion/set-running"] = -1
    fdm["propulsion/fuel_freeze"] = 1
    assert fdm.run_ic()
    fdm["simulation/do_simple_trim"] = 0
    fdm.run()  # one frame at the trim (as tests/test_jsbsim_piston.py)
    start = {n: fdm[n] for n in _STATE + engines + tuple(extra)}
    trim = {n: fdm[n] for n in COMMANDS}
    rows, every = [], int(round(SAMPLE * rate))
    for i in range(1, int(round(duration * rate)) + 1):
        t = i / rate
        for k, d in offsets.items():
            fdm[k] = trim[k] + np.interp(t, times, d)
        fdm.run()
        if i % every == 0:
            rows.append(_row(fdm))
    return start, trim, np.array(rows)


def metric(rows, lat0, lon0):
    """Samples with latitude/longitude as north/east metres from (lat0, lon0)."""
    out = np.array(rows, dtype=float)
    out[:, 0] = (out[:, 0] - lat0) * R_EARTH
    out[:, 1] = (out[:, 1] - lon0) * R_EARTH * np.cos(lat0)
    return out


def start_state(model, start, trim):
    """jaxaero's state at JSBSim's start: flight state, FCS at rest for the commands (where
    it has no one-pass rest, ``model.rest_loop``: its states from JSBSim's component values,
    ``fcs_from_values``), the engines' states copied (a piston's RPM and manifold pressure,
    a turbine's N1 and N2)."""
    ic = {
        "ic/geod-alt-ft": start["position/geod-alt-ft"],
        "ic/lat-geod-rad": start["position/lat-geod-rad"],
        "ic/long-gc-rad": start["position/long-gc-rad"],
        "ic/vt-fps": start["velocities/vt-fps"],
        "ic/alpha-rad": start["aero/alpha-rad"],
        "ic/beta-rad": start["aero/beta-rad"],
        "ic/theta-rad": start["attitude/theta-rad"],
        "ic/phi-rad": start["attitude/phi-rad"],
        "ic/psi-true-rad": start["attitude/psi-rad"],
    }
    commands = {k: v for k, v in trim.items() if k in model.input_names}
    y0 = model.initial_state_from_jsbsim(ic, controls=commands)
    if model.rest_loop:
        y0 = model.fcs_from_values(y0, start)
    omega = jnp.asarray([start[f"velocities/{a}i-rad_sec"] for a in "pqr"])
    y0 = dataclasses.replace(y0, body_rates=omega)
    engines = {e.prefix: jnp.asarray([start[n] for n in _engine_names(e)]) for e in model.engines}
    if engines:
        y0 = dataclasses.replace(y0, engine={**y0.engine, "engines": engines})
    return y0, commands


def _engine_names(engine):
    pair = ("propeller-rpm", "map-pa") if hasattr(engine, "propeller") else ("n1", "n2")
    return tuple(f"{engine.prefix}/{q}" for q in pair)


def fly_jaxaero(model, y0, commands, times, offsets, duration=DURATION, **options):
    values = {k: jnp.asarray(commands.get(k, 0.0) + d) for k, d in offsets.items()}
    values.update({k: jnp.asarray(v) for k, v in commands.items() if k not in offsets})
    ts = np.arange(1, int(round(duration / SAMPLE)) + 1) * SAMPLE
    traj = ja.simulate(model, y0, t1=duration, ts=ts, controls=ja.controls.Schedule(times, values),
                       rtol=1e-9, atol=1e-9, **options)  # fmt: skip
    assert bool(traj.success)
    yaw, pitch, roll = (np.asarray(traj.euler[:, i]) for i in range(3))
    rates = np.asarray(traj.body_rates)
    return np.stack([np.asarray(traj.latitude), np.asarray(traj.longitude),
                     np.asarray(traj.altitude), np.asarray(traj.airspeed),
                     np.asarray(traj.alpha), np.asarray(traj.beta), roll, pitch, yaw,
                     rates[:, 0], rates[:, 1], rates[:, 2]], axis=1)  # fmt: skip


def compare(ours, fine, coarse):
    """Per signal: the error against 1 200 Hz (angles φ, θ, ψ wrapped to ±π), the bound
    ``K |120 − 1 200| + floor``."""
    difference = ours - fine
    difference[:, 6:9] = np.angle(np.exp(1j * difference[:, 6:9]))
    error = np.abs(difference).max(axis=0)
    bound = K * np.abs(coarse - fine).max(axis=0) + FLOORS
    return error, bound


AMPLITUDES = {"fcs/elevator-cmd-norm": 0.1, "fcs/aileron-cmd-norm": 0.2,
              "fcs/rudder-cmd-norm": 0.2}  # fmt: skip


@pytest.fixture(scope="module")
def c172x(quiet):
    model = ja.jsbsim.load(
        "c172x", earth=ja.WGS84(), exclude_systems=C172X_AUTOPILOT, tracking_gain=TRACKING_GAIN
    )
    ic = {"ic/h-sl-ft": 3000.0, "ic/vt-kts": 100.0, "ic/gamma-deg": 0.0}
    engines = ("propulsion/engine/propeller-rpm", "propulsion/engine/map-pa")
    times, offsets = schedule(DURATION, AMPLITUDES, ramp=0.04)
    runs = {rate: fly_jsbsim("c172x", ic, rate, times, offsets, engines) for rate in (120, 1200)}
    start, trim, fine = runs[1200]
    y0, commands = start_state(model, start, trim)
    ours = fly_jaxaero(model, y0, commands, times, offsets)
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    return {k: metric(v, lat0, lon0) for k, v in
            (("ours", ours), ("fine", fine), ("coarse", runs[120][2]))}  # fmt: skip


@pytest.mark.slow  # the c172x's flight compiles: over 10 s (README)
def test_c172x_flies_as_jsbsim(c172x):
    """Every signal within ``K |120 − 1 200 Hz| + floor`` of JSBSim's 1 200 Hz flight (module
    docstring); the inputs moved the aircraft (α, roll and yaw rates away from the trim)."""
    error, bound = compare(c172x["ours"], c172x["fine"], c172x["coarse"])
    table = dict(zip(SIGNALS, zip(error, bound, strict=True), strict=True))
    assert np.all(error <= bound), table
    fine = c172x["fine"]
    assert np.ptp(fine[:, 4]) > 0.01 and np.ptp(fine[:, 9]) > 0.05 and np.ptp(fine[:, 11]) > 0.02


# -- the f16: the pilot's load factors, calibrated and ground speed, FCS states from JSBSim --

F16_DURATION = 2.0
F16_TRACKING_GAIN = 1e3  # 1/s: the kinematics 1 ms behind (module docstring)
#: No rudder input: JSBSim's FGKinemat restarts each frame from its output property, which
#: the f16's yaw-load-pid writes too (``fcs/rudder-pos-norm``), so that JSBSim's rudder
#: follows the pid rather than the yaw-scheduler while the pilot's rudder command is not 0
#: (a per-frame step: see the module docstring); jaxaero's kinematic follows its input.
F16_AMPLITUDES = {"fcs/elevator-cmd-norm": 0.05, "fcs/aileron-cmd-norm": 0.1,
                  "fcs/rudder-cmd-norm": 0.0}  # fmt: skip


@pytest.fixture(scope="module")
def f16(quiet):
    model = ja.jsbsim.load(
        "f16", earth=ja.WGS84(), exclude_systems=("pushback", "hook"),
        tracking_gain=F16_TRACKING_GAIN,
    )  # fmt: skip
    assert model.rest_loop  # the g-loop through a kinematic: the FCS states from JSBSim
    ic = {"ic/h-sl-ft": 10000.0, "ic/vt-kts": 400.0, "ic/gamma-deg": 0.0}
    engines = tuple(n for e in model.engines for n in _engine_names(e))
    times, offsets = schedule(F16_DURATION, F16_AMPLITUDES, ramp=0.04)
    runs = {
        rate: fly_jsbsim(
            "f16", ic, rate, times, offsets, engines, model.fcs_value_properties, F16_DURATION
        )  # fmt: skip
        for rate in (120, 1200)
    }
    start, trim, fine = runs[1200]
    y0, commands = start_state(model, start, trim)
    max_steps = int(F16_DURATION * F16_TRACKING_GAIN) + 16384  # steps of about 3/k at most
    ours = fly_jaxaero(model, y0, commands, times, offsets, F16_DURATION, max_steps=max_steps)
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    return {k: metric(v, lat0, lon0) for k, v in
            (("ours", ours), ("fine", fine), ("coarse", runs[120][2]))}  # fmt: skip


@pytest.mark.slow  # the f16's flight compiles: over 10 s (README)
def test_f16_flies_as_jsbsim(f16):
    """The f16 (its FCS reads ``velocities/vc-kts``, ``vg-fps``, ``u-fps``, ``v-fps`` and
    the pilot's ``accelerations/n-pilot-y-norm``, ``n-pilot-z-norm`` through PIDs and
    kinematics) from JSBSim's trim, its FCS states taken from JSBSim's component values
    (``fcs_from_values``: the g-loop has no one-pass rest), 2 s through the elevator 3-2-1-1
    and the aileron doublet: every signal within ``K |120 − 1 200 Hz| + floor`` (K = 1, as
    the c172x); the inputs moved it."""
    error, bound = compare(f16["ours"], f16["fine"], f16["coarse"])
    table = dict(zip(SIGNALS, zip(error, bound, strict=True), strict=True))
    assert np.all(error <= bound), table
    fine = f16["fine"]
    assert np.ptp(fine[:, 4]) > 2e-3 and np.ptp(fine[:, 9]) > 0.02
