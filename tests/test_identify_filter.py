"""Filter error (``identify(method="filter_error")``): unbiased estimates in turbulence.

The log: the linear-derivative glider of ``tests/glider_case.py`` (``SixDofSequential``,
the aerobatic aircraft's mass, inertia and derivatives, no engine) from its exact glide
trim at 50 m/s, 1 000 m, with a 3-2-1-1 elevator input, flown by ``jaxaero.simulate``
through a frozen Dryden turbulence field (``jaxaero.wind.FrozenTurbulence``, isotropic,
σ = ``SIGMA`` m/s, L = 533.4 m, realisation ``SEED``), sampled at ``RATE`` Hz with the
sensor noise of ``glider_case.NOISE``. The fit is not told of the turbulence (calm air).
Longitudinal derivatives are fitted to the longitudinal signals (``SIGNALS``).

- Output error attributes the gust response to the parameters: at least one estimate
  lies beyond 2 of its (Cramér–Rao) standard errors from the truth.
- Filter error (an EKF through the model with the gusts as process noise of estimated
  intensity, their gradient across the path a Gauss–Markov state) lies within 2 standard
  errors of the truth on every fitted derivative (measured: up to 1.3), also on
  realisation 1, where without the gradient state it lay 5.7 of them off on Cm_q; its
  estimate of the gradient matches the field's own along the flown path.
- In calm air (the same inputs and sensor noise, no turbulence) filter error agrees
  with output error within their standard errors, and its turbulence estimate is small.
- A vane bias injected in α is recovered (``sensor_errors={"alpha": ("bias",)}``) within
  2 standard errors, the derivatives with it.
- Two logs (two turbulence realisations) give the information-weighted combination of
  their single-log fits, with standard errors smaller than either's.
- The filter's cost is differentiable: its gradient matches central finite differences.
- Options that do not apply are refused, naming the argument.
"""

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from glider_case import AEROBATIC, NOISE, glide_trim, glider, three_two_one_one

import jaxaero as ja
from jaxaero import identify
from jaxaero._identify import _filter
from jaxaero._identify._layout import layout_of, start_values
from jaxaero._identify._output import setup
from jaxaero.controls import Schedule
from jaxaero.io import FlightLog

RATE, DURATION = 20.0, 10.0  # Hz, s
AIRSPEED, ALTITUDE = 50.0, 1000.0
SIGMA, LENGTH = 1.5, 533.4  # m/s, m: moderate turbulence, MIL-HDBK-1797's L_u
# Eddies down to 80 m (kappa_max = 2 pi L / 80 m): gust velocities, whose effect on the
# air-relative state the filter models; smaller eddies add gust rates (the curl), which
# it does not (see jaxaero/_identify/_filter.py).
KAPPA_RANGE = (1e-2, 2 * np.pi * LENGTH / 80.0)
SEED = 0  # turbulence realisation and sensor-noise draw
PARAMS = ["CL_alpha", "Cm_alpha", "Cm_q", "Cm_de"]
SIGNALS = ("airspeed", "alpha", "q", "pitch", "az")


def _start(model):
    """The truth with every fitted derivative 10 % off."""
    return eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in PARAMS],
        model,
        [jnp.asarray(0.9 * AEROBATIC[n]) for n in PARAMS],
    )


def _log(turbulent: bool, seed: int = SEED):
    """The log (module doc), turbulence realisation and noise draw ``seed``, the σ_t of a
    random walk with the field's mean squared increment per sample, and the rms (per
    component) of the air's rotation from the field's across-path gradient of the
    along-path gust along the flown path (what the filter's σ_g models)."""
    model = ja.SixDofSequential(glider(AEROBATIC))
    alpha, gamma, elevator0 = glide_trim(AEROBATIC)
    ts = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    de = elevator0 + three_two_one_one(ts, start=1.0, unit=0.6, amplitude=0.02)
    schedule = Schedule(ts, ja.SixDofInputs(de, 0.0 * ts, 0.0 * ts, 0.0 * ts))
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -ALTITUDE), airspeed=AIRSPEED, inclination=gamma, alpha=alpha
    )
    wind = None
    if turbulent:
        wind = ja.wind.FrozenTurbulence(
            jax.random.key(seed),
            SIGMA,
            LENGTH,
            spectrum="dryden",
            num_modes=64,
            kappa_range=KAPPA_RANGE,
        )
    traj = ja.simulate(
        model, y0, t1=ts[-1], ts=ts, controls=schedule, wind=wind, rtol=1e-8, atol=1e-8
    )
    assert traj.success
    wind_o = np.asarray(traj.wind_o)
    clean = FlightLog.from_trajectory(traj)
    rng = np.random.default_rng(seed)
    signals = {
        k: np.asarray(clean[k]) + (NOISE[k] * rng.standard_normal(ts.size) if k in NOISE else 0.0)
        for k in clean.signals
    }
    log = FlightLog(ts, signals, name=("turbulent" if turbulent else "calm") + f" {seed}")
    # The σ_t of a random-walk gust with the field's mean squared increment per sample
    # along the flown path (E|Δw|² = 8 σ_t² V Δt / L: 2 along, 3 + 3 across).
    increments = np.sum(np.diff(wind_o, axis=0) ** 2, axis=1)
    equivalent = np.sqrt(np.mean(increments) * LENGTH / (8 * AIRSPEED / RATE))
    gradient = 0.0
    if turbulent:
        # ∇u = Gᵀ ê (u = ê·V_W, G[i, j] = ∂V_i/∂r_j) across the path (I − ê êᵀ) gives the
        # rotation ½ ∇⊥u × ê: two components, of ∂u/∂z and ∂u/∂y (flat Earth: N = O).
        _, grad, _ = jax.vmap(wind.prepared().value_and_jacobian)(
            jnp.asarray(traj.position_n), jnp.asarray(ts)
        )
        v_air = np.asarray(traj.velocity_o) - wind_o
        e = v_air / np.linalg.norm(v_air, axis=1, keepdims=True)
        along = np.einsum("kji,kj->ki", np.asarray(grad), e)
        across = along - np.sum(along * e, axis=1, keepdims=True) * e
        rotation = 0.5 * np.cross(across, e)
        gradient = float(np.sqrt(np.mean(np.sum(rotation**2, axis=1)) / 2))
    return model, log, equivalent, gradient


@pytest.fixture(scope="module")
def turbulent():
    return _log(True)


@pytest.fixture(scope="module")
def calm():
    return _log(False)


def _fit(model, log, method, **options):
    return identify(_start(model), log, PARAMS, signals=SIGNALS, method=method, **options)


def _z(res):
    return {n: (res.values[n] - AEROBATIC[n]) / res.stderr[n] for n in PARAMS}


@pytest.fixture(scope="module")
def turbulent_filter_fit(turbulent):
    model, log, *_ = turbulent
    return _fit(model, log, "filter_error")


@pytest.fixture(scope="module")
def other_turbulent():
    """Realisation 1 (the rms of its across-path gradient rotation along the flown path:
    0.0062 rad/s, realisation 0's 0.0072)."""
    return _log(True, seed=1)


@pytest.fixture(scope="module")
def other_filter_fit(other_turbulent):
    model, log, *_ = other_turbulent
    return _fit(model, log, "filter_error")


@pytest.fixture(scope="module")
def turbulent_fits(turbulent, turbulent_filter_fit):
    model, log, *_ = turbulent
    return _fit(model, log, "output_error"), turbulent_filter_fit


@pytest.mark.slow
def test_output_error_biased_filter_error_not(turbulent, turbulent_fits):
    """Turbulence the fit does not know: output error's estimates miss the truth by more
    than 2 of its standard errors (at least one derivative); filter error's are within
    2 on all. Seed ``SEED``. The turbulence estimate matches the σ_t of a random walk
    with the field's own mean squared increment between samples along the flown path
    (computed from the simulated wind) within a factor of 2: the band-limited field is
    smoother than a random walk, so the two need not agree closely."""
    oe, fe = turbulent_fits
    equivalent = turbulent[2]
    assert oe.success and fe.success
    z_oe, z_fe = _z(oe), _z(fe)
    assert max(abs(z) for z in z_oe.values()) > 2.0, z_oe
    assert all(abs(z) < 2.0 for z in z_fe.values()), z_fe
    assert fe.method == "filter_error"
    assert equivalent / 2 < fe.turbulence_sigma < 2 * equivalent, (fe.turbulence_sigma, equivalent)
    assert 0 < fe.turbulence_stderr < fe.turbulence_sigma
    assert fe.turbulence_length_scale == pytest.approx(LENGTH)
    assert "turbulence intensity" in fe.report()
    assert f"rms {fe.turbulence_gradient_sigma:.3g} ±" in fe.report()  # the gradient state's
    assert oe.turbulence_sigma is None


@pytest.mark.slow
def test_calm_air_agrees_with_output_error(calm):
    """No turbulence: σ_t goes (nearly) to its floor, the filter hardly corrects, and its
    estimates are output error's within 2 standard errors (the larger of the two): the
    two differ in how they treat the noisy first sample, which output error takes as
    the exact initial state and the filter weighs by its noise (measured: up to 1.4 of
    them, on Cm_q, output error's being the one 2.1 of its own from the truth). Filter
    error is within 2 standard errors of the truth here too."""
    model, log, *_ = calm
    oe, fe = _fit(model, log, "output_error"), _fit(model, log, "filter_error")
    assert oe.success and fe.success
    for n in PARAMS:
        assert abs(fe.values[n] - oe.values[n]) < 2 * max(fe.stderr[n], oe.stderr[n]), n
    assert all(abs(z) < 2.0 for z in _z(fe).values()), _z(fe)
    assert fe.turbulence_sigma < 0.05, fe.turbulence_sigma


BIAS = 0.02  # rad: the α vane bias injected (≈ 1.1°, about 7 times the α noise)


def test_filter_error_recovers_sensor_bias(turbulent):
    """The turbulent log with ``BIAS`` added to every α sample (a misaligned vane) and
    ``sensor_errors={"alpha": ("bias",)}``: the fitted bias is the injected one within 2
    of its standard errors, resolved (the standard error under a quarter of it), and the
    derivatives stay within 2 standard errors of the truth. The bias also corrects the
    logged α the filter starts from (``_sensors.initial_corrections``); left in, it would
    start the filter 0.02 rad off in α."""
    model, log, *_ = turbulent
    signals = dict(log.signals)
    signals["alpha"] = np.asarray(signals["alpha"]) + BIAS
    biased = FlightLog(log.time, signals, name="biased alpha")
    res = _fit(model, biased, "filter_error", sensor_errors={"alpha": ("bias",)})
    assert res.success
    bias, se = res.sensor_errors[("alpha", "bias")], res.stderr["alpha.bias"]
    assert abs(bias - BIAS) < 2 * se, (bias, se)
    assert 0 < se < BIAS / 4, se
    assert all(abs(z) < 2.0 for z in _z(res).values()), _z(res)


@pytest.mark.slow  # three filter fits (one shared with test_output_error_biased_filter_error_not)
def test_filter_error_on_two_logs(
    turbulent, turbulent_filter_fit, other_turbulent, other_filter_fit
):
    """Two logs of the same manoeuvre, each through its own turbulence realisation and
    noise draw (seeds 0 and 1; equal lengths, so filtered together under ``vmap``), one
    set of derivatives and one σ_t, against the two logs fitted one at a time. The
    information of independent logs adds, so to first order the joint estimate is the
    information-weighted mean of the single-log estimates and its variance the inverse of
    the summed information: agreement within 0.5 of its standard errors and 10 % (the
    two differ by the model's nonlinearity and the shared σ_t and σ_g, 0.58 m/s against
    0.55 and 0.61 alone; measured: 0.13 and 1.5 %). So the joint standard errors are smaller
    than one
    log's. Not against the truth: the joint fit lies within 2 standard errors of it
    (measured: 1.85 on CL_alpha, the others within 0.7), too near the bound to assert."""
    model, log, *_ = turbulent
    other = other_turbulent[1]
    one, alone = turbulent_filter_fit, other_filter_fit
    both = _fit(model, [log, other], "filter_error")
    assert one.success and alone.success and both.success
    for n in PARAMS:
        w, v = one.stderr[n] ** -2, alone.stderr[n] ** -2
        mean = (w * one.values[n] + v * alone.values[n]) / (w + v)
        assert abs(both.values[n] - mean) < 0.5 * both.stderr[n], (n, both.values[n], mean)
        assert both.stderr[n] == pytest.approx((w + v) ** -0.5, rel=0.1), n
        assert both.stderr[n] < min(one.stderr[n], alone.stderr[n]), n
    assert [f["time"].size for f in both.fits] == [log.time.size, other.time.size]
    alpha = SIGNALS.index("alpha")
    np.testing.assert_array_equal(both.fits[1]["measured"][:, alpha], np.asarray(other["alpha"]))


@pytest.mark.slow  # one filter fit, shared with test_filter_error_on_two_logs
def test_across_path_gust_gradients(other_turbulent, other_filter_fit):
    """The across-path gradient of the along-path gust (``∂u/∂z``, half the pitch gust rate
    of isotropic turbulence, acting through Cm_q), on realisation 1: filter error, which
    carries it as a Gauss–Markov state, lies within 2 standard errors of the truth on
    every derivative (measured: up to 1.3; without that state 5.7 of them off on Cm_q
    and 5.1 on Cm_de). Its estimate σ_g of the gradient's rotation matches the rms of
    ``½ ∇⊥u × ê`` along the flown path (from the simulated field's own gradient, an
    independent figure) within a factor of 2, as σ_t is held to its counterpart: the
    field's gradients are not stationary over 10 s, nor is a band-limited field's
    correlation that of the filter's Gauss–Markov model, so no closer agreement is
    claimed (measured: 0.0091 ± 0.0021 rad/s against 0.0062; realisation 0: 0.0070
    against 0.0072)."""
    fe, gradient = other_filter_fit, other_turbulent[3]
    assert fe.success
    assert all(abs(z) < 2.0 for z in _z(fe).values()), _z(fe)
    sigma_g = fe.turbulence_gradient_sigma
    assert gradient / 2 < sigma_g < 2 * gradient, (sigma_g, gradient)
    assert 0 < fe.turbulence_gradient_stderr < sigma_g


def _filter_setup(model, log):
    start = _start(model)
    layout = layout_of(start, PARAMS, [log], False, False)
    theta = start_values(start, layout, None)
    data = setup(start, [log], layout, theta, SIGNALS, ja.wind.Calm(), diffrax.ForwardMode(),
                 1e-7, 1e-7, None, None, jnp.float64)  # fmt: skip
    return _filter.FilterSetup(data, LENGTH, _filter.substeps_for(data, None))


def test_theta_step_jacobian_matches_finite_differences(calm):
    """The Jacobian of the fixed-gain whitened innovations (what the θ step and the
    Cramér–Rao bounds use; ``jax.jacfwd`` through the scan of filter steps) against
    central differences of the same residuals, step 1e-6 in each normalised unknown:
    agreement to 1e-5 of the column's norm (truncation O(h²), rounding ~1e-16/h)."""
    model, log, *_ = calm
    fs = _filter_setup(model, log)
    n = fs.base.theta_start.shape[0]
    noise = jnp.log(jnp.asarray([NOISE[s] for s in SIGNALS]))
    # Non-weak float64 arguments, as identify passes them: the compiled filter is reused.
    process = jnp.log(jnp.asarray([0.5, 0.01], jnp.float64))  # σ_t, σ_g
    _, chol, gains, _ = _filter.run_filter(jnp.zeros(n), process, noise, fs)
    x = jnp.full(n, 0.3)
    _, j = _filter.residuals_and_jacobian(x, fs, gains, chol)
    h = 1e-6
    for i in range(n):
        e = jnp.zeros(n).at[i].set(h)
        plus = _filter.residuals_and_jacobian(x + e, fs, gains, chol)[0]
        minus = _filter.residuals_and_jacobian(x - e, fs, gains, chol)[0]
        fd = (plus - minus) / (2 * h)
        assert float(jnp.linalg.norm(j[:, i] - fd)) < 1e-5 * float(jnp.linalg.norm(fd)), i


@pytest.mark.slow
def test_cost_gradient_matches_finite_differences(calm):
    """The derivative of the filter's negative log-likelihood (``jax.jvp``: forward mode
    through the scan of EKF steps, each with its own Jacobians) against central differences
    in Cm_alpha's normalised unknown, in ln σ_t and in ln σ_g, step 1e-5: agreement to 1e-5
    relative (the differences' truncation error is O(h²) ~ 1e-10 of the curvature)."""
    model, log, *_ = calm
    fs = _filter_setup(model, log)
    n = fs.base.theta_start.shape[0]
    phi = jnp.concatenate(
        [
            jnp.zeros(n),
            jnp.log(jnp.asarray([0.5, 0.01])),  # σ_t, σ_g
            jnp.log(jnp.asarray([NOISE[s] for s in SIGNALS])),
        ]
    )
    h = 1e-5
    for i in (PARAMS.index("Cm_alpha"), n, n + 1):
        e = jnp.zeros_like(phi).at[i].set(1.0)
        _, derivative = jax.jvp(lambda p: _filter.cost(p, fs), (phi,), (e,))
        fd = (_filter.cost(phi + h * e, fs) - _filter.cost(phi - h * e, fs)) / (2 * h)
        assert float(derivative) == pytest.approx(float(fd), rel=1e-5), i


@pytest.mark.parametrize(
    "option, value, named",
    [
        ("segment_duration", 2.0, "segment_duration"),
        ("rtol", 1e-6, "rtol"),
        ("sensor_errors", {"alpha": ("delay",)}, "sensor_errors"),
        ("turbulence_scale", -1.0, "turbulence_scale"),
    ],
)
def test_refused_options_name_the_argument(calm, option, value, named):
    model, log, *_ = calm
    with pytest.raises(ValueError, match=named):
        identify(model, log, PARAMS, signals=SIGNALS, method="filter_error", **{option: value})


def test_turbulence_scale_needs_filter_error(calm):
    model, log, *_ = calm
    with pytest.raises(ValueError, match="turbulence_scale"):
        identify(model, log, PARAMS, signals=SIGNALS, turbulence_scale=533.4)
