"""JSBSim as a live reference for the point-mass model on the rotating WGS-84 Earth.

DESIGN.md §8 rung 9. The NESC sphere (1 slug, 0.5 ft diameter, C_D = 0.1) is dropped from
rest relative to the Earth from about 30 000 ft, over the equator and over 35° N, through a
wind that varies with altitude in all three components, and flown for 30 s in JSBSim (the
``ball`` aircraft turned into that sphere) and in ``jaxaero.PointMassQuaternion``; geodetic
altitude, Earth-relative velocity (local NED), horizontal position and true airspeed are
compared every 0.1 s.

How JSBSim is set up, and why:

- Aircraft: the stock ``aircraft/ball/ball.xml`` is 20 010 lb with C_D = 0 and 1 ft² (it
  is a test article, not this sphere). It is copied into a temporary folder with the
  sphere's data: empty weight 32.174049 lb (JSBSim's ``slugtolb``, so exactly 1 slug), no
  point masses, wing area 0.1963495 ft², drag ``qbar·S·0.1``, I = 3.6 slug·ft²; its
  parachute/rocket forces, their flight-control channel and its CSV output are dropped.
- Earth: JSBSim's defaults are WGS-84 (the same a, b, Ω and GM as ``jaxaero.WGS84``) with
  J2 = 1.08262982e-3; ``simulation/gravity-model`` is set to 1 (J2 gravitation; 0 would be
  GM/r²) and read back, and its gravitation at the release point is checked against
  jaxaero's.
- Integrator: JSBSim integrates the inertial position and velocity with explicit multistep
  formulas; both translational ones are set to Adams–Bashforth 5 (``9``), the highest order
  it has, at dt = 1/1200 s.
- Initial conditions: ``ic/h-sl-ft`` is *not* geodetic height off the equator (JSBSim's
  "sea level" radius is measured along the geocentric radius: 0.15 ft off at 35° and
  30 000 ft). JSBSim is started at ``ic/h-sl-ft`` = 30 000 ft and jaxaero at the geodetic
  latitude, longitude and height JSBSim reports after ``run_ic`` (``position/geod-alt-ft``),
  and the altitudes compared are geodetic.
- Wind: the field is defined as in jaxaero — navigation-frame (NED at the drop point) wind
  components as functions of the exact geodetic height of the point (jaxaero computes it
  from ``r_N`` with ``earth.position_from_n``; JSBSim reports it). JSBSim's
  ``atmosphere/wind-{north,east,down}-fps`` are the velocity of the air in *its* local NED
  frame, which is the geodetic NED frame at the vehicle (checked below from its ECEF
  velocity; rotating the wind with the geocentric latitude instead puts 0.2 ft of error in
  the altitude at 35°). The rotation from the drop-point frame to the vehicle's is small
  (the wind carries the sphere 35 ft north and 60 ft east) but applied exactly. JSBSim
  propagates first and then evaluates the forces at the new state within one ``run()``, so
  a wind set from Python before ``run()`` would be one step stale (1.6e-4 ft/s of error at
  this dt); instead, after each step the wind is set for the new altitude and the forces
  are re-evaluated by a zero-length step (``suspend_integration``/``run``/
  ``resume_integration``) before the next step integrates them. ``run_ic`` fills the
  multistep history with its first accelerations and resets the wind to the IC wind, so
  the horizontal wind at release is given to the IC as well (a history without it costs a
  constant 4e-6 ft/s).

What remains: JSBSim's US76 uses rounded constants (sea-level pressure 2116.228 psf =
101 325.56 Pa, molar mass 28.9645 g/mol against US76's 101 325 Pa and 28.9644) and
evaluates the atmosphere at ``h-sl`` rather than geodetic height, so its density differs
from jaxaero's by a few 1e-6 (relative). That alone accounts for the few thousandths of a
foot of altitude difference: flown with an atmosphere that reproduces JSBSim's (below,
``JSBSimTroposphere``), jaxaero agrees with JSBSim to 1e-5 ft and 3e-7 ft/s.
"""

import math
import xml.etree.ElementTree as ET

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.atmosphere import AtmosphereState

jsbsim = pytest.importorskip("jsbsim")

FT = 0.3048
SLUG = 14.5939029  # kg
SLUG_WEIGHT_LB = 32.174049  # JSBSim's slugtolb: this weight in lb is a mass of 1 slug
AREA_FT2 = 0.1963495
CD = 0.1
DT = 1.0 / 1200.0  # s
T_FINAL = 30.0  # s
SAVE_EVERY = 120  # JSBSim steps between samples (0.1 s)
H_SL0_FT = 30000.0  # JSBSim's ic/h-sl-ft
ADAMS_BASHFORTH_5 = 9  # JSBSim's eIntegrateType::eAdamsBashforth5
DROPS = {"equator": (0.0, 0.0), "35N": (35.0, -75.0)}  # geodetic latitude, longitude (deg)

# Acceptance bounds of the issue (and DESIGN.md §8: worse than 0.05 ft means a modelling
# difference, not noise). Measured: 3.5e-3 ft / 5.1e-4 ft/s over the equator, 8.6e-4 ft /
# 2.0e-4 ft/s at 35° N, all of it from JSBSim's rounded US76 constants and its h-sl
# atmosphere argument (see the module docstring); the horizontal position is held to the
# altitude bound.
TOL_ALTITUDE_FT = 0.05
TOL_POSITION_FT = 0.05
TOL_VELOCITY_FPS = 0.005
TOL_AIRSPEED_FPS = 0.005
# With JSBSim's atmosphere reproduced, what is left is JSBSim's start: the IC cannot hold
# the vertical wind, so its first multistep history lacks the updraft's drag, a constant
# 2.6e-7 ft/s in v_down and 8.8e-6 ft of altitude after 30 s (measured; the horizontal
# components agree to 1e-8 ft/s). Adams-Bashforth 3, 4 and 5 give the same numbers, so
# truncation error is below this, and jaxaero's at rtol = atol = 1e-11 further still.
# The bounds leave margins of ten and forty; a wind-timing slip of one JSBSim step
# (1.6e-4 ft/s), the geocentric instead of the geodetic local frame, or a missing
# Coriolis, transport-rate or wind-derivative term all fail them by orders of magnitude.
TOL_SAME_ATMOSPHERE_FT = 1e-4
TOL_SAME_ATMOSPHERE_FPS = 1e-5


def wind_ft(h_ft, xp):
    """Wind (navigation-frame NED, ft/s) at geodetic height ``h_ft`` (ft); ``xp``: math or jnp.

    About (24, 40, −1.5) ft/s at 30 000 ft and (14, 12, −1.1) ft/s at 16 000 ft: north
    with a wave, east linear, a small updraft varying with height.
    """
    north = 8.0 + 6e-4 * h_ft + 4.0 * xp.sin(h_ft / 3000.0)
    east = -20.0 + 2e-3 * h_ft
    down = 1.0 - 1e-4 * h_ft + 0.5 * xp.cos(h_ft / 5000.0)
    return north, east, down


def wind_n(position_n, t, earth):
    """The same field for jaxaero (m/s), at the exact geodetic height of ``position_n``."""
    h_ft = earth.geodetic(earth.position_from_n(position_n))[2] / FT
    return FT * jnp.stack(wind_ft(h_ft, jnp))


def no_inputs(t, state):
    """Zero α, β, roll rate and throttle. One callable object for every ``simulate`` call,
    so that all runs share one compilation per atmosphere (``controls=None`` makes a new
    callable per call and therefore recompiles every time)."""
    return ja.PointMassInputs()


def ned_to_ecef(lat, lon, v):
    """``M_EO v`` (as ``jaxaero.earth.dcm_e_o``), in plain floats for the JSBSim loop."""
    sp, cp, sl, cl = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    n, e, d = v
    return (
        -sp * cl * n - sl * e - cp * cl * d,
        -sp * sl * n + cl * e - cp * sl * d,
        cp * n - sp * d,
    )


def ecef_to_ned(lat, lon, v):
    """``M_OE v``."""
    sp, cp, sl, cl = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    x, y, z = v
    return (
        -sp * cl * x - sp * sl * y + cp * z,
        -sl * x + cl * y,
        -cp * cl * x - cp * sl * y - sp * z,
    )


def jsbsim_h_sl_minus_geodetic(latitude, altitude):
    """JSBSim's ``position/h-sl-ft`` minus geodetic height (m) at a geodetic point (rad, m).

    JSBSim's altitude above sea level is ``|r|`` minus the radius of the ellipsoid along
    the same geocentric direction, i.e. measured along the radius instead of the normal.
    """
    earth = ja.WGS84()
    r_e = earth.ecef(latitude, jnp.zeros_like(latitude), altitude)
    p = jnp.hypot(r_e[0], r_e[1])
    cos_psi2 = p**2 / (p**2 + r_e[2] ** 2)
    b = earth.semi_major_axis * (1.0 - earth.flattening)
    e2 = earth.flattening * (2.0 - earth.flattening)
    return jnp.sqrt(p**2 + r_e[2] ** 2) - b / jnp.sqrt(1.0 - e2 * cos_psi2) - altitude


class JSBSimTroposphere(ja.AbstractAtmosphere):
    """The US76 troposphere as JSBSim 1.3 computes it (diagnostic only, below 11 km).

    Sea-level pressure 2116.228 psf, molar mass 28.9645 g/mol (JSBSim's constants; US76:
    101 325 Pa, 28.9644 g/mol), evaluated at JSBSim's ``h-sl`` for the given geodetic height,
    with the ``h-sl`` offset taken at the drop latitude (the sphere drifts 35 ft north: a
    few 1e-7 ft of change, 1e-11 in density). Pressure and density in
    JSBSim's slug-based units are converted with 1 slug = 14.5939029 kg, as the mass is, so
    that ``ρ S / m`` is the same.
    """

    latitude: jax.Array  # rad

    def __call__(self, altitude):
        z = altitude + jsbsim_h_sl_minus_geodetic(self.latitude, altitude)
        h = 6356766.0 * z / (6356766.0 + z)  # geopotential, as JSBSim (and US76)
        r_air = 8.31432 / 28.9645e-3
        t0, lapse = 288.15, -6.5e-3
        p0 = 2116.228 * SLUG / FT  # psf = slug/(ft s²) -> Pa
        temperature = t0 + lapse * h
        pressure = p0 * (t0 / temperature) ** (9.80665 / (r_air * lapse))
        density = pressure / (r_air * temperature)
        return AtmosphereState(temperature, pressure, density, jnp.sqrt(1.4 * r_air * temperature))


@pytest.fixture(scope="module")
def quiet_jsbsim():
    """JSBSim at debug level 0 with INFO messages (one about the ball's moment axes) off."""
    base = jsbsim.FGJSBBase()
    level, logger = base.debug_lvl, jsbsim.get_logger()
    base.debug_lvl = 0
    quiet = jsbsim.DefaultLogger(jsbsim.LogLevel.WARN)
    jsbsim.set_logger(quiet)
    yield quiet
    jsbsim.set_logger(logger)
    base.debug_lvl = level


@pytest.fixture(scope="module")
def aircraft_path(tmp_path_factory):
    """A folder with ``ball/ball.xml``: JSBSim's ball turned into the NESC sphere."""
    tree = ET.parse(f"{jsbsim.get_default_root_dir()}/aircraft/ball/ball.xml")
    root = tree.getroot()
    root.find("metrics/wingarea").text = f" {AREA_FT2} "
    mass = root.find("mass_balance")
    for axis in ("ixx", "iyy", "izz"):
        mass.find(axis).text = " 3.6 "
    mass.find("emptywt").text = f" {SLUG_WEIGHT_LB} "
    for point in mass.findall("pointmass"):
        mass.remove(point)
    drag = root.find("aerodynamics/axis[@name='DRAG']/function/product")
    assert [p.text.strip() for p in drag.findall("property")] == [
        "aero/qbar-psf",
        "metrics/Sw-sqft",
    ]
    drag.find("value").text = f" {CD} "
    for tag in ("external_reactions", "flight_control", "output"):
        root.remove(root.find(tag))
    path = tmp_path_factory.mktemp("jsbsim_aircraft")
    (path / "ball").mkdir()
    tree.write(path / "ball" / "ball.xml")
    return path


def fly_jsbsim(aircraft_path, latitude_deg, longitude_deg):
    """The drop in JSBSim; returns the samples and what was checked of its setup."""
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.disable_output()
    fdm.set_aircraft_path(str(aircraft_path))
    assert fdm.load_model("ball")
    fdm.set_dt(DT)
    fdm["simulation/gravity-model"] = 1
    for name in ("rate/translational", "position/translational"):
        fdm[f"simulation/integrator/{name}"] = ADAMS_BASHFORTH_5
    fdm["ic/lat-geod-deg"] = latitude_deg
    fdm["ic/long-gc-deg"] = longitude_deg
    fdm["ic/h-sl-ft"] = H_SL0_FT
    for name in ("u-fps", "v-fps", "w-fps", "phi-deg", "theta-deg", "psi-true-deg"):
        fdm[f"ic/{name}"] = 0.0
    # run_ic computes the first accelerations, fills the multistep history with them and
    # resets the wind to the IC wind; the IC can carry the horizontal wind (the local frame
    # at release is the navigation frame), so the history starts with the right drag. (The
    # IC has no vertical wind: the 1.5 ft/s updraft, set below, is missing from the first
    # history entries, which costs 3e-7 ft/s.)
    north, east, _ = wind_ft(fdm["ic/geod-alt-ft"], math)
    fdm["ic/vw-mag-fps"] = math.hypot(north, east)
    fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(east, north))  # where the air goes
    assert fdm.run_ic()
    ic_wind = [fdm[f"atmosphere/wind-{name}-fps"] for name in ("north", "east", "down")]
    lat0, lon0 = fdm["position/lat-geod-rad"], fdm["position/long-gc-rad"]

    def set_wind():
        # Navigation-frame wind at JSBSim's geodetic height -> ECEF -> JSBSim's local NED.
        w_e = ned_to_ecef(lat0, lon0, wind_ft(fdm["position/geod-alt-ft"], math))
        w_o = ecef_to_ned(fdm["position/lat-geod-rad"], fdm["position/long-gc-rad"], w_e)
        for name, value in zip(("north", "east", "down"), w_o, strict=True):
            fdm[f"atmosphere/wind-{name}-fps"] = value

    def evaluate_forces():
        fdm.suspend_integration()
        fdm.run()
        fdm.resume_integration()

    set_wind()
    evaluate_forces()
    wind0 = [fdm[f"atmosphere/wind-{name}-fps"] for name in ("north", "east", "down")]
    setup = dict(
        mass_slug=fdm["inertia/mass-slugs"],
        area_ft2=fdm["metrics/Sw-sqft"],
        cd=fdm["aero/coefficient/CD"] / (fdm["aero/qbar-psf"] * AREA_FT2),
        gravity_model=fdm["simulation/gravity-model"],
        integrators=[
            fdm[f"simulation/integrator/{n}"]
            for n in ("rate/translational", "position/translational")
        ],
        gravitation_fps2=fdm["accelerations/gravity-ft_sec2"],
        ecef_ft=[fdm[f"position/ecef-{c}-ft"] for c in "xyz"],
        # Body axes = local NED at release: the air-relative velocity is minus the wind.
        aero_uvw_fps=[fdm[f"velocities/{c}-aero-fps"] for c in "uvw"],
        wind0_fps=wind0,
        ic_wind_fps=ic_wind,
        vtrue0_fps=fdm["velocities/vtrue-fps"],
        start=(lat0, lon0, fdm["position/geod-alt-ft"]),
    )
    names = (
        "simulation/sim-time-sec",
        "position/geod-alt-ft",
        "position/lat-geod-rad",
        "position/long-gc-rad",
        "velocities/v-north-fps",
        "velocities/v-east-fps",
        "velocities/v-down-fps",
        "velocities/vtrue-fps",
        "velocities/ecef-x-fps",
        "velocities/ecef-y-fps",
        "velocities/ecef-z-fps",
        "position/h-sl-ft",
        "atmosphere/rho-slugs_ft3",
    )
    rows = [[fdm[n] for n in names]]
    for step in range(1, round(T_FINAL / DT) + 1):
        fdm.run()
        set_wind()
        evaluate_forces()
        if step % SAVE_EVERY == 0:
            rows.append([fdm[n] for n in names])
    rows = np.array(rows)
    samples = {
        k: rows[:, i] for i, k in enumerate(("t", "h", "lat", "lon", "vn", "ve", "vd", "vtas"))
    }
    samples["v_from_ecef"] = np.array([ecef_to_ned(r[2], r[3], r[8:11]) for r in rows])
    samples["h_sl"], samples["rho"] = rows[:, 11], rows[:, 12]
    return setup, samples


def fly_jaxaero(start, ts, atmosphere):
    """The same drop in jaxaero, started at JSBSim's geodetic release point."""
    lat0, lon0, h0_ft = start
    # The origin as arrays, not floats: both drops then share one compilation.
    earth = ja.WGS84(origin_latitude=jnp.asarray(lat0), origin_longitude=jnp.asarray(lon0))
    sphere = ja.aircraft.Sphere(mass=SLUG, reference_area=AREA_FT2 * FT**2, drag_coefficient=CD)
    model = ja.PointMassQuaternion(sphere, earth=earth, atmosphere=atmosphere)
    wind = ja.wind.Function(wind_n, earth)
    y0 = model.initial_state(
        latitude=lat0, longitude=lon0, altitude=h0_ft * FT, velocity_o=jnp.zeros(3), wind=wind
    )
    traj = ja.simulate(
        model, y0, t1=ts[-1], wind=wind, controls=no_inputs, ts=ts, rtol=1e-11, atol=1e-11
    )
    assert bool(traj.success)
    return traj


@pytest.fixture(scope="module", params=list(DROPS))
def drop(request, quiet_jsbsim, aircraft_path):
    setup, jsb = fly_jsbsim(aircraft_path, *DROPS[request.param])
    return dict(setup=setup, jsbsim=jsb, jaxaero=fly_jaxaero(setup["start"], jsb["t"], ja.US76()))


def differences(jsb, traj):
    """JSBSim minus jaxaero: altitude, north/east position (ft), velocity, airspeed (ft/s)."""
    earth = ja.WGS84()
    m, n = (np.asarray(r) for r in earth.radii(jsb["lat"]))
    h = jsb["h"] * FT
    return dict(
        altitude=jsb["h"] - np.asarray(traj.altitude) / FT,
        north=(m + h) * (jsb["lat"] - np.asarray(traj.latitude)) / FT,
        east=(n + h) * np.cos(jsb["lat"]) * (jsb["lon"] - np.asarray(traj.longitude)) / FT,
        velocity=np.stack([jsb["vn"], jsb["ve"], jsb["vd"]], -1) - np.asarray(traj.velocity_o) / FT,
        airspeed=jsb["vtas"] - np.asarray(traj.airspeed) / FT,
    )


@pytest.mark.slow
def test_jsbsim_setup(drop):
    """JSBSim flies the NESC sphere on its WGS-84/J2 Earth, with the wind meant."""
    setup, jsb = drop["setup"], drop["jsbsim"]
    assert setup["mass_slug"] == pytest.approx(1.0, rel=1e-12)
    assert setup["area_ft2"] == pytest.approx(AREA_FT2, rel=1e-12)
    assert setup["cd"] == pytest.approx(CD, rel=1e-12)
    assert setup["gravity_model"] == 1
    assert setup["integrators"] == [ADAMS_BASHFORTH_5] * 2
    # Same J2 gravitation as jaxaero at the release point (GM, a, J2 agree).
    gravitation = ja.WGS84().gravitation_e(jnp.asarray(setup["ecef_ft"]) * FT)
    assert setup["gravitation_fps2"] == pytest.approx(
        float(jnp.linalg.norm(gravitation)) / FT, rel=1e-9
    )
    # Wind properties are the velocity of the air (not where it blows from): at rest
    # relative to the Earth, the air-relative velocity is minus the wind.
    np.testing.assert_allclose(setup["aero_uvw_fps"], -np.asarray(setup["wind0_fps"]), atol=1e-9)
    assert setup["vtrue0_fps"] == pytest.approx(np.linalg.norm(setup["wind0_fps"]), rel=1e-12)
    np.testing.assert_allclose(setup["ic_wind_fps"][:2], setup["wind0_fps"][:2], atol=1e-6)
    assert setup["ic_wind_fps"][2] == 0.0
    assert 15.0 < setup["vtrue0_fps"] < 60.0
    # JSBSim's local NED (of v-north/east/down and of the wind) is the geodetic one: its
    # ECEF velocity rotated with the geodetic latitude gives the same components (with the
    # geocentric latitude they would differ by up to 3 ft/s at 35°).
    v_ned = np.stack([jsb["vn"], jsb["ve"], jsb["vd"]], -1)
    np.testing.assert_allclose(jsb["v_from_ecef"], v_ned, rtol=0, atol=1e-6)
    # The sphere stays in the troposphere (JSBSimTroposphere's domain) and falls ~14 000 ft.
    assert 30000.0 > jsb["h"][0] > jsb["h"][-1] > 15000.0
    assert jsb["t"][-1] == pytest.approx(T_FINAL, abs=1e-9)


def test_jaxaero_matches_jsbsim(drop):
    """The issue's acceptance test: ≤ 0.05 ft in altitude, ≤ 0.005 ft/s in velocity."""
    d = differences(drop["jsbsim"], drop["jaxaero"])
    assert np.max(np.abs(d["altitude"])) < TOL_ALTITUDE_FT
    assert np.max(np.abs(d["north"])) < TOL_POSITION_FT
    assert np.max(np.abs(d["east"])) < TOL_POSITION_FT
    assert np.max(np.abs(d["velocity"])) < TOL_VELOCITY_FPS
    assert np.max(np.abs(d["airspeed"])) < TOL_AIRSPEED_FPS


@pytest.mark.slow
def test_residual_is_jsbsim_atmosphere(drop):
    """The remaining difference is JSBSim's US76, not the dynamics."""
    jsb = drop["jsbsim"]
    lat0 = jnp.asarray(drop["setup"]["start"][0])
    rho_si = jsb["rho"] * SLUG / FT**3
    # JSBSim's h-sl is measured along the geocentric radius (0.08-0.15 ft above geodetic at 35°).
    offset = jax.vmap(jsbsim_h_sl_minus_geodetic)(jsb["lat"], jsb["h"] * FT)
    np.testing.assert_allclose(jsb["h_sl"] - jsb["h"], np.asarray(offset) / FT, rtol=0, atol=1e-7)
    # JSBSim runs US76: at its own h-sl, jaxaero's density agrees to its rounded constants
    # (+4.6e-6 … +6.7e-6 between 30 000 and 16 000 ft) ...
    us76 = jax.vmap(lambda z: ja.US76()(z).density)(jsb["h_sl"] * FT)
    assert np.max(np.abs(rho_si / np.asarray(us76) - 1.0)) < 1e-5
    # ... and JSBSimTroposphere reproduces its density along the whole flight.
    atmosphere = JSBSimTroposphere(latitude=lat0)
    same = jax.vmap(lambda z: atmosphere(z).density)(jsb["h"] * FT)
    assert np.max(np.abs(rho_si / np.asarray(same) - 1.0)) < 1e-8
    # With that atmosphere the two simulations agree to JSBSim's integration error.
    d = differences(jsb, fly_jaxaero(drop["setup"]["start"], jsb["t"], atmosphere))
    for name in ("altitude", "north", "east"):
        assert np.max(np.abs(d[name])) < TOL_SAME_ATMOSPHERE_FT, name
    for name in ("velocity", "airspeed"):
        assert np.max(np.abs(d[name])) < TOL_SAME_ATMOSPHERE_FPS, name
