"""``jaxaero.jsbsim`` (issue 15, first slice) against JSBSim itself, live (pip ``jsbsim``).

- The linear glider (``tests/jsbsim_linear``) flown by JSBSim and by ``ja.jsbsim.load`` of
  the same XML from the same initial conditions with the same surface inputs: JSBSim at
  120, 480 and 1 920 Hz (its default integrators converge at first order here, checked),
  Richardson-extrapolated to dt → 0; jaxaero (Tsit5, rtol 1e-10) must be closer to that
  limit than JSBSim's own 1 920 Hz run is (a fraction of JSBSim's error estimate).
- Shipped aircraft: the aerodynamic forces and moments of the function evaluator equal
  JSBSim's ``forces/fb*-aero-lbs`` and ``moments/*-aero-lbsft`` at several states, and the
  mass properties equal JSBSim's ``inertia/*``.
- A census of the operators and FCS components every shipped aircraft uses, and that an
  unsupported one is refused with its element and line.
- Bad input: one-line errors naming file, element and line.
- A forward-mode derivative through a flight with respect to a number of the file equals
  central differences; the model's vector field vmaps.
"""

import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

jsbsim = pytest.importorskip("jsbsim")

FT = 0.3048
ROOT = Path(__file__).resolve().parent / "jsbsim_linear"
LINEAR = ROOT / "aircraft" / "linear" / "linear.xml"
SHIPPED = Path(jsbsim.get_default_root_dir())

# Initial conditions (off-trim, with rates, so that all axes move) and surface inputs.
IC = {
    "ic/lat-geod-deg": 45.0,
    "ic/long-gc-deg": 10.0,
    "ic/h-sl-ft": 3000.0 / FT,  # the skid contact is 1 m below the c.g.: far from the ground
    "ic/vt-fps": 50.0 / FT,
    "ic/alpha-deg": 3.0,
    "ic/beta-deg": 1.0,
    "ic/theta-deg": 1.0,
    "ic/phi-deg": 10.0,
    "ic/psi-true-deg": 30.0,
    "ic/p-rad_sec": 0.05,
    "ic/q-rad_sec": 0.02,
    "ic/r-rad_sec": -0.01,
}
T1 = 4.0
TIMES = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 4.0])
SURFACES = {  # rad, piecewise linear: an elevator doublet, an aileron doublet, a rudder step
    "fcs/elevator-pos-rad": np.array([0.0, 0.0, -0.05, 0.05, 0.0, 0.0]),
    "fcs/right-aileron-pos-rad": np.array([0.0, 0.02, 0.02, -0.02, -0.02, 0.0]),
    "fcs/rudder-pos-rad": np.array([0.0, 0.0, 0.01, 0.01, 0.0, 0.0]),
}
SIGNALS = (
    "position/geod-alt-ft",
    "position/lat-geod-rad",
    "position/long-gc-rad",
    "velocities/vt-fps",
    "aero/alpha-rad",
    "aero/beta-rad",
    "attitude/psi-rad",
    "attitude/theta-rad",
    "attitude/phi-rad",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
)
RATES_HZ = (120, 480, 1920)
SAMPLE_HZ = 10


def fly_jsbsim(rate_hz):
    """The glider in JSBSim at ``rate_hz`` (its default integrators, J2 gravity); the
    surfaces are set before each step to their value at the step's end (as
    ``tests/test_identify.py``)."""
    fdm = jsbsim.FGFDMExec(str(ROOT))
    fdm.set_debug_level(0)
    assert fdm.load_model("linear")
    fdm.set_dt(1.0 / rate_hz)
    fdm["simulation/gravity-model"] = 1

    def surfaces(t):
        for name, values in SURFACES.items():
            fdm[name] = np.interp(t, TIMES, values)
        fdm["fcs/left-aileron-pos-rad"] = -fdm["fcs/right-aileron-pos-rad"]

    for name, value in IC.items():
        fdm[name] = value
    surfaces(0.0)
    assert fdm.run_ic()
    rows, times = [[fdm[n] for n in SIGNALS]], [0.0]
    every = rate_hz // SAMPLE_HZ
    for i in range(1, int(round(T1 * rate_hz)) + 1):
        surfaces(i / rate_hz)
        fdm.run()
        if i % every == 0:
            rows.append([fdm[n] for n in SIGNALS])
            times.append(fdm["simulation/sim-time-sec"])
    mass = {
        n: fdm[f"inertia/{n}"]
        for n in ("mass-slugs", "ixx-slugs_ft2", "iyy-slugs_ft2", "izz-slugs_ft2")
    }
    return np.array(times), np.array(rows), mass


def as_rows(traj):
    """jaxaero's trajectory as JSBSim's ``SIGNALS`` (ft, rad; rates relative to the Earth:
    ``aero_rates_b`` in calm air)."""
    return np.stack(
        [
            np.asarray(traj.altitude) / FT,
            np.asarray(traj.latitude),
            np.asarray(traj.longitude),
            np.asarray(traj.airspeed) / FT,
            np.asarray(traj.alpha),
            np.asarray(traj.beta),
            *np.asarray(traj.euler).T,
            *np.asarray(traj.aero_rates_b).T,
        ],
        -1,
    )


def angle_gap(a, b):
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@pytest.fixture(scope="module")
def glider():
    return ja.jsbsim.load(LINEAR, earth=ja.WGS84())


@pytest.fixture(scope="module")
def flights(quiet, glider):
    jsb = {rate: fly_jsbsim(rate) for rate in RATES_HZ}
    times, rows, _ = jsb[RATES_HZ[-1]]
    # Start at JSBSim's geodetic altitude (its h-sl is along the radius, DESIGN.md §8.9).
    ic = {k: v for k, v in IC.items() if k != "ic/h-sl-ft"}
    ic["ic/geod-alt-ft"] = rows[0, 0]
    y0 = glider.initial_state_from_jsbsim(ic)
    controls = ja.controls.Schedule(TIMES, {k: jnp.asarray(v) for k, v in SURFACES.items()})
    traj = ja.simulate(glider, y0, t1=T1, ts=times, controls=controls, rtol=1e-10, atol=1e-10)
    assert bool(traj.success)
    return dict(jsbsim=jsb, jaxaero=as_rows(traj), traj=traj, y0=y0, controls=controls)


def test_glider_loads_as_jsbsim(flights, glider):
    """Mass and inertia with JSBSim's unit conversions; the same initial state."""
    _, rows, mass = flights["jsbsim"][RATES_HZ[-1]]
    slug, slug_ft2 = 14.593902937206364, 14.593902937206364 * FT**2
    assert float(glider.aircraft.mass) / slug == pytest.approx(mass["mass-slugs"], rel=1e-12)
    inertia = np.diag(np.asarray(glider.aircraft.inertia)) / slug_ft2
    expected = [mass["ixx-slugs_ft2"], mass["iyy-slugs_ft2"], mass["izz-slugs_ft2"]]
    np.testing.assert_allclose(inertia, expected, rtol=1e-12)
    start = flights["jaxaero"][0]
    np.testing.assert_allclose(start[3:6], rows[0, 3:6], rtol=1e-9, atol=1e-12)
    assert np.max(angle_gap(start[6:9], rows[0, 6:9])) < 1e-9
    # JSBSim's ic/ body rates are relative to the Earth, as initial_state_from_jsbsim's.
    np.testing.assert_allclose(start[9:], rows[0, 9:], atol=1e-9)


def test_glider_flies_as_jsbsim(flights):
    """jaxaero lies closer to JSBSim's dt → 0 limit than JSBSim's own 1 920 Hz flight.

    JSBSim's error here is first order in dt (checked: quartering dt from 120 to 480 Hz
    and from 480 to 1 920 Hz divides the differences by 4.0–4.1), so
    ``J∞ ≈ J1920 + (J1920 − J480)/3`` and JSBSim's own error at 1 920 Hz is about
    ``E = |J1920 − J480|/3`` (2.1e-3 ft, 5.8e-4 ft/s, 4e-5 … 1e-4 rad, 1e-4 … 3e-4 rad/s).
    jaxaero (Tsit5, rtol 1e-10: its own error is negligible) must be within ``0.05 E`` of
    ``J∞`` in the angles and rates (measured 0.009–0.016 E: 4e-7 … 1.6e-6 rad, 1e-6 …
    2.7e-6 rad/s) and within ``0.4 E`` in position and airspeed (measured 0.04–0.28 E:
    5.8e-4 ft, 1.3e-4 ft/s), where the extrapolation's own residual and JSBSim's US76
    constants (5e-6 in density) remain. A 1 % change of one derivative (C_Lα 4.8 → 4.85)
    fails it by factors of 3 to 400.
    """
    (_, j120, _), (_, j480, _), (_, j1920, _) = (flights["jsbsim"][r] for r in RATES_HZ)
    ours = flights["jaxaero"]
    angles = slice(6, 9)

    def gap(a, b):
        d = np.abs(a - b)
        d[:, angles] = angle_gap(a[:, angles], b[:, angles])
        return d.max(0)

    coarse, fine = gap(j120, j480), gap(j480, j1920)
    ratio = coarse / fine
    assert np.all((ratio > 3.5) & (ratio < 5.0)), dict(zip(SIGNALS, ratio, strict=True))
    limit = j1920 + (j1920 - j480) / 3.0
    error_1920 = fine / 3.0
    ours_gap = gap(ours, limit)
    # Meaningful: JSBSim itself converged to small differences.
    assert error_1920[0] < 0.01 and error_1920[4] < 1e-3
    factors = [0.4] * 4 + [0.05] * 8  # position, airspeed | angles, rates
    for name, g, e, k in zip(SIGNALS, ours_gap, error_1920, factors, strict=True):
        assert g <= k * e, f"{name}: |jaxaero - JSBSim(dt->0)| = {g:.3g}, JSBSim's error {e:.3g}"


def test_glider_outputs_name_the_inputs(flights):
    """The applied inputs come back in the trajectory by property name (surfaces of a file
    without FCS are inputs; their degree and magnitude views follow, as in FGFCS)."""
    inputs = flights["traj"].inputs
    de = np.asarray(inputs.commands["fcs/elevator-pos-rad"])
    times = flights["jsbsim"][RATES_HZ[-1]][0]
    expected = np.interp(times, TIMES, SURFACES["fcs/elevator-pos-rad"])
    np.testing.assert_allclose(de, expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.asarray(inputs.fcs["fcs/elevator-pos-deg"]), np.rad2deg(de))
    np.testing.assert_allclose(np.asarray(inputs.fcs["fcs/mag-elevator-pos-rad"]), np.abs(de))


# -- shipped aircraft: static aerodynamics and mass properties ------------------------------

STATES = (  # h ft, vt ft/s, alpha deg, beta deg, p, q, r rad/s, elevator, aileron, rudder
    (10000.0, 400.0, 4.0, 2.0, 0.1, 0.05, -0.02, 0.1, 0.2, -0.1),
    (5000.0, 250.0, 12.0, -5.0, -0.2, 0.1, 0.1, -0.3, -0.1, 0.2),
    (20000.0, 600.0, -2.0, 0.5, 0.0, -0.05, 0.03, 0.0, 0.05, 0.0),
)
STATIC_AIRCRAFT = ("f16", "737", "c172x", "SGS")


@pytest.mark.parametrize("name", STATIC_AIRCRAFT)
def test_shipped_aerodynamics_equal_jsbsim(quiet, name):
    """The function evaluator on real files: forces (lbf) and moments about the c.g.
    (lbf ft) equal JSBSim's after ``run_ic`` at three states, given the same properties
    (JSBSim's, for every property the aerodynamics read). Tolerance 1e-9 of the largest
    component: both evaluate the same float64 operations (measured ≤ 3e-15); a wrong table
    lookup, unit or moment arm is 1e-3 or more."""
    aero = ja.jsbsim.aerodynamics(name)
    fdm = jsbsim.FGFDMExec(str(SHIPPED))
    fdm.set_debug_level(0)
    assert fdm.load_model(name)
    for h, vt, alpha, beta, p, q, r, de, da, dr in STATES:
        for key, value in (
            ("h-sl-ft", h),
            ("vt-fps", vt),
            ("alpha-deg", alpha),
            ("beta-deg", beta),
            ("p-rad_sec", p),
            ("q-rad_sec", q),
            ("r-rad_sec", r),
        ):
            fdm[f"ic/{key}"] = value
        fdm["fcs/elevator-cmd-norm"], fdm["fcs/aileron-cmd-norm"] = de, da
        fdm["fcs/rudder-cmd-norm"] = dr
        assert fdm.run_ic()
        force, moment = aero({n: fdm[n] for n in aero.reads})
        f_ref = np.array([fdm[f"forces/fb{c}-aero-lbs"] for c in "xyz"])
        m_ref = np.array([fdm[f"moments/{c}-aero-lbsft"] for c in "lmn"])
        assert np.max(np.abs(f_ref)) > 100.0 and np.max(np.abs(m_ref)) > 100.0
        np.testing.assert_allclose(
            np.asarray(force), f_ref, rtol=0, atol=1e-9 * np.abs(f_ref).max()
        )
        np.testing.assert_allclose(
            np.asarray(moment), m_ref, rtol=0, atol=1e-9 * np.abs(m_ref).max()
        )
    mass = ja.jsbsim.mass_properties(name)
    assert mass["weight"] == pytest.approx(fdm["inertia/weight-lbs"], rel=1e-12)
    cg = [fdm[f"inertia/cg-{c}-in"] for c in "xyz"]
    np.testing.assert_allclose(mass["cg"], cg, rtol=1e-12, atol=1e-9)
    inertia = mass["inertia"]
    expected = [fdm[f"inertia/i{a}-slugs_ft2"] for a in ("xx", "yy", "zz")]
    np.testing.assert_allclose(np.diag(inertia), expected, rtol=1e-10)
    # JSBSim reports -J12, +J13, -J23 of its inertia matrix J (FGMassBalance::GetIxz).
    products = [-inertia[0, 1], inertia[0, 2], -inertia[1, 2]]
    expected = [fdm[f"inertia/i{a}-slugs_ft2"] for a in ("xy", "xz", "yz")]
    np.testing.assert_allclose(products, expected, rtol=1e-10, atol=1e-9 * max(np.diag(inertia)))


# -- census of the shipped aircraft ---------------------------------------------------------

_NOT_OPERATORS = {"description", "documentation", "independentVar", "tableData"}
_CHANNEL_EXTRAS = {"documentation", "description"}


def _system_roots(tree, folder):
    """The aircraft's FCS/system sections, following ``file=`` to its Systems folder or
    the package's ``systems`` folder (as JSBSim looks them up)."""
    out = []
    for section in tree:
        if section.tag not in ("flight_control", "system", "autopilot"):
            continue
        name = section.get("file")
        if name is None:
            out.append(section)
            continue
        name = name if name.endswith(".xml") else name + ".xml"
        for candidate in (folder / "Systems" / name, folder / name, SHIPPED / "systems" / name):
            if candidate.is_file():
                out.append(ET.parse(candidate).getroot())
                break
    return out


def _operators(function_node):
    return {e.tag for e in function_node.iter() if e.tag not in _NOT_OPERATORS} - {"function"}


def census():
    """For every shipped aircraft: the function operators (aerodynamics and systems) and
    the FCS component types it uses, read with ElementTree (independently of the loader)."""
    out = {}
    for folder in sorted((SHIPPED / "aircraft").iterdir()):
        path = folder / f"{folder.name}.xml"
        if not path.is_file():
            continue
        tree = ET.parse(path).getroot()
        if tree.tag != "fdm_config":
            continue
        aero_ops, system_ops, components = set(), set(), set()
        aero = tree.find("aerodynamics")
        for f in [] if aero is None else aero.iter("function"):
            aero_ops |= _operators(f)
        for section in _system_roots(tree, folder):
            for f in section.iter("function"):
                system_ops |= _operators(f)
            for channel in section.iter("channel"):
                components |= {c.tag for c in channel} - _CHANNEL_EXTRAS
        out[folder.name] = dict(aero=aero_ops, systems=system_ops, components=components)
    return out


def test_census_of_shipped_aircraft(capsys):
    """Every operator and component the shipped aircraft use is one the loader knows
    (supported or refused by name); every aircraft whose aerodynamics use only supported
    operators loads them; printed: who uses what."""
    data = census()
    assert len(data) >= 55
    known_ops = ja.jsbsim.SUPPORTED_OPERATORS | ja.jsbsim.UNSUPPORTED_OPERATORS
    known_components = ja.jsbsim.SUPPORTED_COMPONENTS | ja.jsbsim.UNSUPPORTED_COMPONENTS
    all_ops = set().union(*(d["aero"] | d["systems"] for d in data.values()))
    all_components = set().union(*(d["components"] for d in data.values()))
    assert all_ops <= known_ops, sorted(all_ops - known_ops)
    assert all_components <= known_components, sorted(all_components - known_components)
    assert {"product", "table", "property", "value", "sum", "abs"} <= all_ops
    loaded, other = [], {}
    for name, d in data.items():
        assert d["aero"] <= ja.jsbsim.SUPPORTED_OPERATORS, (name, d["aero"])
        try:
            ja.jsbsim.aerodynamics(name)
            loaded.append(name)
        except ValueError as e:
            other[name] = str(e)
    # Refused for other reasons than operators: a solid-propellant tank, a 4-dimensional
    # table (the one in ballx), the <limitation> notes in the aerodynamics files of two
    # airships (read since <aerodynamics file=...> is: before, their aerodynamics loaded
    # empty). The F450 quadcopter, refused before as weighing 0 lbs, loads since its
    # <mass_balance file="Mass.xml"/> is read.
    assert set(other) == {"J246", "ballx", "Submarine_Scout", "ZLT-NT"}, other
    assert "<grain_config>" in other["J246"]
    for name in ("Submarine_Scout", "ZLT-NT"):
        assert "Systems/" in other[name] and "<limitation>" in other[name], other[name]
    assert "lookup='axis4'" in other["ballx"]
    with capsys.disabled():
        print(f"\n{len(data)} shipped aircraft; aerodynamics loaded for {len(loaded)}; {other}")
        for label, key in (
            ("aero operators", "aero"),
            ("system operators", "systems"),
            ("FCS components", "components"),
        ):
            users = {}
            for name, d in data.items():
                for item in d[key]:
                    users.setdefault(item, []).append(name)
            print(f"{label}: " + ", ".join(f"{k} {len(v)}" for k, v in sorted(users.items())))
        unsupported = sorted(all_components - ja.jsbsim.SUPPORTED_COMPONENTS)
        print(f"refused components in use: {', '.join(unsupported)}")


#: Shipped aircraft that load as flight models since the stall hysteresis and
#: ``<external_reactions>`` (with the reason): 21 of the 60 loaded before (with propulsion
#: or without), 24 then, and the c172x with its autopilot systems left out. Since the
#: auxiliary properties (``velocities/vc-kts``, ``vg-fps``, ``u-fps`` …, the pilot's load
#: factors): 26 (``AUXILIARY_LOADED``), and the f16 with its pushback and hook left out.
NEWLY_LOADED = {"787-8": "external_reactions", "c172p": "stall hysteresis",
                "c172r": "stall hysteresis"}  # fmt: skip
AUXILIARY_LOADED = {
    "f22": ({}, "velocities/u-fps, v-fps in its FCS"),
    "B17": ({"without_propulsion": True}, "velocities/u-fps, w-fps in its aero"),
}


def test_shipped_aircraft_that_load_now(quiet):
    """The three above load; the c172x with its navigation, fuel-volume, GNC and autopilot
    systems left out; the f16 with its pushback and hook systems left out (its FCS reads
    the calibrated airspeed, the ground speed, the Earth-relative body velocities and the
    pilot-station load factors, and its g-loop runs through a kinematic: no one-pass rest,
    ``rest_loop`` names the read); the shipped f16 as it is still stops at its pushback
    system's wheel speed (ground reactions), named with its line."""
    for name in NEWLY_LOADED:
        ja.jsbsim.load(name)
    for name, (options, _) in AUXILIARY_LOADED.items():
        assert {"velocities/u-fps"} <= ja.jsbsim.load(name, **options).reads
    excluded = ("Navigation", "Fuel content in volume", "GNCUtilities", "Autopilot", "c172ap")
    model = ja.jsbsim.load("c172x", exclude_systems=excluded)
    assert "aero/stall-hyst-norm" in dict(model.dynamic)
    model = ja.jsbsim.load("787-8")
    assert "external_reactions/pushback/magnitude" in model.input_names
    model = ja.jsbsim.load("f16", exclude_systems=("pushback", "hook"))
    assert "accelerations/n-pilot-z-norm" in model.reads and model.eyepoint_ft is not None
    assert "'accelerations/n-pilot-z-norm', which the forces or moments read at rest" in (
        model.rest_loop
    )
    with pytest.raises(ValueError, match="fcs_at_rest|cannot put this FCS at rest"):
        model.fcs_at_rest(model.initial_state(altitude=3000.0, airspeed=200.0), {})
    with pytest.raises(ValueError, match=r"pushback.xml', line \d+, <test>: reads the unknown "
                       "property 'gear/unit/wheel-speed-fps'"):  # fmt: skip
        ja.jsbsim.load("f16")


def _line_of(path, pattern):
    for i, line in enumerate(Path(path).read_text().splitlines(), 1):
        if re.search(pattern, line):
            return i
    raise AssertionError(pattern)


def test_unsupported_component_of_a_shipped_aircraft_is_named(quiet):
    """The c172x's heading sensor is refused with its element, name and line."""
    path = SHIPPED / "aircraft" / "c172x" / "c172x.xml"
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load("c172x", without_propulsion=True, alphadot="zero")
    message = str(info.value)
    line = _line_of(path, r"<sensor")
    assert f"{str(path)!r}, line {line}, <sensor>" in message
    assert "not supported yet" in message and "\n" not in message


# -- bad input -------------------------------------------------------------------------------


def _variant(tmp_path, old, new, name="bad"):
    """A copy of the linear glider's XML with ``old`` replaced by ``new``."""
    text = LINEAR.read_text()
    assert old in text
    path = tmp_path / f"{name}.xml"
    path.write_text(text.replace(old, new, 1))
    return path


def _refusal(path, **kwargs):
    with pytest.raises(ValueError) as info:
        ja.jsbsim.load(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message, message
    return message


AERO = "  <aerodynamics>\n"


@pytest.mark.parametrize(
    "insert, element, words",
    [
        (
            '  <flight_control name="x"><channel name="c">\n'
            '    <sensor name="f"><input>fcs/elevator-cmd-norm</input><lag>1</lag>'
            "</sensor>\n  </channel></flight_control>\n",
            "sensor",
            "is not supported yet",
        ),
        (
            '  <flight_control name="x"><channel name="c">\n'
            '    <fcs_function name="f"><function><random/></function></fcs_function>\n'
            "  </channel></flight_control>\n",
            "random",
            "operator <random> is not supported yet",
        ),
        (
            '  <flight_control name="x"><channel name="c">\n'
            '    <summer name="a"><input>fcs/b</input></summer>\n'
            '    <summer name="b"><input>fcs/a</input></summer>\n'
            "  </channel></flight_control>\n",
            "input",
            "algebraic loop",
        ),
        (
            '  <flight_control name="x"><channel name="c">\n'
            '    <pure_gain name="g"><input>fcs/elevator-cmd-norm</input><gain>1</gain>\n'
            "    <output>fcs/elevator-pos-rad</output><delay>2</delay></pure_gain>\n"
            "  </channel></flight_control>\n",
            "delay",
            "not supported yet",
        ),
        (
            '  <system file="no-such-system"/>\n',
            "system",
            "system file 'no-such-system.xml' is missing",
        ),
        (
            '  <propulsion><engine file="engine"/></propulsion>\n',
            "engine",
            "without_propulsion=True",
        ),
        (
            '  <external_reactions><force name="f" frame="INERTIAL">\n'
            "    <location><x>0</x></location><direction><x>1</x></direction></force>\n"
            "  </external_reactions>\n",
            "force",
            "frame='INERTIAL' is not supported yet",
        ),
        (
            '  <external_reactions><force name="f" frame="BODY">\n'
            "    <location><x>0</x></location><direction><x>1</x></direction>\n"
            "    <function><value>1</value></function></force>\n  </external_reactions>\n",
            "function",
            "<function> in an external <force> is not supported yet",
        ),
        (
            '  <external_reactions><force name="f" frame="BODY">\n'
            "    <location><x>0</x></location></force>\n  </external_reactions>\n",
            "force",
            "needs a <direction>",
        ),
        (
            '  <external_reactions><force name="f" frame="BODY">\n'
            "    <location><x>0</x></location><direction><x>0</x></direction></force>\n"
            "  </external_reactions>\n",
            "direction",
            "the zero vector",
        ),
    ],
)
def test_bad_element_is_named_with_its_line(tmp_path, insert, element, words):
    path = _variant(tmp_path, AERO, insert + AERO)
    message = _refusal(path)
    assert words in message, message
    lines = [i for i, t in enumerate(path.read_text().splitlines(), 1) if f"<{element}" in t]
    assert any(f"{str(path)!r}, line {n}, <{element}>" in message for n in lines), message


def test_unknown_property_is_named(tmp_path):
    path = _variant(
        tmp_path, "<property>aero/beta-rad</property>", "<property>aero/no-such-thing</property>"
    )
    message = _refusal(path)
    line = _line_of(path, "aero/no-such-thing")
    assert f"{str(path)!r}, line {line}, <property>" in message
    assert "'aero/no-such-thing'" in message


def test_alphadot_is_refused_when_asked(tmp_path):
    path = _variant(
        tmp_path, "<property>aero/beta-rad</property>", "<property>aero/alphadot-rad_sec</property>"
    )
    message = _refusal(path, alphadot="refuse")
    assert "aero/alphadot-rad_sec" in message and "alphadot='zero'" in message
    assert f"line {_line_of(path, 'alphadot')}" in message
    for mode in ("zero", "model"):  # "model", the default: tests/test_jsbsim_aero_state.py
        model = ja.jsbsim.load(path, alphadot=mode)
        assert "fcs/elevator-pos-rad" in model.input_names


def test_engines_load_without_thrust_only_when_asked(tmp_path):
    path = _variant(tmp_path, AERO, '  <propulsion><engine file="x"/></propulsion>\n' + AERO)
    model = ja.jsbsim.load(path, without_propulsion=True)
    assert model.aircraft.propulsion is None


def test_table_rows_must_match_breakpoints(tmp_path):
    table = (
        '<table><independentVar lookup="row">aero/alpha-rad</independentVar>'
        '<independentVar lookup="column">aero/beta-rad</independentVar>\n'
        "<tableData>\n  -1 1\n  0 1 2\n  1 3\n</tableData></table>"
    )
    path = _variant(tmp_path, "<value>0.1</value>", table)
    message = _refusal(path)
    assert "rows do not match" in message and "<tableData>" in message
    assert f"line {_line_of(path, '<tableData>')}" in message


def test_missing_and_malformed_files(tmp_path):
    missing = tmp_path / "none.xml"
    assert repr(str(missing)) in _refusal(missing)
    with pytest.raises(ValueError, match="does not exist"):
        ja.jsbsim.load("no-such-aircraft", root=ROOT)
    broken = tmp_path / "broken.xml"
    broken.write_text(LINEAR.read_text().replace("</metrics>", "", 1))
    message = _refusal(broken)
    assert f"{str(broken)!r}, line" in message and "malformed XML" in message


def test_initial_conditions_and_inputs_refuse_unknown_names(glider, tmp_path):
    with pytest.raises(ValueError, match="'ic/flaps'"):
        glider.initial_state_from_jsbsim({"ic/h-sl-ft": 1000.0, "ic/vt-fps": 100.0, "ic/flaps": 1})
    y0 = glider.initial_state_from_jsbsim({"ic/h-sl-ft": 1000.0, "ic/vt-fps": 100.0})
    with pytest.raises(ValueError, match="'fcs/elevator-pos-deg' not inputs"):
        glider.vector_field(0.0, y0, ja.wind.Calm(), lambda t, y: {"fcs/elevator-pos-deg": 1.0})
    # A reset file gives the same state as its ic/ properties.
    reset = tmp_path / "reset.xml"
    reset.write_text(
        '<?xml version="1.0"?>\n<initialize name="r">\n'
        '  <latitude unit="DEG" type="geodetic">45</latitude>\n'
        '  <longitude unit="DEG">10</longitude>\n  <altitude unit="FT">9842.5</altitude>\n'
        '  <vt unit="KTS">97.2</vt>\n  <alpha unit="DEG">3</alpha>\n'
        '  <theta unit="DEG">1</theta>\n  <psi unit="DEG">30</psi>\n</initialize>\n'
    )
    from_file = glider.initial_state_from_jsbsim(reset)
    from_dict = glider.initial_state_from_jsbsim(
        {
            "ic/lat-geod-deg": 45.0,
            "ic/long-gc-deg": 10.0,
            "ic/h-sl-ft": 9842.5,
            "ic/vt-kts": 97.2,
            "ic/alpha-deg": 3.0,
            "ic/theta-deg": 1.0,
            "ic/psi-true-deg": 30.0,
        }
    )
    for a, b in zip(jax.tree.leaves(from_file), jax.tree.leaves(from_dict), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)
    bad = tmp_path / "bad_reset.xml"
    bad.write_text('<initialize name="r">\n  <running>1</running>\n</initialize>\n')
    with pytest.raises(ValueError, match=r"line 2, <running>"):
        glider.initial_state_from_jsbsim(bad)


# -- transformations -------------------------------------------------------------------------


def _lift_slope(model):
    """The 4.8 of ``<product><value>4.8</value><property>aero/alpha-rad</property>`` in the
    glider's LIFT function: a float leaf of the loaded model."""
    return model.aircraft.aero.forces[2][0].expr.args[2].args[1].args[0].value


def test_derivative_through_a_flight_matches_finite_differences():
    """d(α at 2 s)/d(C_Lα) by forward mode through the adaptive solver (diffrax
    ForwardMode) equals central differences of the same compiled flight (h = 1e-4 on
    4.8; rtol 1e-11 makes the difference quotient accurate to ~1e-7 relative)."""
    model = ja.jsbsim.load(LINEAR)
    assert float(_lift_slope(model)) == 4.8
    y0 = model.initial_state_from_jsbsim(
        {
            "ic/h-sl-ft": 9842.0,
            "ic/vt-fps": 164.0,
            "ic/alpha-deg": 3.0,
            "ic/theta-deg": 1.0,
            "ic/q-rad_sec": 0.1,
        }
    )
    controls = {"fcs/elevator-pos-rad": jnp.asarray(-0.01)}  # a plain dict: constant inputs

    def alpha_end(slope):
        m = eqx.tree_at(_lift_slope, model, slope)
        traj = ja.simulate(
            m, y0, t1=2.0, controls=controls, rtol=1e-11, atol=1e-11, adjoint=diffrax.ForwardMode()
        )
        return traj.alpha[-1]

    value_and_derivative = eqx.filter_jit(lambda c: jax.jvp(alpha_end, (c,), (jnp.ones_like(c),)))
    h = 1e-4
    _, derivative = value_and_derivative(jnp.asarray(4.8))
    plus, _ = value_and_derivative(jnp.asarray(4.8 + h))
    minus, _ = value_and_derivative(jnp.asarray(4.8 - h))
    central = (plus - minus) / (2 * h)
    assert abs(float(derivative)) > 1e-4
    assert float(derivative) == pytest.approx(float(central), rel=1e-6)


def test_vector_field_vmaps_over_a_number_of_the_file(glider, flights):
    """A batch of aircraft differing in one number of the file, in one ``vmap``, equals
    the loop."""
    y0, controls = flights["y0"], flights["controls"]
    slopes = jnp.array([4.0, 4.8, 6.0])

    def derivative(slope):
        m = eqx.tree_at(_lift_slope, glider, slope)
        return m.vector_field(0.7, y0, ja.wind.Calm(), controls)

    batch = jax.vmap(derivative)(slopes)
    for i, s in enumerate(slopes):
        one = derivative(s)
        for a, b in zip(jax.tree.leaves(batch), jax.tree.leaves(one), strict=True):
            np.testing.assert_allclose(a[i], b, rtol=1e-13, atol=1e-15)
    assert float(batch.alpha[2] - batch.alpha[0]) != 0.0


# -- static flight-control components against JSBSim's own FCS --------------------------------

FCS = """  <flight_control name="test FCS">
    <channel name="pitch">
      <summer name="Pitch Trim Sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>-fcs/pitch-trim-cmd-norm</input>
        <bias>0.05</bias>
        <clipto><min>-1</min><max>0.8</max></clipto>
      </summer>
      <scheduled_gain name="pitch-schedule">
        <input>fcs/pitch-trim-sum</input>
        <table>
          <independentVar lookup="row">fcs/flap-cmd-norm</independentVar>
          <tableData>
            0.0 1.0
            0.5 0.8
            1.0 0.5
          </tableData>
        </table>
      </scheduled_gain>
      <aerosurface_scale name="Elevator Control">
        <input>fcs/pitch-schedule</input>
        <domain><min>-1</min><max>1</max></domain>
        <range><min>-0.35</min><max>0.3</max></range>
        <output>fcs/elevator-pos-rad</output>
      </aerosurface_scale>
    </channel>
    <channel name="roll and yaw">
      <deadband name="aileron-deadband">
        <input>fcs/aileron-cmd-norm</input>
        <width>0.1</width>
        <gain>1.5</gain>
      </deadband>
      <aerosurface_scale name="Right Aileron">
        <input>fcs/aileron-deadband</input>
        <zero_centered>false</zero_centered>
        <domain><min>-1.5</min><max>1.5</max></domain>
        <range><min>-0.3</min><max>0.2</max></range>
        <output>fcs/right-aileron-pos-rad</output>
      </aerosurface_scale>
      <switch name="rudder-mode">
        <default value="0.5"/>
        <test logic="OR" value="fcs/rudder-cmd-norm">
          fcs/flap-cmd-norm gt 0.7
          <test logic="AND">
            fcs/aileron-cmd-norm ge 0.0
            fcs/rudder-cmd-norm lt 0.2
          </test>
        </test>
      </switch>
      <fcs_function name="rudder-function">
        <input>fcs/rudder-mode</input>
        <function>
          <ifthen>
            <gt><property>fcs/elevator-cmd-norm</property><value>0</value></gt>
            <value>0.2</value>
            <sum><value>0.1</value><abs><property>fcs/elevator-cmd-norm</property></abs></sum>
          </ifthen>
        </function>
      </fcs_function>
      <pure_gain name="Rudder Control">
        <input>fcs/rudder-function</input>
        <gain>-0.7</gain>
        <clipto><min>-0.05</min><max>0.05</max></clipto>
        <output>fcs/rudder-pos-rad</output>
      </pure_gain>
    </channel>
  </flight_control>
"""
COMMANDS = [  # elevator, pitch trim, flap, aileron, rudder
    (0.0, 0.0, 0.0, 0.0, 0.0),
    (0.9, -0.2, 0.2, 0.03, 0.5),
    (-0.6, 0.1, 0.75, -0.6, -0.3),
    (0.3, 0.0, 1.0, 0.8, 0.1),
    (-1.0, 0.3, 0.4, 0.05, 0.15),
]


def test_static_fcs_equals_jsbsim(quiet, tmp_path):
    """Summer (bias, clipto), scheduled gain, aerosurface scales (zero-centred or not),
    deadband, switch (default, nested OR/AND tests), fcs_function (ifthen) and pure gain:
    the surface positions equal JSBSim's FCS after ``run_ic`` (same float64 arithmetic:
    1e-12), and the aerodynamics see them: the forces equal JSBSim's to 1e-5 relative
    (jaxaero's US76 density is 5e-6 below JSBSim's, from its rounded constants: see
    tests/test_jsbsim.py; a surface off by 0.01 rad changes them by 1e-3 or more)."""
    folder = tmp_path / "aircraft" / "fcs"
    folder.mkdir(parents=True)
    path = _variant(tmp_path, AERO, FCS + AERO)
    shutil.copy(path, folder / "fcs.xml")
    model = ja.jsbsim.load(folder / "fcs.xml", earth=ja.WGS84())
    assert "fcs/elevator-pos-rad" not in model.input_names  # driven by the FCS now
    fdm = jsbsim.FGFDMExec(str(tmp_path))
    fdm.set_debug_level(0)
    assert fdm.load_model("fcs")
    names = (
        "fcs/elevator-cmd-norm",
        "fcs/pitch-trim-cmd-norm",
        "fcs/flap-cmd-norm",
        "fcs/aileron-cmd-norm",
        "fcs/rudder-cmd-norm",
    )
    surfaces = ("fcs/elevator-pos-rad", "fcs/right-aileron-pos-rad", "fcs/rudder-pos-rad")
    seen = set()
    for values in COMMANDS:
        for k, v in IC.items():
            fdm[k] = v
        for n, v in zip(names, values, strict=True):
            fdm[n] = v
        assert fdm.run_ic()
        ic = {k: v for k, v in IC.items() if k != "ic/h-sl-ft"}
        ic["ic/geod-alt-ft"] = fdm["position/geod-alt-ft"]
        y0 = model.initial_state_from_jsbsim(ic)
        commands = {n: jnp.asarray(v) for n, v in zip(names, values, strict=True)}
        out = model.outputs(0.0, y0, ja.wind.Calm(), ja.controls.ConstantInputs(commands))
        for s in surfaces:
            assert float(out.inputs.fcs[s]) == pytest.approx(fdm[s], rel=1e-12, abs=1e-15), s
            seen.add(round(fdm[s], 12))
        force = np.asarray(out.specific_force_b) * float(model.aircraft.mass) / 4.4482216152605
        f_ref = np.array([fdm[f"forces/fb{c}-aero-lbs"] for c in "xyz"])
        np.testing.assert_allclose(force, f_ref, rtol=0, atol=1e-5 * np.abs(f_ref).max())
    assert len(seen) >= 10  # the commands exercise the components (clips, branches)


@pytest.mark.parametrize(
    "ic",
    [
        {
            "ic/vc-kts": 150.0,
            "ic/alpha-deg": 4.0,
            "ic/beta-deg": -2.0,
            "ic/theta-deg": 6.0,
            "ic/phi-deg": -20.0,
            "ic/psi-true-deg": 200.0,
        },
        {"ic/mach": 0.3, "ic/alpha-rad": 0.05, "ic/gamma-deg": -3.0, "ic/psi-true-deg": 90.0},
        {
            "ic/u-fps": 250.0,
            "ic/v-fps": 10.0,
            "ic/w-fps": 20.0,
            "ic/theta-deg": 5.0,
            "ic/phi-deg": 15.0,
            "ic/psi-true-deg": -45.0,
            "ic/q-rad_sec": 0.1,
        },
    ],
)
def test_initial_conditions_equal_jsbsim(quiet, glider, ic):
    """Calibrated airspeed and Mach number (through the atmosphere), flight-path angle and
    body velocities give JSBSim's airspeed (to 1e-5 relative; measured 1.5e-6 and 1.9e-6
    for calibrated and Mach: the US76 constants, JSBSim's h-sl), α, β
    and Euler angles (1e-9 rad) after ``run_ic``."""
    base = {"ic/lat-geod-deg": 30.0, "ic/long-gc-deg": -100.0, "ic/h-sl-ft": 12000.0}
    fdm = jsbsim.FGFDMExec(str(ROOT))
    fdm.set_debug_level(0)
    assert fdm.load_model("linear")
    for k, v in {**base, **ic}.items():
        fdm[k] = v
    assert fdm.run_ic()
    ours = {**ic, **{k: v for k, v in base.items() if k != "ic/h-sl-ft"}}
    ours["ic/geod-alt-ft"] = fdm["position/geod-alt-ft"]
    y0 = glider.initial_state_from_jsbsim(ours)
    out = glider.outputs(0.0, y0, ja.wind.Calm(), ja.controls.ConstantInputs({}))
    assert float(out.airspeed) / FT == pytest.approx(fdm["velocities/vt-fps"], rel=1e-5)
    assert float(out.alpha) == pytest.approx(fdm["aero/alpha-rad"], abs=1e-9)
    assert float(out.beta) == pytest.approx(fdm["aero/beta-rad"], abs=1e-9)
    euler = [fdm[f"attitude/{a}-rad"] for a in ("psi", "theta", "phi")]
    assert np.max(angle_gap(np.asarray(out.euler), np.asarray(euler))) < 1e-9
    rates = [fdm[f"velocities/{c}-rad_sec"] for c in "pqr"]
    np.testing.assert_allclose(np.asarray(out.aero_rates_b), rates, atol=1e-12)
