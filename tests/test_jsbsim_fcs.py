"""``jaxaero.jsbsim``'s FCS components with a state (filters, integrator, pid, actuator,
kinematic) against JSBSim itself, live (pip ``jsbsim``).

- One channel of every kind, on the linear glider (``tests/jsbsim_linear``), driven by the
  same piecewise-linear commands (breakpoints on JSBSim's frames) in JSBSim at 120 and
  480 Hz and in ``ja.simulate`` (Tsit5, rtol 1e-10): each component's output property,
  sample by sample.
  - Filters: JSBSim's Tustin discretisation of the same transfer function differs from the
    continuous one by O(dt²): the gap must shrink 16-fold from 120 to 480 Hz (measured
    16.00) and be below 3e-5 at 480 Hz (measured 1.4e-6 … 1.0e-5 on outputs of about 1).
  - Integrals: JSBSim's trapezoid is exact for a piecewise-linear input: 1e-8 for the pid
    (measured ~1e-15), 1e-6 for the integrator with its trigger (measured 3.9e-7), outside
    the 0.225 s after a reset (ours decays at the tracking gain).
  - Rate limits, hysteresis, kinematic: ours approach the limited motion with a finite
    tracking gain ``k``; the gap must be below ``2 r/k`` (``r`` the fastest rate) plus
    JSBSim's own 1e-3 and must fall at least 5-fold from ``k = 100`` to ``1000``
    (measured 8–10-fold), or to JSBSim's own per-frame error where a target turns.
- At rest: ``fcs_at_rest`` equals JSBSim's outputs after 15 s of constant commands.
- Trim of a glider whose elevator is driven through a lag filter and an actuator.
- A shipped aircraft that loads now (the SGS sailplane, a kinematic flap), flown 1 s, its
  flap position against JSBSim's.
- A pid's ``kd`` without ``pvdot`` (JSBSim differences the input): the exact lag of ours.
- Bad input: a missing coefficient, an unsupported element.
- Systems left out (``exclude_systems``): what they define becomes inputs; the c172x's
  autopilot outputs at JSBSim's autopilot-off values.
- The stall hysteresis (``<hysteresis_limits>``) latched as JSBSim's, frame by frame.
- ``<external_reactions>``: forces and moments in every frame against JSBSim's, and their
  change to the equations of motion.
"""

import re
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._functions import Environment

jsbsim = pytest.importorskip("jsbsim")

ROOT = Path(__file__).resolve().parent / "jsbsim_linear"
LINEAR = ROOT / "aircraft" / "linear" / "linear.xml"
AERO = "  <aerodynamics>\n"

FCS = """  <flight_control name="dynamic components">
    <property value="4.0">fcs/lag-rate</property>
    <channel name="filters">
      <lag_filter name="lag">
        <input>fcs/elevator-cmd-norm</input>
        <c1>fcs/lag-rate</c1>
      </lag_filter>
      <washout_filter name="washout">
        <input>fcs/elevator-cmd-norm</input>
        <c1>2.0</c1>
      </washout_filter>
      <lead_lag_filter name="lead-lag">
        <input>fcs/elevator-cmd-norm</input>
        <c1>0.5</c1> <c2>2.0</c2> <c3>0.25</c3> <c4>1.5</c4>
      </lead_lag_filter>
      <second_order_filter name="second-order">
        <input>fcs/elevator-cmd-norm</input>
        <c1>0.2</c1> <c2>1.0</c2> <c3>25.0</c3> <c4>1.0</c4> <c5>4.0</c5> <c6>25.0</c6>
      </second_order_filter>
    </channel>
    <channel name="integrals">
      <integrator name="integrator">
        <input>fcs/elevator-cmd-norm</input>
        <c1>2.0</c1>
        <trigger>fcs/speedbrake-cmd-norm</trigger>
      </integrator>
      <pid name="pid">
        <input>fcs/elevator-cmd-norm</input>
        <kp>1.5</kp> <ki type="trap">0.8</ki> <kd>0.3</kd>
        <pvdot>fcs/rudder-cmd-norm</pvdot>
        <clipto><min>-1</min><max>1</max></clipto>
      </pid>
      <pid name="pid-differenced">
        <input>fcs/elevator-cmd-norm</input>
        <kp>0.5</kp> <kd>0.05</kd>
      </pid>
    </channel>
    <channel name="rate limits">
      <actuator name="actuator">
        <input>fcs/elevator-cmd-norm</input>
        <lag>20</lag>
        <rate_limit>1.5</rate_limit>
        <bias>0.01</bias>
        <clipto><min>-0.5</min><max>0.55</max></clipto>
      </actuator>
      <actuator name="hysteresis">
        <input>fcs/elevator-cmd-norm</input>
        <deadband_width>0.1</deadband_width>
        <hysteresis_width>0.2</hysteresis_width>
        <rate_limit sense="incr">2.0</rate_limit>
        <rate_limit sense="decr">1.0</rate_limit>
      </actuator>
      <kinematic name="kinematic">
        <input>fcs/aileron-cmd-norm</input>
        <traverse>
          <setting><position>0</position><time>0</time></setting>
          <setting><position>10</position><time>1</time></setting>
          <setting><position>30</position><time>1</time></setting>
          <setting><position>40</position><time>2</time></setting>
        </traverse>
      </kinematic>
      <kinematic name="kinematic-noscale">
        <input>fcs/elevator-cmd-norm</input>
        <traverse>
          <setting><position>-0.5</position><time>0</time></setting>
          <setting><position>0</position><time>0.5</time></setting>
          <setting><position>0.5</position><time>1.0</time></setting>
        </traverse>
        <noscale/>
      </kinematic>
    </channel>
  </flight_control>
"""
FILTERS = ("lag", "washout", "lead-lag", "second-order")
INTEGRALS = ("integrator", "pid")
DIFFERENCED = "pid-differenced"  # kd without pvdot: JSBSim differences the input
RATE_LIMITED = {"actuator": 1.5, "hysteresis": 2.0, "kinematic": 20.0, "kinematic-noscale": 1.0}
NAMES = FILTERS + INTEGRALS + (DIFFERENCED,) + tuple(RATE_LIMITED)

# Commands: piecewise linear, breakpoints on the frames of 120 and 480 Hz.
TIMES = np.array([0.0, 0.25, 0.5, 1.0, 1.25, 2.0, 2.25, 3.0, 4.0, 4.25, 7.5])
COMMANDS = {
    "fcs/elevator-cmd-norm": np.array([0, 0, 0.8, 0.8, -0.6, -0.6, 0, 0, 0, 0, 0]),
    "fcs/rudder-cmd-norm": np.array([0, 0, 0.5, -0.3, 0.2, 0.2, 0, 0.4, 0, 0, 0]),
    # The kinematic's target (x 40) is reached before the command turns.
    "fcs/aileron-cmd-norm": np.array([0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.9, 0.9, 0.9, 0.1, 0.1]),
    # The integrator's trigger: hold from 1.0 s, reset from 2.125 s to 3.0 s.
    "fcs/speedbrake-cmd-norm": np.array([0, 0, 0, 0, 1, 1, -1, 0, 0, 0, 0]),
}
T1 = 7.5
RESET = (2.125, 2.35)
IC = {"ic/h-sl-ft": 10000.0, "ic/vt-fps": 160.0}


def write_aircraft(folder: Path, fcs: str, name: str = "fcs") -> Path:
    """The linear glider with ``fcs`` inserted, as ``<folder>/aircraft/<name>/<name>.xml``."""
    path = folder / "aircraft" / name / f"{name}.xml"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = LINEAR.read_text()
    assert AERO in text
    path.write_text(text.replace(AERO, fcs + AERO, 1))
    return path


def jsbsim_fdm(root: Path, name: str, rate_hz: float):
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate_hz)  # before loading: the components take their dt at load
    assert fdm.load_model(name)
    for k, v in IC.items():
        fdm[k] = v
    return fdm


def fly_fcs_jsbsim(root: Path, rate_hz: int):
    """The components' outputs in JSBSim: the commands are set before each frame to their
    value at its end, as ``tests/test_jsbsim_import.py`` does."""
    fdm = jsbsim_fdm(root, "fcs", rate_hz)

    def commands(t):
        for k, v in COMMANDS.items():
            fdm[k] = float(np.interp(t, TIMES, v))

    commands(0.0)
    assert fdm.run_ic()  # commands 0: every state starts (and stays) at 0
    rows = [[fdm[f"fcs/{n}"] for n in NAMES]]
    for i in range(1, int(round(T1 * rate_hz)) + 1):
        commands(i / rate_hz)
        fdm.run()
        rows.append([fdm[f"fcs/{n}"] for n in NAMES])
    return np.array(rows)


def with_tracking_gain(model, gain):
    """``model`` with every component's tracking gain set to ``gain`` (a leaf: no retrace)."""
    dynamic = ja.jsbsim.DynamicComponent

    def leaves(m):
        return [c.tracking_gain for c in m.aircraft.aero.fcs.values() if isinstance(c, dynamic)]

    return eqx.tree_at(leaves, model, [jnp.asarray(gain)] * len(leaves(model)))


def outputs_of(traj):
    return np.stack([np.asarray(traj.inputs.fcs[f"fcs/{n}"]) for n in NAMES], -1)


@pytest.fixture(scope="module")
def flights(quiet, tmp_path_factory):
    root = tmp_path_factory.mktemp("fcs")
    path = write_aircraft(root, FCS)
    jsb = {rate: fly_fcs_jsbsim(root, rate) for rate in (120, 480)}
    model = ja.jsbsim.load(path)
    y0 = model.initial_state_from_jsbsim(IC)
    ts = np.arange(int(round(T1 * 120)) + 1) / 120.0
    controls = ja.controls.Schedule(TIMES, {k: jnp.asarray(v) for k, v in COMMANDS.items()})
    ours = {}
    for gain in (100.0, 1000.0):
        traj = ja.simulate(
            with_tracking_gain(model, gain), y0, t1=T1, ts=ts, controls=controls,
            rtol=1e-10, atol=1e-10,
        )  # fmt: skip
        assert bool(traj.success)
        ours[gain] = outputs_of(traj)
    return dict(jsbsim=jsb, ours=ours, ts=ts, model=model, path=path, root=root)


def _gaps(flights, gain=100.0):
    """|ours − JSBSim| per component at 120 Hz and at 480 Hz (on the 120 Hz samples)."""
    ours = flights["ours"][gain]
    j120, j480 = flights["jsbsim"][120], flights["jsbsim"][480][::4]
    return np.abs(ours - j120), np.abs(ours - j480)


@pytest.mark.slow
def test_the_components_are_exercised(flights):
    """The commands move every component well away from 0, rate limits and clips act."""
    j480 = flights["jsbsim"][480]
    model = flights["model"]
    assert dict(model.default_inputs())["fcs/lag-rate"] == 4.0  # a coefficient property
    assert {k for k, _ in model.dynamic} == {f"fcs/{n}" for n in NAMES}
    for i, name in enumerate(NAMES):
        assert np.max(np.abs(j480[:, i])) > 0.3, name
    rates = np.abs(np.diff(j480, axis=0)) * 480
    actuator = NAMES.index("actuator")
    assert np.max(rates[:, actuator]) == pytest.approx(1.5, rel=1e-6)  # rate-limited
    assert np.max(j480[:, actuator]) == pytest.approx(0.55)  # clipped
    assert np.max(j480[:, NAMES.index("pid")]) == pytest.approx(1.0)


@pytest.mark.parametrize("name", FILTERS)
def test_filters_equal_jsbsim_to_second_order(flights, name):
    """Tustin at dt vs the continuous filter: a gap of O(dt²), 16 times smaller at 480 Hz
    than at 120 Hz (measured 16.00), below 3e-5 at 480 Hz (measured ≤ 1.0e-5)."""
    i = NAMES.index(name)
    g120, g480 = (g[:, i].max() for g in _gaps(flights))
    assert g480 < 3e-5, (name, g480)
    assert 14.0 < g120 / g480 < 18.0, (name, g120, g480)


@pytest.mark.parametrize("name", INTEGRALS)
def test_integrals_equal_jsbsim(flights, name):
    """The integrator (trapezoid, with a trigger that holds and resets it) and the pid
    (``ki type="trap"``, ``kd`` on ``pvdot``, clipped): JSBSim's trapezoid is exact for a
    piecewise-linear input, so 1e-8 for the pid (measured ~1e-15) and 1e-6 for the
    integrator (measured 3.9e-7: it integrates until its ramping trigger reaches JSBSim's
    threshold 1e-6, 0.25 µs after the frame where JSBSim's hold starts); not within the
    0.225 s after the reset starts, where ours decays at the tracking gain (JSBSim: at
    once)."""
    i = NAMES.index(name)
    ts = flights["ts"]
    outside = ~((ts >= RESET[0]) & (ts <= RESET[1]))
    tolerance = 1e-6 if name == "integrator" else 1e-8
    for gap in _gaps(flights):
        assert gap[outside, i].max() < tolerance, (name, gap[outside, i].max())
    if name == "integrator":  # the reset happened: JSBSim's integral went to 0 and back
        j = flights["jsbsim"][480][::4, i]
        assert abs(j[np.searchsorted(ts, 2.5)]) == 0.0 and j[np.searchsorted(ts, 2.0)] > 0.5


def test_differenced_pid_is_jsbsims_difference_through_the_tracking_lag(flights):
    """A pid with ``kd`` and no ``pvdot``: JSBSim's ``kd (u_n - u_{n-1})/dt`` of the
    piecewise-linear command is its slope on each frame, and ours the slope through a
    lag of ``1/k``, so after each change of slope ``Δ`` at ``t_b`` the two differ by
    exactly ``-kd Δ e^{-k (t - t_b)}``: ours − JSBSim's equals that sum to 1e-7 (the
    solver's tolerance; measured ~1e-9) at 120 and 480 Hz and at k = 100 and 1000, and
    the largest gap falls with k (0.1 of the 0.28 jump at k = 100 → e^-8 of it)."""
    i = NAMES.index(DIFFERENCED)
    ts = flights["ts"]
    u = COMMANDS["fcs/elevator-cmd-norm"]
    slopes = np.diff(u) / np.diff(TIMES)
    jumps = np.diff(np.concatenate([[0.0], slopes]))  # at TIMES[:-1]
    largest = {}
    for gain in (100.0, 1000.0):
        after = np.clip(ts[:, None] - TIMES[None, :-1], 0.0, None)
        lag = np.where(ts[:, None] > TIMES[None, :-1], np.exp(-gain * after), 0.0)
        predicted = -0.05 * lag @ jumps
        for gap in (g[:, i] for g in _signed_gaps(flights, gain)):
            np.testing.assert_allclose(gap, predicted, atol=1e-7)
        largest[gain] = np.abs(predicted).max()
    assert 0.02 < largest[100.0] and largest[1000.0] < 1e-3 * largest[100.0]


def _signed_gaps(flights, gain):
    ours = flights["ours"][gain]
    return ours - flights["jsbsim"][120], ours - flights["jsbsim"][480][::4]


@pytest.mark.parametrize("name", tuple(RATE_LIMITED))
def test_rate_limits_approach_jsbsim_as_the_tracking_gain_grows(flights, name):
    """Actuator (lag, rate limit, bias, clip), actuator with deadband and hysteresis and
    one-sided rate limits, kinematic (scaled, and ``<noscale/>``): at k = 100 1/s the gap
    to JSBSim at 480 Hz is below ``2 r/k + 1e-3`` (``r`` the fastest rate; measured 0.014,
    0.031, 0.079, 0.0039 for actuator, hysteresis, kinematic, noscale kinematic), and it
    falls at least 5-fold at k = 1000 (measured 9.4, 8.3, 10.0-fold: the continuous
    formulation converges to JSBSim's per-frame limiting) or to 1.5 frames of JSBSim's
    motion (the noscale kinematic, whose target turns while it moves: there JSBSim's frame
    decides when it turns; measured 0.0018 = 0.86 frame)."""
    i = NAMES.index(name)
    coarse = _gaps(flights, 100.0)[1][:, i].max()
    fine = _gaps(flights, 1000.0)[1][:, i].max()
    assert coarse < 2.0 * RATE_LIMITED[name] / 100.0 + 1e-3, (name, coarse)
    one_frame = RATE_LIMITED[name] / 480.0  # JSBSim's motion in one frame at 480 Hz
    assert fine < max(coarse / 5.0, 1.5 * one_frame), (name, coarse, fine)


def test_fcs_at_rest_equals_jsbsim_settled(quiet, flights):
    """``initial_state_from_jsbsim(..., controls=)`` puts the FCS at rest for constant
    commands: the outputs equal JSBSim's after 15 s of the same commands (1e-7; JSBSim's
    slowest mode, 2/s, has decayed to 1e-13), and the states' rates are 0. Hysteresis is
    left out (at rest: at the centre of its band, as JSBSim after trim; JSBSim's flight
    ends at its edge), and so are the integrals (no rest)."""
    commands = {
        "fcs/elevator-cmd-norm": 0.4,
        "fcs/aileron-cmd-norm": 0.3,
        "fcs/rudder-cmd-norm": 0.2,
    }
    fdm = jsbsim_fdm(flights["root"], "fcs", 120)
    for k, v in commands.items():
        fdm[k] = v
    assert fdm.run_ic()
    for _ in range(15 * 120):
        fdm.run()
    model = flights["model"]
    y0 = model.initial_state_from_jsbsim(IC, controls=commands)
    controls = ja.controls.ConstantInputs(commands)
    out = eqx.filter_jit(model.outputs)(0.0, y0, ja.wind.Calm(), controls)
    checked = [n for n in NAMES if n not in INTEGRALS and n != "hysteresis"]  # D = 0 at rest
    for n in checked:
        assert float(out.inputs.fcs[f"fcs/{n}"]) == pytest.approx(fdm[f"fcs/{n}"], abs=1e-7), n
    rates = eqx.filter_jit(model.vector_field)(0.0, y0, ja.wind.Calm(), controls).engine["fcs"]
    for n in [*checked, "hysteresis"]:
        np.testing.assert_allclose(np.asarray(rates[f"fcs/{n}"]), 0.0, atol=1e-12)
    assert float(out.inputs.fcs["fcs/lead-lag"]) == pytest.approx(0.4 * 2.0 / 1.5)  # C2/C4


PITCH = """  <flight_control name="pitch">
    <channel name="pitch">
      <lag_filter name="pitch-filter">
        <input>fcs/elevator-cmd-norm</input>
        <c1>5</c1>
      </lag_filter>
      <actuator name="elevator-actuator">
        <input>fcs/pitch-filter</input>
        <lag>20</lag>
        <rate_limit>1</rate_limit>
        <output>fcs/elevator-pos-rad</output>
      </actuator>
    </channel>
  </flight_control>
"""


@pytest.mark.slow
def test_trim_through_filters(tmp_path):
    """A glider whose elevator is the command through a lag filter and an actuator (gain 1
    at rest) trims to the analytic glide of its linear derivatives: the command equals the
    elevator of ``C_m = 0`` (1e-9), and ``result.state`` has the FCS at rest for it
    (rates 0), as ``fcs_at_rest(result.state, result.inputs)`` also gives."""
    model = ja.jsbsim.load(write_aircraft(tmp_path, PITCH, "pitch"))
    assert "fcs/elevator-cmd-norm" in model.trim_unknowns()
    airspeed, altitude = 50.0, 1000.0
    rho = float(model.atmosphere(jnp.asarray(altitude)).density)
    weight = float(model.aircraft.mass) * 9.80665
    qs = 0.5 * rho * airspeed**2 * float(model.aircraft.reference_area)

    def coefficients(alpha):  # the glider's file: C_m = 0 gives the elevator
        de = (0.02 - 0.6 * alpha) / 1.2
        cl = 0.1 + 4.8 * alpha + 0.4 * de
        return cl, 0.03 + 0.06 * cl**2, de

    lo, hi = 0.0, 0.3
    for _ in range(80):  # bisection: lift and drag balance the weight
        alpha = 0.5 * (lo + hi)
        cl, cd, de = coefficients(alpha)
        lo, hi = (lo, alpha) if qs * np.hypot(cl, cd) > weight else (alpha, hi)
    gamma = -np.arctan(cd / cl)
    result = ja.trim(model, airspeed=airspeed, altitude=altitude, inclination=gamma)
    assert bool(result.success)
    assert float(result.inputs["fcs/elevator-cmd-norm"]) == pytest.approx(de, abs=1e-9)
    assert float(result.alpha) == pytest.approx(alpha, abs=1e-9)
    state = result.state
    again = model.fcs_at_rest(state, result.inputs)
    for a, b in zip(jax.tree.leaves(state.engine), jax.tree.leaves(again.engine), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=1e-15)
    rates = model.vector_field(0.0, state, ja.wind.Calm(), lambda t, y: result.inputs)
    for v in jax.tree.leaves(rates.engine):
        np.testing.assert_allclose(np.asarray(v), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(state.engine["fcs"]["fcs/elevator-actuator"]), de)


@pytest.mark.slow
def test_shipped_sailplane_flies_with_its_flaps(quiet):
    """The SGS sailplane (refused before: its flaps are a kinematic component) loads and
    flies 1 s with a flap command stepped at t = 0 from rest; its flap position equals
    JSBSim's (120 Hz, from the same rest) within 1e-9 deg on the constant-rate
    traverse (the motion is 5 deg/s in both; the target is not reached within 1 s)."""
    model = ja.jsbsim.load("SGS", without_propulsion=True, alphadot="zero")
    assert [c.kind for _, c in model.dynamic] == ["kinematic"]
    ic = {"ic/h-sl-ft": 5000.0, "ic/vc-kts": 60.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 0.0}
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    assert fdm.load_model("SGS")
    for k, v in ic.items():
        fdm[k] = v
    assert fdm.run_ic()
    fdm["fcs/flap-cmd-norm"] = 0.5
    times, flaps = [0.0], [fdm["fcs/flap-pos-deg"]]
    for i in range(1, 121):
        fdm.run()
        if i % 30 == 0:
            times.append(i / 120.0)
            flaps.append(fdm["fcs/flap-pos-deg"])
    y0 = model.initial_state_from_jsbsim(ic)
    controls = ja.controls.ConstantInputs({"fcs/flap-cmd-norm": 0.5})
    traj = ja.simulate(model, y0, t1=1.0, ts=np.array(times), controls=controls)
    assert bool(traj.success)
    ours = np.asarray(traj.inputs.fcs["fcs/flap-pos-deg"])
    assert flaps[-1] > 4.0  # moving
    np.testing.assert_allclose(ours, flaps, rtol=0, atol=1e-9)
    assert np.all(np.isfinite(np.asarray(traj.alpha)))


#: Shipped aircraft refused before FCS states (by a kinematic component) that load now.
#: (The f15 loaded too, but its evaluation recursed without end: two components named
#: "elevator position" make its kinematic's output an alias of the second one, which
#: reads it; the graph check sees aliases now and refuses it as a loop.)
NEWLY_LOADED = ("A320", "SGS", "T37", "c182", "minisgs", "pa28", "t6texan2")


def test_shipped_aircraft_with_kinematic_components_load(quiet):
    """Of the 60 shipped aircraft, 2 loaded with ``without_propulsion=True,
    alphadot='zero'`` before (paraglider, wrightFlyer1903) and 9 then: these 7 more, each
    with a kinematic component among its FCS states (most others stop at
    ``aero/cl-squared``, external reactions or a pid's ``kd``)."""
    for name in NEWLY_LOADED:
        model = ja.jsbsim.load(name, without_propulsion=True, alphadot="zero")
        assert "kinematic" in {c.kind for _, c in model.dynamic}, name


# -- bad input -------------------------------------------------------------------------------


def _refusal(tmp_path, fcs):
    path = write_aircraft(tmp_path, fcs, "bad")
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message, message
    return path, message


def _channel(body):
    head = '  <flight_control name="x">\n    <channel name="c">\n'
    return head + body + "    </channel>\n  </flight_control>\n"


def _where(path, message, element):
    lines = [i for i, t in enumerate(path.read_text().splitlines(), 1) if f"<{element}" in t]
    return any(f"{str(path)!r}, line {n}, <{element}>" in message for n in lines)


@pytest.mark.parametrize(
    "body, element, words",
    [
        (
            '      <lead_lag_filter name="f">\n        <input>fcs/elevator-cmd-norm</input>\n'
            "        <c1>1</c1> <c2>1</c2> <c4>1</c4>\n      </lead_lag_filter>\n",
            "lead_lag_filter",
            "needs <c3>",
        ),
        (
            '      <actuator name="a">\n        <input>fcs/elevator-cmd-norm</input>\n'
            "        <rate_limit>1</rate_limit>\n        <delay>0.1</delay>\n      </actuator>\n",
            "delay",
            "not supported yet",
        ),
        (
            '      <actuator name="a">\n        <input>fcs/elevator-cmd-norm</input>\n'
            "        <fail_stuck>1</fail_stuck>\n      </actuator>\n",
            "fail_stuck",
            "not supported by jaxaero.jsbsim",
        ),
        (
            '      <kinematic name="k">\n        <input>fcs/flap-cmd-norm</input>\n'
            "        <traverse>\n          <setting><position>0</position><time>0</time>"
            "</setting>\n        </traverse>\n      </kinematic>\n",
            "kinematic",
            "two <setting>s",
        ),
        (
            '      <second_order_filter name="s">\n        <input>fcs/elevator-cmd-norm</input>\n'
            "        <c1>1</c1> <c2>1</c2> <c3>1</c3> <c4>0</c4> <c5>1</c5> <c6>1</c6>\n"
            "      </second_order_filter>\n",
            "second_order_filter",
            "improper",
        ),
    ],
)
def test_bad_component_is_named_with_its_line(tmp_path, body, element, words):
    path, message = _refusal(tmp_path, _channel(body))
    assert words in message, message
    assert _where(path, message, element), message


def test_state_without_fcs_states_is_refused(flights):
    """A state built for another model (no FCS states) is refused by ``simulate``."""
    model = flights["model"]
    glider = ja.jsbsim.load(LINEAR)
    y0 = glider.initial_state_from_jsbsim(IC)
    with pytest.raises(ValueError, match=re.escape("state.engine['fcs']")):
        ja.simulate(model, y0, t1=0.1)


def test_a_loop_through_an_integrator_loads_and_one_through_a_filter_has_no_rest(tmp_path):
    """A loop of properties through a component without feed-through is not an algebraic
    loop (JSBSim's autopilots close them); at rest, a loop through a filter cannot be
    evaluated in one pass: ``fcs_at_rest`` says so and the state starts at 0."""
    loop = (
        '      <summer name="error">\n        <input>fcs/elevator-cmd-norm</input>\n'
        "        <input>-fcs/{0}</input>\n      </summer>\n"
        '      <{1} name="{0}">\n        <input>fcs/error</input>\n        <c1>2</c1>\n'
        "      </{1}>\n"
    )
    path = write_aircraft(tmp_path, _channel(loop.format("held", "integrator")), "integral")
    model = ja.jsbsim.load(path)
    assert model.rest_loop == ""
    path = write_aircraft(tmp_path, _channel(loop.format("lagged", "lag_filter")), "lagged")
    model = ja.jsbsim.load(path)
    assert "line" in model.rest_loop
    y0 = model.initial_state_from_jsbsim(IC)
    assert float(y0.engine["fcs"]["fcs/lagged"][0]) == 0.0
    with pytest.raises(ValueError, match="loop of FCS properties"):
        model.fcs_at_rest(y0, {})
    # A washout feeds its input through: a loop through it is an algebraic loop.
    path, message = _refusal(tmp_path, _channel(loop.format("washed", "washout_filter")))
    assert "algebraic loop" in message and _where(path, message, "input"), message


# -- systems left out, the stall hysteresis, external reactions ------------------------------

C172X_AUTOPILOT = ("Navigation", "Fuel content in volume", "GNCUtilities", "Autopilot", "c172ap")
SYSTEMS = """  <system name="ap">
    <property value="0.3">ap/gain</property>
    <channel name="c">
      <sensor name="ap/heading"><input>attitude/heading-true-rad</input></sensor>
      <pure_gain name="ap/elevator-cmd"><input>ap/heading</input><gain>1</gain></pure_gain>
      <pure_gain name="Unread"><input>ap/heading</input><gain>1</gain></pure_gain>
    </channel>
  </system>
  <flight_control name="fcs">
    <channel name="pitch">
      <summer name="pitch sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>ap/elevator-cmd</input>
        <input>ap/gain</input>
        <output>fcs/elevator-pos-rad</output>
      </summer>
    </channel>
  </flight_control>
"""


def test_excluded_systems_become_inputs(quiet, tmp_path):
    """A system left out (``exclude_systems``, by ``name=``) is not read (its sensor is not
    refused); what it defines and the rest reads is an input, default its ``<property
    value=...>`` or 0, settable like a pilot command; what nothing reads is not an input.
    An unknown name is one line listing the aircraft's systems. On the shipped c172x (its
    navigation, fuel-volume, GNC and autopilot systems left out), the autopilot's outputs
    read by the FCS are inputs at 0: JSBSim's values with its autopilot off (exactly)."""
    path = write_aircraft(tmp_path, SYSTEMS, "ap")
    with pytest.raises(ValueError, match=r"line \d+, <sensor>"):
        ja.jsbsim.load(path)
    model = ja.jsbsim.load(path, exclude_systems=("ap",))
    defaults = dict(model.input_defaults)
    assert defaults["ap/elevator-cmd"] == 0.0 and defaults["ap/gain"] == 0.3
    assert "fcs/unread" not in defaults and "ap/heading" not in defaults
    y0 = model.initial_state_from_jsbsim(IC)
    out = model.outputs(0.0, y0, ja.wind.Calm(), lambda t, y: {"ap/elevator-cmd": 0.2})
    assert abs(float(out.inputs.fcs["fcs/elevator-pos-rad"]) - 0.5) < 1e-15
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path, exclude_systems=("autopilot",))
    message = str(info.value)
    assert "\n" not in message and "'autopilot', not a system" in message, message
    assert "its systems are 'ap', 'fcs'" in message, message
    with pytest.raises(ValueError, match="a tuple of system names"):
        ja.jsbsim.load(path, exclude_systems="ap")
    c172x = ja.jsbsim.load("c172x", exclude_systems=C172X_AUTOPILOT, without_propulsion=True)
    autopilot = {k: v for k, v in c172x.input_defaults if k.startswith("ap/")}
    assert set(autopilot) == {"ap/elevator_cmd", "ap/aileron_cmd", "ap/roll-cmd-norm-output"}
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    assert fdm.load_model("c172x")
    for k, v in {"ic/h-sl-ft": 3000.0, "ic/vt-kts": 100.0}.items():
        fdm[k] = v
    assert fdm.run_ic()
    for _ in range(12):
        fdm.run()
    assert {k: fdm[k] for k in autopilot} == autopilot


def _c172x_fdm(ic):
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    assert fdm.load_model("c172x")
    for k, v in ic.items():
        fdm[k] = v
    assert fdm.run_ic()
    return fdm


def test_stall_hysteresis_latches_as_jsbsims(quiet):
    """``aero/stall-hyst-norm`` of the shipped c172x (``<hysteresis_limits>`` 0.09, 0.36
    rad) against JSBSim: at rest (a start) it is JSBSim's after ``run_ic``, 1 at α = 0.4,
    0 at α = 0.2 (from 0 between the limits); along a JSBSim flight from α = 0.4 with the
    stick forward (α falls through the band, where the latch holds 1, and below 0.09, where
    it drops), every frame's value is jaxaero's latch target of the previous value and
    that frame's α, exactly; the state's rate drives it there at the tracking gain."""
    model = ja.jsbsim.load("c172x", exclude_systems=C172X_AUTOPILOT, without_propulsion=True)
    (hyst,) = [c for k, c in model.dynamic if k == "aero/stall-hyst-norm"]
    ic = {"ic/h-sl-ft": 5000.0, "ic/vt-kts": 60.0, "ic/theta-deg": 0.0}
    for alpha, held in ((0.4, 1.0), (0.2, 0.0)):
        fdm = _c172x_fdm({**ic, "ic/alpha-rad": alpha})
        assert fdm["aero/stall-hyst-norm"] == held
        y0 = model.initial_state_from_jsbsim({**ic, "ic/alpha-rad": alpha})
        assert float(y0.engine["fcs"]["aero/stall-hyst-norm"][0]) == held
    fdm = _c172x_fdm({**ic, "ic/alpha-rad": 0.4})
    fdm["fcs/elevator-cmd-norm"] = 1.0
    previous, seen = 1.0, set()
    for _ in range(240):
        fdm.run()
        alpha, value = fdm["aero/alpha-rad"], fdm["aero/stall-hyst-norm"]
        env = Environment({"aero/alpha-rad": jnp.asarray(alpha)}, {})
        target = float(hyst._latch(jnp.asarray(previous), env))
        assert target == value, (alpha, previous, value)
        rate = float(hyst.derivative(jnp.asarray([previous]), env)[0])
        assert rate == float(hyst.tracking_gain) * (value - previous)
        seen.add((0.09 <= alpha <= 0.36, value))
        previous = value
    assert {(True, 1.0), (False, 0.0)} <= seen  # held in the band, dropped below it


EXTERNAL = """  <external_reactions>
    <force name="body" frame="BODY">
      <location unit="M"><x>2</x><y>0.5</y><z>-0.3</z></location>
      <direction><x>1</x><y>0</y><z>1</z></direction>
    </force>
    <force name="local">
      <location unit="IN"><x>-40</x><y>-20</y><z>10</z></location>
      <direction><x>0.2</x><y>1</y><z>-0.5</z></direction>
    </force>
    <force name="local-ned" frame="LOCAL">
      <location unit="IN"><x>30</x><y>15</y><z>-12</z></location>
      <direction><x>1</x><y>2</y><z>3</z></direction>
    </force>
    <force name="wind" frame="WIND">
      <location unit="IN"><x>-60</x><y>25</y><z>20</z></location>
      <direction><x>-1</x><y>0.3</y><z>0.2</z></direction>
    </force>
    <moment name="twist" frame="WIND">
      <direction><x>0.5</x><y>-1</y><z>2</z></direction>
    </moment>
  </external_reactions>
"""
MAGNITUDES = {
    "external_reactions/body/magnitude": 300.0,
    "external_reactions/local/magnitude": -120.0,
    "external_reactions/local-ned/magnitude": 250.0,
    "external_reactions/wind/magnitude": 400.0,
    "external_reactions/twist/magnitude-lbsft": 900.0,
}


def test_external_reactions_equal_jsbsims(quiet, tmp_path):
    """Forces in the BODY (and the default, no ``frame=``), LOCAL and WIND frames at
    locations off the c.g. and a WIND-frame moment, of nonzero magnitudes, on the linear
    glider in a banked, pitched, yawed, sideslipping state: JSBSim's
    ``forces/fb[xyz]-external-lbs`` and ``moments/[lmn]-external-lbsft`` to 1e-9 relative
    (the same rotations in float64; measured ~1e-15), and the change they make to the
    rates of the body rates and of the body velocities (JSBSim's ``accelerations/pdot``,
    ``udot`` … with the magnitudes on minus off) to 1e-9: they enter the equations of
    motion. The magnitudes are inputs, default 0 (JSBSim's)."""
    path = write_aircraft(tmp_path, EXTERNAL, "external")
    model = ja.jsbsim.load(path)
    assert {k: v for k, v in model.input_defaults if k.startswith("ext")} == dict.fromkeys(
        MAGNITUDES, 0.0
    )
    ic = {"ic/h-sl-ft": 8000.0, "ic/vt-fps": 180.0, "ic/alpha-deg": 6.0, "ic/beta-deg": 4.0}
    ic.update({"ic/phi-deg": 25.0, "ic/theta-deg": 12.0, "ic/psi-true-deg": 40.0})
    ic.update({"ic/p-rad_sec": 0.1, "ic/q-rad_sec": -0.05, "ic/r-rad_sec": 0.08})
    rates = ("pdot-rad_sec2", "qdot-rad_sec2", "rdot-rad_sec2")
    accelerations = ("udot-ft_sec2", "vdot-ft_sec2", "wdot-ft_sec2")
    jsb = {}
    for on in (False, True):
        fdm = jsbsim_fdm(tmp_path, "external", 120)
        for k, v in ic.items():
            fdm[k] = v
        for k, v in MAGNITUDES.items():
            fdm[k] = v if on else 0.0
        assert fdm.run_ic()
        names = [f"accelerations/{r}" for r in rates + accelerations]
        names += [f"forces/fb{a}-external-lbs" for a in "xyz"]
        names += [f"moments/{a}-external-lbsft" for a in "lmn"]
        jsb[on] = {k: fdm[k] for k in names}
    y0 = model.initial_state_from_jsbsim(ic)
    ours = model.external_properties(y0, MAGNITUDES)
    for k, v in ours.items():
        assert abs(float(v) - jsb[True][k]) <= 1e-9 * max(abs(jsb[True][k]), 1.0), (k, v)
        assert jsb[False][k] == 0.0
    assert abs(jsb[True]["moments/l-external-lbsft"]) > 100  # the frames are exercised

    def derivative(inputs):
        return model.vector_field(0.0, y0, ja.wind.Calm(), lambda t, y: inputs)

    on, off = derivative(MAGNITUDES), derivative({})
    change = np.asarray(on.body_rates - off.body_rates)
    expected = [jsb[True][f"accelerations/{r}"] - jsb[False][f"accelerations/{r}"] for r in rates]
    np.testing.assert_allclose(change, expected, rtol=1e-9, atol=1e-12)

    def uvw(v, a, b):  # body velocity (ft/s) from airspeed (m/s), α, β
        return (
            jnp.stack([jnp.cos(a) * jnp.cos(b), jnp.sin(b), jnp.sin(a) * jnp.cos(b)]) * v / 0.3048
        )

    jac = jax.jacfwd(uvw, argnums=(0, 1, 2))(y0.airspeed, y0.alpha, y0.beta)
    change = sum(j * (getattr(on, n) - getattr(off, n))
                 for j, n in zip(jac, ("airspeed", "alpha", "beta"), strict=True))  # fmt: skip
    expected = [
        jsb[True][f"accelerations/{a}"] - jsb[False][f"accelerations/{a}"] for a in accelerations
    ]
    np.testing.assert_allclose(np.asarray(change), expected, rtol=1e-9, atol=1e-9)


def test_f16_fcs_from_jsbsims_values(quiet):
    """The f16's FCS (no one-pass rest: ``fcs_at_rest`` refused) set from JSBSim's own
    component values after its trim (``fcs_from_values``) gives back JSBSim's values: each
    kinematic's and pid's value equals JSBSim's to 1e-9 (the kinematics hold the value;
    a pid's integral is its value less kp times its input, JSBSim's input given); a
    missing value is refused by name."""
    model = ja.jsbsim.load("f16", exclude_systems=("pushback", "hook"))
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / 120)
    assert fdm.load_model("f16")
    for k, v in {"ic/h-sl-ft": 10000.0, "ic/vc-kts": 400.0, "ic/gamma-deg": 0.0}.items():
        fdm[k] = v
    fdm["propulsion/set-running"] = -1
    assert fdm.run_ic()
    fdm["simulation/do_simple_trim"] = 0
    for _ in range(60):  # half a second off the trim: the pids and kinematics moving
        fdm["fcs/aileron-cmd-norm"] = 0.1
        fdm.run()
    values = {n: fdm[n] for n in model.fcs_value_properties}
    state = model.initial_state(altitude=3000.0, airspeed=200.0)
    with pytest.raises(ValueError, match="fcs_from_values needs the values of fcs/g-load-pid"):
        model.fcs_from_values(state, {k: v for k, v in values.items() if k != "fcs/g-load-pid"})
    state = model.fcs_from_values(state, values)
    env = Environment({**values, **{c.key: state.engine["fcs"][k] for k, c in model.dynamic}}, {})
    for k, c in model.dynamic:
        np.testing.assert_allclose(c.output(state.engine["fcs"][k], env), fdm[k], atol=1e-9,
                                   err_msg=k)  # fmt: skip
    assert abs(fdm["fcs/roll-rate-pid"]) > 1e-3 and abs(fdm["fcs/aileron-position"]) > 1e-3
