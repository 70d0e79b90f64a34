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

import numpy as np
import pytest

import jaxaero as ja

pytest.importorskip("jsbsim")

from jsbsim_flight_case import (  # noqa: E402  (tests/: shared with benchmarks/jsbsim_flights.py)
    C172X_AUTOPILOT,
    SIGNALS,
    Case,
    compare,
    fly_jaxaero,
    fly_jsbsim,
    metric,
    schedule,
    start_state,
)

DURATION, SAMPLE, RAMP = 3.0, 0.25, 0.04  # s
K = 1.0
RTOL = 1e-9
TRACKING_GAIN = 1e4  # 1/s: the actuators' hysteresis followed 0.1 ms behind (docstring)


def _flights(case, model, duration, max_steps=16384):
    """JSBSim at 120 and 1 200 Hz and jaxaero from JSBSim's 1 200 Hz start, through the
    schedule: the three sample arrays with positions in metres."""
    ic = {"ic/h-sl-ft": case.altitude_ft, "ic/vt-kts": case.airspeed_kt, "ic/gamma-deg": 0.0}
    times, offsets = schedule(duration, case.amplitudes, RAMP)
    runs = {rate: fly_jsbsim(case, model, rate, ic, {}, times, offsets, duration, SAMPLE)
            for rate in (120, 1200)}  # fmt: skip
    start, trim, fine = runs[1200]
    y0 = start_state(model, start, trim)
    ours = fly_jaxaero(model, y0, trim, times, offsets, duration, SAMPLE, RTOL, max_steps)
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    return {k: metric(v, lat0, lon0) for k, v in
            (("ours", ours), ("fine", fine), ("coarse", runs[120][2]))}  # fmt: skip


def _check(flights):
    error, _, bound = compare(flights["ours"], flights["fine"], flights["coarse"], K)
    table = dict(zip(SIGNALS, zip(error, bound, strict=True), strict=True))
    assert np.all(error <= bound), table


C172X = Case("c172x", 3000.0, 100.0, (0.1, 0.2, 0.2), dict(exclude_systems=C172X_AUTOPILOT))


@pytest.fixture(scope="module")
def c172x(quiet):
    model = ja.jsbsim.load("c172x", earth=ja.WGS84(), tracking_gain=TRACKING_GAIN, **C172X.load)
    return _flights(C172X, model, DURATION)


@pytest.mark.slow  # the c172x's flight compiles: over 10 s (README)
def test_c172x_flies_as_jsbsim(c172x):
    """Every signal within ``K |120 − 1 200 Hz| + floor`` of JSBSim's 1 200 Hz flight (module
    docstring); the inputs moved the aircraft (α, roll and yaw rates away from the trim)."""
    _check(c172x)
    fine = c172x["fine"]
    assert np.ptp(fine[:, 4]) > 0.01 and np.ptp(fine[:, 9]) > 0.05 and np.ptp(fine[:, 11]) > 0.02


# -- the f16: the pilot's load factors, calibrated and ground speed, FCS states from JSBSim --

F16_DURATION = 2.0
F16_TRACKING_GAIN = 1e3  # 1/s: the kinematics 1 ms behind (module docstring)
#: No rudder input: JSBSim's FGKinemat restarts each frame from its output property, which
#: the f16's yaw-load-pid writes too (``fcs/rudder-pos-norm``), so that JSBSim's rudder
#: follows the pid rather than the yaw-scheduler while the pilot's rudder command is not 0
#: (a per-frame step: see the module docstring); jaxaero's kinematic follows its input.
F16 = Case("f16", 10000.0, 400.0, (0.05, 0.1, 0.0), dict(exclude_systems=("pushback", "hook")))


@pytest.fixture(scope="module")
def f16(quiet):
    model = ja.jsbsim.load("f16", earth=ja.WGS84(), tracking_gain=F16_TRACKING_GAIN, **F16.load)
    assert model.rest_loop  # the g-loop through a kinematic: the FCS states from JSBSim
    max_steps = int(F16_DURATION * F16_TRACKING_GAIN) + 16384  # steps of about 3/k at most
    return _flights(F16, model, F16_DURATION, max_steps)


@pytest.mark.slow  # the f16's flight compiles: over 10 s (README)
def test_f16_flies_as_jsbsim(f16):
    """The f16 (its FCS reads ``velocities/vc-kts``, ``vg-fps``, ``u-fps``, ``v-fps`` and
    the pilot's ``accelerations/n-pilot-y-norm``, ``n-pilot-z-norm`` through PIDs and
    kinematics) from JSBSim's trim, its FCS states taken from JSBSim's component values
    (``fcs_from_values``: the g-loop has no one-pass rest), 2 s through the elevator 3-2-1-1
    and the aileron doublet: every signal within ``K |120 − 1 200 Hz| + floor`` (K = 1, as
    the c172x); the inputs moved it."""
    _check(f16)
    fine = f16["fine"]
    assert np.ptp(fine[:, 4]) > 2e-3 and np.ptp(fine[:, 9]) > 0.02
