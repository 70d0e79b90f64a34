"""``jaxaero.jsbsim`` propulsion (issue 15): turbine engines with direct thrusters, against
JSBSim itself, live (pip ``jsbsim``), on the shipped 737 (two CFM56 turbines).

- Static: along a JSBSim flight with throttle steps on both engines (fuel frozen, so that
  JSBSim's c.g. stays where jaxaero's fixed masses put it), jaxaero's engine model fed
  JSBSim's own properties (N1, N2, throttle positions, Mach, density altitude) gives
  JSBSim's ``thrust-lbs`` of each engine and the total ``forces/fb*-prop-lbs`` and
  ``moments/*-prop-lbsft`` to 1e-9 relative: the same function graph (the engine file's
  thrust tables), the same thrust law, the same moment arms. The density altitude the
  engine tables read equals JSBSim's ``atmosphere/density-altitude``.
- Dynamic: ``ja.trim`` trims the 737 in level flight with the throttle among its unknowns;
  JSBSim and jaxaero start from the trimmed state with the spools at rest, then the
  throttles step (engine 0 up to 0.9, engine 1 down by 0.2) and both fly 3 s. N1, N2 and
  thrust of each engine and the flight (airspeed, α, θ, q, r, ψ) agree with JSBSim's
  1 200 Hz run within half of JSBSim's own 120-vs-1 200 Hz difference (plus 1e-4 in the
  signal's unit, for samples where both JSBSim runs sit exactly on a spool target and
  jaxaero's continuous approach is a hair short of it, see below). JSBSim's ``Seek`` moves
  a spool by ``dt × rate`` per frame with the rate of the frame's start, and its
  integrators are explicit: first order, so its 1 200 Hz run is about a ninth of that
  difference from the dt → 0 limit, and half of it leaves room for jaxaero's own
  continuous-time approximations (the tracking gain ``k`` = 100/s with which a spool
  reaches its target: an exponential approach of 10 ms within ``rate/k`` of it, and the
  FCS rate limits likewise).
- The trimmed throttle, α and pitch command equal JSBSim's own trim at the same flight
  condition within JSBSim's trim tolerance and the gravity models' difference (see the
  test).
- Bad input: a missing engine or thruster file, an unsupported engine or thruster type, water
  injection: one-line errors naming file, element and line.
"""

from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.jsbsim._propulsion import density_altitude_ft

jsbsim = pytest.importorskip("jsbsim")

FT = 0.3048
H_FT, V_FPS = 20000.0, 450.0  # the 737's flight condition: 20 000 ft, about 266 kt
LINEAR = Path(__file__).resolve().parent / "jsbsim_linear" / "aircraft" / "linear" / "linear.xml"
ENGINE_SIGNALS = [f"propulsion/engine[{i}]/{q}" for i in (0, 1) for q in ("n1", "n2", "thrust-lbs")]
FLIGHT_SIGNALS = [
    "velocities/vt-fps",
    "aero/alpha-rad",
    "attitude/theta-rad",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "attitude/psi-rad",
]


def _fdm(rate=120, name="737"):
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / rate)
    assert fdm.load_model(name)
    return fdm


def _start(fdm, ic, commands):
    """JSBSim at ``ic`` with its engines running, fuel frozen and ``commands`` applied."""
    for k, v in ic.items():
        fdm[k] = v
    fdm["propulsion/set-running"] = -1  # sets the throttles to 1: the commands come after
    fdm["propulsion/fuel_freeze"] = 1
    for k, v in commands.items():
        fdm[k] = v
    assert fdm.run_ic()


@pytest.fixture(scope="module")
def model():
    return ja.jsbsim.load("737", earth=ja.WGS84())


def test_the_engines_load_with_their_inputs_and_states(model):
    assert [e.prefix for e in model.engines] == ["propulsion/engine", "propulsion/engine[1]"]
    assert {"fcs/throttle-cmd-norm", "fcs/throttle-cmd-norm[1]"} <= set(model.input_names)
    assert "fcs/throttle-cmd-norm" in model.trim_unknowns()
    y0 = model.initial_state(altitude=H_FT * FT, airspeed=V_FPS * FT, alpha=0.1)
    assert {k: v.shape for k, v in y0.engine["engines"].items()} == {
        "propulsion/engine": (2,),
        "propulsion/engine[1]": (2,),
    }
    # The default inputs (throttle 0): both spools at idle (the CFM56's idlen1, idlen2).
    np.testing.assert_allclose(np.asarray(y0.engine["engines"]["propulsion/engine"]), [30, 60])


#: Throttle commands per engine before and after a step at the second frame: the 737's
#: two engines in opposite directions; the XB-70's six from afterburner (``augmethod`` 1:
#: throttle above 0.99 and N2 above 97) down to 0.5 (dry again at once: the throttle).
STATIC = {
    "737": ((0.3, 0.7), (1.0, 0.1)),
    "XB-70": ((1.0,) * 6, (0.5,) * 6),
}


@pytest.mark.parametrize("name", list(STATIC))
def test_thrust_equals_jsbsim_statically(quiet, model, name):
    """Along a JSBSim flight with throttle steps (spools moving), the engine model fed
    JSBSim's properties gives JSBSim's thrust of each engine and the total force and
    moment to 1e-9 relative."""
    aircraft = model if name == "737" else ja.jsbsim.load(name)
    before, after = STATIC[name]
    n = len(before)
    assert len(aircraft.engines) == n
    fdm = _fdm(name=name)
    _start(
        fdm,
        {"ic/h-sl-ft": H_FT, "ic/vt-fps": V_FPS, "ic/alpha-deg": 4.0, "ic/theta-deg": 4.0},
        {f"fcs/throttle-cmd-norm[{i}]": t for i, t in enumerate(before)},
    )
    reads = ["velocities/mach", "atmosphere/density-altitude", "atmosphere/sigma"]
    reads += [f"fcs/throttle-pos-norm[{i}]" for i in range(n)]
    reads += [f"propulsion/engine[{i}]/{q}" for i in range(n) for q in ("n1", "n2")]
    compared = [f"propulsion/engine[{i}]/thrust-lbs" for i in range(n)]
    compared += [f"forces/fb{a}-prop-lbs" for a in "xyz"]
    compared += [f"moments/{a}-prop-lbsft" for a in "lmn"]
    thrusts = []
    for k in range(1, 121):
        if k == 2:
            for i, t in enumerate(after):
                fdm[f"fcs/throttle-cmd-norm[{i}]"] = t
        fdm.run()
        if k % 20 == 1:
            ours = aircraft.propulsion_properties({r: fdm[r] for r in reads})
            for c in compared:
                mine = float(ours[c.replace("[0]", "")])
                # Where the engines cancel (a moment of symmetric ones): rounding of the
                # total thrust times an arm of 100 ft.
                floor = 1e-3 * abs(fdm["forces/fbx-prop-lbs"]) * (100 if "moments" in c else 1)
                scale = max(abs(fdm[c]), floor)
                assert abs(mine - fdm[c]) <= 1e-9 * scale, (k, c, mine, fdm[c])
            thrusts.append(fdm["propulsion/engine[0]/thrust-lbs"])
    assert len(thrusts) == 6
    if name == "737":
        assert 30.0 < fdm["propulsion/engine[1]/n1"] < 70.0  # the spool still moving
        # Asymmetric thrust: the engines 193 in either side of the c.g. yaw the aircraft.
        assert abs(fdm["moments/n-prop-lbsft"]) > 1e4
    else:  # the first sample with afterburner, the others dry: much less thrust
        assert thrusts[0] > 1.5 * max(thrusts[1:])


def test_shipped_turbine_aircraft_load(quiet):
    """The shipped aircraft that loaded without propulsion and have turbine engines with
    direct thrusters load with them now; the C-130 (a turbine with a propeller) is refused
    at its propeller."""
    for name, count in (("A320", 2), ("F80C", 1), ("MD11", 3), ("T37", 2), ("t6texan2", 1)):
        assert len(ja.jsbsim.load(name).engines) == count, name
    with pytest.raises(ValueError, match=r"t56_prop.xml', line \d+, <propeller>: the"):
        ja.jsbsim.load("C130")


@pytest.mark.parametrize("altitude_ft", [0.0, 20000.0, 45000.0, 60000.0])
def test_density_altitude_equals_jsbsim(quiet, altitude_ft):
    """The engine tables' column ``atmosphere/density-altitude``: jaxaero's (the US76
    density at the altitude, inverted through the standard's layers) equals JSBSim's at
    the same altitude (over the equator, where JSBSim's ``h-sl-ft`` is geodetic) to 1e-6
    ft: on a standard day both are the altitude itself."""
    fdm = _fdm()
    _start(fdm, {"ic/h-sl-ft": altitude_ft, "ic/vt-fps": 500.0}, {})
    rho = ja.US76()(jnp.asarray(fdm["position/geod-alt-ft"] * FT, jnp.float64)).density
    ours = float(density_altitude_ft(rho))
    assert abs(ours - fdm["atmosphere/density-altitude"]) < 1e-6 * (1 + altitude_ft / 1e4)


@pytest.fixture(scope="module")
def flights(quiet, model):
    """The trim, and JSBSim (120 and 1 200 Hz) and jaxaero flying 3 s from it after a
    throttle step."""
    trim = ja.trim(
        model,
        airspeed=V_FPS * FT,
        altitude=H_FT * FT,
    )  # from the default start, 0: the 737's aerosurface_scale is differentiable there
    trimmed = {k: float(v) for k, v in trim.inputs.items()}
    throttle = trimmed["fcs/throttle-cmd-norm"]
    step = {**trimmed, "fcs/throttle-cmd-norm": 0.9, "fcs/throttle-cmd-norm[1]": throttle - 0.2}
    alpha = float(trim.alpha)
    ic = {"ic/h-sl-ft": H_FT, "ic/vt-fps": V_FPS, "ic/alpha-rad": alpha, "ic/theta-rad": alpha}
    rows, starts = {}, {}
    times = np.arange(1, 7) * 0.5
    for rate in (120, 1200):
        fdm = _fdm(rate)
        _start(fdm, ic, {**trimmed, "fcs/throttle-cmd-norm[0]": throttle})
        fdm.run()  # one frame at the trim: the spools at rest for its throttle
        starts[rate] = {n: fdm[n] for n in _STATE}
        for k, v in step.items():
            fdm[k] = v
        fdm["fcs/throttle-cmd-norm[0]"] = step["fcs/throttle-cmd-norm"]
        out = []
        for i in range(1, int(round(3.0 * rate)) + 1):
            fdm.run()
            if i % (rate // 2) == 0:
                out.append([fdm[n] for n in ENGINE_SIGNALS + FLIGHT_SIGNALS])
        rows[rate] = np.array(out)
    s = starts[1200]
    y0 = model.initial_state_from_jsbsim(
        {
            "ic/geod-alt-ft": s["position/geod-alt-ft"],
            "ic/lat-geod-deg": s["position/lat-geod-deg"],
            "ic/long-gc-deg": s["position/long-gc-deg"],
            "ic/vt-fps": s["velocities/vt-fps"],
            "ic/alpha-rad": s["aero/alpha-rad"],
            "ic/beta-rad": s["aero/beta-rad"],
            "ic/theta-rad": s["attitude/theta-rad"],
            "ic/phi-rad": s["attitude/phi-rad"],
            "ic/psi-true-rad": s["attitude/psi-rad"],
            "ic/p-rad_sec": s["velocities/p-rad_sec"],
            "ic/q-rad_sec": s["velocities/q-rad_sec"],
            "ic/r-rad_sec": s["velocities/r-rad_sec"],
        },
        controls=trimmed,
    )
    traj = ja.simulate(
        model, y0, t1=3.0, ts=times, controls=ja.controls.ConstantInputs(step), rtol=1e-9,
        atol=1e-9,
    )  # fmt: skip
    assert bool(traj.success)
    p = traj.inputs.propulsion
    ours = np.stack(
        [np.asarray(p[n.replace("[0]", "")]) for n in ENGINE_SIGNALS]
        + [
            np.asarray(traj.airspeed) / FT,
            np.asarray(traj.alpha),
            np.asarray(traj.euler[:, 1]),
            np.asarray(traj.body_rates[:, 1]),
            np.asarray(traj.body_rates[:, 2]),
            np.asarray(traj.euler[:, 0]),
        ],
        axis=1,
    )
    return dict(trim=trim, trimmed=trimmed, ours=ours, rows=rows, y0=y0)


_STATE = (
    "position/geod-alt-ft",
    "position/lat-geod-deg",
    "position/long-gc-deg",
    "velocities/vt-fps",
    "aero/alpha-rad",
    "aero/beta-rad",
    "attitude/theta-rad",
    "attitude/phi-rad",
    "attitude/psi-rad",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
)


@pytest.mark.slow  # the flights fixture: a trim and three flights (~45 s)
def test_trim_puts_the_spools_at_rest_for_the_throttle(flights):
    """The trim's state has each engine's spools at JSBSim's running steady state for the
    trimmed throttle, ``N = N_idle + T (N_max - N_idle)`` (``FGTurbine::InitRunning``), and
    the start of the flight (the FCS and engines at rest for the trimmed inputs) too."""
    trim, t = flights["trim"], flights["trimmed"]["fcs/throttle-cmd-norm"]
    assert 0.2 < t < 1.0
    for engines in (trim.state.engine["engines"], flights["y0"].engine["engines"]):
        for v in engines.values():
            np.testing.assert_allclose(np.asarray(v), [30 + 70 * t, 60 + 40 * t], rtol=1e-12)


@pytest.mark.slow  # the flights fixture: a trim and three flights (~45 s)
def test_trim_equals_jsbsim_trim(quiet, flights):
    """JSBSim's own trim (``simulation/do_simple_trim``, longitudinal) at the same flight
    condition: the same throttle and α within 5e-4 relative and the same pitch command
    (JSBSim trims ``fcs/pitch-trim-cmd-norm``, which the 737's FCS adds to the elevator
    command) within 5e-3. JSBSim stops at ``|u̇|, |ẇ| < 1e-3 ft/s²`` (a throttle change of
    about 1e-5 and a smaller α change), and its gravity (J2 gravitation) differs from
    jaxaero's WGS-84 normal gravity by about 1e-4 relative at the equator: α and throttle
    (which hold the weight and the drag it makes) move by about as much."""
    fdm = _fdm()
    _start(fdm, {"ic/h-sl-ft": H_FT, "ic/vt-fps": V_FPS, "ic/gamma-deg": 0.0}, {})
    fdm["simulation/do_simple_trim"] = 0
    trim = flights["trim"]
    ours = flights["trimmed"]
    assert abs(ours["fcs/throttle-cmd-norm"] / fdm["fcs/throttle-cmd-norm[0]"] - 1) < 5e-4
    assert abs(float(trim.alpha) / fdm["aero/alpha-rad"] - 1) < 5e-4
    pitch = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
    assert abs(ours["fcs/elevator-cmd-norm"] / pitch - 1) < 5e-3


@pytest.mark.slow
@pytest.mark.parametrize("group", ["engines", "flight"])
def test_throttle_step_equals_jsbsim(flights, group):
    """N1, N2, thrust of both engines, then the flight, within half of JSBSim's own
    120-vs-1 200 Hz difference of its 1 200 Hz run (module docstring), per signal over
    the 3 s."""
    columns = slice(0, 6) if group == "engines" else slice(6, 12)
    names = (ENGINE_SIGNALS + FLIGHT_SIGNALS)[columns]
    ours = flights["ours"][:, columns]
    fine, coarse = flights["rows"][1200][:, columns], flights["rows"][120][:, columns]
    error = np.abs(ours - fine).max(axis=0)
    bound = 0.5 * np.abs(coarse - fine).max(axis=0) + 1e-4
    assert np.all(error <= bound), dict(zip(names, zip(error, bound, strict=True), strict=True))
    if group == "engines":  # the step moved the spools: engine 0 up, engine 1 down
        assert fine[-1, 0] > fine[0, 0] + 5 and fine[-1, 3] < fine[0, 3] - 5


# -- bad input -------------------------------------------------------------------------------

TURBINE = """<?xml version="1.0"?>
<turbine_engine name="t">
  <milthrust> 1000 </milthrust>
  {extra}
  <function name="IdleThrust"><value>0.05</value></function>
  <function name="MilThrust"><value>1.0</value></function>
</turbine_engine>
"""
THRUSTER = (
    '<thruster file="{thruster}"><location unit="IN"><x>0</x><y>0</y><z>0</z></location></thruster>'
)


def _aircraft(tmp_path, engine="eng", thruster="direct", files=None):
    """The linear glider with one engine, its files in its ``Engines`` folder."""
    folder = tmp_path / "aircraft" / "x"
    (folder / "Engines").mkdir(parents=True)
    for name, text in (files or {}).items():
        (folder / "Engines" / f"{name}.xml").write_text(text)
    text = LINEAR.read_text()
    propulsion = (
        f'  <propulsion>\n    <engine file="{engine}">\n      '
        + THRUSTER.format(thruster=thruster)
        + "\n    </engine>\n  </propulsion>\n"
    )
    path = folder / "x.xml"
    path.write_text(text.replace("  <aerodynamics>\n", propulsion + "  <aerodynamics>\n", 1))
    return path


def _refusal(path):
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path)
    message = str(info.value)
    assert "\n" not in message, message
    return message


def _line(path, element):
    return [i for i, t in enumerate(Path(path).read_text().splitlines(), 1) if f"<{element}" in t]


DIRECT = '<?xml version="1.0"?>\n<direct name="d"/>\n'


@pytest.mark.parametrize(
    "engine, thruster, files, where, element, words",
    [
        ("none", "direct", {}, "x", "engine", "engine file 'none.xml' is missing"),
        ("eng", "none", {"eng": TURBINE.format(extra="")}, "x", "thruster",
         "thruster file 'none.xml' is missing"),
        ("eng", "direct", {"eng": '<?xml version="1.0"?>\n<rocket_engine name="r"/>\n',
                           "direct": DIRECT}, "eng", "rocket_engine",
         "<rocket_engine> engine is not supported yet"),
        ("eng", "prop", {"eng": TURBINE.format(extra=""), "prop": '<?xml version="1.0"?>\n'
                         '<propeller name="p"/>\n'}, "prop", "propeller",
         "<propeller> thruster is not supported yet"),
        ("eng", "direct", {"eng": TURBINE.format(extra="<injected> 1 </injected>"),
                           "direct": DIRECT}, "eng", "injected", "water injection"),
        ("eng", "direct", {"eng": TURBINE.format(extra="<spool> 1 </spool>"), "direct": DIRECT},
         "eng", "spool", "<spool> in a <turbine_engine> is not supported yet"),
    ],
)  # fmt: skip
def test_bad_engine_is_named_with_its_file_and_line(
    tmp_path, engine, thruster, files, where, element, words
):
    path = _aircraft(tmp_path, engine, thruster, files)
    message = _refusal(path)
    assert words in message, message
    file = path if where == "x" else path.parent / "Engines" / f"{where}.xml"
    assert any(f"{str(file)!r}, line {n}, <{element}>" in message for n in _line(file, element))


def test_a_turbine_on_the_glider_flies_with_its_thrust(tmp_path):
    """The same files, well formed: the glider loads with one turbine, its states at rest
    for the throttle, and the thrust (here constant tables: ``F = 1000 (0.05 + 0.95 T²)``
    at rest) is what the vector field applies along the body x axis."""
    files = {"eng": TURBINE.format(extra="<bypassratio> 1 </bypassratio>"), "direct": DIRECT}
    model = ja.jsbsim.load(_aircraft(tmp_path, files=files))
    controls = {"fcs/throttle-cmd-norm": 0.5}
    y0 = model.initial_state(altitude=1000.0, airspeed=50.0, alpha=0.05)
    y0 = model.fcs_at_rest(y0, controls)
    np.testing.assert_allclose(np.asarray(y0.engine["engines"]["propulsion/engine"]), [65, 80])
    out = model.outputs(0.0, y0, ja.wind.Calm(), lambda t, y: controls)
    thrust = float(out.inputs.propulsion["propulsion/engine/thrust-lbs"])
    np.testing.assert_allclose(thrust, 1000 * (0.05 + 0.95 * 0.25), rtol=1e-12)
    bare = ja.jsbsim.load(_aircraft(tmp_path / "bare", files=files), without_propulsion=True)
    y1 = bare.initial_state(altitude=1000.0, airspeed=50.0, alpha=0.05)
    extra = (
        out.specific_force_b
        - bare.outputs(0.0, y1, ja.wind.Calm(), lambda t, y: {}).specific_force_b
    )
    mass = float(model.aircraft.mass)
    np.testing.assert_allclose(np.asarray(extra) * mass, [thrust * 4.4482216152605, 0, 0],
                               rtol=1e-9, atol=1e-9)  # fmt: skip


def test_thrust_is_differentiable_in_the_engine_numbers(tmp_path):
    """``jax.grad`` through the engine: the thrust ``F = F_mil (I + (1 - I) M N2norm²)`` is
    linear in the file's ``milthrust``, so ``dF/dF_mil = F / F_mil`` (at N2norm = 0.5)."""
    files = {"eng": TURBINE.format(extra=""), "direct": DIRECT}
    model = ja.jsbsim.load(_aircraft(tmp_path, files=files))
    props = {"propulsion/engine/n1": 65.0, "propulsion/engine/n2": 80.0}

    def thrust(milthrust):
        m = eqx.tree_at(lambda m: m.engines[0].milthrust, model, milthrust)
        return m.propulsion_properties(props)["propulsion/engine/thrust-lbs"]

    value, slope = jax.value_and_grad(thrust)(jnp.asarray(1000.0))
    np.testing.assert_allclose(float(value), 1000 * (0.05 + 0.95 * 0.25), rtol=1e-12)
    np.testing.assert_allclose(float(slope), float(value) / 1000, rtol=1e-12)


def test_afterburner_and_thrust_direction_equal_jsbsim(quiet, tmp_path):
    """The shipped F100-PW-229 (``augmethod`` 2: the throttle above 1 is the afterburner
    command) on the linear glider, its direct thruster pitched 5° and yawed −3° at an
    offset from the c.g., flown by JSBSim from its own root folder with the throttle stepped
    from 0.8 to 1.6 (60 % afterburner): the engine model fed JSBSim's properties gives its
    thrust, force and moment to 1e-9 relative (the same function graph and geometry)."""
    root = tmp_path / "root"
    folder = root / "aircraft" / "x"
    (folder / "Engines").mkdir(parents=True)
    shipped = Path(jsbsim.get_default_root_dir()) / "engine"
    for name in ("F100-PW-229", "direct"):
        (folder / "Engines" / f"{name}.xml").write_text((shipped / f"{name}.xml").read_text())
    thruster = (
        '<thruster file="direct"><location unit="IN"><x>10</x><y>20</y><z>-5</z></location>'
        '<orient unit="DEG"><roll>0</roll><pitch>5</pitch><yaw>-3</yaw></orient></thruster>'
    )
    tank = (
        '<tank type="FUEL"><location unit="IN"><x>0</x><y>0</y><z>0</z></location>'
        '<capacity unit="LBS">100</capacity><contents unit="LBS">50</contents></tank>'
    )
    propulsion = (
        f'  <propulsion>\n    <engine file="F100-PW-229"><feed>0</feed>{thruster}</engine>\n'
        f"    {tank}\n  </propulsion>\n"
    )
    text = LINEAR.read_text().replace("  <aerodynamics>\n", propulsion + "  <aerodynamics>\n", 1)
    (folder / "x.xml").write_text(text)
    model = ja.jsbsim.load("x", root=root)
    (engine,) = model.engines
    assert engine.augmented and engine.augmethod == 2
    fdm = jsbsim.FGFDMExec(str(root))
    fdm.set_debug_level(0)
    assert fdm.load_model("x")
    ic = {"ic/h-sl-ft": 10000.0, "ic/vt-fps": 300.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 2.0}
    _start(fdm, ic, {"fcs/throttle-cmd-norm": 0.8})
    reads = ["velocities/mach", "atmosphere/density-altitude", "atmosphere/sigma"]
    reads += ["fcs/throttle-pos-norm", "propulsion/engine/n1", "propulsion/engine/n2"]
    compared = ["propulsion/engine/thrust-lbs"] + [f"forces/fb{a}-prop-lbs" for a in "xyz"]
    compared += [f"moments/{a}-prop-lbsft" for a in "lmn"]
    thrusts = []
    for k in range(1, 61):
        if k == 2:
            fdm["fcs/throttle-cmd-norm"] = 1.6
        fdm.run()
        if k % 10 == 1:
            ours = model.propulsion_properties({r: fdm[r] for r in reads})
            for c in compared:
                assert abs(float(ours[c]) - fdm[c]) <= 1e-9 * abs(fdm[c]), (k, c, ours[c], fdm[c])
            thrusts.append(fdm["propulsion/engine/thrust-lbs"])
    assert thrusts[-1] > 1.3 * thrusts[0]  # the afterburner lit
    assert abs(fdm["forces/fbz-prop-lbs"]) > 0.05 * thrusts[-1]  # pitched: a z component
