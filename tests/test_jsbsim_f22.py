"""An FCS started where JSBSim's is, on the shipped f22 (pip ``jsbsim``, live): after
``run_ic`` without a trim, JSBSim's filters and kinematic transitions start from 0
(``FGFilter``'s first frame outputs its initial input 0, ``FGKinemat`` moves from its
output's 0), not at rest for the commands. The f22 at 5 000 ft and 189 kt (its C_L = 0.5,
``benchmarks/jsbsim_fleet.py``'s condition) with half throttle: at rest its flaps (scheduled
on the calibrated airspeed) would be at 30° and its throttle lags at 0.5; JSBSim's are at
0.01° and 0 and move from there, the spools running down to idle. Started at rest, jaxaero
flew another flight (the fleet's f22: p at 1 130 times its bound, q at 55); started from
JSBSim's component values (``fcs_from_values``, ``tests/jsbsim_flight_case.start_state``)
every signal is within it (p at 0.97, the others ≤ 0.35).

- ``fcs_from_values`` on the f22's 18 FCS states (lag, washout and lead-lag filters,
  integrators, actuators, kinematics) gives back JSBSim's component values; before, its
  lead-lag filter (``fcs/lef-alpha-filter``) was refused.
- The state ``start_state`` builds at JSBSim's state 0.1 s after ``run_ic`` has JSBSim's
  pitch acceleration; the FCS at rest is 0.4 rad/s² off.
- At JSBSim's properties, the f22's aerodynamic forces and moments and its engines' equal
  JSBSim's (its TVC, flaps, leading-edge flaps and differential tails read as JSBSim's).

JSBSim's f22 actuators have ``<lag>0</lag>``: a Tustin lag with C = 0 holds its first
input (``FGActuator::Lag``), so the aileron, rudder, elevator and TVC never move, in JSBSim
as here (``x' = 0 (u - x)``); the first test checks that too.
"""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._functions import Environment

jsbsim = pytest.importorskip("jsbsim")

from jsbsim_flight_case import _STATE, _engine_properties, _fdm, start_state  # noqa: E402

IC = {"ic/h-sl-ft": 5000.0, "ic/vt-kts": 189.0, "ic/gamma-deg": 0.0}
COMMANDS = {"propulsion/set-running": -1, "propulsion/fuel_freeze": 1,
            "fcs/throttle-cmd-norm": 0.5}  # fmt: skip
#: The f22's actuators with ``<lag>0</lag>`` (lines 546, 684, 1008, 1344 of f22.xml).
FROZEN = ("fcs/aileron-act", "fcs/rudder-act", "fcs/elevator-act", "fcs/tvc-act")


@pytest.fixture(scope="module")
def f22():
    return ja.jsbsim.load("f22", earth=ja.WGS84())


def _jsbsim(model, rate, frames, aileron=0.0):
    """JSBSim at ``IC`` with ``COMMANDS`` after ``run_ic`` and ``frames`` frames (the
    aileron command set after ``run_ic``)."""
    fdm = _fdm("f22", rate)
    for k, v in {**IC, **COMMANDS}.items():
        fdm[k] = v
    assert fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["fcs/aileron-cmd-norm"] = aileron
    for _ in range(frames):
        fdm.run()
    return fdm


def test_fcs_states_from_jsbsims_values(quiet, f22):
    """Each of the f22's FCS states set from JSBSim's value of its component 0.5 s after
    ``run_ic`` (120 Hz, an aileron command of 0.1: filters, integrators, kinematics
    moving) gives back that value: 1e-9 (the inverse of the output, round-off; a
    lead-lag's ``x = (y − d u)/b``). The actuators with lag 0 hold their first input in
    JSBSim while their input moves, and have no rate here."""
    fdm = _jsbsim(f22, 120, 60, aileron=0.1)
    values = {n: fdm[n] for n in f22.fcs_value_properties}
    kinds = {c.kind for _, c in f22.dynamic}
    assert {"lag_filter", "washout_filter", "lead_lag_filter", "pid", "actuator",
            "kinematic"} <= kinds  # fmt: skip
    state = f22.fcs_from_values(f22.initial_state(altitude=1500.0, airspeed=97.0), values)
    env = Environment({**values, **{c.key: state.engine["fcs"][k] for k, c in f22.dynamic}}, {})
    for k, c in f22.dynamic:
        np.testing.assert_allclose(c.output(state.engine["fcs"][k], env), fdm[k], atol=1e-9,
                                   err_msg=k)  # fmt: skip
    assert abs(fdm["fcs/lef-alpha-filter"]) > 0.1 and abs(fdm["fcs/roll-rate-integrator"]) > 1e-3
    assert 0.05 < fdm["fcs/flap-controller"] < 0.2  # moving (1/6 per s), its rest is 1
    commands = {k: jnp.asarray(fdm[k]) for k in f22.input_names}
    rates = f22.vector_field(0.0, state, ja.wind.Calm(), ja.controls.ConstantInputs(commands))
    for k in FROZEN:
        assert fdm[k] == 0.0  # its first input, JSBSim's
        np.testing.assert_array_equal(np.asarray(rates.engine["fcs"][k]), 0.0, err_msg=k)
    assert abs(fdm["fcs/roll-reg-scale"]) > 0.05  # the aileron actuator's input moved


def test_start_from_jsbsims_fcs_values_has_jsbsims_pitch_acceleration(quiet, f22):
    """jaxaero's state at JSBSim's state 0.1 s after ``run_ic`` (1 200 Hz; flight state,
    engines and FCS states from JSBSim's values, ``start_state``) has JSBSim's inertial
    pitch acceleration ``accelerations/qidot-rad_sec2`` to 2e-3 of it: JSBSim's moments of
    a frame are those before its propagation, with its static FCS components and its α̇
    from the last frame, O(dt) off the state jaxaero sees. Measured −3.9e-4 of it at
    1 200 Hz, −8.8e-5 at 4 800 Hz (converging), −4.3e-3 at 120 Hz, where JSBSim's α̇ is a
    frame old and 1.2 % above the consistent one (before the α̇ fixed point, jaxaero's
    moments saw an α̇ 1.3 % off, which cancelled that at 120 Hz only: 3.6e-4 at 120 Hz,
    4.5e-3 at 4 800 Hz). With the FCS at rest for the same commands (30° of flap,
    half-throttle lags) it is 0.4 rad/s² off, the other sign."""
    fdm = _jsbsim(f22, 1200, 120)
    engines = tuple(n for _, names in _engine_properties(f22) for n in names)
    start = {n: fdm[n] for n in _STATE + engines + f22.fcs_value_properties}
    commands = {k: fdm[k] for k in f22.input_names}
    controls = ja.controls.ConstantInputs({k: jnp.asarray(v) for k, v in commands.items()})
    jsb = fdm["accelerations/qidot-rad_sec2"]
    assert jsb < -0.05
    y0 = start_state(f22, start, commands)
    qdot = f22.vector_field(0.0, y0, ja.wind.Calm(), controls).body_rates[1]
    assert float(qdot) == pytest.approx(jsb, rel=2e-3)
    at_rest = f22.fcs_at_rest(y0, commands)  # (its spools kept at JSBSim's)
    spools = y0.engine["engines"]
    at_rest = dataclasses.replace(at_rest, engine={**at_rest.engine, "engines": spools})
    qdot_rest = f22.vector_field(0.0, at_rest, ja.wind.Calm(), controls).body_rates[1]
    assert float(qdot_rest) - jsb > 0.3


@pytest.mark.parametrize("frames", [0, 60])
def test_f22_aerodynamics_and_engines_at_jsbsims_properties(quiet, f22, frames):
    """The f22's aerodynamic forces (lbf) and moments (lbf ft), given JSBSim's properties
    (every one the functions read: its FCS outputs, TVC angle, α̇ …), equal JSBSim's at
    ``run_ic`` and 0.5 s after (120 Hz, an aileron command): 1e-9 of the largest
    component (the same float64 operations; a wrong table, sign or arm is 1e-3 or more).
    So do its two turbines' thrust and moments about the c.g., given JSBSim's spools and
    throttles, after the first frame (at ``run_ic`` JSBSim's engines are in their trim
    phase)."""
    aero = ja.jsbsim.aerodynamics("f22")
    fdm = _jsbsim(f22, 120, frames, aileron=0.1)
    force, moment = aero({n: fdm[n] for n in aero.reads})
    f_ref = np.array([fdm[f"forces/fb{c}-aero-lbs"] for c in "xyz"])
    m_ref = np.array([fdm[f"moments/{c}-aero-lbsft"] for c in "lmn"])
    np.testing.assert_allclose(np.asarray(force), f_ref, rtol=0, atol=1e-9 * np.abs(f_ref).max())
    np.testing.assert_allclose(np.asarray(moment), m_ref, rtol=0, atol=1e-9 * np.abs(m_ref).max())
    if frames == 0:
        return
    reads = {p.name for e in f22.engines for p in e.reads()}
    reads |= {n for _, names in _engine_properties(f22) for n in names}
    out = f22.propulsion_properties({n: fdm[n] for n in reads})
    for name in ("forces/fbx-prop-lbs", "moments/m-prop-lbsft"):
        assert abs(fdm[name]) > 1e3
        assert float(out[name]) == pytest.approx(fdm[name], rel=1e-9), name
