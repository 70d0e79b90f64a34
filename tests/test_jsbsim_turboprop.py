"""``jaxaero.jsbsim`` turboprop engines (``FGTurboProp``) driving their propellers, against
JSBSim itself, live (pip ``jsbsim``): the shipped DHC6 (two PT6A-27, constant-speed
propellers, gear ratio 16) and pc7 (PT6A, constant speed, gear ratio 18.75), their files
read by JSBSim and by jaxaero alike.

Every JSBSim run here starts with the engines running (``propulsion/set-running`` after
``run_ic``) and the throttle pulled to 0 for one frame before the commands: JSBSim's
``set-running`` spins the engines up at full throttle, where the propeller torque exceeds
``ielumaxtorque``, and its torque limiter (IELU, not modelled by jaxaero:
``jaxaero.jsbsim._turboprop``; a jaxaero flight ends where it would act,
``tests/test_jsbsim_torque_limit.py``) then holds the throttle low, raising it by 0.05/s,
until the lever is pulled below it. The torque stays below the limit in these flights
(JSBSim's ``ielu_intervent`` is checked to stay 0).

- Static: along a JSBSim flight with sideslip, body rates, a throttle and a propeller-lever
  change, each engine fed JSBSim's state (propeller RPM at the frame's start, N1 and blade
  angle after its steps, JSBSim's order) and inputs gives JSBSim's thrust, power, torque,
  ``EnginePowerVC``, fuel flow … and total propulsive force and moment to 1e-9 relative;
  JSBSim's per-frame RPM and blade-angle steps are one Euler step of jaxaero's rates, its
  N1 step the exact solution over the frame of jaxaero's linear N1 ODE.
- Dynamic: the pc7 flies 3 s beside JSBSim at 120 and 1 200 Hz (N1 spooling up, the
  governor acting).
- Rest: the rates vanish at rest; the rest state is differentiable.
- Bad input: one line naming file, element and line.
"""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._functions import Environment
from jaxaero.jsbsim._turboprop import PROPELLER_READS

jsbsim = pytest.importorskip("jsbsim")
import jsbsim_flight_case as fl  # noqa: E402

SHIPPED = Path(jsbsim.get_default_root_dir())
LINEAR = Path(__file__).resolve().parent / "jsbsim_linear" / "aircraft" / "linear" / "linear.xml"
#: The start of every flight here: 5 000 ft, 150 kt, α 2°.
IC = {"ic/h-sl-ft": 5000.0, "ic/vt-kts": 150.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 2.0}
#: What the engines' outputs read besides their state.
VC_READS = ("atmosphere/P-psf", "velocities/ve-kts")


def _indexed(base, i):
    return base if i == 0 else f"{base}[{i}]"


def _commands(model, throttle, advance):
    out = {}
    for e in model.engines:
        out[_indexed("fcs/throttle-cmd-norm", e.index)] = throttle
        out[_indexed("fcs/advance-cmd-norm", e.index)] = advance
    return out


def _fdm(name, rate, ic, commands, freeze=True):
    """JSBSim at ``ic``, engines running, the IELU let go (module docstring), fuel frozen
    (or not), ``commands`` applied."""
    fdm = jsbsim.FGFDMExec(str(SHIPPED))
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate)
    assert fdm.load_model(name)
    for k, v in ic.items():
        fdm[k] = v
    assert fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["propulsion/fuel_freeze"] = int(freeze)
    for k in commands:
        if "throttle" in k:
            fdm[k] = 0.0
    fdm.run()
    for k, v in commands.items():
        fdm[k] = v
    return fdm


@pytest.fixture(scope="module")
def models():
    return {name: ja.jsbsim.load(name, earth=ja.WGS84()) for name in ("DHC6", "pc7")}


def test_turboprops_load_with_their_states(models):
    """The DHC6's two engines and the pc7's: turboprops with constant-speed propellers,
    three states each, a propeller lever per engine among the inputs; at rest the rates
    vanish and N1 is at its target."""
    dhc6, pc7 = models["DHC6"], models["pc7"]
    assert [type(e).__name__ for e in dhc6.engines] == ["TurboProp"] * 2
    assert [e.size for e in dhc6.engines] == [3, 3]
    assert {"fcs/advance-cmd-norm", "fcs/advance-cmd-norm[1]"} <= set(dhc6.input_names)
    (engine,) = pc7.engines
    assert engine.propeller.mode == "governed" and engine.state_names[1] == "n1"
    assert float(engine.idle_n1) == 60.0 and float(engine.max_power_hp) == 549.8
    assert float(engine.propeller.gear_ratio) == 18.75
    y0 = pc7.initial_state(altitude=1524.0, airspeed=77.0, alpha=0.03)
    controls = ja.controls.ConstantInputs({"fcs/throttle-cmd-norm": 0.5})
    rpm, n1, _ = np.asarray(y0.engine["engines"]["propulsion/engine"])
    assert n1 == 60.0 and 1000 < rpm < 3000  # at rest for throttle 0 (the state's inputs)
    y0 = pc7.fcs_at_rest(y0, {"fcs/throttle-cmd-norm": 0.5})
    rpm, n1, beta = np.asarray(y0.engine["engines"]["propulsion/engine"])
    np.testing.assert_allclose(n1, 80.0, rtol=1e-12)
    np.testing.assert_allclose(rpm, 1900.0, rtol=1e-9)  # the governor's minrpm, lever 0
    out = pc7.outputs(0.0, y0, ja.wind.Calm(), controls)
    props = out.inputs.propulsion
    assert set(props) >= {f"propulsion/engine/{n}" for n in ("n1", "power-hp", "thrust-lbs")}
    rates = pc7.vector_field(0.0, y0, ja.wind.Calm(), controls).engine["engines"]
    np.testing.assert_allclose(np.asarray(rates["propulsion/engine"]), 0.0, atol=1e-6)
    assert float(props["propulsion/engine/thrust-lbs"]) > 100.0 and -12 < beta < 45


#: Static flight: frame -> commands (throttle, propeller lever).
STEPS = {0: (0.7, 0.5), 240: (0.4, 1.0)}
COMPARED = ("thrust-lbs", "power-hp", "propeller-torque-ftlb", "propeller-power-ftlbps",
            "prop-induced-velocity_fps", "advance-ratio", "helical-tip-Mach",
            "thrust-coefficient", "EnginePowerVC")  # fmt: skip


@pytest.mark.parametrize("name", ["DHC6", "pc7"])
def test_engine_and_propeller_equal_jsbsim_statically(quiet, models, name):
    """Along a JSBSim flight (sideslip 3°, body rates, throttle 0.7 then 0.4, lever 0.5
    then 1: N1, RPM and blade angle moving), each engine fed JSBSim's state (RPM at the
    frame's start, N1 and β after their steps: JSBSim steps N1 and β before the power and
    thrust and the RPM last) and inputs gives JSBSim's values to 1e-9 relative (the same
    equations in the same float64 operations, bilinear tables interpolated in another
    order: measured ≤ 1e-13). JSBSim's per-frame RPM and β steps are one Euler step of
    jaxaero's rates; its N1 step, ``ExpSeek``, is the exact solution of jaxaero's N1 ODE
    over the frame, ``N1' τ (1 - e^(-dt/τ))``, both to 1e-9 of the step (the step is a
    difference of two numbers ~1e4 times larger: its rounding ~1e-12). Then one frame with
    fuel flowing: JSBSim's fuel flow and combustion efficiency (fuel frozen, JSBSim reports
    no flow)."""
    model = models[name]
    engines = model.engines
    fdm = _fdm(name, 120, {**IC, "ic/beta-deg": 3.0, "ic/p-rad_sec": 0.05,
                           "ic/q-rad_sec": 0.02, "ic/r-rad_sec": -0.05},
               _commands(model, *STEPS[0]))  # fmt: skip
    dt = fdm.get_delta_t()
    definitions = {**model.aircraft.aero.functions, **model.aircraft.aero.fcs}
    totals = ["forces/fbx-prop-lbs"] + [f"moments/{a}-prop-lbsft" for a in "lmn"]

    def sample():
        props = {r: fdm[r] for r in PROPELLER_READS + VC_READS}
        for e in engines:
            props.update({e.throttle: fdm[e.throttle], e.advance: fdm[e.advance]})
            props[e.function("propeller-rpm")] = before[e.prefix][0]
            props.update({e.function(n): fdm[e.function(n)] for n in ("n1", "blade-angle")})
        return props

    samples = 0
    for k in range(1, 601):
        if k in STEPS:
            for c, v in _commands(model, *STEPS[k]).items():
                fdm[c] = v
        state = ("propeller-rpm", "n1", "blade-angle")
        before = {e.prefix: [fdm[e.function(n)] for n in state] for e in engines}
        fdm.run()
        if k == 240:
            n1_top = fdm[engines[0].function("n1")]
        if k % 60:
            continue
        props = sample()
        ours = model.propulsion_properties(props)
        env = Environment({n: jnp.asarray(v) for n, v in props.items()}, definitions)
        for e in engines:
            assert fdm[e.function("ielu_intervent")] == 0, (k, e.prefix)
            for q in COMPARED:
                c = e.function(q)
                mine = float(ours[c]) if c in ours else float(env.get(c))
                assert abs(mine - fdm[c]) <= 1e-9 * abs(fdm[c]) + 1e-12, (k, c, mine, fdm[c])
            given = {n: jnp.asarray(v) for n, v in props.items()}
            x = jnp.asarray([before[e.prefix][0]] + [fdm[e.function(n)] for n in state[1:]])
            rates = e.derivative(x, Environment(given, definitions))
            step = fdm[e.function("propeller-rpm")] - before[e.prefix][0]
            assert abs(float(rates[0]) * dt - step) <= 1e-9 * abs(step) + 1e-12, (k, step)
            rates = e.derivative(jnp.asarray(before[e.prefix]), Environment(given, definitions))
            step = fdm[e.function("n1")] - before[e.prefix][1]
            tau = float(e.n1_delay) * (1.0 if step > 0 else 2.4)
            exact = float(rates[1]) * tau * -np.expm1(-dt / tau)
            assert abs(exact - step) <= 1e-9 * abs(step) + 1e-12, (k, exact, step)
            beta = fdm[e.function("blade-angle")]
            if float(e.propeller.min_pitch) < beta < float(e.propeller.max_pitch):
                step = beta - before[e.prefix][2]
                assert abs(float(rates[2]) * dt - step) <= 1e-9 * abs(step) + 1e-12, (k, step)
        for c in totals:
            mine = float(ours[c])
            assert abs(mine - fdm[c]) <= 1e-9 * abs(fdm[c]) + 1e-9, (k, c, mine, fdm[c])
        samples += 1
    assert samples == 10
    assert abs(fdm["moments/n-prop-lbsft"]) > 1.0  # torque, gyroscopic terms, sideslipping
    assert fdm[engines[0].function("n1")] < n1_top - 1  # throttled back
    fdm["propulsion/fuel_freeze"] = 0
    before = {e.prefix: [fdm[e.function(n)] for n in state] for e in engines}
    fdm.run()
    ours = model.propulsion_properties(sample())
    for e in engines:
        for q in ("fuel-flow-rate-pps", "combustion_efficiency"):
            c = e.function(q)
            mine = float(ours[c])
            assert abs(mine - fdm[c]) <= 1e-9 * abs(fdm[c]) and fdm[c] > 0, (c, mine, fdm[c])


SIGNALS = ("n1", "propeller-rpm", "blade-angle", "thrust-lbs")


@pytest.fixture(scope="module")
def pc7_flights(quiet, models):
    """JSBSim's pc7 at 120 and 1 200 Hz, 3 s from the module's start at throttle 0.6, lever
    0.8: its start (one frame after the commands) and samples every 0.1 s."""
    model = models["pc7"]
    commands = _commands(model, 0.6, 0.8)
    (engine,) = model.engines
    out = {}
    for rate in (120, 1200):
        fdm = _fdm("pc7", rate, {**IC, "ic/gamma-deg": 0.0}, commands)
        fdm.run()
        names = fl._STATE + tuple(engine.function(n) for n in engine.state_names)
        start = {n: fdm[n] for n in names}
        for n in model.fcs_value_properties:  # what `start_state` sets the FCS states from
            try:
                start[n] = fdm[n]
            except KeyError:  # an input JSBSim does not have
                start[n] = dict(model.input_defaults)[n]
        rows = []
        for i in range(1, 3 * rate + 1):
            fdm.run()
            assert fdm[engine.function("ielu_intervent")] == 0
            if i % (rate // 10) == 0:
                rows.append(fl._row(fdm) + [fdm[engine.function(n)] for n in SIGNALS])
        out[rate] = (start, np.array(rows))
    return commands, out


@pytest.mark.slow  # the pc7's flight compiles: over 30 s
def test_flight_equals_jsbsim(models, pc7_flights):
    """The pc7 from JSBSim's 1 200 Hz start (N1 spooling from about 60 toward 84 %, the
    governor holding the propeller near 2 140 RPM), 3 s: position, airspeed, angles, rates
    (`jsbsim_flight_case`'s signals, angles wrapped) and N1, RPM, blade angle and thrust agree
    with JSBSim's 1 200 Hz flight within half of JSBSim's own 120-vs-1 200 Hz difference
    plus a floor (`jsbsim_flight_case.FLOORS`; 1e-6 of the scale of an engine signal):
    JSBSim's integrators and its RPM and blade-angle steps are explicit, first order (its
    1 200 Hz flight is about a ninth of that difference from the dt → 0 limit); measured
    ≤ 0.08 of the difference. JSBSim's N1 step is exact for a constant throttle: jaxaero's
    N1 is within 1e-8 % of it."""
    model = models["pc7"]
    commands, runs = pc7_flights
    start, fine = runs[1200]
    coarse = runs[120][1]
    trim = {k: commands.get(k, v) for k, v in model.input_defaults}
    y0 = fl.start_state(model, start, trim)
    ts = np.arange(1, 31) * 0.1
    controls = ja.controls.ConstantInputs({k: jnp.asarray(v) for k, v in trim.items()})
    traj = ja.simulate(model, y0, t1=3.0, ts=ts, controls=controls, rtol=1e-9, atol=1e-9,
                       max_steps=100_000)  # fmt: skip
    assert bool(traj.success), traj.termination
    yaw, pitch, roll = (np.asarray(traj.euler[:, i]) for i in range(3))
    rates = np.asarray(traj.body_rates)
    p = traj.inputs.propulsion
    ours = np.stack(
        [np.asarray(traj.latitude), np.asarray(traj.longitude), np.asarray(traj.altitude),
         np.asarray(traj.airspeed), np.asarray(traj.alpha), np.asarray(traj.beta), roll, pitch,
         yaw, rates[:, 0], rates[:, 1], rates[:, 2]]
        + [np.asarray(p[f"propulsion/engine/{n}"]) for n in SIGNALS], axis=1,
    )  # fmt: skip
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    o, f, c = (fl.metric(v, lat0, lon0) for v in (ours, fine, coarse))
    n = len(fl.SIGNALS)
    error, baseline, bound = fl.compare(o[:, :n], f[:, :n], c[:, :n], 0.5)
    assert np.all(error <= bound), dict(
        zip(fl.SIGNALS, zip(error, bound, strict=True), strict=True)
    )
    error = np.abs(o[:, n:] - f[:, n:]).max(axis=0)
    bound = 0.5 * np.abs(c[:, n:] - f[:, n:]).max(axis=0) + 1e-6 * np.abs(f[:, n:]).max(axis=0)
    assert np.all(error <= bound), dict(zip(SIGNALS, zip(error, bound, strict=True), strict=True))
    assert error[0] < 1e-8  # N1: JSBSim's ExpSeek is exact
    assert f[-1, n] > start["propulsion/engine/n1"] + 10  # spooled up


def test_rest_state_is_differentiable(models):
    """``jax.grad`` through the pc7's engine at rest (the governor's blade angle and the
    RPM by bisection in ``jax.lax.custom_root``, the implicit derivative) equals central
    differences of the rest blade angle in the throttle to 1e-6 relative (steps of 1e-4:
    errors O(h²) ≈ 1e-8 relative)."""
    (engine,) = models["pc7"].engines
    definitions = {**models["pc7"].aircraft.aero.functions, **models["pc7"].aircraft.aero.fcs}
    air = {"atmosphere/rho-slugs_ft3": 0.002048, "atmosphere/a-fps": 1097.0,
           "velocities/u-aero-fps": 253.0, "velocities/w-aero-fps": 8.0,
           "atmosphere/P-psf": 1761.0, "velocities/ve-kts": 137.0}  # fmt: skip

    def rest(throttle):
        given = {n: jnp.asarray(air.get(n, 0.0)) for n in PROPELLER_READS + VC_READS}
        given.update({engine.throttle: throttle, engine.advance: jnp.asarray(0.8)})
        env = Environment(given, definitions)
        x = engine.rest_state(env)
        return x, engine.quantities(x, engine.inputs(env))["rates"]

    run = jax.jit(rest)
    t, h = jnp.asarray(0.6), 1e-4
    x, rates = run(t)
    np.testing.assert_allclose(np.asarray(rates), 0.0, atol=1e-6)
    np.testing.assert_allclose(float(x[0]), 1900.0 + 0.8 * 300.0, rtol=1e-9)  # governed
    slope = jax.jit(jax.grad(lambda t: rest(t)[0][2]))(t)
    fd = (run(t + h)[0][2] - run(t - h)[0][2]) / (2 * h)
    np.testing.assert_allclose(float(slope), float(fd), rtol=1e-6)
    assert float(slope) > 1  # more power, coarser blade at the same RPM


def test_equivalent_airspeed_and_reynolds_number_equal_jsbsim(quiet, models):
    """What the turboprops' ``EnginePowerVC`` and the pc7's aerodynamics read besides the
    air data: ``velocities/ve-kts`` (``FGAuxiliary``: ``sqrt(2 qbar/ρ_SL)``, ρ_SL JSBSim's
    standard-day density) and ``aero/Re`` (``V_t c̄/ν``, ν from ``FGAtmosphere``'s
    Sutherland law). On JSBSim's own q̄, T, ρ: to 1e-12 relative; from jaxaero's state at
    JSBSim's frame (sideslipping): to 2e-5 (its US76 atmosphere at the geodetic height
    against JSBSim's: 4e-6 in ``ve-kts`` as in ``vc-kts``, 8e-6 in ``Re`` measured)."""
    from jaxaero.jsbsim._auxiliary import STD_SL_DENSITY
    from jaxaero.jsbsim._model import SUTHERLAND_BETA, SUTHERLAND_T

    model = models["pc7"]
    fdm = fl._fdm("pc7", 120)
    for k, v in {**IC, "ic/beta-deg": 2.0}.items():
        fdm[k] = v
    assert fdm.run_ic()
    fdm.run()
    names = ("velocities/ve-kts", "aero/Re", "aero/qbar-psf", "atmosphere/T-R",
             "atmosphere/rho-slugs_ft3", "velocities/vt-fps")  # fmt: skip
    frame = {n: fdm[n] for n in fl._STATE + names}
    ve_kts = np.sqrt(2 * frame["aero/qbar-psf"] / STD_SL_DENSITY) * 3600 * 0.3048 / 1852
    np.testing.assert_allclose(ve_kts, frame["velocities/ve-kts"], rtol=1e-12)
    t, rho = frame["atmosphere/T-R"], frame["atmosphere/rho-slugs_ft3"]
    nu = SUTHERLAND_BETA * t**1.5 / (SUTHERLAND_T + t) / rho
    chord = float(model.aircraft.aero.metrics["metrics/cbarw-ft"])
    np.testing.assert_allclose(frame["velocities/vt-fps"] * chord / nu, frame["aero/Re"],
                               rtol=1e-12)  # fmt: skip
    got = model.flight_properties(model.initial_state_from_jsbsim(fl.ic_of(frame, rates=False)))
    for n in names[:2]:
        np.testing.assert_allclose(float(got[n]), frame[n], rtol=2e-5, err_msg=n)


# -- shipped aircraft and bad input ---------------------------------------------------------


def test_other_shipped_turboprop_aircraft_are_refused_in_one_line():
    """The L410, fokker50 and C130 are still refused, each in one line naming a file and a
    line: the C130's t56 is a ``turbine_engine`` with a propeller (JSBSim hands the
    propeller the turbine's thrust as a power), the L410 and fokker50 for their
    aerodynamics and FCS, not their turboprops."""
    for name in ("L410", "fokker50", "C130"):
        with pytest.raises(ValueError, match=r"^'[^']+\.xml', line \d+, <[^>]+>: ") as info:
            ja.jsbsim.load(name)
        assert "\n" not in str(info.value), name
        assert "turboprop" not in str(info.value), (name, str(info.value))


ENGINE = (SHIPPED / "aircraft" / "pc7" / "Engines" / "PT6A.xml").read_text()
PROPELLER = (SHIPPED / "aircraft" / "pc7" / "Engines" / "Propeller.xml").read_text()
_FCS = (
    '  <flight_control name="x"><channel name="c"><summer name="x-summer"><input>fcs/elevator-'
    "cmd-norm</input><output>{out}</output></summer></channel></flight_control>\n"
)


def _aircraft(tmp_path, engine, fcs=""):
    """The linear glider with the pc7's turboprop ``engine`` and propeller (and an FCS
    channel writing ``fcs``)."""
    folder = tmp_path / "aircraft" / "x"
    (folder / "Engines").mkdir(parents=True)
    (folder / "Engines" / "eng.xml").write_text(engine)
    (folder / "Engines" / "prop.xml").write_text(PROPELLER)
    propulsion = (
        '  <propulsion>\n    <engine file="eng">\n      <thruster file="prop"><location '
        'unit="IN"><x>-40</x><y>0</y><z>0</z></location></thruster>\n    </engine>\n'
        "  </propulsion>\n"
    )
    text = LINEAR.read_text().replace("  <aerodynamics>\n", propulsion + "  <aerodynamics>\n", 1)
    if fcs:
        text = text.replace("</fdm_config>", _FCS.format(out=fcs) + "</fdm_config>")
    path = folder / "x.xml"
    path.write_text(text)
    return path


_NO_POWER_TABLE = ENGINE.replace('name="EnginePowerRPM_N1"', 'name="PowerTable"')


@pytest.mark.parametrize(
    "engine, fcs, where, element, words",
    [
        (_NO_POWER_TABLE, "", "eng", "table", "a turboprop table 'PowerTable' is not one JSBSim"),
        (_NO_POWER_TABLE.replace('name="PowerTable"', 'name="ITT_N1"'), "", "eng",
         "turboprop_engine", "needs a <table name='EnginePowerRPM_N1'>"),
        (ENGINE.replace("<n1idle_max_delay>              1", "<n1idle_max_delay> 0"), "",
         "eng", "n1idle_max_delay", "<n1idle_max_delay> must be positive"),
        (ENGINE.replace("<maxpower", "<spool>1</spool>\n  <maxpower"), "", "eng", "spool",
         "<spool> in a <turboprop_engine> is not supported yet"),
        (ENGINE.replace('name="EnginePowerVC"', 'name="EnginePowerX"'), "", "eng", "function",
         "<function name='EnginePowerX'> is not supported yet"),
        (ENGINE, "propulsion/engine/reverser", "x", "engine", "reverse and beta range"),
        (ENGINE, "fcs/feather-pos-norm", "x", "engine", "feathering is not supported"),
    ],
)  # fmt: skip
def test_bad_turboprop_is_named_with_its_file_and_line(tmp_path, engine, fcs, where, element,
                                                       words):  # fmt: skip
    path = _aircraft(tmp_path, engine, fcs)
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message and words in message, message
    file = path if where == "x" else path.parent / "Engines" / "eng.xml"
    lines = [i for i, t in enumerate(file.read_text().splitlines(), 1) if f"<{element}" in t]
    assert any(f"{str(file)!r}, line {n}, <{element}>" in message for n in lines), message
