"""jit, vmap and grad through simulate; bad input (DESIGN.md §8 rung 11)."""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

MODEL = ja.PointMassQuaternion(ja.aircraft.aerobatic())
Y0 = MODEL.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=80.0)
CONTROLS = ja.controls.Schedule(
    [0.0, 1.0, 4.0, 5.0], ja.PointMassInputs(alpha=[0.05, 0.15, 0.15, 0.05], throttle=0.8)
)
T1 = 6.0
TS = jnp.linspace(0.0, T1, 7)


def shear_gust(params):
    """Wind parameterised by a flat vector: shear gradient (3), gust amplitude (3), gust start."""
    return ja.wind.LinearShear(
        wind_at_reference=(2.0, -3.0, 0.0), gradient=params[:3], reference_altitude=1000.0
    ) + ja.wind.TravellingGust(
        amplitude=params[3:6], direction=(1.0, 0.0, 0.0), length=120.0, start=params[6]
    )


def final_position(params, fixed_step=False, adjoint=None):
    wind = shear_gust(params)
    kw = dict(rtol=1e-10, atol=1e-10, adjoint=adjoint)
    if fixed_step:
        kw = dict(
            stepsize_controller=diffrax.ConstantStepSize(),
            dt0=0.01,
            max_steps=1000,
            adjoint=adjoint,
        )
    tr = ja.simulate(MODEL, Y0, t1=T1, ts=TS, wind=wind, controls=CONTROLS, **kw)
    return tr.position_n[-1]


PARAMS = jnp.array([0.01, -0.02, 0.003, 3.0, -4.0, 2.0, 150.0])


def batch_params(n, seed=0):
    rng = np.random.default_rng(seed)
    scale = np.array([0.01, 0.01, 0.002, 3.0, 3.0, 2.0, 50.0])
    return jnp.asarray(PARAMS + rng.normal(size=(n, 7)) * scale)


def smooth_shear(params):
    return ja.wind.LinearShear(
        wind_at_reference=(2.0, -3.0, 0.0), gradient=params[:3], reference_altitude=1000.0
    )


@jax.jit
def fly(wind):
    return ja.simulate(
        MODEL, Y0, t1=T1, ts=TS, wind=wind, controls=CONTROLS, throw=False, rtol=1e-10, atol=1e-10
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "make, atol",
    [
        # A smooth (C∞) field: every element takes the same steps as alone; agreement is
        # round-off (measured 1e-12 m).
        (smooth_shear, 1e-9),
        # The 1−cos gust is only C¹, so the vector field (which uses dV_W/dt) has kinks at
        # the gust's edges; batched kernels reassociate sums, which can flip an accept/reject
        # decision there and change the step sequence (measured: 130 vs 135 steps, 4e-6 m).
        (shear_gust, 2e-5),
    ],
    ids=["shear", "shear+gust"],
)
def test_vmap_over_64_wind_fields_equals_loop(make, atol):
    params = batch_params(64)
    winds = jax.vmap(make)(params)  # a batched field: stacked parameters
    batched = jax.vmap(fly)(winds)
    assert batched.position_n.shape == (64, len(TS), 3)
    assert bool(jnp.all(batched.success))
    for i in range(0, 64, 9):
        single = fly(make(params[i]))
        np.testing.assert_allclose(batched.position_n[i], single.position_n, rtol=0, atol=atol)
    # stack() builds the same batch from a list of fields.
    stacked = ja.wind.stack([make(p) for p in params[:4]])
    np.testing.assert_allclose(jax.vmap(fly)(stacked).position_n, batched.position_n[:4], atol=atol)


@pytest.mark.slow
@pytest.mark.parametrize("fixed_step", [True, False], ids=["fixed-step", "adaptive"])
def test_grad_wrt_wind_parameters_matches_finite_differences(fixed_step):
    """Reverse-mode gradient through diffrax vs central differences.

    Fixed steps (dt = 0.01 s): AD differentiates exactly the discrete map that the
    differences see, so they agree to the differences' own truncation (~1e-6 relative with
    steps of 1e-4 of each parameter's scale), for all seven parameters. Adaptive
    (rtol = 1e-10): the step sequence moves with the parameters, so the differences carry
    noise of order (tolerance × |position|) / step; steps of 1e-2 of the scale keep it
    below 1e-3, and only the shear parameters are compared (where the sequence crosses the
    C¹-only gust's edges the noise is percent-level, measured).
    """
    f = jax.jit(lambda p: final_position(p, fixed_step))
    jac = jax.jit(jax.jacrev(lambda p: final_position(p, fixed_step)))(PARAMS)
    scale = np.array([0.01, 0.01, 0.002, 3.0, 3.0, 2.0, 50.0])
    rtol = 1e-5 if fixed_step else 2e-3
    for j in range(7) if fixed_step else range(3):
        # The gust start moves the gust's edges, where the vector field (which contains
        # dV_W/dt of a C¹ gust) has kinks: the discrete map's derivative then varies on a
        # millimetre scale, so that parameter needs a step of 1e-5 of its scale (0.5 mm).
        h = (1e-4 if fixed_step else 1e-2) * scale[j] * (0.1 if j == 6 else 1.0)
        e = jnp.zeros(7).at[j].set(h)
        fd = (f(PARAMS + e) - f(PARAMS - e)) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=rtol, atol=rtol * np.abs(fd).max())
    assert np.abs(np.asarray(jac[:, 3:6])).max() > 0.1  # the gust matters to the result


@pytest.mark.slow
def test_forward_mode_equals_reverse_mode():
    """Forward mode (diffrax's ForwardMode adjoint) equals reverse mode on the same steps.

    Fixed steps, so that both differentiate the same discrete map: agreement to round-off.
    (With adaptive steps forward mode also differentiates the step-size choice, which
    reverse mode does not; they then differ at the tolerance level.)
    """
    fwd = diffrax.ForwardMode()
    jac_fwd = jax.jit(jax.jacfwd(lambda p: final_position(p, True, fwd)))(PARAMS)
    jac_rev = jax.jit(jax.jacrev(lambda p: final_position(p, True)))(PARAMS)
    np.testing.assert_allclose(jac_fwd, jac_rev, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_second_call_does_not_recompile():
    traces = []

    def wind_fn(r, t, p):
        traces.append(1)  # runs only while JAX traces
        return p * jnp.array([1.0, 0.5, 0.0]) * (1.0 - r[2] / 1000.0)

    def run(p, y0, **kw):
        wind = ja.wind.Function(wind_fn, p)
        return ja.simulate(MODEL, y0, t1=T1, ts=TS, wind=wind, controls=CONTROLS, **kw)

    run(jnp.asarray(2.0), Y0)
    n_first = len(traces)
    assert n_first > 0
    y0b = MODEL.initial_state(position_n=(10.0, 0.0, -900.0), airspeed=75.0)
    out = run(jnp.asarray(3.0), y0b)  # new values, same structure: no new trace
    assert len(traces) == n_first
    assert out.success
    # Other tolerances (Python floats) are values too, not a new program.
    out = run(jnp.asarray(3.0), y0b, rtol=1e-8, atol=1e-9)
    assert len(traces) == n_first
    assert out.success and int(out.stats["num_steps"]) > 0


def test_default_and_constant_controls_do_not_recompile():
    """controls=None and constant inputs are wrapped in a module, not a fresh lambda per call."""
    traces = []

    def wind_fn(r, t, p):
        traces.append(1)
        return p * jnp.ones(3)

    for controls in (None, ja.PointMassInputs(alpha=0.05, throttle=0.5)):
        for value in (1.0, 2.0):
            ja.simulate(
                MODEL,
                Y0,
                t1=1.0,
                wind=ja.wind.Function(wind_fn, jnp.asarray(value)),
                controls=controls,
            )
            if value == 1.0:
                n_first = len(traces)
        assert len(traces) == n_first


@pytest.mark.slow
def test_failed_element_of_a_batch_is_flagged_not_filled():
    """A NaN wind in one batch element fails that element only, with its result code."""
    params = batch_params(4, seed=1)
    params = params.at[2, 3].set(jnp.nan)
    winds = jax.vmap(shear_gust)(params)
    fly = jax.jit(
        jax.vmap(
            lambda w: ja.simulate(
                MODEL, Y0, t1=T1, ts=TS, wind=w, controls=CONTROLS, throw=False, max_steps=256
            )
        )
    )
    out = fly(winds)
    np.testing.assert_array_equal(np.asarray(out.success), [True, True, False, True])
    assert not bool(jnp.all(out.result == diffrax.RESULTS.successful))
    # The failed element's samples after the failure are not finite numbers.
    assert not np.all(np.isfinite(np.asarray(out.position_n[2])))
    assert np.all(np.isfinite(np.asarray(out.position_n)[[0, 1, 3]]))


# --- bad input ------------------------------------------------------------------------------


def test_bad_aircraft_parameters():
    with pytest.raises(ValueError, match="mass"):
        ja.aircraft.Sphere(mass=-1.0, reference_area=0.1, drag_coefficient=0.5)
    with pytest.raises(ValueError, match="reference_area"):
        ja.aircraft.Sphere(mass=1.0, reference_area=0.0, drag_coefficient=0.5)
    with pytest.raises(ValueError, match="aero"):
        ja.aircraft.Aircraft(mass=1.0, reference_area=1.0, aero="polar")
    with pytest.raises(ValueError, match="Aircraft"):
        ja.PointMassQuaternion("not an aircraft")


def test_bad_initial_states():
    with pytest.raises(ValueError, match="V_A > 0"):
        MODEL.initial_state(
            position_n=(0, 0, -100.0),
            velocity_o=(5.0, 0.0, 0.0),
            wind=ja.wind.Constant(velocity_n=(5.0, 0.0, 0.0)),
        )
    with pytest.raises(ValueError, match="V_A > 0"):
        MODEL.initial_state(position_n=(0, 0, -100.0), airspeed=0.0)
    with pytest.raises(ValueError, match="position"):
        MODEL.initial_state(airspeed=50.0)
    with pytest.raises(ValueError, match="velocity"):
        MODEL.initial_state(altitude=100.0)
    with pytest.raises(ValueError, match="not both"):
        MODEL.initial_state(altitude=100.0, airspeed=50.0, velocity_o=(50.0, 0, 0))
    with pytest.raises(ValueError, match="shape"):
        MODEL.initial_state(position_n=(0.0, -100.0), airspeed=50.0)


@pytest.mark.slow
@pytest.mark.runtime_errors
def test_non_unit_quaternion_and_bad_airspeed_are_runtime_errors():
    bad_q = eqx.tree_at(lambda s: s.q_o_abar, Y0, Y0.q_o_abar * 1.1)
    with pytest.raises(Exception, match="unit quaternion"):
        ja.simulate(MODEL, bad_q, t1=1.0)
    bad_v = eqx.tree_at(lambda s: s.airspeed, Y0, -jnp.asarray(3.0))
    with pytest.raises(Exception, match="airspeed"):
        ja.simulate(MODEL, bad_v, t1=1.0)


def test_bad_simulate_arguments():
    with pytest.raises(ValueError, match="t1 must be greater"):
        ja.simulate(MODEL, Y0, t1=0.0)
    with pytest.raises(ValueError, match="t1 must be greater"):
        ja.simulate(MODEL, Y0, t0=5.0, t1=2.0)
    with pytest.raises(ValueError, match="wind"):
        ja.simulate(MODEL, Y0, t1=1.0, wind=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="controls"):
        ja.simulate(MODEL, Y0, t1=1.0, controls=0.3)
    with pytest.raises(ValueError, match="PointMassInputs"):
        ja.simulate(MODEL, Y0, t1=1.0, controls=lambda t, y: (0.1, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="ts"):
        ja.simulate(MODEL, Y0, t1=1.0, ts=jnp.zeros((2, 2)))


@pytest.mark.runtime_errors
def test_nan_wind_is_a_clear_error():
    wind = ja.wind.Constant(velocity_n=(jnp.nan, 0.0, 0.0))
    with pytest.raises(Exception, match="NaN"):
        ja.simulate(MODEL, Y0, t1=1.0, wind=wind)


def test_wind_function_with_wrong_shape():
    wind = ja.wind.Function(lambda r, t, p: jnp.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        ja.simulate(MODEL, Y0, t1=1.0, wind=wind)


def test_schedule_validation():
    with pytest.raises(ValueError, match="increasing"):
        ja.controls.Schedule([0.0, 2.0, 1.0], ja.PointMassInputs(alpha=[0.0, 0.1, 0.2]))
    with pytest.raises(ValueError, match="values"):
        ja.controls.Schedule([0.0, 1.0], ja.PointMassInputs(alpha=[0.0, 0.1, 0.2]))


@pytest.mark.slow
def test_float32_flight_with_a_float64_schedule():
    """Under x64, a float32 state with a (float64) Schedule integrates in float32."""
    y32 = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), Y0)
    tr = ja.simulate(MODEL, y32, t1=T1, ts=TS, controls=CONTROLS)
    assert tr.position_n.dtype == jnp.float32 and tr.success
    ref = ja.simulate(MODEL, Y0, t1=T1, ts=TS, controls=CONTROLS)
    # float32 round-off over a 500 m flight: centimetres (measured ~1e-2 m).
    np.testing.assert_allclose(tr.position_n, ref.position_n, atol=0.5)
