"""``jaxaero.jsbsim`` piston engines with propellers (issue 15), against JSBSim itself, live
(pip ``jsbsim``), on the c172x's Lycoming IO-320 (``eng_io320``) and fixed-pitch propeller
(``prop_75in2f``).

The shipped c172x flies with its navigation, fuel-volume, GNC and autopilot systems left
out (``load(..., exclude_systems=C172X_AUTOPILOT)``: they feed nothing but the autopilot,
whose outputs the FCS reads become inputs at 0, their value with JSBSim's autopilot off,
which is its default); its stall hysteresis is modelled (``aero/stall-hyst-norm``, 0 in
these flights, α below 0.36 rad). Aerodynamics, FCS, mass balance, engine and propeller
are the shipped files, read by JSBSim and by jaxaero alike.

- Static: along a JSBSim flight with sideslip, body rates and a throttle step, the engine
  and propeller fed JSBSim's own state (propeller RPM, manifold pressure) and inputs give
  JSBSim's thrust, power, torque, induced velocity, advance ratio, tip Mach and the total
  propulsive force and moment (P-factor, torque reaction and gyroscopic terms) to 1e-9
  relative (measured ≤ 5e-16), and JSBSim's per-frame change of RPM and manifold pressure
  is one Euler step of jaxaero's rates to 1e-9.
- Trim: jaxaero's longitudinal trim (JSBSim's ``do_simple_trim`` mode) by Newton steps
  from JSBSim's own trim at 3 000 ft, 100 kt, against it.
- Dynamic: a throttle step from JSBSim's trim, 3 s, against JSBSim at 120 and 1 200 Hz.
- Bad input: a missing propeller file, a supercharger, a pitch range the wrong way round:
  one line naming file, element and line (variable-pitch and constant-speed propellers:
  ``tests/test_jsbsim_propeller_pitch.py``).
"""

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._functions import Environment
from jaxaero.jsbsim._piston import AIR_READS

jsbsim = pytest.importorskip("jsbsim")
from jsbsim_flight_case import ic_of  # noqa: E402

FT = 0.3048
KT = 1.6878098571011957  # ft/s
H_FT, V_KT = 3000.0, 100.0
SHIPPED = Path(jsbsim.get_default_root_dir())
LINEAR = Path(__file__).resolve().parent / "jsbsim_linear" / "aircraft" / "linear" / "linear.xml"
P = "propulsion/engine/"
#: The c172x's systems that feed only its autopilot (left out: module docstring).
C172X_AUTOPILOT = ("Navigation", "Fuel content in volume", "GNCUtilities", "Autopilot", "c172ap")


@pytest.fixture(scope="module")
def root():
    """JSBSim's root: the shipped c172x, engines and systems."""
    return SHIPPED


@pytest.fixture(scope="module")
def model():
    return ja.jsbsim.load("c172x", earth=ja.WGS84(), exclude_systems=C172X_AUTOPILOT)


def _fdm(root, rate=120):
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate)
    assert fdm.load_model("c172x")
    return fdm


def _start(fdm, ic, commands):
    """JSBSim at ``ic`` with its engine running, fuel frozen and ``commands`` applied."""
    for k, v in ic.items():
        fdm[k] = v
    fdm["propulsion/set-running"] = -1  # sets the throttle to 1: the commands come after
    fdm["propulsion/fuel_freeze"] = 1
    for k, v in commands.items():
        fdm[k] = v
    assert fdm.run_ic()


def test_the_piston_loads_with_its_inputs_states_and_properties(model):
    (engine,) = model.engines
    assert engine.prefix == "propulsion/engine" and engine.size == 2
    assert float(engine.displacement_in3) == 320.0 and float(engine.max_hp) == 160.0
    assert float(engine.propeller.diameter_ft) == 75.0 / 12.0
    assert "fcs/throttle-cmd-norm" in model.input_names
    # The c172x's automatic mixture control (an fcs_function) drives the mixture command.
    assert "fcs/mixture-cmd-norm" not in model.input_names
    assert "fcs/throttle-cmd-norm" in model.trim_unknowns()
    y0 = model.initial_state(altitude=H_FT * FT, airspeed=V_KT * KT * FT, alpha=0.05)
    rpm, manifold = np.asarray(y0.engine["engines"]["propulsion/engine"])
    # At rest for throttle 0 (idle, windmilling at 100 kt): a low RPM, a low manifold
    # pressure; the rates vanish there.
    assert 500 < rpm < 1500 and 0.1 < manifold / 101325 < 0.5
    out = model.outputs(0.0, y0, ja.wind.Calm(), lambda t, y: {})
    props = out.inputs.propulsion
    assert set(props) >= {P + n for n in ("thrust-lbs", "engine-rpm", "power-hp", "map-inhg")}
    np.testing.assert_allclose(float(props[P + "engine-rpm"]), rpm, rtol=1e-12)
    rates = model.vector_field(0.0, y0, ja.wind.Calm(), lambda t, y: {}).engine["engines"]
    np.testing.assert_allclose(np.asarray(rates["propulsion/engine"]), 0.0, atol=1e-6)


#: Static comparisons: the c172x (IO-320, fixed pitch, P-factor, mixture control),
#: the shipped paraglider (Polini Thor 80: gear ratio, ct/cp factors, its own
#: man-press-lag and static friction, JSBSim's default bsfc) and Wright Flyer (gear ratio,
#: anticlockwise sense): altitude (ft), true airspeed (kt), frames (JSBSim's own paraglider
#: flight diverges to NaN within 0.2 s from this start: ten frames of it).
STATIC = {
    "c172x": (H_FT, V_KT, 120),
    "paraglider": (1000.0, 20.0, 10),
    "wrightFlyer1903": (30.0, 25.0, 120),
}


@pytest.mark.parametrize("name", list(STATIC))
def test_engine_and_propeller_equal_jsbsim_statically(quiet, root, model, name):
    """Along a JSBSim flight (sideslip 3°, body rates, throttle 0.8 then 0.3: RPM and
    manifold pressure moving), jaxaero's engine and propeller fed JSBSim's state and
    inputs give JSBSim's values to 1e-9 relative: the same equations in the same float64
    operations (measured ≤ 5e-16 on the c172x). JSBSim's frame uses the manifold pressure
    it has just updated and the RPM of the frame's start (it updates the RPM last): those
    are the state given here. Its per-frame changes are one explicit Euler step of
    jaxaero's rates: the RPM's with that state, the manifold pressure's from the frame's
    start."""
    if name != "c172x":
        root, model = SHIPPED, ja.jsbsim.load(name)
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    assert fdm.load_model(name)
    altitude, speed, frames = STATIC[name]
    ic = {"ic/h-sl-ft": altitude, "ic/vt-kts": speed, "ic/alpha-deg": 2.0, "ic/theta-deg": 2.0}
    ic.update({"ic/beta-deg": 3.0, "ic/p-rad_sec": 0.1, "ic/q-rad_sec": 0.05, "ic/r-rad_sec": -0.1})
    _start(fdm, ic, {"fcs/throttle-cmd-norm": 0.8})
    dt = fdm.get_delta_t()
    compared = [P + n for n in ("thrust-lbs", "power-hp", "propeller-torque-ftlb",
                                "prop-induced-velocity_fps", "advance-ratio", "helical-tip-Mach",
                                "thrust-coefficient", "propeller-power-ftlbps")]  # fmt: skip
    compared += ["forces/fbx-prop-lbs"] + [f"moments/{a}-prop-lbsft" for a in "lmn"]
    (engine,) = model.engines
    definitions = {**model.aircraft.aero.functions, **model.aircraft.aero.fcs}
    samples = 0
    for k in range(1, frames + 1):
        if k == 3:
            fdm["fcs/throttle-cmd-norm"] = 0.3
        rpm0, map0 = fdm[P + "propeller-rpm"], fdm[P + "map-pa"]
        fdm.run()
        if k % 15 != 1 and k > 4:
            continue
        props = {r: fdm[r] for r in AIR_READS}
        props.update({r: fdm[r] for r in ("fcs/throttle-pos-norm", "fcs/mixture-pos-norm")})
        props.update({P + "propeller-rpm": rpm0, P + "map-pa": fdm[P + "map-pa"]})
        ours = model.propulsion_properties(props)
        for c in compared:
            mine = float(ours[c.removesuffix("[0]")])
            assert abs(mine - fdm[c]) <= 1e-9 * abs(fdm[c]) + 1e-12, (k, c, mine, fdm[c])
        if name == "c172x":
            assert abs(fdm["moments/n-prop-lbsft"]) > 10  # the P-factor's yaw, sideslipping
        given = {k_: jnp.asarray(v) for k_, v in props.items()}
        rates = engine.derivative(
            jnp.asarray([rpm0, fdm[P + "map-pa"]]), Environment(given, definitions)
        )
        step = fdm[P + "propeller-rpm"] - rpm0
        assert abs(float(rates[0]) * dt - step) <= 1e-9 * abs(step) + 1e-12, (k, rates, step)
        rates = engine.derivative(jnp.asarray([rpm0, map0]), Environment(given, definitions))
        step = fdm[P + "map-pa"] - map0
        assert abs(float(rates[1]) * dt - step) <= 1e-9 * abs(step) + 1e-9, (k, rates, step)
        samples += 1
    assert samples == (11 if frames == 120 else 4)
    assert fdm[P + "map-inhg"] < 25  # throttled back


@pytest.fixture(scope="module")
def jsbsim_trim(quiet, root):
    """JSBSim's trim (``do_simple_trim``, longitudinal) at 3 000 ft, 100 kt, level."""
    fdm = _fdm(root)
    _start(fdm, {"ic/h-sl-ft": H_FT, "ic/vt-kts": V_KT, "ic/gamma-deg": 0.0}, {})
    fdm["simulation/do_simple_trim"] = 0
    return fdm


@pytest.mark.slow  # the c172x's residual compiles: over 10 s (README)
def test_trim_equals_jsbsim_trim(jsbsim_trim, model):
    """jaxaero's longitudinal trim (JSBSim's ``do_simple_trim`` mode 0: α, pitch command and
    throttle for ``V̇ = α̇ = q̇ = 0``, wings level, β = 0), by Newton steps from JSBSim's
    trim with jaxaero's own residual (``trim_residual``: the FCS and engine at rest) and
    a forward-difference Jacobian, converges (residuals below 1e-9) to JSBSim's: the throttle and α
    within 5e-4 relative and the pitch command (JSBSim trims ``fcs/pitch-trim-cmd-norm``,
    which the c172x's FCS adds to the elevator command) within 5e-3, as for the 737
    (tests/test_jsbsim_propulsion.py: JSBSim stops at ``|u̇|, |ẇ| < 1e-3 ft/s²``, and its
    gravity differs from WGS-84's normal gravity by about 1e-4); the engine at rest in the
    trim's state has JSBSim's steady RPM and manifold pressure (``FGPropulsion::
    GetSteadyState``) within 5e-4 relative. (``ja.trim``'s Levenberg–Marquardt solve itself
    is checked on the 737 and the glider; compiling it for the c172x takes 80 s.)"""
    fdm = jsbsim_trim
    airspeed, altitude = V_KT * KT * FT, H_FT * FT

    def state_inputs(x):
        alpha, pitch, throttle = x[0], x[1], x[2]
        y = model.initial_state(altitude=altitude, airspeed=airspeed, alpha=alpha)
        return y, {"fcs/elevator-cmd-norm": pitch, "fcs/throttle-cmd-norm": throttle}

    def residual(x):
        y, inputs = state_inputs(x)
        r = model.trim_residual(0.0, y, inputs, ja.wind.Calm(), 0.0)
        return jnp.stack([r[0], r[1], r[4]])  # V̇, α̇, q̇

    pitch = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
    x = np.array([fdm["aero/alpha-rad"], pitch, fdm["fcs/throttle-cmd-norm"]])
    f = jax.jit(residual)  # compiles in ~7 s (its jacfwd in ~30 s): forward differences
    for _ in range(4):
        r = np.asarray(f(x))
        jac = np.stack([(np.asarray(f(x + 1e-7 * e)) - r) / 1e-7 for e in np.eye(3)], axis=1)
        x = x - np.linalg.solve(jac, r)
    assert float(np.max(np.abs(np.asarray(f(x))))) < 1e-9
    alpha, pitch_ours, throttle = (float(v) for v in x)
    assert abs(throttle / fdm["fcs/throttle-cmd-norm"] - 1) < 5e-4
    assert abs(alpha / fdm["aero/alpha-rad"] - 1) < 5e-4
    assert abs(pitch_ours / pitch - 1) < 5e-3
    y, inputs = state_inputs(jnp.asarray(x))
    y = model.trim_state(0.0, y, inputs, ja.wind.Calm())
    rpm, manifold = np.asarray(y.engine["engines"]["propulsion/engine"])
    assert abs(rpm / fdm[P + "propeller-rpm"] - 1) < 5e-4
    assert abs(manifold / fdm[P + "map-pa"] - 1) < 5e-4


SIGNALS = [P + "propeller-rpm", P + "thrust-lbs", "velocities/vt-fps", "aero/alpha-rad"]
_STATE = (
    "position/geod-alt-ft", "position/lat-geod-rad", "position/long-gc-rad", "velocities/vt-fps",
    "aero/alpha-rad", "aero/beta-rad", "attitude/theta-rad", "attitude/phi-rad",
    "attitude/psi-rad", "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
    P + "propeller-rpm", P + "map-pa",
)  # fmt: skip


@pytest.mark.slow  # the c172x's flight compiles: over 10 s (README)
def test_throttle_step_equals_jsbsim(jsbsim_trim, root, model):
    """From JSBSim's trim, the throttle steps to 1 and both fly 3 s: propeller RPM, thrust,
    airspeed and α agree with JSBSim's 1 200 Hz run within half of JSBSim's own
    120-vs-1 200 Hz difference (plus 1e-6 of the signal's scale), per signal. JSBSim's
    integrators, its RPM and manifold-pressure steps are explicit, first order: its
    1 200 Hz run is about a ninth of that difference from the dt → 0 limit, and half of it
    leaves room for jaxaero's continuous-time FCS (actuator hysteresis and rate limits
    followed with a tracking gain, see ``load``)."""
    trim_fdm = jsbsim_trim
    commands = {k: trim_fdm[k] for k in ("fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm",
                                         "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm",
                                         "fcs/throttle-cmd-norm")}  # fmt: skip
    ic = {"ic/h-sl-ft": H_FT, "ic/vt-kts": V_KT, "ic/gamma-deg": 0.0}
    rows, starts = {}, {}
    for rate in (120, 1200):
        fdm = _fdm(root, rate)
        _start(fdm, ic, {})
        fdm["simulation/do_simple_trim"] = 0
        fdm.run()
        starts[rate] = {n: fdm[n] for n in _STATE}
        fdm["fcs/throttle-cmd-norm"] = 1.0
        out = []
        for i in range(1, 3 * rate + 1):
            fdm.run()
            if i % (rate // 2) == 0:
                out.append([fdm[n] for n in SIGNALS])
        rows[rate] = np.array(out)
    s = starts[1200]
    ic = ic_of(s)
    y0 = model.initial_state_from_jsbsim(ic, controls=commands)
    engine = jnp.asarray([s[P + "propeller-rpm"], s[P + "map-pa"]])
    y0 = dataclasses.replace(y0, engine={**y0.engine, "engines": {"propulsion/engine": engine}})
    step = {**commands, "fcs/throttle-cmd-norm": 1.0}
    traj = ja.simulate(
        model, y0, t1=3.0, ts=np.arange(1, 7) * 0.5, controls=ja.controls.ConstantInputs(step),
        rtol=1e-8, atol=1e-8,
    )  # fmt: skip
    assert bool(traj.success)
    p = traj.inputs.propulsion
    ours = np.stack([np.asarray(p[P + "propeller-rpm"]), np.asarray(p[P + "thrust-lbs"]),
                     np.asarray(traj.airspeed) / FT, np.asarray(traj.alpha)], axis=1)  # fmt: skip
    fine, coarse = rows[1200], rows[120]
    error = np.abs(ours - fine).max(axis=0)
    bound = 0.5 * np.abs(coarse - fine).max(axis=0) + 1e-6 * np.abs(fine).max(axis=0)
    assert np.all(error <= bound), dict(zip(SIGNALS, zip(error, bound, strict=True), strict=True))
    assert fine[-1, 0] > starts[1200][P + "propeller-rpm"] + 50  # the step spun it up


# -- shipped aircraft and bad input ---------------------------------------------------------


def test_shipped_piston_aircraft_load_or_are_refused_at_their_propeller():
    """Fixed-pitch piston aircraft that load without propulsion load with it now, and so
    does the c182 with its constant-speed propeller (tests/test_jsbsim_propeller_pitch.py);
    the p51d's supercharger is refused at its file and line."""
    for name in ("paraglider", "wrightFlyer1903"):
        assert len(ja.jsbsim.load(name).engines) == 1, name
    assert [e.size for e in ja.jsbsim.load("c182").engines] == [3]
    with pytest.raises(ValueError, match=r"V-1650-7.xml', line \d+, <boostmanual>: supercharg"):
        ja.jsbsim.load("p51d")


THRUSTER = (
    '<thruster file="{prop}"><location unit="IN"><x>-40</x><y>0</y><z>0</z></location>'
    "<sense>1</sense></thruster>"
)


def _aircraft(tmp_path, prop="prop", files=None):
    """The linear glider with one piston engine ``eng``, its files in ``Engines``."""
    folder = tmp_path / "aircraft" / "x"
    (folder / "Engines").mkdir(parents=True)
    for name, text in (files or {}).items():
        (folder / "Engines" / f"{name}.xml").write_text(text)
    propulsion = (
        '  <propulsion>\n    <engine file="eng">\n      '
        + THRUSTER.format(prop=prop)
        + "\n    </engine>\n  </propulsion>\n"
    )
    path = folder / "x.xml"
    text = LINEAR.read_text()
    path.write_text(text.replace("  <aerodynamics>\n", propulsion + "  <aerodynamics>\n", 1))
    return path


ENGINE = (SHIPPED / "engine" / "eng_io320.xml").read_text()
PROPELLER = (SHIPPED / "engine" / "prop_75in2f.xml").read_text()


@pytest.mark.parametrize(
    "files, where, element, words",
    [
        ({"eng": ENGINE}, "x", "thruster", "thruster file 'prop.xml' is missing"),
        ({"eng": ENGINE.replace("<maxhp>", "<numboostspeeds>1</numboostspeeds>\n<maxhp>"),
          "prop": PROPELLER}, "eng", "numboostspeeds", "superchargers"),
        ({"eng": ENGINE, "prop": PROPELLER.replace("<minpitch> 22", "<minpitch> 30")}, "prop",
         "minpitch", "<minpitch> (30.0) must be below <maxpitch> (22.0)"),
        ({"eng": ENGINE.replace("<maxhp>", "<turbo>1</turbo>\n<maxhp>"), "prop": PROPELLER},
         "eng", "turbo", "<turbo> in a <piston_engine> is not supported yet"),
    ],
)  # fmt: skip
def test_bad_piston_is_named_with_its_file_and_line(tmp_path, files, where, element, words):
    path = _aircraft(tmp_path, files=files)
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message and words in message, message
    file = path if where == "x" else path.parent / "Engines" / f"{where}.xml"
    lines = [i for i, t in enumerate(file.read_text().splitlines(), 1) if f"<{element}" in t]
    assert any(f"{str(file)!r}, line {n}, <{element}>" in message for n in lines), message


def test_rest_state_and_thrust_are_differentiable(model):
    """``jax.grad`` through the engine at rest (bisection in ``jax.lax.custom_root``, the
    implicit derivative) equals central finite differences of the rest RPM in the throttle
    and of the thrust in ``maxhp`` to 1e-6 relative (the differences' own error: steps of
    1e-4, errors O(h²) ≈ 1e-8 relative), and a vmapped batch of throttles gives each one's
    rest."""
    (engine,) = model.engines
    definitions = {**model.aircraft.aero.functions, **model.aircraft.aero.fcs}
    air = {"atmosphere/P-psf": 1912.0, "atmosphere/T-R": 507.9, "atmosphere/a-fps": 1104.9,
           "atmosphere/rho-slugs_ft3": 0.002175, "velocities/u-aero-fps": 168.0,
           "velocities/v-aero-fps": 2.0, "velocities/w-aero-fps": 5.0,
           "fcs/mixture-pos-norm": 0.9}  # fmt: skip
    air["propulsion/pt-lbs_sqft"] = air["atmosphere/P-psf"] + 0.5 * air[
        "atmosphere/rho-slugs_ft3"
    ] * (168.0**2 + 29.0)
    for n in AIR_READS:
        air.setdefault(n, 0.0)

    def rest(throttle, max_hp=engine.max_hp):
        e = dataclasses.replace(engine, max_hp=max_hp)
        given = {k: jnp.asarray(v) for k, v in air.items()}
        given["fcs/throttle-pos-norm"] = throttle
        env = Environment(given, definitions)
        x = e.rest_state(env)
        return x, e.quantities(x, e.inputs(env))["thrust-lbs"]

    t, h, hp = jnp.asarray(0.6), 1e-4, engine.max_hp
    run = jax.jit(rest)
    slope = jax.jit(jax.grad(lambda t: rest(t)[0][0]))(t)
    fd = (run(t + h)[0][0] - run(t - h)[0][0]) / (2 * h)
    np.testing.assert_allclose(float(slope), float(fd), rtol=1e-6)
    assert float(slope) > 100  # RPM per unit throttle: opening it spins the propeller up
    slope = jax.jit(jax.grad(lambda m: rest(t, m)[1]))(hp)
    fd = (run(t, hp + 1e-2)[1] - run(t, hp - 1e-2)[1]) / 2e-2
    np.testing.assert_allclose(float(slope), float(fd), rtol=1e-6)
    batch = jax.jit(jax.vmap(lambda t: rest(t)[0]))(jnp.asarray([0.3, 0.6]))
    np.testing.assert_allclose(np.asarray(batch[1]), np.asarray(run(t)[0]), rtol=1e-12)
    inputs = {k: jnp.asarray(v) for k, v in air.items()}
    inputs["fcs/throttle-pos-norm"] = jnp.asarray(0.3)
    rates = engine.quantities(batch[0], inputs)["rates"]
    np.testing.assert_allclose(np.asarray(rates), 0.0, atol=1e-6)
