"""jaxaero.wind.kinematics: gradient, total derivative and rotation along a path (DESIGN §3)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja


def field():
    return (
        ja.wind.LinearShear(wind_at_reference=(2.0, -3.0, 0.2), gradient=(0.01, -0.02, 0.001))
        + ja.wind.Downburst(center_ne=(300.0, -100.0), max_outflow=12.0, radius=500.0)
        + ja.wind.DiscreteGust(amplitude=(1.0, 2.0, -1.5), start_time=0.5, duration=3.0)
    )


@pytest.mark.parametrize(
    "earth", [None, ja.WGS84(origin_latitude=0.9, origin_longitude=0.2)], ids=["flat", "wgs84"]
)
def test_jvp_and_jacfwd_total_derivatives_agree(earth):
    r = jnp.array([120.0, 40.0, -300.0])
    v = jnp.array([60.0, -20.0, 5.0])
    full = ja.wind.kinematics(field(), r, 1.2, v, earth=earth)
    fast = ja.wind.kinematics(field(), r, 1.2, v, earth=earth, gradient=False)
    np.testing.assert_allclose(full.derivative_o, fast.derivative_o, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(full.wind_o, fast.wind_o, rtol=1e-14)
    assert fast.gradient_n is None and full.gradient_n.shape == (3, 3)


def test_round_earth_derivative_is_the_rate_of_local_components():
    """(dV_W/dt)^O_O from the formula with the transport-rate term equals the time
    derivative, along the path, of the local-NED components M_ON(p(t)) V_W,N(r_N(p(t)), t)
    taken by jax.jvp through the earth's geometry (independent of that term)."""
    earth = ja.WGS84(origin_latitude=0.9, origin_longitude=0.2)
    wind = field()
    position = earth.position_from_n(jnp.array([2000.0, -1500.0, -800.0]))
    v_o = jnp.array([70.0, 45.0, -8.0])
    t0 = 1.7

    def local_components(tau):
        p = position + tau * earth.position_derivative(position, v_o)
        return earth.dcm_o_n(p) @ wind(earth.position_n(p), t0 + tau)

    _, rate = jax.jvp(local_components, (0.0,), (1.0,))
    k = ja.wind.kinematics(wind, earth.position_n(position), t0, v_o, earth=earth)
    np.testing.assert_allclose(k.derivative_o, rate, rtol=1e-9, atol=1e-12)
    # The transport-rate term matters at this accuracy: without it the two differ.
    assert (
        np.abs(
            np.asarray(
                k.derivative_o - rate + jnp.cross(earth.transport_rate_o(position, v_o), k.wind_o)
            )
        ).max()
        > 1e-7
    )


def test_rotation_of_solid_body_vortex():
    omega = 0.05
    vortex = ja.wind.Function(lambda r, t, w: w * jnp.stack([-r[1], r[0], 0.0 * r[2]]), omega)
    k = ja.wind.kinematics(vortex, jnp.array([30.0, -70.0, -100.0]), 0.0, jnp.zeros(3))
    np.testing.assert_allclose(k.rotation_n, [0.0, 0.0, omega], atol=1e-15)
    np.testing.assert_allclose(k.gradient_n, [[0, -omega, 0], [omega, 0, 0], [0, 0, 0]], atol=1e-15)


def test_kinematics_rejects_batches():
    with pytest.raises(ValueError, match="one point"):
        ja.wind.kinematics(field(), jnp.zeros((4, 3)), 0.0, jnp.zeros((4, 3)))
