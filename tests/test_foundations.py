"""Frames, atmosphere and earth models (DESIGN.md §8 rung 1 and §6)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero import _frames as fr

RNG = np.random.default_rng(0)


def random_unit_quaternions(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


# --- frames -----------------------------------------------------------------------------


def test_quaternion_dcm_round_trip_and_product():
    for p, q in zip(random_unit_quaternions(20), random_unit_quaternions(20), strict=True):
        p, q = jnp.asarray(p), jnp.asarray(q)
        m = fr.dcm_from_quat(q)
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(np.linalg.det(m), 1.0, atol=1e-14)
        q_back = fr.quat_from_dcm(m)
        # q and -q are the same rotation; quat_from_dcm returns q0 >= 0.
        np.testing.assert_allclose(q_back, np.sign(q[0]) * q, atol=1e-13)
        # Composition: M(p ⊗ q) = M(p) M(q) (frames chained a -> b -> c).
        np.testing.assert_allclose(
            fr.dcm_from_quat(fr.quat_mul(p, q)), fr.dcm_from_quat(p) @ m, atol=1e-14
        )


def test_elementary_rotations_match_textbook_dcms():
    a = 0.3
    c, s = np.cos(a), np.sin(a)
    np.testing.assert_allclose(fr.dcm_from_quat(fr.quat_z(a)), [[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(fr.dcm_from_quat(fr.quat_y(a)), [[c, 0, s], [0, 1, 0], [-s, 0, c]])
    np.testing.assert_allclose(fr.dcm_from_quat(fr.quat_x(a)), [[1, 0, 0], [0, c, -s], [0, s, c]])


def test_euler_round_trip():
    for yaw, pitch, roll in RNG.uniform([-3, -1.5, -3], [3, 1.5, 3], size=(20, 3)):
        q = fr.quat_from_aero_angles(yaw, pitch, roll)
        np.testing.assert_allclose(fr.euler_from_quat(q), [yaw, pitch, roll], atol=1e-12)


def test_xi_omega_equals_quaternion_product():
    """½ Ξ(q) ω == ½ q ⊗ (0, ω) (DESIGN rung 1), and the norm term vanishes at |q| = 1."""
    for q in random_unit_quaternions(10):
        w = jnp.asarray(RNG.normal(size=3))
        q = jnp.asarray(q)
        expected = 0.5 * fr.quat_mul(q, jnp.concatenate([jnp.zeros(1), w]))
        np.testing.assert_allclose(fr.quat_derivative(q, w, gain=5.0), expected, atol=1e-14)


def test_dcm_b_abar_is_the_alpha_beta_rotation():
    alpha, beta = 0.2, -0.15
    q_abar_b = fr.quat_mul(fr.quat_z(-beta), fr.quat_y(alpha))
    np.testing.assert_allclose(fr.dcm_b_abar(alpha, beta), fr.dcm_from_quat(q_abar_b).T, atol=1e-15)
    v = fr.dcm_b_abar(alpha, beta) @ jnp.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(
        v, [np.cos(alpha) * np.cos(beta), np.sin(beta), np.sin(alpha) * np.cos(beta)], atol=1e-15
    )


# --- atmosphere -------------------------------------------------------------------------

# U.S. Standard Atmosphere 1976, Table 1 (layer bases, geopotential altitude) and Table I
# (geometric 10 km). Tolerances are the printed precision of the tables.
US76_TABLE = [
    # geopotential H (m), T (K), p (Pa)
    (0.0, 288.15, 101325.0),
    (11000.0, 216.65, 22632.06),
    (20000.0, 216.65, 5474.889),
    (32000.0, 228.65, 868.0187),
    (47000.0, 270.65, 110.9063),
]


@pytest.mark.parametrize("h_geopotential, temperature, pressure", US76_TABLE)
def test_us76_layer_bases(h_geopotential, temperature, pressure):
    r0 = 6356766.0
    z = r0 * h_geopotential / (r0 - h_geopotential)
    air = ja.US76()(z)
    np.testing.assert_allclose(air.temperature, temperature, rtol=1e-6)
    np.testing.assert_allclose(air.pressure, pressure, rtol=2e-6)


def test_us76_sea_level_and_10km():
    sl = ja.US76()(0.0)
    np.testing.assert_allclose(sl.density, 1.2250, rtol=1e-4)
    np.testing.assert_allclose(sl.speed_of_sound, 340.294, rtol=1e-5)
    air = ja.US76()(10000.0)  # geometric
    np.testing.assert_allclose(air.temperature, 223.252, rtol=1e-5)
    np.testing.assert_allclose(air.pressure, 26499.9, rtol=1e-5)
    np.testing.assert_allclose(air.density, 0.413510, rtol=1e-5)


def test_us76_differentiable_and_vmappable():
    h = jnp.linspace(0.0, 45000.0, 7) + 123.0  # away from layer boundaries
    rho = jax.vmap(lambda z: ja.US76()(z).density)(h)
    drho = jax.vmap(jax.grad(lambda z: ja.US76()(z).density))(h)
    fd = jax.vmap(lambda z: ja.US76()(z).density)(h + 0.5) - jax.vmap(
        lambda z: ja.US76()(z).density
    )(h - 0.5)
    np.testing.assert_allclose(drho, fd, rtol=1e-6)
    assert np.all(np.diff(rho) < 0)


# --- earth ------------------------------------------------------------------------------


def test_wgs84_geodetic_ecef_round_trip():
    earth = ja.WGS84()
    for lat, lon, h in RNG.uniform([-1.5, -3.1, -500.0], [1.5, 3.1, 40000.0], size=(20, 3)):
        r = earth.ecef(lat, lon, h)
        np.testing.assert_allclose(earth.geodetic_from_ecef(r), [lat, lon, h], atol=1e-9)


def test_wgs84_navigation_frame_round_trip():
    earth = ja.WGS84(origin_latitude=0.6, origin_longitude=-1.2)
    r_n = jnp.array([12000.0, -5000.0, -9000.0])
    position = earth.position_from_n(r_n)
    np.testing.assert_allclose(earth.position_n(position), r_n, atol=1e-7)
    origin = earth.position_from_geodetic(0.6, -1.2, 0.0)
    np.testing.assert_allclose(earth.position_n(origin), 0.0, atol=1e-7)
    np.testing.assert_allclose(earth.dcm_o_n(origin), np.eye(3), atol=1e-15)


def test_wgs84_gravity_matches_normal_gravity():
    """J2 gravitation + centrifugal vs WGS-84 normal gravity (Somigliana, NIMA TR8350.2).

    Normal gravity is the field of the level ellipsoid, with all zonal terms; the J2
    truncation leaves J4 ≈ −2.4e-6, which is worth about 1.2e-4 m/s² at the poles and a
    few 1e-5 at the equator: hence the tolerances.
    """
    earth = ja.WGS84()
    g_eq = earth.gravity_o(earth.position_from_geodetic(0.0, 0.0, 0.0))
    g_pole = earth.gravity_o(earth.position_from_geodetic(np.pi / 2 - 1e-9, 0.0, 0.0))
    np.testing.assert_allclose(g_eq, [0.0, 0.0, 9.7803253359], atol=5e-5)
    np.testing.assert_allclose(g_pole[2], 9.8321849378, atol=2e-4)
    # Normal gravity is normal to the ellipsoid: no north component at 45°, to J2 accuracy.
    g45 = earth.gravity_o(earth.position_from_geodetic(np.pi / 4, 0.3, 0.0))
    assert abs(g45[0]) < 1e-4 and abs(g45[1]) < 1e-12


def test_wgs84_rates_are_the_derivatives_of_the_frame():
    """Position rate and transport rate against finite differences of ECEF position and M_EO."""
    earth = ja.WGS84()
    position = earth.position_from_geodetic(0.7, 0.2, 3000.0)
    v_o = jnp.array([80.0, -40.0, 10.0])
    dt = 1e-3
    p_dot = earth.position_derivative(position, v_o)

    def frame(p):
        lat, lon, h = earth.geodetic(p)
        return earth.ecef(lat, lon, h), ja.earth.dcm_e_o(lat, lon)

    (r1, m1), (r0, m0) = frame(position + dt * p_dot), frame(position - dt * p_dot)
    r_dot = (r1 - r0) / (2 * dt)
    np.testing.assert_allclose(r_dot, frame(position)[1] @ v_o, rtol=1e-6)
    # dM_EO/dt = M_EO [ω^EO ×]
    m_dot = (m1 - m0) / (2 * dt)
    w = earth.transport_rate_o(position, v_o)
    np.testing.assert_allclose(m_dot, frame(position)[1] @ fr.skew(w), atol=1e-11)


def test_flat_earth_reports_offset_latitude_longitude():
    earth = ja.FlatEarth(origin_latitude=0.5, origin_longitude=0.1)
    lat, lon, h = earth.geodetic(jnp.array([1000.0, 2000.0, -300.0]))
    m, n = ja.WGS84().radii(0.5)
    np.testing.assert_allclose(
        [lat, lon, h], [0.5 + 1000 / m, 0.1 + 2000 / (n * np.cos(0.5)), 300.0]
    )


def test_bad_earth_parameters():
    with pytest.raises(ValueError, match="gravity"):
        ja.FlatEarth(gravity=-9.8)
    with pytest.raises(ValueError, match="flattening"):
        ja.WGS84(flattening=1.5)
