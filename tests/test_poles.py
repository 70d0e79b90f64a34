"""Flight over a pole and across the date line (issue 14 item 3): the WGS-84 position state
is the ECEF position, so nothing is singular there.

On a non-rotating sphere with point-mass gravitation a flight along any great circle is
the same flight; so a straight, wings-level flight that passes 1 km from the North Pole
must reproduce, sample for sample, the same flight along the equator (model A vs model
B, to integration tolerance), stay in its great-circle plane and come out on the other
side heading south. The date-line flight is the equatorial flight shifted to longitude
180°: the same altitudes and speeds. (Exactly over a pole the *attitude* relative to
local NED is singular, as NED itself is: the aerodynamic quaternion is kept relative to
it; the position state is not.)
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

DEG = np.pi / 180.0
SPHERE = dict(radius=6371000.0, gm=3.986004418e14)  # not rotating


@pytest.mark.slow
def test_past_the_pole_equals_along_the_equator():
    aircraft = ja.aircraft.aerobatic()
    ts = jnp.linspace(0.0, 140.0, 15)
    tight = dict(rtol=1e-10, atol=1e-10)
    runs = {}
    inputs = None
    for name, lat0, lon0, course in (
        ("equator", 0.0, 0.0, np.pi / 2),  # heading east along the equator
        ("pole", 89.9 * DEG, 0.0, 5.0 * DEG),  # 11 km short of the pole, 5° right of north
        ("date line", 0.0, 179.99 * DEG, np.pi / 2),  # heading east across 180°
    ):
        # Origins as arrays (pytree leaves): one compiled flight serves all three.
        origin = dict(origin_latitude=jnp.asarray(lat0), origin_longitude=jnp.asarray(lon0))
        model = ja.PointMassQuaternion(aircraft, earth=ja.spherical_earth(**SPHERE, **origin))
        if inputs is None:  # trimmed on the equator, where that is a great circle; the
            inputs = ja.trim(model, airspeed=90.0, altitude=1000.0, course=course).inputs
        # same inputs, wings level, fly the same great circle anywhere (a trim at constant
        # course near the pole would fly a rhumb line instead).
        y0 = model.initial_state(altitude=1000.0, airspeed=90.0, course=course)
        runs[name] = ja.simulate(model, y0, t1=140.0, ts=ts, controls=inputs, **tight)
    pole, equator, date_line = runs["pole"], runs["equator"], runs["date line"]
    r = np.asarray(pole.position_ecef)
    assert bool(pole.success) and np.all(np.isfinite(r))
    lat = np.asarray(pole.latitude) / DEG
    assert lat.max() > 89.99 and lat[-1] < lat.max()  # went past, 1.0 km from the pole
    assert np.cos(pole.longitude[-1]) < -0.5  # on the far side now (longitude 142°)
    assert np.cos(pole.course[-1]) < -0.5  # southbound now (course 142°)
    normal = np.cross(r[0], r[1])
    normal /= np.linalg.norm(normal)
    np.testing.assert_allclose(r @ normal, 0.0, atol=1e-6)  # one great-circle plane, m
    for other in (equator, date_line):
        q = np.asarray(other.position_ecef)
        np.testing.assert_allclose(pole.altitude, other.altitude, atol=1e-6)
        np.testing.assert_allclose(pole.airspeed, other.airspeed, atol=1e-7)
        np.testing.assert_allclose(
            np.linalg.norm(r - r[0], axis=1), np.linalg.norm(q - q[0], axis=1), atol=1e-5
        )
    assert np.ptp(np.cos(np.asarray(date_line.longitude))) < 1e-4  # stayed at ~180°
    assert np.sin(date_line.longitude[-1]) < 0 < np.sin(date_line.longitude[0])  # crossed it
