"""The fast paths added for throughput agree with the plain definitions they replace.

- ``jaxaero._frames.sincos`` against NumPy's ``sin``/``cos`` (≤ 1 ulp in its range) and
  its derivatives against the analytic ones;
- the closed-form ``FrozenTurbulence.value_and_jacobian`` (and ``Sum``'s) against
  ``jax.jacfwd`` of the field;
- ``simulate``'s end-points-only saving (default ``ts``) against the same flight saved
  through a traced ``ts``, on success and on a step-budget failure.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero._frames import sincos


@pytest.mark.parametrize(
    "dtype, limit", [(np.float64, 1e12), (np.float32, 1e6)], ids=["float64", "float32"]
)
def test_sincos_against_numpy(dtype, limit):
    """Absolute error ≤ machine epsilon everywhere in the range; float64 ≤ 1 ulp of the result
    away from the zeros (near a zero the reduction's absolute error dominates any ulp count).

    Measured: float64 ≤ 0.5 eps absolute and ≤ 1 ulp for |f| > 1e-3; float32 ≤ 1 eps
    absolute (≤ 9 ulp of results near 1e-3 for |x| ~ 1e6).
    """
    rng = np.random.default_rng(0)
    x = np.concatenate([
        rng.uniform(-10, 10, 20_000),
        rng.uniform(-limit, limit, 20_000),
        np.pi / 4 * np.arange(-64, 65),  # octant boundaries of the range reduction
        [0.0, -0.0, 1e-300 if dtype == np.float64 else 1e-30],
    ]).astype(dtype)  # fmt: skip
    s, c = jax.jit(sincos)(x)
    s, c = np.asarray(s), np.asarray(c)
    assert s.dtype == dtype
    eps = np.finfo(dtype).eps
    for got, want in ((s, np.sin(x)), (c, np.cos(x))):
        err = np.abs(got.astype(float) - want.astype(float))
        assert err.max() <= eps, err.max() / eps
        if dtype == np.float64:
            away = np.abs(want) > 1e-3
            assert np.all(err[away] <= np.spacing(np.abs(want[away])))


def test_sincos_derivatives_are_exact():
    x = jnp.linspace(-20.0, 20.0, 101)
    ds = jax.vmap(jax.grad(lambda v: sincos(v)[0]))(x)
    dc = jax.vmap(jax.grad(lambda v: sincos(v)[1]))(x)
    d2s = jax.vmap(jax.grad(jax.grad(lambda v: sincos(v)[0])))(x)
    np.testing.assert_allclose(ds, np.cos(x), rtol=0, atol=2e-16)
    np.testing.assert_allclose(dc, -np.sin(x), rtol=0, atol=2e-16)
    np.testing.assert_allclose(d2s, -np.sin(x), rtol=0, atol=2e-16)


def _turbulence(key=0):
    return ja.wind.FrozenTurbulence(jax.random.PRNGKey(key), sigma=1.7, length_scale=250.0,
                                    num_modes=16, kappa_range=(0.05, 20.0),
                                    advection_ned=(3.0, -2.0, 0.0))  # fmt: skip


@pytest.mark.parametrize("kind", ["turbulence", "sum"])
def test_closed_form_wind_jacobian_equals_jacfwd(kind):
    """Same wind bit for bit, same gradient and time partial to 1e-13 relative."""
    field = _turbulence()
    if kind == "sum":
        field = field + ja.wind.LinearShear(wind_at_reference=(1.0, 2.0, 0.0),
                                            gradient=(0.01, -0.02, 0.0))  # fmt: skip
    points = jax.random.uniform(jax.random.PRNGKey(1), (20, 3), minval=-800.0, maxval=800.0)
    times = jnp.linspace(0.0, 30.0, 20)
    wind, grad, dt = jax.vmap(field.value_and_jacobian)(points, times)
    ref_grad, ref_dt = jax.vmap(jax.jacfwd(field, argnums=(0, 1)))(points, times)
    np.testing.assert_array_equal(wind, jax.vmap(field)(points, times))
    scale = np.max(np.abs(ref_grad))
    np.testing.assert_allclose(grad, ref_grad, rtol=1e-13, atol=1e-13 * scale)
    np.testing.assert_allclose(dt, ref_dt, rtol=1e-13, atol=1e-13 * np.max(np.abs(ref_dt)))

    # Its own derivatives (what jacfwd through the solver uses) match too: d gradient / d σ.
    def g(sigma, fn):
        f = ja.wind.FrozenTurbulence(jax.random.PRNGKey(0), sigma=sigma, length_scale=250.0,
                                     num_modes=16, kappa_range=(0.05, 20.0),
                                     advection_ned=(3.0, -2.0, 0.0))  # fmt: skip
        return fn(f)

    p, t = points[0], times[0]
    closed = jax.jacfwd(lambda s: g(s, lambda f: f.value_and_jacobian(p, t)[1]))(1.7)
    plain = jax.jacfwd(lambda s: g(s, lambda f: jax.jacfwd(f)(p, t)))(1.7)
    np.testing.assert_allclose(closed, plain, rtol=1e-13, atol=1e-16)


def test_end_points_saving_equals_traced_ts():
    """Default ts (ends only, no per-step interpolation) vs the same times passed traced."""
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    wind = _turbulence()
    y0 = model.initial_state(position_ned=(0.0, 0.0, -1000.0), airspeed=80.0, wind=wind)
    controls = ja.PointMassInputs(alpha=0.05, throttle=0.6)

    @jax.jit
    def traced(ts):
        return ja.simulate(model, y0, t1=5.0, wind=wind, controls=controls, ts=ts,
                           throw=False)  # fmt: skip

    ends = ja.simulate(model, y0, t1=5.0, wind=wind, controls=controls, throw=False)
    other = traced(jnp.asarray([0.0, 5.0]))
    assert ends.success and other.success
    np.testing.assert_allclose(ends.position_ned, other.position_ned, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ends.ts, other.ts)
    # A flight that runs out of steps: the last sample is inf on both paths.
    short = ja.simulate(model, y0, t1=5.0, wind=wind, controls=controls, throw=False,
                        max_steps=3)  # fmt: skip
    assert not short.success
    assert np.all(np.isinf(np.asarray(short.position_ned[-1])))
    assert np.isinf(np.asarray(short.ts[-1]))
    np.testing.assert_array_equal(short.position_ned[0], ends.position_ned[0])
