"""The fast paths added for throughput agree with the plain definitions they replace.

- ``jaxaero._frames.sincos`` against NumPy's ``sin``/``cos`` (≤ 1 ulp in its range) and
  its derivatives against the analytic ones;
- the closed-form ``FrozenTurbulence.value_and_jacobian`` and ``rate_and_rotation`` (and
  ``Sum``'s) against ``jax.jacfwd`` of the field;
- ``simulate``'s end-points-only saving (default ``ts``) against the same flight saved
  through a traced ``ts``, on success and on a step-budget failure;
- the written-out 3-vector products (``dot3``, ``matvec3``, …) against NumPy;
- ``FrozenTurbulence`` through ``prepared()`` (``FourierModes``) against the NumPy formula;
- ``UnrolledTsit5`` against ``diffrax.Tsit5`` (the same method, its stages written out).
"""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero import _frames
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
                                    advection_n=(3.0, -2.0, 0.0))  # fmt: skip


@pytest.mark.slow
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
                                     advection_n=(3.0, -2.0, 0.0))  # fmt: skip
        return fn(f)

    p, t = points[0], times[0]
    closed = jax.jacfwd(lambda s: g(s, lambda f: f.value_and_jacobian(p, t)[1]))(1.7)
    plain = jax.jacfwd(lambda s: g(s, lambda f: jax.jacfwd(f)(p, t)))(1.7)
    np.testing.assert_allclose(closed, plain, rtol=1e-13, atol=1e-16)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["turbulence", "prepared", "sum", "downburst"])
def test_rate_and_rotation_equals_jacfwd(kind):
    """``∂V/∂t + G v`` and ``½ curl V`` against ``jax.jacfwd`` of the field, and so are their
    derivatives with respect to the point (what reverse mode through the 6-DoF models uses).

    FourierModes evaluates both in closed form (different sums from the jacfwd's, so agreement
    to rounding, 1e-13 relative); the downburst takes the default (``value_and_jacobian``).
    """
    field = _turbulence()
    if kind == "prepared":
        field = field.prepared()
    elif kind == "sum":
        field = field + ja.wind.LinearShear(wind_at_reference=(1.0, 2.0, 0.0),
                                            gradient=(0.01, -0.02, 0.0))  # fmt: skip
    elif kind == "downburst":
        field = ja.wind.Downburst(center_ne=(100.0, -50.0), max_outflow=15.0, radius=600.0)
    points = jax.random.uniform(jax.random.PRNGKey(1), (20, 3), minval=-800.0, maxval=800.0)
    points = points.at[:, 2].set(-jnp.abs(points[:, 2]) - 50.0)
    times = jnp.linspace(0.0, 30.0, 20)
    velocities = jax.random.normal(jax.random.PRNGKey(2), (20, 3)) * jnp.array([150.0, 30.0, 20])

    def reference(p, t, v):
        gradient, partial_t = jax.jacfwd(field, argnums=(0, 1))(p, t)
        return partial_t + gradient @ v, ja.wind.half_curl(gradient)

    rate, rotation = jax.vmap(field.rate_and_rotation)(points, times, velocities)
    ref_rate, ref_rotation = jax.vmap(reference)(points, times, velocities)
    assert float(np.max(np.abs(ref_rotation))) > 1e-4  # the field does rotate here
    for got, want in ((rate, ref_rate), (rotation, ref_rotation)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13 * np.max(np.abs(want)))

    d_closed = jax.jacrev(lambda p: field.rate_and_rotation(p, times[0], velocities[0]))(points[0])
    d_plain = jax.jacfwd(lambda p: reference(p, times[0], velocities[0]))(points[0])
    for got, want in zip(d_closed, d_plain, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))


@pytest.mark.slow
def test_end_points_saving_equals_traced_ts():
    """Default ts (ends only, no per-step interpolation) vs the same times passed traced."""
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    wind = _turbulence()
    y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=80.0, wind=wind)
    controls = ja.PointMassInputs(alpha=0.05, throttle=0.6)

    @jax.jit
    def traced(ts):
        return ja.simulate(model, y0, t1=5.0, wind=wind, controls=controls, ts=ts,
                           throw=False)  # fmt: skip

    ends = ja.simulate(model, y0, t1=5.0, wind=wind, controls=controls, throw=False)
    other = traced(jnp.asarray([0.0, 5.0]))
    assert ends.success and other.success
    np.testing.assert_allclose(ends.position_n, other.position_n, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ends.ts, other.ts)
    # A flight that runs out of steps: the last sample is inf on both paths.
    short = ja.simulate(model, y0, t1=5.0, wind=wind, controls=controls, throw=False,
                        max_steps=3)  # fmt: skip
    assert not short.success
    assert np.all(np.isinf(np.asarray(short.position_n[-1])))
    assert np.isinf(np.asarray(short.ts[-1]))
    np.testing.assert_array_equal(short.position_n[0], ends.position_n[0])


def test_small_vector_products_equal_numpy():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 3))
    m, n = rng.normal(size=(2, 3, 3))
    cases = [
        (_frames.dot3(a, b), a @ b),
        (_frames.matvec3(m, a), m @ a),
        (_frames.rmatvec3(m, a), m.T @ a),
        (_frames.cross3(a, b), np.cross(a, b)),
        (_frames.norm3(a), np.linalg.norm(a)),
        (_frames.matmul3(m, n), m @ n),
        (_frames.matmul3_nt(m, n), m @ n.T),
    ]
    for got, want in cases:
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15)


def test_turbulence_modes_against_numpy_formula():
    """``FrozenTurbulence`` (evaluated through ``prepared()``, a ``FourierModes``) against the
    defining sum σ Σ α_n ê_n cos((κ_n/L) k̂_n·(r − U t) + φ_n) in NumPy from the raw leaves,
    and its derivatives with respect to σ and L against central differences."""
    field = _turbulence()
    assert isinstance(field.prepared(), ja.wind.FourierModes)
    sum_field = field + ja.wind.LinearShear(wind_at_reference=(1.0, 2.0, 0.0),
                                            gradient=(0.01, -0.02, 0.0))  # fmt: skip
    assert isinstance(sum_field.prepared().fields[0], ja.wind.FourierModes)
    points = np.asarray(jax.random.uniform(jax.random.PRNGKey(2), (20, 3), minval=-800.0,
                                           maxval=800.0))  # fmt: skip
    times = np.linspace(0.0, 30.0, 20)

    def numpy_wind(sigma, length_scale, r, t):
        k = np.asarray(field.kappa) / length_scale * np.asarray(field.wave_direction)  # (3, N)
        theta = (r - np.asarray(field.advection_n) * t) @ k + np.asarray(field.phase)
        a = sigma * np.asarray(field.amplitude) * np.asarray(field.velocity_direction)
        return a @ np.cos(theta)

    want = np.stack([numpy_wind(1.7, 250.0, r, t) for r, t in zip(points, times, strict=True)])
    np.testing.assert_allclose(jax.vmap(field)(points, times), want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(jax.vmap(sum_field.prepared().fields[0])(points, times), want,
                               rtol=0, atol=1e-12)  # fmt: skip

    def wind_at(sigma, length_scale):
        f = ja.wind.FrozenTurbulence(jax.random.PRNGKey(0), sigma, length_scale, num_modes=16,
                                     kappa_range=(0.05, 20.0),
                                     advection_n=(3.0, -2.0, 0.0))  # fmt: skip
        return f.prepared()(jnp.asarray(points[0]), times[3])

    d_sigma, d_length = jax.jacfwd(wind_at, argnums=(0, 1))(1.7, 250.0)
    r0, t0 = points[0], times[3]
    h_s, h_l = 1e-5, 1e-3
    fd_sigma = (numpy_wind(1.7 + h_s, 250.0, r0, t0) - numpy_wind(1.7 - h_s, 250.0, r0, t0)) / (
        2 * h_s
    )
    fd_length = (numpy_wind(1.7, 250.0 + h_l, r0, t0) - numpy_wind(1.7, 250.0 - h_l, r0, t0)) / (
        2 * h_l
    )
    # Central differences: truncation ~h^2 times the third derivative, rounding ~eps |f| / h;
    # both far below these tolerances (the wind is linear in sigma).
    np.testing.assert_allclose(d_sigma, fd_sigma, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(d_length, fd_length, rtol=1e-6, atol=1e-9)


def _pm_flight():
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    wind = ja.wind.LinearShear(wind_at_reference=(3.0, 2.0, 0.0), gradient=(0.01, 0.0, 0.0),
                               reference_altitude=1000.0) + ja.wind.TravellingGust(
        amplitude=(1.0, 2.0, 4.0), direction=(1.0, 0.0, 0.0), length=120.0, speed=5.0,
        start=200.0)  # fmt: skip
    y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=90.0, wind=wind)
    return model, wind, y0, ja.controls.half_cuban_eight()


@pytest.mark.slow
def test_unrolled_tsit5_is_diffrax_tsit5():
    """Fixed steps: the same numbers to rounding, dense output (``ts`` between steps, from the
    stacked stages) included. Adaptive, with the schedule's kinks as jump times (so the first
    stage is re-evaluated after each): the same steps and the same trajectory to far below the
    tolerance. Reverse-mode gradients through both agree."""
    model, wind, y0, controls = _pm_flight()
    ts = jnp.linspace(0.0, 16.0, 33)
    kw = dict(t1=16.0, wind=wind, controls=controls, ts=ts)
    fixed = dict(stepsize_controller=diffrax.ConstantStepSize(), dt0=0.07)
    a = ja.simulate(model, y0, solver=diffrax.Tsit5(), **fixed, **kw)
    b = ja.simulate(model, y0, solver=ja.UnrolledTsit5(), **fixed, **kw)
    np.testing.assert_allclose(b.position_n, a.position_n, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.airspeed, a.airspeed, rtol=0, atol=1e-10)

    jumps = diffrax.PIDController(rtol=1e-7, atol=1e-7, jump_ts=jnp.asarray(controls.times))
    a = ja.simulate(model, y0, solver=diffrax.Tsit5(), stepsize_controller=jumps, **kw)
    b = ja.simulate(model, y0, solver=ja.UnrolledTsit5(), stepsize_controller=jumps, **kw)
    assert int(a.stats["num_steps"]) == int(b.stats["num_steps"])
    np.testing.assert_allclose(b.position_n, a.position_n, rtol=0, atol=1e-6)

    def final_north(shear_gradient, solver):
        w = eqx.tree_at(lambda w: w.fields[0].gradient, wind, shear_gradient)
        tr = ja.simulate(model, y0, t1=8.0, wind=w, controls=controls, solver=solver)
        return tr.position_n[-1, 0]

    g0 = jnp.asarray([0.01, 0.0, 0.0])
    ga = jax.grad(final_north)(g0, diffrax.Tsit5())
    gb = jax.grad(final_north)(g0, ja.UnrolledTsit5())
    np.testing.assert_allclose(gb, ga, rtol=1e-5, atol=1e-3)
    assert np.all(np.isfinite(np.asarray(gb))) and np.any(np.asarray(gb) != 0)


@pytest.mark.slow
def test_unrolled_tsit5_batched_failure_is_per_flight():
    """Under vmap with throw=False a flight that runs out of steps is flagged on its own."""
    model, wind, y0, controls = _pm_flight()
    gusts = jnp.asarray([[1.0, 2.0, 4.0], [1.0, 2.0, 40.0]])

    def fly(amplitude, max_steps):
        w = eqx.tree_at(lambda w: w.fields[1].amplitude, wind, amplitude)
        tr = ja.simulate(model, y0, t1=16.0, wind=w, controls=controls, throw=False,
                         max_steps=max_steps, solver=ja.UnrolledTsit5())  # fmt: skip
        return tr.success, tr.stats["num_steps"]

    ok, steps = jax.vmap(lambda a: fly(a, 4096))(gusts)
    assert np.all(np.asarray(ok))
    assert int(steps[1]) > int(steps[0])  # the strong gust needs more steps
    budget = int((steps[0] + steps[1]) // 2)
    ok, _ = jax.vmap(lambda a: fly(a, budget))(gusts)
    assert np.asarray(ok).tolist() == [True, False]
