"""Wind-field distributions (jaxaero.sampling) against independent references.

Moments against closed forms and quadrature (with sampling-error bounds
estimated from the samples), the wind direction convention against the
meteorological definition, the gust encounter time against a flyer's path, the
MIL-spec presets against the MIL-F-8785C table, realisations against the
turbulence spectrum's variance, jacfwd against central differences, and the
chunking rule against the unchunked draw (exact).
"""

import math
import tomllib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats
from scipy import integrate

import jaxaero.sampling as S
import jaxaero.wind as W

KEY = jax.random.key(20240917)
FT = 0.3048


@pytest.fixture(scope="module")
def everything():
    """The default scenario plus a downburst, so every component is exercised."""
    return S.WindDistribution(
        **S.WindDistribution.default().components(),
        downburst=S.Downburst(
            S.Normal(1500.0, 300.0),
            S.Normal(0.0, 300.0),
            S.Uniform(5.0, 15.0),
            radius=S.LogNormal(800.0, 0.2),
            z_star=S.TruncatedNormal(200.0, 30.0, 120.0, 300.0),
        ),
    )


# --------------------------------------------------------------------------- scalar distributions


def _truncated_normal_moments(mean, std, low, high):
    """Mean and std of N(mean, std) restricted to [low, high], by quadrature of the pdf."""
    pdf = scipy.stats.norm(mean, std).pdf
    mass = integrate.quad(pdf, low, high)[0]
    m1 = integrate.quad(lambda x: x * pdf(x), low, high)[0] / mass
    m2 = integrate.quad(lambda x: (x - m1) ** 2 * pdf(x), low, high)[0] / mass
    return m1, math.sqrt(m2)


CASES = [
    (S.Normal(1.5, 0.7), (1.5, 0.7)),
    (S.Uniform(-2.0, 5.0), (1.5, 7.0 / math.sqrt(12.0))),
    (S.TruncatedNormal(1.0, 2.0, -0.5, 4.0), _truncated_normal_moments(1.0, 2.0, -0.5, 4.0)),
    (S.TruncatedNormal(0.0, 1.0, 0.0, math.inf), _truncated_normal_moments(0.0, 1.0, 0.0, np.inf)),
    (S.LogNormal(3.0, 0.4), tuple(float(np.sqrt(m) if i else m) for i, m in enumerate(
        scipy.stats.lognorm(s=0.4, scale=3.0).stats(moments="mv")))),
    (S.Fixed(2.5), (2.5, 0.0)),
]  # fmt: skip


@pytest.mark.parametrize("dist, reference", CASES, ids=lambda c: type(c).__name__)
def test_distribution_moments_and_reproducibility(dist, reference):
    mean, std = reference
    # analytic moments: closed forms / scipy.stats.lognorm / quadrature (to ~1e-12)
    np.testing.assert_allclose(float(dist.mean()), mean, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(float(dist.std()), std, rtol=1e-9, atol=1e-12)

    n = 200_000
    x = np.asarray(dist.sample(KEY, (n,)))
    assert x.shape == (n,) and x.dtype == np.float64
    low, high = dist.support()
    assert np.all(x >= low) and np.all(x <= high)
    if std == 0:
        assert np.all(x == mean)
    else:
        # 5 standard errors: the mean's is std/sqrt(n); the variance's sqrt((m4 - var^2)/n),
        # with the fourth central moment m4 estimated from the same samples
        assert abs(x.mean() - mean) < 5 * std / math.sqrt(n)
        m4 = np.mean((x - x.mean()) ** 4)
        assert abs(x.var() - std**2) < 5 * math.sqrt((m4 - x.var() ** 2) / n)

    again = np.asarray(dist.sample(KEY, (n,)))
    other = np.asarray(dist.sample(jax.random.key(1), (n,)))
    np.testing.assert_array_equal(again, x)
    assert std == 0 or np.mean(other == x) < 1e-3


@pytest.mark.parametrize("dist, _", CASES, ids=lambda c: type(c).__name__)
def test_distribution_config_round_trip(dist, _):
    cfg = dist.to_config()
    back = S.distribution_from_config(cfg, where="x")
    assert type(back) is type(dist) and eqx.tree_equal(back, dist)
    assert eqx.tree_equal(S.distribution_from_config(2.5, where="x"), S.Fixed(2.5))


# --------------------------------------------------------------------------- chunking, batching


def test_chunks_equal_one_draw(everything):
    d = everything
    whole = d.sample_parameters(KEY, 16)
    assert set(whole) == set(d.names) and len(d.names) == 16
    assert all(v.shape == (16,) for v in whole.values())
    first, second = d.sample_parameters(KEY, 10, start=0), d.sample_parameters(KEY, 6, start=10)
    # the same under jit, n static and start traced (eqx.filter_jit keeps Python ints static)
    jitted = eqx.filter_jit(d.sample_parameters)(KEY, 6, jnp.asarray(10))
    for name in d.names:
        np.testing.assert_array_equal(np.concatenate([first[name], second[name]]), whole[name])
        np.testing.assert_array_equal(jitted[name], second[name])

    keys = jax.random.key_data(d.sample_keys(KEY, 16))
    chunked = np.concatenate(
        [
            jax.random.key_data(d.sample_keys(KEY, 10)),
            jax.random.key_data(d.sample_keys(KEY, 6, 10)),
        ]
    )
    np.testing.assert_array_equal(chunked, keys)
    assert len({tuple(k) for k in np.asarray(keys)}) == 16  # one realisation per sample

    # a parameter's samples do not depend on which other components are present
    steady_only = S.WindDistribution(steady=d.components()["steady"]).sample_parameters(KEY, 16)
    np.testing.assert_array_equal(steady_only["wind_speed"], whole["wind_speed"])


def test_sample_is_vmapped_field_and_matches_a_loop(everything):
    d, n = everything, 4
    batch = d.sample(KEY, n)
    assert all(leaf.shape[0] == n for leaf in jax.tree.leaves(batch))
    params, keys = d.sample_parameters(KEY, n), d.sample_keys(KEY, n)
    points = jnp.array([[900.0, 50.0, -1000.0], [1400.0, -200.0, -300.0]])
    times = jnp.array([10.5, 3.0])

    def evaluate(wind):
        return jax.vmap(wind)(points, times)

    batched = jax.jit(jax.vmap(evaluate))(batch)
    # a loop over samples, each field built on its own (no vmap over samples)
    one = jax.jit(lambda p, k: evaluate(d.field(p, k)))
    for i in range(n):
        expected = one({k: v[i] for k, v in params.items()}, keys[i])
        np.testing.assert_allclose(batched[i], expected, rtol=1e-12, atol=1e-13)


# --------------------------------------------------------------------------- field physics


@pytest.mark.parametrize(
    "degrees, expected",
    [(0.0, (-10.0, 0.0)), (90.0, (0.0, -10.0)), (180.0, (10.0, 0.0)), (270.0, (0.0, 10.0)),
     (45.0, (-10.0 / math.sqrt(2), -10.0 / math.sqrt(2)))],
)  # fmt: skip
def test_steady_wind_blows_from_direction(degrees, expected):
    # meteorological convention: the direction the wind comes FROM, clockwise from north;
    # a wind from the west (270 deg) has a positive east component (DESIGN.md section 2).
    # Radians inside: direction_rad; the old degree-taking direction warns and converts.
    d = S.WindDistribution(steady=S.SteadyWind(10.0, direction_rad=math.radians(degrees),
                                               vertical=-1.5))  # fmt: skip
    v = d.field(d.means())(jnp.array([3.0, 4.0, -500.0]), 7.0)
    np.testing.assert_allclose(v, [*expected, -1.5], atol=1e-12)
    with pytest.warns(DeprecationWarning, match="direction_rad"):
        old = S.WindDistribution(steady=S.SteadyWind(10.0, degrees, -1.5))
    np.testing.assert_allclose(old.field(old.means())(jnp.zeros(3), 0.0), v, rtol=1e-15)


def test_sampled_steady_wind_and_shear(everything):
    c = everything.components()
    d = S.WindDistribution(steady=c["steady"], shear=c["shear"])
    params = d.sample_parameters(KEY, 8)
    for i in range(8):
        p = {k: v[i] for k, v in params.items()}
        at_ref = d.field(p)(jnp.array([0.0, 0.0, -1000.0]), 0.0)
        # the steady wind is the wind at the shear's reference altitude: speed and
        # "from" direction recovered from the vector
        np.testing.assert_allclose(jnp.hypot(at_ref[0], at_ref[1]), p["wind_speed"], rtol=1e-12)
        blows_from = np.arctan2(-at_ref[1], -at_ref[0]) % (2 * math.pi)  # radians
        np.testing.assert_allclose(blows_from, p["wind_direction"], atol=1e-12)
        above = d.field(p)(jnp.array([0.0, 0.0, -1100.0]), 0.0)
        shear = jnp.array([p["shear_north"], p["shear_east"], 0.0])
        np.testing.assert_allclose(above - at_ref, 100.0 * shear, atol=1e-12)


def test_gust_is_met_at_the_sampled_time():
    # a flyer leaving the origin northward at the encounter speed (90 m/s) at 1000 m
    gust = S.Gust(3.0, 120.0, 12.0, direction="north", component="up", encounter_speed=90.0)
    d = S.WindDistribution(gust=gust)
    wind = d.field(d.means())
    flyer = lambda t: wind(jnp.array([90.0 * t, 0.0, -1000.0]), t)  # noqa: E731
    np.testing.assert_allclose(flyer(12.0 - 1e-3), 0.0, atol=1e-12)  # before the leading edge
    assert float(-flyer(12.0 + 0.1)[2]) > 0  # inside: an updraft (negative down component)
    np.testing.assert_allclose(flyer(12.0 + 60.0 / 90.0), [0.0, 0.0, -3.0], atol=1e-12)  # peak
    np.testing.assert_allclose(flyer(12.0 + 120.0 / 90.0 + 1e-3), 0.0, atol=1e-12)  # behind it

    # a gust travelling north at 30 m/s is met at the same time; 0.5 s later the flyer is
    # (90 - 30) * 0.5 = 30 m into it
    moving = S.WindDistribution(gust=S.Gust(3.0, 120.0, 12.0, speed=30.0))
    wind = moving.field(moving.means())
    np.testing.assert_allclose(wind(jnp.array([90.0 * 12.0, 0.0, 0.0]), 12.0), 0.0, atol=1e-12)
    expected = -3.0 * 0.5 * (1.0 - math.cos(2.0 * math.pi * 30.0 / 120.0))
    np.testing.assert_allclose(wind(jnp.array([90.0 * 12.5, 0.0, 0.0]), 12.5)[2], expected)


@pytest.mark.parametrize(
    "intensity, altitude_ft, sigma_ft_s",
    # MIL-F-8785C Fig. 7 (probability of exceedance 1e-3 "moderate", 1e-5 "severe"): tabulated
    # points 7500 ft -> 10.1 ft/s and 25000 ft -> 20.0 ft/s; 10000 ft by linear interpolation
    # between 7500 ft (10.1) and 15000 ft (8.0): 9.4 ft/s = 2.865 m/s. (The docstring of
    # jaxaero.wind.mil_spec_turbulence says 9.7 ft/s = 2.96 m/s there; its table says 9.4.)
    [("moderate", 7500.0, 10.1), ("severe", 25000.0, 20.0), ("moderate", 10000.0, 9.4)],
)
def test_turbulence_mil_spec_presets(intensity, altitude_ft, sigma_ft_s):
    d = S.WindDistribution(turbulence=S.Turbulence.mil_spec(intensity, altitude_ft * FT))
    turbulence = d.field(d.means(), KEY)
    assert isinstance(turbulence, W.FrozenTurbulence)
    np.testing.assert_allclose(float(turbulence.sigma), sigma_ft_s * FT, rtol=1e-12)
    np.testing.assert_allclose(float(turbulence.length_scale), 1750.0 * FT, rtol=1e-12)  # L_u
    assert d.scales()["turbulence_sigma"] == 0.0


def test_turbulence_realisations_differ_and_have_the_spectrum_variance(everything):
    # fixed sigma: the samples differ only by their realisation keys
    sigma, n = 1.3, 3000
    turbulence = S.Turbulence(sigma, 300.0, num_modes=32, kappa_range=(0.05, 20.0))
    d = S.WindDistribution(steady=everything.components()["steady"], turbulence=turbulence)
    params = d.sample_parameters(KEY, n)
    point = jnp.array([250.0, -80.0, -1000.0])
    batch = d.sample(KEY, n)
    turb = jax.jit(jax.vmap(lambda w: w.fields[1](point, 4.0)))(batch)
    assert np.all(np.abs(np.diff(np.asarray(turb), axis=0)).max(axis=1) > 0)
    # frozen pattern advected with each sample's steady wind
    np.testing.assert_allclose(batch.fields[1].advection_n, batch.fields[0].velocity_n)
    np.testing.assert_array_equal(batch.fields[1].sigma, np.full(n, sigma))
    assert np.all(params["turbulence_sigma"] == sigma)

    # ensemble variance per component = sigma^2 * (2/3) * integral of the von Karman energy
    # spectrum over the band, computed here from the textbook form by quadrature; bound: 5
    # standard errors estimated from the fourth moment of the samples
    a = math.gamma(1 / 3) / (math.sqrt(math.pi) * math.gamma(5 / 6))
    spectrum = lambda k: 55 / (9 * math.pi) * (a * k) ** 4 / (1 + (a * k) ** 2) ** (17 / 6)  # noqa: E731
    fraction = 2.0 / 3.0 * integrate.quad(spectrum, 0.05, 20.0, limit=200)[0]
    x = np.asarray(turb).ravel()
    var = np.mean(x**2)  # zero mean by construction (random phases)
    se = math.sqrt((np.mean(x**4) - var**2) / x.size)
    assert abs(var - sigma**2 * fraction) < 5 * se, (var, sigma**2 * fraction, se)


# --------------------------------------------------------------------------- derivatives


def test_jacfwd_wrt_parameters_matches_central_differences(everything):
    d = everything
    params = {k: jnp.asarray(v) for k, v in d.means().items()}
    # put the point inside the gust (leading edge at 90 m/s * 10 s = 900 m) and in the
    # downburst's outflow, away from every kink
    params.update(gust_start=jnp.asarray(10.0), gust_length=jnp.asarray(150.0))
    params.update(wind_speed=jnp.asarray(5.0), wind_direction=jnp.asarray(math.radians(200.0)))
    key = d.sample_keys(KEY, 1)[0]
    point, t = jnp.array([960.0, 700.0, -150.0]), jnp.asarray(6.0)

    @jax.jit
    def wind(p):
        return d.field(p, key)(point, t)

    jac = jax.jit(jax.jacfwd(wind))(params)
    for name in d.names:
        h = 1e-6 * max(1.0, abs(float(params[name])))
        up = dict(params, **{name: params[name] + h})
        down = dict(params, **{name: params[name] - h})
        fd = (wind(up) - wind(down)) / (2 * h)
        # central differences: truncation ~h^2 |f'''|, round-off ~1e-16 |f| / h ~ 1e-9
        np.testing.assert_allclose(jac[name], fd, rtol=1e-6, atol=1e-7, err_msg=name)
    assert np.any(np.abs(jac["downburst_max_outflow"]) > 1e-3)
    assert np.any(np.abs(jac["gust_amplitude"]) > 0.1)
    assert np.any(np.abs(jac["turbulence_sigma"]) > 1e-3)


# --------------------------------------------------------------------------- config


def _plain_python(x):
    if isinstance(x, dict):
        return all(isinstance(k, str) and _plain_python(v) for k, v in x.items())
    if isinstance(x, list):
        return all(_plain_python(v) for v in x)
    return type(x) in (str, int, float, bool)


def test_config_round_trip(everything):
    for d in (S.WindDistribution.default(), everything, S.WindDistribution()):
        cfg = d.to_config()
        assert _plain_python(cfg)
        back = S.WindDistribution.from_config(cfg)
        assert eqx.tree_equal(back, d) and back.names == d.names

    vector_gust = S.Gust(1.0, 80.0, 4.0, direction=(1.0, 1.0, 0.0), component="east")
    d = S.WindDistribution(gust=vector_gust)
    assert eqx.tree_equal(S.WindDistribution.from_config(d.to_config()), d)


def test_config_from_toml():
    text = """
    [wind.steady]
    speed = {uniform = {low = 0.0, high = 8.0}}
    direction = {uniform = {low = 0.0, high = 360.0}}
    [wind.shear]
    gradient_north = {normal = {mean = 0.0, std = 0.005}}
    [wind.gust]
    amplitude = {normal = {mean = 2.0, std = 1.0}}
    length = 100
    start = {truncated_normal = {mean = 10.0, std = 5.0, low = 2.0, high = inf}}
    [wind.turbulence]
    intensity = "moderate"
    altitude = 3048.0
    """
    d = S.WindDistribution.from_config(tomllib.loads(text)["wind"])
    # degrees in the TOML, radians inside: 0-360 deg is the default's 0-2 pi rad, exactly
    default = S.WindDistribution.default().components()["steady"]
    assert eqx.tree_equal(d.components()["steady"], default)
    assert d.scales()["shear_east"] == 0.0 and d.scales()["shear_north"] == 0.005
    assert d.means()["gust_length"] == 100.0
    np.testing.assert_allclose(d.means()["turbulence_sigma"], 9.4 * FT, rtol=1e-12)
    assert eqx.tree_equal(S.WindDistribution.from_config(d.to_config()), d)


def _gust(**kw):
    return {"gust": {"amplitude": 1.0, "length": 100.0, "start": 10.0, **kw}}


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: S.Normal(0.0, -1.0), "Normal(std=-1.0) is invalid: std must be >= 0"),
        (lambda: S.Normal(math.nan, 1.0), "Normal(mean=nan) is invalid: mean must be a number"),
        (lambda: S.Uniform(3.0, 1.0), "Uniform(low=3.0, high=1.0) is invalid: low must be < high"),
        (lambda: S.Uniform(0.0, math.inf), "Uniform(high=inf) is invalid: high must be finite"),
        (lambda: S.TruncatedNormal(0.0, 1.0, 2.0, 2.0), "low must be < high"),
        (lambda: S.TruncatedNormal(0.0, 0.0, 0.0, 1.0), "TruncatedNormal(std=0.0) is invalid"),
        (lambda: S.LogNormal(0.0, 1.0), "LogNormal(median=0.0) is invalid: median must be > 0"),
        (lambda: S.LogNormal(1.0, -0.1), "LogNormal(sigma=-0.1) is invalid"),
        (lambda: S.Normal(jnp.zeros(3), 1.0), "Normal(mean=...) must be a scalar"),
        (lambda: S.distribution_from_config({"gaussian": {"mean": 0, "std": 1}},
                                            where="wind.gust.amplitude"),
         "wind.gust.amplitude.gaussian: unknown distribution; allowed: fixed, normal, uniform"),
        (lambda: S.distribution_from_config({"normal": {"mean": 0.0}}, where="wind.a"),
         "wind.a.normal: missing key(s) std"),
        (lambda: S.distribution_from_config({"normal": {"mean": 0, "sdt": 1}}, where="wind.a"),
         "wind.a.normal.sdt: unknown key; allowed: mean, std"),
        (lambda: S.distribution_from_config({"normal": {"mean": 0.0, "std": -2.0}}, where="w.a"),
         "w.a: Normal(std=-2.0) is invalid: std must be >= 0"),
        (lambda: S.distribution_from_config("windy", where="wind.a"), "wind.a: expected a number"),
        (lambda: S.distribution_from_config({"uniform": {"low": "0", "high": 1}}, where="w"),
         "w.uniform.low: must be a number"),
        (lambda: S.WindDistribution.from_config(_gust(lenght=100.0)),
         "wind.gust.lenght: unknown key; allowed: amplitude, length, start, direction"),
        (lambda: S.WindDistribution.from_config(_gust(lenght=100.0)), "did you mean 'length'?"),
        (lambda: S.WindDistribution.from_config({"gust": {"amplitude": 1.0}}),
         "wind.gust: missing key(s) length, start"),
        (lambda: S.WindDistribution.from_config({"gale": {}}),
         "wind.gale: unknown key; allowed: steady, shear, gust, downburst, turbulence"),
        (lambda: S.WindDistribution.from_config(_gust(length={"normal": {"mean": 100, "std": 10}})),
         "wind.gust: Gust(length=Normal("),
        (lambda: S.WindDistribution.from_config(_gust(component="sideways")),
         "wind.gust: Gust(component='sideways') is invalid"),
        (lambda: S.WindDistribution.from_config(_gust(direction=[1.0, 0.0])),
         "wind.gust.direction: must be a list of 3 numbers"),
        (lambda: S.WindDistribution.from_config(_gust(speed=100.0)),
         "encounter_speed must be > speed"),
        (lambda: S.WindDistribution.from_config({"shear": {"reference_altitude": "high"}}),
         "wind.shear.reference_altitude: must be a number"),
        (lambda: S.WindDistribution.from_config(
            {"turbulence": {"intensity": "extreme", "altitude": 1000.0}}),
         "wind.turbulence: mil_spec_turbulence(intensity=...) must be one of"),
        (lambda: S.WindDistribution.from_config(
            {"turbulence": {"intensity": "light", "sigma": 1.0}}),
         "wind.turbulence: give either intensity and altitude"),
        (lambda: S.WindDistribution.from_config({"turbulence": {"sigma": 1.0}}),
         "wind.turbulence: missing key(s) length_scale"),
        (lambda: S.WindDistribution.from_config(
            {"turbulence": {"sigma": 1.0, "length_scale": 300.0, "num_modes": 0}}),
         "wind.turbulence: Turbulence(num_modes=0) is invalid"),
        (lambda: S.WindDistribution.from_config(
            {"turbulence": {"sigma": 1.0, "length_scale": 300.0, "form": "kolmogorov"}}),
         "Turbulence(form='kolmogorov') is invalid: form must be one of von_karman, dryden"),
        (lambda: S.WindDistribution.from_config(
            {"downburst": {"north": 0, "east": 0, "max_outflow": 10, "epsilon": 300}}),
         "wind.downburst: Downburst(epsilon=Fixed("),
        (lambda: S.WindDistribution(steady=S.Shear()), "WindDistribution(steady=...) must be"),
        (lambda: S.WindDistribution.default().field({"wind_speed": 1.0}),
         "params is missing wind_direction"),
        (lambda: S.WindDistribution.default().sample_parameters(KEY, 2.5), "n must be"),
        (lambda: S.WindDistribution(mass=S.Sampled(dict, m=1.0)).field({"mass_m": 1.0}),
         "the mass family's build returned a dict, not a jaxaero.wind field"),
        (lambda: S.WindDistribution(a_b=S.Sampled(dict, c=1.0), a=S.Sampled(dict, b_c=1.0)),
         "a.b_c and a_b.c are both named a_b_c"),
    ],
)  # fmt: skip
def test_bad_input_raises_value_error_with_key_path(make, message):
    with pytest.raises(ValueError) as info:
        make()
    assert message in str(info.value), str(info.value)


# --------------------------------------------------------------------------- Sampled


def _log_shear(speed, direction):
    """A MIL-F-8785C logarithmic shear, wind from ``direction`` (rad) at 6.096 m."""
    return W.LogShear(jnp.stack([-speed * jnp.cos(direction), -speed * jnp.sin(direction),
                                 0.0 * speed]))  # fmt: skip


def test_sampled_reports_parameters_and_draws_reproducibly():
    item = S.Sampled(_log_shear, speed=S.Normal(6.0, 2.0), direction=math.pi)
    assert item.names == ("speed", "direction")
    assert item.means() == {"speed": 6.0, "direction": math.pi}
    assert item.scales() == {"speed": 2.0, "direction": 0.0}
    assert eqx.tree_equal(item.distributions()["direction"], S.Fixed(math.pi))  # number -> Fixed
    p = item.sample_parameters(KEY, 8)
    np.testing.assert_array_equal(p["speed"], item.sample_parameters(KEY, 8)["speed"])
    assert not np.array_equal(p["speed"], item.sample_parameters(jax.random.key(1), 8)["speed"])
    np.testing.assert_array_equal(item.sample_parameters(KEY, 3, 5)["speed"], p["speed"][5:])
    # the same rule as WindDistribution: a family's draws are its parameters' draws there
    dist = S.WindDistribution(log_shear=item)
    assert dist.names == ("log_shear_speed", "log_shear_direction")
    np.testing.assert_array_equal(
        S.Sampled(dict, log_shear_speed=S.Normal(6.0, 2.0)).sample_parameters(KEY, 8)[
            "log_shear_speed"
        ],
        dist.sample_parameters(KEY, 8)["log_shear_speed"],
    )
    batch = item.sample(KEY, 8)  # build(**params) per sample, batched
    assert isinstance(batch, W.LogShear) and batch.wind_at_reference.shape == (8, 3)
    np.testing.assert_allclose(batch.wind_at_reference[:, 0], p["speed"], rtol=1e-15)


def test_sampled_build_with_a_key_and_any_pytree():
    def turbulence(sigma, *, key):
        return W.FrozenTurbulence(key, sigma, 300.0, num_modes=4, kappa_range=(0.05, 20.0))

    item = S.Sampled(turbulence, sigma=S.Uniform(0.5, 1.5))
    p, keys = item.sample_parameters(KEY, 3), item.sample_keys(KEY, 3)
    a = item({"sigma": p["sigma"][1]}, keys[1])
    np.testing.assert_array_equal(a.phase, item({"sigma": p["sigma"][1]}, keys[1]).phase)
    assert not np.array_equal(a.phase, item({"sigma": p["sigma"][1]}, keys[2]).phase)
    with pytest.raises(ValueError, match="needs a PRNG key"):
        item({"sigma": 1.0})
    # not only wind: a sampled model parameter (any pytree)
    mass = S.Sampled(lambda mass: {"mass": mass}, mass=S.Normal(870.0, 10.0))
    assert mass.sample(KEY, 4)["mass"].shape == (4,)
    with pytest.raises(ValueError, match="'mas' is not a parameter of build; it takes mass"):
        S.Sampled(lambda mass: mass, mas=1.0)
    with pytest.raises(ValueError, match="build needs direction"):
        S.Sampled(_log_shear, speed=1.0)


def test_order_survives_a_pytree_round_trip(everything):
    # JAX rebuilds dicts with sorted keys; the names' order (the sweep's parameter axis) and
    # the fields' order must not change through jit
    back = eqx.filter_jit(lambda d: d)(everything)
    assert back.names == everything.names and tuple(back.families) == tuple(everything.families)
    item = S.Sampled(dict, zeta=1.0, alpha=2.0)
    assert jax.tree.unflatten(*reversed(jax.tree.flatten(item))).names == ("zeta", "alpha")
