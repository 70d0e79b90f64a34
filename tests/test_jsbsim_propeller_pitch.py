"""``jaxaero.jsbsim`` variable-pitch and constant-speed propellers (issue 15), against JSBSim
itself, live (pip ``jsbsim``): the shipped c182 (``prop_81in2v``: 17 … 31.8°, governed
900 … 2 400 RPM), pa28 (``propC8v``) and B17 (four ``propHS139v``, gear ratio 1.54,
``ct_factor``/``cp_factor``), their files read by JSBSim and by jaxaero alike.

- Static: along a JSBSim flight with sideslip, body rates, throttle and propeller-lever
  changes (the governor driving the blade angle to both ends of its range and back), the
  engine and propeller fed JSBSim's state (RPM, manifold pressure, blade angle) and inputs
  give JSBSim's thrust, power, torque … and blade angle to 1e-9 relative, and JSBSim's
  per-frame steps of RPM and blade angle are one Euler step of jaxaero's rates.
- Dynamic: the governor's RPM and blade angle, and the thrust, after a throttle step and a
  lever change, 3 s, against JSBSim at 120 and 1 200 Hz (the engine along JSBSim's flight;
  the whole aircraft in a slow test).
- Rest: the governed RPM at rest, the angle held at an end where the governor cannot
  reach it, differentiable and vmappable.
- Bad input: one line naming file, element and line.
"""

import dataclasses
from pathlib import Path

import diffrax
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
SHIPPED = Path(jsbsim.get_default_root_dir())
LINEAR = Path(__file__).resolve().parent / "jsbsim_linear" / "aircraft" / "linear" / "linear.xml"
P = "propulsion/engine/"
#: The start of every flight here: 3 000 ft, 100 kt, level, α 4°.
IC = {"ic/h-sl-ft": 3000.0, "ic/vt-kts": 100.0, "ic/gamma-deg": 0.0, "ic/alpha-deg": 4.0}


@pytest.fixture(scope="module")
def c182():
    return ja.jsbsim.load("c182", earth=ja.WGS84())


def _fdm(name, rate, ic, commands):
    """JSBSim at ``ic``, engines running (``set-running`` after ``run_ic``: before it the
    c182's engine does not start), fuel frozen, ``commands`` applied."""
    fdm = jsbsim.FGFDMExec(str(SHIPPED))
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate)
    assert fdm.load_model(name)
    for k, v in ic.items():
        fdm[k] = v
    assert fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["propulsion/fuel_freeze"] = 1
    for k, v in commands.items():
        fdm[k] = v
    return fdm


STATE_NAMES = ("propeller-rpm", "map-pa", "blade-angle")


def _reads(e) -> tuple:
    return (*AIR_READS, e.throttle, e.mixture_position, e.advance)


def test_constant_speed_propellers_load_with_a_governor_state(c182):
    (engine,) = c182.engines
    p = engine.propeller
    assert p.mode == "governed" and engine.size == 3
    assert (float(p.min_pitch), float(p.max_pitch)) == (17.0, 31.8)
    assert (float(p.min_rpm), float(p.max_rpm)) == (900.0, 2400.0)
    assert p.c_thrust.columns is not None and p.c_thrust.columns.shape == (4,)
    assert "fcs/advance-cmd-norm" in c182.input_names
    assert "blade-angle" in engine.published
    b17 = ja.jsbsim.load("B17")
    assert [e.size for e in b17.engines] == [3] * 4
    assert "fcs/advance-cmd-norm[3]" in b17.input_names
    # Fixed pitch is unchanged: the c172x's engine keeps its two states.
    (fixed,) = ja.jsbsim.load("paraglider").engines
    assert fixed.propeller.mode == "fixed" and fixed.size == 2 and not fixed.commands


#: Along the static flight: frame -> commands. Lever 1 (2 400 RPM) at throttle 0.8, then
#: lever 0 (900 RPM: the angle runs to its maximum and stays), then lever 0.5 and throttle
#: 0.4 (back inside the range), then throttle 0.1 (the angle at its minimum).
STATIC_STEPS = {
    0: {"fcs/throttle-cmd-norm": 0.8, "fcs/advance-cmd-norm": 1.0},
    150: {"fcs/advance-cmd-norm": 0.0},
    300: {"fcs/advance-cmd-norm": 0.5, "fcs/throttle-cmd-norm": 0.4},
    450: {"fcs/throttle-cmd-norm": 0.1},
}


@pytest.mark.parametrize("name", ["c182", "pa28", "B17"])
def test_governed_propeller_equals_jsbsim_statically(quiet, name):
    """Along a JSBSim flight (sideslip 3°, body rates, the commands of ``STATIC_STEPS``),
    jaxaero's engines and propellers fed JSBSim's state and inputs give JSBSim's values to
    1e-9 relative: the same equations in the same float64 operations (measured ≤ 1e-13,
    the pa28's, on a small value).
    JSBSim's frame steps the blade angle first (``GetPowerRequired``, from the frame's
    start RPM) and computes thrust and power with the new angle: that angle, the updated
    manifold pressure and the start RPM are the state given here. Its per-frame steps are
    one explicit Euler step of jaxaero's rates: the blade angle's from the frame's start
    (clamped to the range, as JSBSim's), the RPM's with that state."""
    model = ja.jsbsim.load(name)
    ic = {**IC, "ic/beta-deg": 3.0, "ic/p-rad_sec": 0.1, "ic/q-rad_sec": 0.05}
    ic["ic/r-rad_sec"] = -0.1
    fdm = _fdm(name, 120, ic, {})
    dt = fdm.get_delta_t()
    names = ("thrust-lbs", "power-hp", "propeller-torque-ftlb", "prop-induced-velocity_fps",
             "advance-ratio", "helical-tip-Mach", "thrust-coefficient", "propeller-power-ftlbps",
             "blade-angle")  # fmt: skip
    definitions = {**model.aircraft.aero.functions, **model.aircraft.aero.fcs}

    @jax.jit
    def evaluate(props, beta0):
        """The published values; each engine's RPM rate at the given state and blade-angle
        rate at its frame-start angle ``beta0[i]``."""
        env = Environment(props, definitions)
        rates = []
        for i, e in enumerate(model.engines):
            x = jnp.stack([props[e.function(n)] for n in STATE_NAMES])
            rates.append([e.derivative(x, env)[0], e.derivative(x.at[2].set(beta0[i]), env)[2]])
        return model.propulsion_properties(props), rates

    ends, worst = set(), 0.0
    for k in range(600):
        for cmd, v in STATIC_STEPS.get(k, {}).items():
            for e in model.engines:
                fdm[cmd + ("" if e.index == 0 else f"[{e.index}]")] = v
        start = {e.prefix: [fdm[e.function(n)] for n in ("propeller-rpm", "blade-angle")]
                 for e in model.engines}  # fmt: skip
        fdm.run()
        if k % 10 != 1:
            continue
        props = {r: fdm[r] for e in model.engines for r in _reads(e)}
        for e in model.engines:
            props[e.function("propeller-rpm")] = start[e.prefix][0]
            props.update({e.function(n): fdm[e.function(n)] for n in ("map-pa", "blade-angle")})
        ours, rates = evaluate(props, [start[e.prefix][1] for e in model.engines])
        for i, e in enumerate(model.engines):
            for n in names:
                theirs, mine = fdm[e.function(n)], float(ours[e.function(n)])
                assert abs(mine - theirs) <= 1e-9 * abs(theirs) + 1e-12, (k, e.prefix, n)
                worst = max(worst, abs(mine - theirs) / max(abs(theirs), 1e-12))
            rpm0, beta0 = start[e.prefix]
            beta1 = fdm[e.function("blade-angle")]
            step = fdm[e.function("propeller-rpm")] - rpm0
            assert abs(float(rates[i][0]) * dt - step) <= 1e-9 * abs(step) + 1e-9, (k, e.prefix)
            rate = float(rates[i][1])
            p = e.propeller
            stepped = np.clip(beta0 + rate * dt, float(p.min_pitch), float(p.max_pitch))
            assert abs(stepped - beta1) <= 1e-9 * abs(beta1), (k, e.prefix, beta0, beta1, rate)
            ends |= {b for b in ("min", "max") if beta1 == float(getattr(p, f"{b}_pitch"))}
            ends |= {"inside"} if float(p.min_pitch) < beta1 < float(p.max_pitch) else set()
    assert ends == {"min", "max", "inside"}, ends  # the flight visits the whole range
    assert worst < 1e-9


#: The dynamic flights: 2 s to settle at throttle 0.6, lever 0.7 (1 950 RPM), mixture 0.9,
#: then 3 s: throttle 1 at 0.5 s, lever 1 (2 400 RPM) at 1.5 s.
COMMANDS = {"fcs/throttle-cmd-norm": 0.6, "fcs/advance-cmd-norm": 0.7, "fcs/mixture-cmd-norm": 0.9}
STEPS = ((0.5, "fcs/throttle-cmd-norm", 1.0), (1.5, "fcs/advance-cmd-norm", 1.0))
SIGNALS = [P + "propeller-rpm", P + "blade-angle", P + "thrust-lbs"]
_STATE = (
    "position/geod-alt-ft", "position/lat-geod-rad", "position/long-gc-rad", "velocities/vt-fps",
    "aero/alpha-rad", "aero/beta-rad", "attitude/theta-rad", "attitude/phi-rad",
    "attitude/psi-rad", "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
    P + "propeller-rpm", P + "map-pa", P + "blade-angle",
)  # fmt: skip


@pytest.fixture(scope="module")
def jsbsim_flights(quiet, c182):
    """The c182's dynamic flight at 120 and 1 200 Hz: the start, JSBSim's signals and the
    engine's reads every 0.1 s, and at 1 200 Hz the reads every frame (``(t, reads)``)."""
    (engine,) = c182.engines
    out = {}
    for rate in (120, 1200):
        fdm = _fdm("c182", rate, IC, COMMANDS)
        for _ in range(2 * rate):
            fdm.run()
        start = {n: fdm[n] for n in _STATE}
        rows, times, reads = [], [0.0], [[fdm[r] for r in _reads(engine)]]
        for i in range(1, 3 * rate + 1):
            for t, cmd, v in STEPS:
                if i - 1 == round(t * rate):
                    fdm[cmd] = v
            fdm.run()
            times.append(i / rate)
            reads.append([fdm[r] for r in _reads(engine)])
            if i % (rate // 10) == 0:
                rows.append([fdm[n] for n in SIGNALS + ["velocities/vt-fps"]])
        out[rate] = (start, np.array(rows), np.array(times), np.array(reads))
    return out


def _bound(fine, coarse):
    """Half of JSBSim's own 120-vs-1 200 Hz difference, plus 1e-6 of each signal's scale.
    JSBSim's steps of RPM, manifold pressure and blade angle are explicit, first order: its
    1 200 Hz run is about a ninth of that difference from the dt → 0 limit."""
    return 0.5 * np.abs(coarse - fine).max(axis=0) + 1e-6 * np.abs(fine).max(axis=0)


def test_governor_along_jsbsim_flight_equals_jsbsim(jsbsim_flights, c182):
    """The engine alone (RPM, manifold pressure, blade angle) integrated (Tsit5, rtol
    1e-10) along JSBSim's 1 200 Hz flight (its air data and commands, linear between
    frames) from JSBSim's state: after the throttle step the governor pulls the RPM back
    to 1 950 by coarsening the blade; after the lever change it fines the blade to reach
    2 400 RPM. RPM, blade angle and thrust every 0.1 s agree with JSBSim's 1 200 Hz run
    within `_bound` (measured ≈ 0.25 of JSBSim's own 120-vs-1 200 Hz difference, half the
    bound: the engine alone sees JSBSim's air data one frame late, interpolated)."""
    (engine,) = c182.engines
    start, fine, times, reads = jsbsim_flights[1200]
    coarse = jsbsim_flights[120][1]
    names = _reads(engine)
    definitions = {**c182.aircraft.aero.functions, **c182.aircraft.aero.fcs}
    ts, table = jnp.asarray(times), jnp.asarray(reads)

    def env(t):
        values = jax.vmap(lambda column: jnp.interp(t, ts, column), in_axes=1)(table)
        return Environment(dict(zip(names, values, strict=True)), definitions)

    def field(t, x, args):
        return engine.derivative(x, env(t))

    def quantities(t, x):
        e = env(t)
        return engine.quantities(x, engine.inputs(e))

    x0 = jnp.asarray([start[P + n] for n in ("propeller-rpm", "map-pa", "blade-angle")])
    sample = jnp.arange(1, 31) * 0.1
    steps = jnp.asarray([t for t, _, _ in STEPS])
    solution = diffrax.diffeqsolve(
        diffrax.ODETerm(field), diffrax.Tsit5(), 0.0, 3.0, 1e-3, x0,
        saveat=diffrax.SaveAt(ts=sample), max_steps=100_000,
        stepsize_controller=diffrax.PIDController(rtol=1e-10, atol=1e-8, jump_ts=steps),
    )  # fmt: skip
    out = jax.vmap(quantities)(sample, solution.ys)
    ours = np.stack([np.asarray(out[n]) for n in ("propeller-rpm", "blade-angle", "thrust-lbs")], 1)
    error, bound = np.abs(ours - fine[:, :3]).max(axis=0), _bound(fine[:, :3], coarse[:, :3])
    assert np.all(error <= bound), dict(zip(SIGNALS, zip(error, bound, strict=True), strict=True))
    rpm = fine[:, 0]
    assert abs(rpm[12] - 1950) < 15 and abs(rpm[-1] - 2400) < 25  # governed both times
    assert fine[14, 1] - fine[4, 1] > 3.0 and fine[19, 1] < fine[14, 1]  # coarser, then finer


@pytest.mark.slow  # the c182's flight compiles: over 30 s
def test_throttle_and_lever_steps_equal_jsbsim(jsbsim_flights, c182):
    """The whole aircraft flies the dynamic flight from JSBSim's state: RPM, blade angle,
    thrust and airspeed agree with JSBSim's 1 200 Hz run within `_bound` (measured ≈ 0.12
    of JSBSim's 120-vs-1 200 Hz difference)."""
    start, fine, _, _ = jsbsim_flights[1200]
    coarse = jsbsim_flights[120][1]
    s = start
    ic = ic_of(s)
    y0 = c182.initial_state_from_jsbsim(ic, controls=COMMANDS)
    engine = jnp.asarray([s[P + n] for n in ("propeller-rpm", "map-pa", "blade-angle")])
    y0 = dataclasses.replace(y0, engine={**y0.engine, "engines": {"propulsion/engine": engine}})

    def controls(t, y):
        out = dict(COMMANDS)
        out.update({cmd: jnp.where(t >= ts, v, COMMANDS[cmd]) for ts, cmd, v in STEPS})
        return out

    traj = ja.simulate(c182, y0, t1=3.0, ts=np.arange(1, 31) * 0.1, controls=controls,
                       rtol=1e-8, atol=1e-8)  # fmt: skip
    assert bool(traj.success)
    p = traj.inputs.propulsion
    ours = np.stack([np.asarray(p[n]) for n in SIGNALS] + [np.asarray(traj.airspeed) / FT], 1)
    error, bound = np.abs(ours - fine).max(axis=0), _bound(fine, coarse)
    names = [*SIGNALS, "velocities/vt-fps"]
    assert np.all(error <= bound), dict(zip(names, zip(error, bound, strict=True), strict=True))


# -- rest, derivatives ----------------------------------------------------------------------

_AIR = {"atmosphere/P-psf": 1912.0, "atmosphere/T-R": 507.9, "atmosphere/a-fps": 1104.9,
        "atmosphere/rho-slugs_ft3": 0.002175, "velocities/u-aero-fps": 168.0,
        "velocities/v-aero-fps": 2.0, "velocities/w-aero-fps": 5.0,
        "fcs/mixture-pos-norm": 0.9, "propulsion/pt-lbs_sqft": 1942.0}  # fmt: skip


def _rest(model, throttle, advance):
    (engine,) = model.engines
    definitions = {**model.aircraft.aero.functions, **model.aircraft.aero.fcs}
    given = {n: jnp.asarray(_AIR.get(n, 0.0)) for n in AIR_READS + ("fcs/mixture-pos-norm",)}
    given.update({engine.throttle: throttle, engine.advance: advance})
    env = Environment(given, definitions)
    x = engine.rest_state(env)
    return x, engine.quantities(x, engine.inputs(env))


def test_rest_is_governed_or_held_at_an_end_and_differentiable(c182):
    """At rest the rates vanish; inside the blade range the RPM is the governed
    ``minrpm + (maxrpm - minrpm) lever``; where the governor cannot reach it the angle is
    held at an end (fine: too little power; coarse: too much). ``jax.grad`` of the rest
    blade angle in the throttle and of the thrust in the lever equals central finite
    differences to 1e-6 (steps 1e-4: O(h²) ≈ 1e-8), and a vmapped batch of levers gives
    each one's rest."""

    def rest(t, a):
        x, q = _rest(c182, t, a)
        return x, q["thrust-lbs"], q["rates"]

    cases = {(0.8, 0.9): "inside", (0.15, 1.0): "min", (1.0, 0.0): "max"}
    t, a, h = 0.8, 0.9, 1e-4
    # One batch: the cases, then the finite differences in the throttle and in the lever.
    points = [*cases, (t + h, a), (t - h, a), (t, a + h), (t, a - h)]
    batch = jax.jit(jax.vmap(rest))(*(jnp.asarray(c) for c in zip(*points, strict=True)))
    xs, thrust, rates = (np.asarray(b) for b in batch)
    np.testing.assert_allclose(rates, 0.0, atol=1e-6)
    for i, ((_, advance), where) in enumerate(cases.items()):
        rpm, beta = xs[i, 0], xs[i, 2]
        if where == "inside":
            assert 17.0 < beta < 31.8
            np.testing.assert_allclose(rpm, 900 + 1500 * advance, rtol=1e-9)
        else:
            assert beta == (17.0 if where == "min" else 31.8), (where, xs[i])
            assert (rpm < 900 + 1500 * advance) == (where == "min"), (where, xs[i])

    @jax.jit
    def tangents(t, a):  # the derivatives in the throttle and in the lever, and the value
        def along(v):
            return jax.jvp(lambda t, a: rest(t, a)[:2], (t, a), (v[0], v[1]))

        return jax.vmap(along)(jnp.eye(2))

    (x, _), (dx, dthrust) = tangents(jnp.asarray(t), jnp.asarray(a))
    d_beta_d_throttle, d_thrust_d_lever = float(dx[0, 2]), float(dthrust[1])
    np.testing.assert_allclose(d_beta_d_throttle, (xs[3, 2] - xs[4, 2]) / (2 * h), rtol=1e-6)
    np.testing.assert_allclose(d_thrust_d_lever, (thrust[5] - thrust[6]) / (2 * h), rtol=1e-6)
    assert d_beta_d_throttle > 1  # more power, coarser blade at the same RPM
    np.testing.assert_allclose(xs[0], np.asarray(x[0]), rtol=1e-12)  # batched = single


# -- bad input ------------------------------------------------------------------------------

PROPELLER = (SHIPPED / "engine" / "prop_81in2v.xml").read_text()
ENGINE = (SHIPPED / "engine" / "eng_io320.xml").read_text()
_FCS = (
    '  <flight_control name="x"><channel name="c"><summer name="x-summer"><input>fcs/elevator-'
    "cmd-norm</input><output>{out}</output></summer></channel></flight_control>\n"
)


def _aircraft(tmp_path, prop, fcs=""):
    """The linear glider with one piston engine and the propeller ``prop`` (and an FCS
    channel writing ``fcs``)."""
    folder = tmp_path / "aircraft" / "x"
    (folder / "Engines").mkdir(parents=True)
    (folder / "Engines" / "eng.xml").write_text(ENGINE)
    (folder / "Engines" / "prop.xml").write_text(prop)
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


@pytest.mark.parametrize(
    "prop, fcs, where, element, words",
    [
        (PROPELLER.replace("<maxpitch> 31.8", "<maxpitch> 17.0"), "", "prop", "table",
         "blade-angle columns on a fixed-pitch propeller"),
        (PROPELLER.replace("<maxpitch> 31.8", "<maxpitch> 12.0"), "", "prop", "minpitch",
         "<minpitch> (17.0) must be below <maxpitch> (12.0)"),
        (PROPELLER, "fcs/feather-pos-norm", "x", "engine", "feathering is not supported"),
        (PROPELLER, "propulsion/engine/blade-angle", "x", "engine",
         "only on a manual variable-pitch one"),
        (PROPELLER.replace("0.10  0.0818  0.0910  0.0870  0.0950", "0.10  0.0818  0.0910"),
         "", "prop", "tableData", "rows do not match its 4 column breakpoints"),
    ],
)  # fmt: skip
def test_bad_propeller_is_named_with_its_file_and_line(tmp_path, prop, fcs, where, element, words):
    path = _aircraft(tmp_path, prop, fcs)
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message and words in message, message
    file = path if where == "x" else path.parent / "Engines" / "prop.xml"
    lines = [i for i, t in enumerate(file.read_text().splitlines(), 1) if f"<{element}" in t]
    assert any(f"{str(file)!r}, line {n}, <{element}>" in message for n in lines), message


def test_manual_pitch_follows_the_fcs_blade_angle(tmp_path):
    """``constspeed`` 0: no governor state; the blade angle is the FCS's
    ``propulsion/engine/blade-angle`` where it sets one (else ``minpitch``), and the thrust
    follows it."""
    prop = PROPELLER.replace("<maxrpm>", "<constspeed>0</constspeed>\n  <maxrpm>")
    model = ja.jsbsim.load(_aircraft(tmp_path, prop, "propulsion/engine/blade-angle"))
    (engine,) = model.engines
    assert engine.propeller.mode == "manual" and engine.size == 2 and engine.pitch_set
    assert "fcs/advance-cmd-norm" not in model.input_names
    props = {n: _AIR.get(n, 0.0) for n in (*AIR_READS, "fcs/mixture-pos-norm")}
    props.update({"fcs/throttle-pos-norm": 0.8, P + "propeller-rpm": 2300.0, P + "map-pa": 8e4})
    thrust = [float(model.propulsion_properties({**props, P + "blade-angle": b})[P + "thrust-lbs"])
              for b in (17.0, 21.0, 26.0)]  # fmt: skip
    assert thrust[0] < thrust[1] < thrust[2], thrust  # 168 ft/s: J ≈ 0.65, coarser pulls more
