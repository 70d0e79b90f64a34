"""NESC cases 15 and 16 (no reference data here): the DAVE-ML F-16 flown by NASA's F16_gnc
guidance round the North Pole (89.95°N) and round 0°N 180°, checked by what must hold.

- Twins. WGS-84 (J2, rotation, ellipsoid) and the US 1976 atmosphere are symmetric about
  the Earth's axis, so a flight started 180° of longitude further on is the same flight
  turned 180° about z: the polar circle from 135°E (its guidance reads no longitude)
  and the date-line circle moved to 0°N 0°E (its guidance fed the turned position's
  longitude). Each twin crosses a meridian where longitude wraps (±180°) while the other
  does not. On a non-rotating sphere with point-mass gravitation any rotation is a
  symmetry: the polar flight equals its twin circling 0°N 0°E, where the local NED frame
  barely turns (near the pole it turns 1.8°/s about the vertical), its guidance fed the
  latitude and yaw it would have in the turned frame.
- The circle: the navigator's offset (its own measure of the distance from the 3-nmi
  circle) stays small and steady once captured; altitude and airspeed are held.
- Continuity: ECEF position and the Euler angles have no jump where longitude wraps.

The initial condition is the law's own design point (F16_gnc's ``trimmedAlpha``,
``throttleTrim``, ``longStkTrim``; level, wings level, rates relative to the Earth zero)
at the case's start, altitude and speed: no trim, so that one compiled flight serves all
six. The full 180-s cases, from a trim, are flown by ``benchmarks/nesc.py --case 15
--case 16``. The F-16 files stay in ``../shared/nesc``; without them these tests skip.
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.earth import dcm_e_o

FT, DEG = 0.3048, math.pi / 180.0
ALTITUDE, SPEED = 10000.0 * FT, 563.643 * FT  # the cases' start: 10 000 ft, 563.643 ft/s
T1 = 60.0  # s: the polar twin crosses 180° at 25 s, the date-line circle at 51 s
TOL = dict(rtol=1e-9, atol=1e-9)
ROT_Z = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])  # 180° about z
# The pole to 0°N 0°E: 90° about y (z -> x, x -> -z); 89.95°N 0°E goes to 0.05°S 0°E.
ROT_Y = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
pytestmark = pytest.mark.slow  # one module fixture: six 60-s flights, one compiled program


class TurnedGuidance(ja.controls.AbstractControls):
    """F16_gnc fed, where ``turned`` is 1, the latitude, longitude and yaw of the flight
    turned by ``rotation`` (``r' = rotation @ r_E``; yaw: the azimuth of the body's x axis
    in the turned local NED frame); where 0, what ``from_daveml`` feeds."""

    gnc: eqx.Module
    rotation: jnp.ndarray
    turned: jnp.ndarray

    def __call__(self, t, state):
        inputs = self.gnc.law_inputs(t, state)
        earth = self.gnc.model.earth
        r_e = earth.position_e(state.position)
        lat, lon, _ = earth.geodetic(r_e)
        x_b = self.rotation @ dcm_e_o(lat, lon) @ state.dcm_o_b[:, 0]
        lat_t, lon_t, _ = earth.geodetic(self.rotation @ r_e)
        m_e_o = dcm_e_o(lat_t, lon_t)
        yaw_t = jnp.arctan2(x_b @ m_e_o[:, 1], x_b @ m_e_o[:, 0])
        for var_id, value in (("ownshipN_deg", lat_t), ("ownshipE_deg", lon_t), ("psi", yaw_t)):
            inputs[var_id] = jnp.where(self.turned > 0.5, value / DEG, inputs[var_id])
        return self.gnc.inputs_from(inputs)


def earth(latitude, longitude, sphere=False):
    """WGS-84, or the non-rotating sphere of radius a with GM/r² gravitation, with every
    constant an array (pytree leaves: all the flights are one compiled program)."""
    c = ja.earth
    consts = (c.WGS84_SEMI_MAJOR_AXIS, 0.0, 0.0, c.WGS84_GM, 0.0) if sphere else (
        c.WGS84_SEMI_MAJOR_AXIS, c.WGS84_FLATTENING, c.WGS84_ROTATION_RATE, c.WGS84_GM,
        c.WGS84_J2)  # fmt: skip
    names = ("semi_major_axis", "flattening", "rotation_rate", "gm", "j2")
    return ja.WGS84(origin_latitude=jnp.asarray(latitude), origin_longitude=jnp.asarray(longitude),
                    **{k: jnp.asarray(v) for k, v in zip(names, consts, strict=True)})  # fmt: skip


@pytest.fixture(scope="module")
def flights(shared_dir):
    path = None if shared_dir is None else shared_dir / "nesc/models/F16_package/F16_S119_source"
    if path is None or not path.is_dir():
        pytest.skip("../shared/nesc not present (fresh clone)")
    craft = ja.aircraft.from_daveml(aero=path / "F16_aero.dml", propulsion=path / "F16_prop.dml",
                                    inertia=path / "F16_inertia.dml",
                                    inertia_inputs={"CG_PCT_MAC": 25.0})  # fmt: skip
    gnc = ja.daveml.load(path / "F16_gnc.dml")
    alpha = float(gnc.constants["trimmedAlpha"]) * DEG  # deg in the file
    throttle = float(gnc.defaults["throttleTrim"])
    keas = float(gnc.constants["trimmedKEAS"])  # the law's design equivalent airspeed, kt
    ts = jnp.linspace(0.0, T1, int(T1 / 0.25) + 1)
    flown = {}
    # name: (latitude, longitude, course (deg), sphere, circlePoleSW, rotation, turned)
    for name, (lat, lon, course, sphere, pole, rotation, turned) in {
        "15": (89.95, -45.0, 90.0, False, 1.0, np.eye(3), 0.0),
        "15 from 135E": (89.95, 135.0, 90.0, False, 1.0, np.eye(3), 0.0),
        "16": (0.0, -179.95, 0.0, False, 0.0, np.eye(3), 0.0),
        "16 at 0N 0E": (0.0, 0.05, 0.0, False, 0.0, ROT_Z, 1.0),
        "15 sphere": (89.95, 0.0, 90.0, True, 1.0, np.eye(3), 0.0),
        "15 sphere at 0N 0E": (-0.05, 0.0, 90.0, True, 1.0, ROT_Y.T, 1.0),
    }.items():
        model = ja.SixDofSequential(craft, earth=earth(lat * DEG, lon * DEG, sphere))
        y0 = model.initial_state(altitude=ALTITUDE, airspeed=SPEED, course=course * DEG,
                                 alpha=alpha, body_rates=(0.0, 0.0, 0.0),
                                 throttle=throttle)  # fmt: skip
        commands = dict(throttle=0.0, longStk=0.0, latStk=0.0, pedal=0.0, sasOn=1.0, apOn=1.0,
                        circlePoleSW=pole, keasCmd=keas, altCmd=ALTITUDE / FT)  # fmt: skip
        law = ja.controls.from_daveml(gnc, model, commands=commands)
        controls = TurnedGuidance(law, jnp.asarray(rotation), jnp.asarray(turned))
        tr = ja.simulate(model, y0, t1=T1, ts=ts, controls=controls, max_steps=100_000, **TOL)
        assert bool(tr.success), name
        flown[name] = tr
    return flown


def arrays(tr):
    return dict(r=np.asarray(tr.position_ecef), lat=np.asarray(tr.latitude) / DEG,
                lon=np.asarray(tr.longitude) / DEG, h=np.asarray(tr.altitude),
                v=np.asarray(tr.airspeed), euler=np.asarray(tr.euler) / DEG,
                rates=np.asarray(tr.body_rates), t=np.asarray(tr.ts))  # fmt: skip


def wrapped(d):
    return (d + 180.0) % 360.0 - 180.0


def law_offset(name, lat, lon):
    """The lateral offset from the circle (m, + outside) as F16_gnc's navigator computes it
    (60 nmi per degree; 15: from the pole, 16: from 0°N 180°), for a flight's latitude and
    longitude (deg)."""
    deg_ft, radius = 60.0 * 6076.12, 3.0 * 6076.12
    if name.startswith("15"):
        return (deg_ft * (90.0 - lat) - radius) * FT
    east = np.where(lon > 0.0, lon - 180.0, lon + 180.0)
    return (np.hypot(deg_ft * lat, deg_ft * east * np.cos(lat * DEG)) - radius) * FT


@pytest.mark.parametrize("name, twin", [("15", "15 from 135E"), ("16", "16 at 0N 0E")])
def test_the_flight_turned_180_degrees_about_the_axis_is_the_same(flights, name, twin):
    """Each pair: one crosses ±180° of longitude, the other does not; the flights agree,
    position turned by 180° about z. Both take the same steps, so they differ by rounding
    only (measured: 3e-8 m, 1e-8 m altitude, 3e-8° Euler, 3e-8 rad/s), not by the
    truncation error (rtol |r| ≈ 6 mm); bounds 1e-5 m, 1e-6 m/s, 1e-6°, 1e-6 rad/s."""
    a, b = arrays(flights[name]), arrays(flights[twin])
    wraps = [int(np.sum(np.abs(np.diff(x["lon"])) > 180.0)) for x in (a, b)]
    assert sorted(wraps) == [0, 1], wraps  # exactly one of the two crosses the date line
    np.testing.assert_allclose(b["r"], a["r"] @ ROT_Z.T, rtol=0, atol=1e-5)
    np.testing.assert_allclose(b["h"], a["h"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b["v"], a["v"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(wrapped(b["euler"] - a["euler"]), 0.0, atol=1e-6)
    np.testing.assert_allclose(b["rates"], a["rates"], rtol=0, atol=1e-6)


def test_past_the_pole_equals_its_twin_at_the_equator(flights):
    """Non-rotating sphere: the polar circle (local NED turning 1.8°/s about the vertical)
    equals its twin round 0°N 0°E (NED almost fixed), turned by 90° about y: positions,
    altitude, airspeed, pitch and roll (relative to the local vertical, which the turn
    maps) and the body rates (body axes), to rounding as above (measured 2e-8 m, 1e-8°,
    3e-8 rad/s). The yaw angles differ: each is measured from its own north."""
    a, b = arrays(flights["15 sphere"]), arrays(flights["15 sphere at 0N 0E"])
    assert np.ptp(np.unwrap(a["lon"], period=360.0)) > 60.0  # swept 70° of longitude
    assert np.ptp(b["lon"]) < 0.2 and np.abs(b["lat"]).max() < 0.1  # stayed near 0°N 0°E
    np.testing.assert_allclose(b["r"], a["r"] @ ROT_Y.T, rtol=0, atol=1e-5)
    np.testing.assert_allclose(b["h"], a["h"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(b["v"], a["v"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(wrapped(b["euler"] - a["euler"])[:, 1:], 0.0, atol=1e-6)
    np.testing.assert_allclose(b["rates"], a["rates"], rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", ["15", "16"])
def test_the_guidance_captures_and_holds_its_circle(flights, name):
    """The navigator's offset from its 3-nmi circle stays within 0 … 200 m outside once
    captured (after 20 s), altitude within 5 m of 10 000 ft, airspeed within 1 m/s of the
    start, bank within the law's 30° limit (0.5° allowed for the LQR's overshoot).

    Why outside: the navigator has no integral action. The steady circle needs a bank of
    about 28° (tan φ = V²/(gR)), so the track error must be 2.8° (bank command −10 χ_err),
    and the law's track estimate ψ + β reads α sin φ ≈ 1.2° left of the true track; the
    course correction −0.01°/ft · offset makes up the rest: 400 ft ≈ 125 m outside.
    Measured over 60 s: 133 … 164 m (still settling; ~131 m at 180 s in the runner),
    altitude range 1.7 m, airspeed 171.80 … 172.28 m/s, bank −30.0 … −26.8°. Polar: the
    course stays east, the Euler yaw (from local north) within 3° of 90° (89.0 measured).
    """
    x = arrays(flights[name])
    offset = law_offset(name, x["lat"], x["lon"])
    late = x["t"] >= 20.0
    assert np.all((offset[late] > 0.0) & (offset[late] < 200.0)), offset[late]
    assert np.abs(offset).max() < 200.0
    assert np.abs(x["h"] - ALTITUDE).max() < 5.0
    assert np.abs(x["v"] - SPEED).max() < 1.0
    assert np.abs(x["euler"][:, 2]).max() < 30.5
    assert np.all((x["euler"][late, 2] < -25.0) & (x["euler"][late, 2] > -30.5))
    if name == "15":
        assert np.abs(x["euler"][late, 0] - 90.0).max() < 3.0
        # the latitude the navigator holds: within 0.002° (200 m) of 89.95°N
        assert np.all((x["lat"][late] < 89.95) & (x["lat"][late] > 89.948))


@pytest.mark.parametrize("name", ["15", "15 from 135E", "16"])
def test_no_jump_where_longitude_wraps(flights, name):
    """Second differences over the 0.25-s samples: ECEF position below 10 m/s² (measured
    5.6: the circle's V²/R = 5.3 m/s²; a 1-m jump would read 16), the Euler angles
    (unwrapped) below 10°/s² (measured 4.9, the roll-in; a 1° jump would read 16)."""
    x = arrays(flights[name])
    dt = np.diff(x["t"])[0]
    d2r = np.linalg.norm(x["r"][2:] - 2.0 * x["r"][1:-1] + x["r"][:-2], axis=1) / dt**2
    e = np.unwrap(x["euler"], period=360.0, axis=0)
    d2e = np.abs(e[2:] - 2.0 * e[1:-1] + e[:-2]).max(1) / dt**2
    assert d2r.max() < 10.0 and d2e.max() < 10.0, (d2r.max(), d2e.max())
