"""The wind-field families against independent references (DESIGN.md §3, §8 rung 2).

Every numerical check compares with something computed another way: central
finite differences, the published closed forms (Oseguera-Bowles, Dryden and von
Kármán spectra by scipy quadrature), SciPy's splines, a brute-force search, or
sampling statistics with their estimated standard errors.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from scipy import integrate, optimize
from scipy.interpolate import make_interp_spline

import jaxaero.wind as W

KEY = jax.random.key(20240611)


# --------------------------------------------------------------------------- helpers


@eqx.filter_jit
def _evaluate_jit(field, p, t):
    grad, dt = jax.jacfwd(field, argnums=(0, 1))(p, t)
    return field(p, t), grad, dt


def _evaluate(field, p, t):
    """(V, dV/dr (3x3), dV/dt (3,)) at one point, by forward-mode AD, jitted.

    p and t are made arrays first so that filter_jit traces them (no recompiles); every
    test uses this one compiled function per field, to keep compilation time down.
    """
    return _evaluate_jit(field, jnp.asarray(p, dtype=float), jnp.asarray(t, dtype=float))


def _value(field, p, t):
    return _evaluate(field, p, t)[0]


def _jacobians(field, p, t):
    return _evaluate(field, p, t)[1:]


def _at_points(field, points, times):
    """(values, dV/dr, dV/dt) at many points, stacked."""
    out = [
        _evaluate(field, p, t) for p, t in zip(np.asarray(points), np.asarray(times), strict=True)
    ]
    return tuple(jnp.stack(o) for o in zip(*out, strict=True))


@eqx.filter_jit
def _over_fields(fields, p, t):
    """(values, dV/dr) of each field of a stacked batch at one point."""
    return jax.vmap(lambda f: (f(p, t), jax.jacfwd(f)(p, t)))(fields)


def _central_differences(field, p, t, hx, ht):
    """(dV/dr, dV/dt) by central differences with steps hx (m) and ht (s)."""
    cols = [(_value(field, p + hx * e, t) - _value(field, p - hx * e, t)) / (2 * hx)
            for e in np.eye(3)]  # fmt: skip
    dt = (_value(field, p, t + ht) - _value(field, p, t - ht)) / (2 * ht)
    return np.stack(cols, axis=1), dt  # grad[output component, input coordinate]


def _check_derivatives(field, points, hx, ht, rtol, atol):
    for p, t in points:
        p, t = np.asarray(p, dtype=float), float(t)
        _, grad, dt = _evaluate(field, p, t)
        grad_fd, dt_fd = _central_differences(field, p, t, hx, ht)
        assert np.all(np.isfinite(grad)) and np.all(np.isfinite(dt)), (p, t)
        scale = atol + rtol * max(float(jnp.max(jnp.abs(grad))), float(jnp.max(jnp.abs(dt))))
        np.testing.assert_allclose(grad, grad_fd, rtol=0, atol=scale, err_msg=f"grad at {p}, {t}")
        np.testing.assert_allclose(dt, dt_fd, rtol=0, atol=scale, err_msg=f"d/dt at {p}, {t}")


def _vortex(r, t, omega):
    """Solid-body rotation of the air at the rate vector omega (rad/s): V = omega x r."""
    return jnp.cross(omega, r)


def _pulsing(r, t, params):
    """A time-dependent, spatially varying Function field."""
    a, f = params
    return a * jnp.array([jnp.sin(f * t) * r[1], r[0] * r[2] * 1e-3, jnp.cos(0.01 * r[0] + t)])


def _gridded_truth(x, y, z, t=0.0, xp=jnp):
    """A smooth analytic field (m/s) sampled for the gridded tests; length scales >= 250 m."""
    u = 3 * xp.sin(x / 400 + 0.3) * xp.cos(y / 300) + z / 500
    v = 2 * xp.cos(x / 500 - 0.2) * xp.exp(z / 800) + 0.5 * xp.sin(t / 30) * xp.cos(y / 400)
    w = 0.5 * xp.sin(y / 250 + z / 350) + 0.2 * xp.cos(t / 40 + x / 600)
    return xp.stack([u, v, w], axis=-1)


def _grid(spacing, nt=0):
    x = np.arange(0.0, 2000.0 + 1e-9, spacing)
    y = np.arange(0.0, 1500.0 + 1e-9, spacing)
    z = np.arange(-1000.0, 1e-9, spacing)
    if nt:
        t = np.linspace(0.0, 120.0, nt)
        T, Z, Y, X = np.meshgrid(t, z, y, x, indexing="ij")
        return x, y, z, t, _gridded_truth(X, Y, Z, T, xp=np)
    Z, Y, X = np.meshgrid(z, y, x, indexing="ij")
    return x, y, z, None, _gridded_truth(X, Y, Z, xp=np)


@pytest.fixture(scope="module")
def gridded3():
    x, y, z, _, values = _grid(50.0)
    return W.Gridded(values, x=x, y=y, z=z), (x, y, z, values)


@pytest.fixture(scope="module")
def gridded4():
    x, y, z, t, values = _grid(100.0, nt=13)
    return W.Gridded(values, x=x, y=y, z=z, t=t), (x, y, z, t, values)


# --------------------------------------------------------------------------- derivatives


def _families():
    """(name, field, points (p, t), fd step in m, fd step in s)."""
    gust = W.DiscreteGust([1.0, -2.0, 0.5], start_time=2.0, duration=4.0)
    travel = W.TravellingGust(
        [0.5, 2.0, -1.0], [3.0, 4.0, 0.0], length=120.0, speed=7.0, start=10.0
    )
    burst = W.Downburst((100.0, -50.0), max_outflow=18.0)
    cases = [
        ("constant", W.Constant([3.0, -2.0, 0.5]), [((10.0, 20.0, -30.0), 1.0)], 1e-3, 1e-3),
        (
            "function_vortex",
            W.Function(_vortex, jnp.array([0.1, -0.2, 0.3])),
            [((10.0, 20.0, -30.0), 0.0), ((-500.0, 3.0, -2.0), 5.0)],
            1e-3,
            1e-3,
        ),
        (
            "function_pulsing",
            W.Function(_pulsing, (jnp.array(0.7), jnp.array(0.3))),
            [((10.0, 20.0, -30.0), 1.3), ((-50.0, 3.0, -200.0), 5.0)],
            1e-3,
            1e-4,
        ),
        (
            "linear_shear",
            W.LinearShear([5.0, 1.0, 0.2], [0.01, -0.003, 0.001], reference_altitude=100.0),
            [((0.0, 0.0, -50.0), 0.0), ((300.0, -20.0, 10.0), 2.0)],
            1e-3,
            1e-3,
        ),
        (
            "log_shear",
            W.LogShear([8.0, -3.0, 0.0]),
            # log branch, near/inside the cubic blend (h_b = e*z0 = 0.124 m), at the
            # ground and below it; fd steps (1e-4 m) below the blend region's scale
            [
                ((0.0, 0.0, -300.0), 0.0),
                ((0.0, 0.0, -6.096), 0.0),
                ((0.0, 0.0, -0.5), 0.0),
                ((0.0, 0.0, -0.1), 0.0),
                ((0.0, 0.0, -0.03), 0.0),
                ((0.0, 0.0, 2.0), 0.0),
            ],
            1e-5,
            1e-3,
        ),
        (
            "discrete_gust",
            gust,
            # before, at the start edge, rising, peak, falling, at the end edge, after
            [((0.0, 0.0, -100.0), t) for t in (0.0, 2.0, 3.0, 4.0, 5.3, 6.0, 9.0)],
            1e-3,
            1e-6,
        ),
        (
            "travelling_gust",
            travel,
            # s = d.r - 10 - 7t at t = 1: the edges are at d.r = 17 and 137
            [
                ((17.0 * 0.6, 17.0 * 0.8, -50.0), 1.0),
                ((40.0 * 0.6, 40.0 * 0.8, 0.0), 1.0),
                ((77.0 * 0.6, 77.0 * 0.8, 5.0), 1.0),
                ((137.0 * 0.6, 137.0 * 0.8, -5.0), 1.0),
                ((300.0, 0.0, 0.0), 1.0),
            ],
            1e-5,
            1e-7,
        ),
        (
            "downburst",
            burst,
            # on the axis, 1 um and 1 mm off it, at r ~ R, far out, at/below the ground
            [
                ((100.0, -50.0, -67.0), 0.0),
                ((100.0 + 1e-6, -50.0, -67.0), 0.0),
                ((100.0, -50.0 + 1e-3, -30.0), 0.0),
                ((100.0 + 800.0, -50.0 + 700.0, -100.0), 0.0),
                ((3000.0, 2000.0, -400.0), 0.0),
                ((600.0, -50.0, 0.0), 0.0),
                ((100.0, 450.0, 20.0), 0.0),
            ],
            1e-6,  # the odd continuation at h = 0 is C1, not C2: fd error O(h) there
            1e-3,
        ),
        (
            "sum",
            W.Constant([1.0, 2.0, 0.0])
            + W.LinearShear([0.0, 1.0, 0.0], [0.01, 0.0, 0.0])
            + gust
            + burst
            + travel,
            [((120.0, -40.0, -60.0), 3.0), ((50.0, 60.0, -20.0), 5.5)],
            1e-4,
            1e-5,
        ),
    ]
    for spectrum in ("von_karman", "dryden"):
        turb = W.FrozenTurbulence(KEY, 1.5, 300.0, advection_n=(10.0, -4.0, 0.5), spectrum=spectrum)
        points = [((0.0, 0.0, 0.0), 0.0), ((123.0, -456.0, -789.0), 12.5)]
        # highest wavenumber 1e3/300 = 3.3 rad/m; fd error ~ (k h)^2/6 ~ 2e-12 at h = 1e-6
        cases.append((f"turbulence_{spectrum}", turb, points, 1e-6, 1e-6))
    return cases


@pytest.mark.parametrize("name,field,points,hx,ht", _families(), ids=[c[0] for c in _families()])
def test_jacfwd_matches_central_differences(name, field, points, hx, ht):
    # Central differences: truncation error ~ h^2 |V'''|/6, round-off ~ 1e-16 |V|/h;
    # with the steps chosen per field both are below 1e-7 of the gradient's scale. At a
    # gust edge one side of the difference is quadratic, so its error is O(h) there:
    # |A| pi^2 h / (2 T^2) = 6e-7 for the discrete gust (h = 1e-6 s, T = 4 s, |A| = 2) and,
    # for the travelling one (length 120 m, speed 7 m/s), 8e-9 in space (h = 1e-5 m) and
    # 4e-9 in time (h = 1e-7 s).
    edge = {"discrete_gust": 1e-6, "travelling_gust": 3e-8}.get(name, 0.0)
    _check_derivatives(field, points, hx, ht, rtol=1e-6, atol=1e-9 + edge)


def test_gridded_jacfwd_matches_central_differences(gridded3, gridded4):
    g3, _ = gridded3
    g4, _ = gridded4
    pts = [((123.0, 456.0, -321.0), 0.0), ((1000.0, 1000.0, -500.0), 0.0), ((5.0, 7.0, -3.0), 0.0)]
    # A piecewise cubic: fd error ~ h^2 |f'''| ~ 1e-8 * 3/400^3 with h = 1e-4 m (tiny);
    # across a knot the spline is C2 (cubic2), so the knot itself is a valid point.
    _check_derivatives(g3, pts, 1e-4, 1e-4, rtol=1e-6, atol=1e-11)
    pts4 = [((123.0, 456.0, -321.0), 33.3), ((1000.0, 1000.0, -500.0), 60.0)]
    _check_derivatives(g4, pts4, 1e-4, 1e-4, rtol=1e-6, atol=1e-11)


def test_curl_of_solid_body_rotation_is_twice_its_rate():
    omega = jnp.array([0.1, -0.2, 0.3])
    field = W.Function(_vortex, omega)
    for p in ([0.0, 0.0, 0.0], [100.0, -20.0, -300.0]):
        grad, _ = _jacobians(field, jnp.asarray(p), jnp.asarray(0.0))
        curl = jnp.array(
            [grad[2, 1] - grad[1, 2], grad[0, 2] - grad[2, 0], grad[1, 0] - grad[0, 1]]
        )
        np.testing.assert_allclose(curl, 2 * omega, rtol=0, atol=1e-15)  # exact (linear field)


# --------------------------------------------------------------------------- shear and gusts


def test_linear_shear_values():
    field = W.LinearShear([5.0, 1.0, 0.2], [0.01, -0.003, 0.001], reference_altitude=100.0)
    out = _value(field, jnp.array([7.0, 8.0, -300.0]), 0.0)  # h = 300: 200 m above h_ref
    np.testing.assert_allclose(out, [7.0, 0.4, 0.4], rtol=1e-14)


def test_log_shear_profile():
    u20 = np.array([8.0, -3.0, 0.0])
    z0 = 0.04572
    field = W.LogShear(u20)
    for h in (0.2, 1.0, 6.096, 50.0, 300.0):
        # MIL-F-8785C: u = u20 ln(h/z0)/ln(20 ft/z0) above the blend altitude
        expected = u20 * math.log(h / z0) / math.log(6.096 / z0)
        np.testing.assert_allclose(_value(field, jnp.array([0.0, 0.0, -h]), 0.0), expected)
    h_b = math.e * z0
    below = [_value(field, jnp.array([0.0, 0.0, -h]), 0.0)[0] for h in np.linspace(0, h_b, 9)]
    assert below[0] == 0.0 and np.all(np.diff(below) > 0)  # monotone to zero at the ground
    assert float(_value(field, jnp.array([0.0, 0.0, 3.0]), 0.0)[0]) == 0.0  # below ground


def test_gust_values():
    gust = W.DiscreteGust([2.0, 0.0, -1.0], start_time=1.0, duration=2.0)
    p = jnp.zeros(3)
    np.testing.assert_allclose(_value(gust, p, 2.0), [2.0, 0.0, -1.0], rtol=1e-14)  # peak
    np.testing.assert_allclose(_value(gust, p, 1.5), [1.0, 0.0, -0.5], rtol=1e-14)  # half
    assert np.all(_value(gust, p, 0.5) == 0) and np.all(_value(gust, p, 3.5) == 0)
    travel = W.TravellingGust([0.0, 3.0, 0.0], [0.0, 0.0, -2.0], length=40.0, speed=5.0, start=0.0)
    # direction normalised to "up"; at t = 2 the gust spans altitudes 10 .. 50 m, peak at 30
    np.testing.assert_allclose(_value(travel, jnp.array([0.0, 0.0, -30.0]), 2.0), [0, 3, 0])
    assert np.all(_value(travel, jnp.array([0.0, 0.0, -5.0]), 2.0) == 0)
    # a flyer at fixed altitude 30 m sees the stationary-profile peak when s = 20
    np.testing.assert_allclose(_value(travel, jnp.array([9.0, 1.0, -30.0]), 2.0)[1], 3.0)


# --------------------------------------------------------------------------- downburst


def _oseguera_bowles(p, lam, R, zs, eps, center):
    """The published form (NASA TM-100632), written directly in NumPy, h >= 0, r > 0."""
    dx, dy = p[0] - center[0], p[1] - center[1]
    r = math.hypot(dx, dy)
    h = -p[2]
    Z = math.exp(-h / zs) - math.exp(-h / eps)
    ur = lam * R**2 / (2 * r) * (-math.expm1(-((r / R) ** 2))) * Z
    w = -lam * (eps * math.expm1(-h / eps) - zs * math.expm1(-h / zs)) * math.exp(-((r / R) ** 2))
    return np.array([ur * dx / r, ur * dy / r, -w])


def test_downburst_matches_published_form():
    burst = W.Downburst((100.0, -50.0), lambda_scale=0.12, radius=900.0, z_star=250.0, epsilon=40.0)
    rng = np.random.default_rng(1)
    for _ in range(20):
        r = rng.uniform(1e-4, 3000.0)
        th = rng.uniform(0, 2 * np.pi)
        p = np.array([100.0 + r * np.cos(th), -50.0 + r * np.sin(th), -rng.uniform(0, 1500)])
        ref = _oseguera_bowles(p, 0.12, 900.0, 250.0, 40.0, (100.0, -50.0))
        np.testing.assert_allclose(_value(burst, jnp.asarray(p), 0.0), ref, rtol=1e-12, atol=1e-13)


def test_downburst_continuity():
    burst = W.Downburst((0.0, 0.0), max_outflow=22.0, radius=1200.0)
    rng = np.random.default_rng(2)
    pts = np.column_stack(
        [rng.uniform(-3000, 3000, 200), rng.uniform(-3000, 3000, 200), rng.uniform(-1500, 100, 200)]
    )
    pts[:10, :2] = rng.normal(scale=1e-3, size=(10, 2))  # right next to the axis
    _, grads, _ = _at_points(burst, jnp.asarray(pts), jnp.zeros(len(pts)))
    div = jnp.trace(grads, axis1=1, axis2=2)
    size = jnp.linalg.norm(grads, axis=(1, 2))
    # exact continuity: only round-off remains, ~1e-16 of the gradient terms
    assert float(jnp.max(jnp.abs(div) / size)) < 1e-12


def test_downburst_max_outflow_value_and_location():
    R, zs, eps, umax = 1000.0, 200.0, 30.0, 20.0
    burst = W.Downburst((0.0, 0.0), max_outflow=umax, radius=R, z_star=zs, epsilon=eps)

    def speed(rh):
        v = _value(burst, jnp.array([rh[0], 0.0, -rh[1]]), 0.0)
        return float(jnp.hypot(v[0], v[1]))

    # brute force on a coarse grid, then a local optimiser
    rs, hs = np.linspace(100, 3000, 59), np.linspace(1, 400, 81)
    best = max((speed((r, h)), r, h) for r in rs for h in hs)
    res = optimize.minimize(lambda rh: -speed(rh), best[1:], method="Nelder-Mead",
                            options={"xatol": 1e-4, "fatol": 1e-12})  # fmt: skip
    # location from the formulas: r*/R solves 2x^2 e^{-x^2} = 1 - e^{-x^2};
    # h* = z* eps ln(z*/eps)/(z* - eps)
    x_star = optimize.brentq(lambda x: 2 * x * x * math.exp(-x * x) - 1 + math.exp(-x * x), 0.5, 2)
    h_star = zs * eps * math.log(zs / eps) / (zs - eps)
    np.testing.assert_allclose(-res.fun, umax, rtol=1e-8)
    np.testing.assert_allclose(res.x, [x_star * R, h_star], rtol=1e-4)
    np.testing.assert_allclose(float(burst.max_outflow_radius), x_star * R, rtol=1e-12)
    np.testing.assert_allclose(float(burst.max_outflow_altitude), h_star, rtol=1e-12)
    # the downdraft on the axis well above the ground: w -> -lambda (z* - eps)
    lam = float(burst.lambda_scale)
    np.testing.assert_allclose(_value(burst, jnp.array([0.0, 0.0, -5000.0]), 0.0)[2],
                               lam * (zs - eps), rtol=1e-10)  # fmt: skip


def test_downburst_below_ground_is_reflection():
    burst = W.Downburst((0.0, 0.0), max_outflow=15.0)
    above = _value(burst, jnp.array([700.0, 300.0, -40.0]), 0.0)
    below = _value(burst, jnp.array([700.0, 300.0, 40.0]), 0.0)
    np.testing.assert_allclose(below, [-above[0], -above[1], above[2]], rtol=1e-14)


# --------------------------------------------------------------------------- turbulence


def _quad_spectra(spectrum, k1, kappa_max=np.inf, kappa_min=0.0):
    """One-sided 1-D spectra (units of sigma^2 L) from E(k) by quadrature (Pope 6.216)."""
    E = lambda k: float(W.energy_spectrum(k, spectrum))  # noqa: E731
    lo = max(k1, kappa_min)
    e11 = integrate.quad(lambda k: E(k) / k * (1 - k1**2 / k**2), lo, kappa_max, limit=400)[0]
    e22 = integrate.quad(lambda k: E(k) / k * (1 + k1**2 / k**2) / 2, lo, kappa_max, limit=400)[0]
    return e11, e22


def _textbook(spectrum, x):
    """MIL-F-8785C / MIL-HDBK-1797 Phi_u, Phi_v (one-sided, units sigma^2 L), x = L*Omega."""
    if spectrum == "dryden":
        return 2 / np.pi / (1 + x**2), (1 + 3 * x**2) / (np.pi * (1 + x**2) ** 2)
    ax2 = (1.339 * x) ** 2
    return 2 / np.pi / (1 + ax2) ** (5 / 6), (1 + 8 / 3 * ax2) / (np.pi * (1 + ax2) ** (11 / 6))


@pytest.mark.parametrize("spectrum", ["von_karman", "dryden"])
def test_energy_spectrum_normalisation_and_textbook_1d_spectra(spectrum):
    total = integrate.quad(lambda k: float(W.energy_spectrum(k, spectrum)), 0, np.inf, limit=400)
    np.testing.assert_allclose(total[0], 1.5, rtol=1e-8)  # int E dk = 3/2 sigma^2
    for x in (0.05, 0.3, 1.0, 3.0, 10.0):
        e11, e22 = _quad_spectra(spectrum, x)
        pu, pv = _textbook(spectrum, x)
        # exact for Dryden; von Karman differs only through a = 1.33898 vs the rounded 1.339
        np.testing.assert_allclose([e11, e22], [pu, pv], rtol=2e-4)


@eqx.filter_jit
def _sample_lines(fields, s):
    """Turbulence along lines through 0 along north, east, down: (keys, 3 lines, len(s), 3)."""

    def one(f):
        def line(d):
            return jax.vmap(lambda si: f(si * d, 0.0))(s)

        return jax.vmap(line)(jnp.eye(3))

    return jax.lax.map(one, fields)


@pytest.mark.parametrize("spectrum", ["von_karman", "dryden"])
def test_turbulence_variance_and_spectra(spectrum):
    sigma, L, n_keys, n, kappa_max = 2.0, 100.0, 96, 1024, 50.0
    dx = L / 20  # Nyquist k L = 20 pi = 63 > kappa_max: no aliasing
    fields = eqx.filter_vmap(
        lambda k: W.FrozenTurbulence(k, sigma, L, spectrum=spectrum, kappa_range=(1e-2, kappa_max))
    )(jax.random.split(KEY, n_keys))
    u = np.asarray(_sample_lines(fields, jnp.arange(n) * dx))

    # Variance per component, averaged over the lines of each realisation, then over the
    # independent realisations; its standard error from their spread. Expected: sigma^2
    # times the band's share f of the energy (the spectrum is not renormalised).
    f = integrate.quad(lambda k: float(W.energy_spectrum(k, spectrum)), 1e-2, kappa_max,
                       limit=400)[0] / 1.5  # fmt: skip
    var = (u**2).mean(axis=(1, 2)) / sigma**2  # (keys, 3)
    se = var.std(axis=0, ddof=1) / np.sqrt(n_keys)
    assert np.all(np.abs(var.mean(axis=0) - f) < 5 * se), (var.mean(axis=0), f, se)
    assert np.all(se < 0.02)  # the test has teeth: 5 se < 10 %

    # Spectra along the lines (Hann window, one-sided, so that sum Phi dOmega = variance),
    # averaged over the three lines and in bands of L*Omega, compared with the band-limited
    # spectra of E(k) by quadrature.
    win = np.hanning(n)
    spec = dx / (np.pi * np.sum(win**2)) * np.abs(np.fft.rfft(u * win[:, None], axis=2)) ** 2
    longitudinal = np.mean([spec[:, i, :, i] for i in range(3)], axis=0) / (sigma**2 * L)
    transverse = np.mean([spec[:, i, :, j] for i in range(3) for j in range(3) if i != j], axis=0)
    transverse = transverse / (sigma**2 * L)
    x = 2 * np.pi * np.fft.rfftfreq(n, dx) * L
    edges = [0.3, 0.7, 1.5, 3.0, 6.0]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = (x >= lo) & (x < hi)
        ref = np.array([_quad_spectra(spectrum, xi, kappa_max, 1e-2) for xi in x[m]]).mean(axis=0)
        for est, r in ((longitudinal, ref[0]), (transverse, ref[1])):
            ratio = est[:, m].mean(axis=1) / r
            se = ratio.std(ddof=1) / np.sqrt(n_keys)
            # sampling error (5 se) plus 2 % for the window's leakage over the band
            assert abs(ratio.mean() - 1) < 5 * se + 0.02, (lo, hi, ratio.mean(), se)
            assert se < 0.06


def test_turbulence_is_divergence_free():
    for spectrum in ("von_karman", "dryden"):
        turb = W.FrozenTurbulence(KEY, 3.0, 533.4, advection_n=(20.0, 0.0, 0.0), spectrum=spectrum)
        pts = jax.random.uniform(jax.random.key(3), (100, 3), minval=-5000.0, maxval=5000.0)
        _, grads, _ = _at_points(turb, pts, jnp.full(len(pts), 7.0))
        div = jnp.trace(grads, axis1=1, axis2=2)
        size = jnp.linalg.norm(grads, axis=(1, 2))
        # each mode is exactly solenoidal (e_n . k_n = 0 to round-off, ~1e-16)
        assert float(jnp.max(jnp.abs(div) / size)) < 1e-12


def test_turbulence_keys_and_vmap():
    p, t = jnp.array([10.0, -20.0, -300.0]), jnp.asarray(4.0)
    a = W.FrozenTurbulence(jax.random.key(5), 1.0, 200.0)
    b = W.FrozenTurbulence(jax.random.key(5), 1.0, 200.0)
    c = W.FrozenTurbulence(jax.random.key(6), 1.0, 200.0)
    assert np.array_equal(_value(a, p, t), _value(b, p, t))
    assert not np.allclose(_value(a, p, t), _value(c, p, t))
    keys = jax.random.split(KEY, 6)
    batch = eqx.filter_vmap(lambda k: W.FrozenTurbulence(k, sigma=1.2, length_scale=300.0))(keys)
    loop = [W.FrozenTurbulence(k, sigma=1.2, length_scale=300.0) for k in keys]
    out, _ = _over_fields(batch, p, t)
    np.testing.assert_allclose(
        out, np.stack([_value(f, p, t) for f in loop]), rtol=1e-12, atol=1e-14
    )
    # sigma and L enter at call time: the realisation is the same, the field scales with sigma
    np.testing.assert_allclose(
        _value(W.FrozenTurbulence(jax.random.key(5), 2.5, 200.0), p, t),
        2.5 * _value(a, p, t),
        rtol=1e-13,
    )


def test_turbulence_advection():
    # frozen: the field at (r, t) equals the field at (r - U t, 0)
    turb = W.FrozenTurbulence(KEY, 1.0, 300.0, advection_n=(12.0, -3.0, 0.5))
    p, t = jnp.array([100.0, 50.0, -400.0]), 9.0
    np.testing.assert_allclose(
        _value(turb, p, t), _value(turb, p - jnp.array([12.0, -3.0, 0.5]) * t, 0.0), rtol=1e-12
    )


def test_mil_spec_table():
    # MIL-F-8785C Fig. 7: moderate (1e-3) at 7500 ft: 10.1 ft/s; at 10000 ft by linear
    # interpolation between 7500 ft (10.1) and 15000 ft (8.0): 9.4 ft/s
    sigma, L = W.mil_spec_turbulence("moderate", 10000 * 0.3048)
    np.testing.assert_allclose(float(sigma), 9.4 * 0.3048, rtol=1e-12)
    np.testing.assert_allclose(float(L), 1750 * 0.3048, rtol=1e-12)
    sigma, _ = W.mil_spec_turbulence("severe", 25000 * 0.3048)
    np.testing.assert_allclose(float(sigma), 20.0 * 0.3048, rtol=1e-12)
    turb = W.FrozenTurbulence.mil_spec(KEY, "light", 3750 * 0.3048, spectrum="dryden")
    np.testing.assert_allclose(float(turb.sigma), 7.4 * 0.3048, rtol=1e-12)


# --------------------------------------------------------------------------- gridded


def _spline_reference(x, y, z, t, values, q, tq=None):
    """Tensor-product not-a-knot cubic spline by successive 1-D SciPy splines."""
    v = make_interp_spline(x, values, k=3, axis=-2)(q[0])  # (..., nz, ny, 3)
    v = make_interp_spline(y, v, k=3, axis=-2)(q[1])
    v = make_interp_spline(z, v, k=3, axis=-2)(q[2])
    if t is not None:
        v = make_interp_spline(t, v, k=3, axis=0)(tq)
    return v


def test_gridded_nodes_and_scipy_spline(gridded3, gridded4):
    g3, (x, y, z, values) = gridded3
    rng = np.random.default_rng(4)
    for _ in range(10):  # at the knots: the data, to round-off
        i, j, k = rng.integers(len(x)), rng.integers(len(y)), rng.integers(len(z))
        out = _value(g3, jnp.array([x[i], y[j], z[k]]), 0.0)
        np.testing.assert_allclose(out, values[k, j, i], rtol=0, atol=1e-12)
    for _ in range(5):  # between knots: SciPy's tensor-product spline
        q = rng.uniform([0, 0, -1000], [2000, 1500, 0])
        ref = _spline_reference(x, y, z, None, values, q)
        np.testing.assert_allclose(_value(g3, jnp.asarray(q), 0.0), ref, rtol=0, atol=1e-11)
    g4, (x, y, z, t, values) = gridded4
    for _ in range(5):
        i, j, k, n = rng.integers(len(x)), rng.integers(len(y)), rng.integers(len(z)), 4
        out = _value(g4, jnp.array([x[i], y[j], z[k]]), t[n])
        np.testing.assert_allclose(out, values[n, k, j, i], rtol=0, atol=1e-12)
    for _ in range(3):
        q, tq = rng.uniform([0, 0, -1000], [2000, 1500, 0]), rng.uniform(0, 120)
        ref = _spline_reference(x, y, z, t, values, q, tq)
        np.testing.assert_allclose(_value(g4, jnp.asarray(q), tq), ref, rtol=0, atol=1e-11)


def test_gridded_accuracy_against_analytic_field(gridded3):
    g50, _ = gridded3
    rng = np.random.default_rng(5)
    q = jnp.asarray(rng.uniform([0, 0, -1000], [2000, 1500, 0], size=(100, 3)))
    truth = _gridded_truth(q[:, 0], q[:, 1], q[:, 2])
    truth_grad = jax.jit(jax.vmap(jax.jacfwd(lambda r: _gridded_truth(r[0], r[1], r[2]))))(q)
    vals, grads, _ = _at_points(g50, q, jnp.zeros(len(q)))
    err, derr = float(jnp.max(jnp.abs(vals - truth))), float(jnp.max(jnp.abs(grads - truth_grad)))
    # Cubic spline error ~ (5/384) h^4 |f''''| per axis: with h = 50 m, amplitude 3 m/s and
    # length 300 m, 3 * 5/384 * (50/300)^4 = 3e-5 m/s; gradient ~ h^3 |f''''|/24 ~ 3e-6 1/s
    # (the not-a-knot ends are less accurate, hence the factor 3 margins). Being the exact
    # tensor-product spline (test above), the error is fourth order in h.
    assert err < 1e-4 and derr < 1e-5, (err, derr)


def test_gridded_time_accuracy(gridded4):
    g4, _ = gridded4
    rng = np.random.default_rng(6)
    q = rng.uniform([0, 0, -1000], [2000, 1500, 0], size=(50, 3))
    tq = rng.uniform(0, 120, size=50)
    vals, _, dt = _at_points(g4, jnp.asarray(q), jnp.asarray(tq))
    truth = _gridded_truth(q[:, 0], q[:, 1], q[:, 2], tq, xp=np)
    dt_truth = jax.jit(jax.vmap(jax.jacfwd(_gridded_truth, argnums=3)))(
        q[:, 0], q[:, 1], q[:, 2], tq
    )
    # h = 100 m, 10 s: (5/384) (100/300)^4 * 3 = 5e-4 m/s in space dominates
    assert float(jnp.max(jnp.abs(vals - truth))) < 2e-3
    # time derivative: (10 s)^3/24 * 0.5/30^4 ~ 3e-5 1/s^2 ... plus space error / 30 s
    assert float(jnp.max(jnp.abs(dt - dt_truth))) < 2e-4


def test_gridded_outside_and_single_knot_axes():
    x, y, z, _, values = _grid(250.0)
    clamp = W.Gridded(values, x=x, y=y, z=z)
    nan = W.Gridded(values, x=x, y=y, z=z, outside="nan")
    extrap = W.Gridded(values, x=x, y=y, z=z, outside="extrapolate")
    out_p, face_p = jnp.array([2500.0, 700.0, -300.0]), jnp.array([2000.0, 700.0, -300.0])
    np.testing.assert_allclose(_value(clamp, out_p, 0.0), _value(clamp, face_p, 0.0), rtol=1e-14)
    assert np.all(np.isnan(_value(nan, out_p, 0.0)))
    assert np.all(np.isfinite(_value(extrap, out_p, 0.0)))
    assert not np.allclose(_value(extrap, out_p, 0.0), _value(clamp, out_p, 0.0))
    # a sounding (one knot in x and y): a 1-D not-a-knot spline in z, uniform horizontally
    zs = np.array([-3000.0, -2000.0, -1200.0, -600.0, -250.0, -50.0, 0.0])
    prof = np.random.default_rng(7).normal(size=(len(zs), 1, 1, 3))
    sounding = W.Gridded(prof, x=[0.0], y=[0.0], z=zs)
    ref = make_interp_spline(zs, prof[:, 0, 0], k=3)
    for zq in (-2500.0, -700.0, -10.0):
        np.testing.assert_allclose(
            _value(sounding, jnp.array([1e4, -3e3, zq]), 0.0), ref(zq), rtol=0, atol=1e-12
        )
    grad, _ = _jacobians(sounding, jnp.array([5.0, 5.0, -700.0]), jnp.asarray(0.0))
    np.testing.assert_allclose(grad[:, :2], 0.0)
    np.testing.assert_allclose(grad[:, 2], ref(-700.0, 1), rtol=1e-10)


def test_gridded_from_xarray():
    x, y, z, t, values = _grid(250.0, nt=3)
    grid = W.Gridded(values, x=x, y=y, z=z, t=t)
    dims = ("time", "z", "y", "x")
    ds = xr.Dataset(
        {c: (dims, values[..., i]) for i, c in enumerate("uvw")},
        coords={"time": t, "z": z, "y": y, "x": x},
    )
    from_ds = W.Gridded.from_xarray(ds, t="time")
    # meteorological layout: u east, v north, w up; altitude levels listed top-down; datetime
    stamps = np.datetime64("2024-06-01T12:00") + (t * 1e3).astype("timedelta64[ms]")
    met = xr.Dataset(
        {
            "U": (("t", "alt", "e", "n"), values[:, ::-1, :, :, 1]),
            "V": (("t", "alt", "e", "n"), values[:, ::-1, :, :, 0]),
            "W": (("t", "alt", "e", "n"), -values[:, ::-1, :, :, 2]),
        },
        coords={"t": stamps, "alt": -z[::-1], "e": y, "n": x},
    )
    met = met.isel(alt=slice(None, None, -1))  # descending altitude coordinate
    from_met = W.Gridded.from_xarray(
        met, "U", "V", "W", x="n", y="e", z="alt", t="t", components="enu", z_positive="up"
    )
    rng = np.random.default_rng(8)
    for _ in range(5):
        p = jnp.asarray(rng.uniform([0, 0, -1000], [2000, 1500, 0]))
        tq = rng.uniform(0, 120)
        ref = _value(grid, p, tq)
        np.testing.assert_allclose(_value(from_ds, p, tq), ref, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(_value(from_met, p, tq), ref, rtol=1e-12, atol=1e-12)


# --------------------------------------------------------------------------- batching


def _eight(kind):
    rng = np.random.default_rng(9)
    r = lambda *s: rng.uniform(0.5, 1.5, size=s)  # noqa: E731
    if kind == "constant":
        return [W.Constant(r(3)) for _ in range(8)]
    if kind == "function":
        return [W.Function(_vortex, jnp.asarray(r(3) * 0.1)) for _ in range(8)]
    if kind == "linear_shear":
        return [W.LinearShear(r(3), 0.01 * r(3), 10 * r()) for _ in range(8)]
    if kind == "log_shear":
        return [W.LogShear(r(3), 6.096 * r(), 0.04 * r()) for _ in range(8)]
    if kind == "discrete_gust":
        return [W.DiscreteGust(r(3), r(), 2 * r()) for _ in range(8)]
    if kind == "travelling_gust":
        return [W.TravellingGust(r(3), r(3), 100 * r(), 5 * r(), 20 * r()) for _ in range(8)]
    if kind == "downburst":
        return [W.Downburst(100 * r(2), 15 * r(), radius=900 * r()) for _ in range(8)]
    if kind == "turbulence":
        keys = jax.random.split(KEY, 8)
        return [W.FrozenTurbulence(k, r(), 300 * r(), num_modes=32) for k in keys]
    if kind == "gridded":
        x, y, z, t, values = _grid(250.0, nt=3)
        return [W.Gridded(values * r(), x=x, y=y, z=z, t=t) for _ in range(8)]
    if kind == "sum":
        return [W.Constant(r(3)) + W.DiscreteGust(r(3), 1.0, 2 * r()) for _ in range(8)]
    raise AssertionError(kind)


@pytest.mark.parametrize(
    "kind",
    [
        "constant", "function", "linear_shear", "log_shear", "discrete_gust",
        "travelling_gust", "downburst", "turbulence", "gridded", "sum",
    ],
)  # fmt: skip
def test_vmap_over_stack_equals_loop(kind):
    fields = _eight(kind)
    p, t = jnp.array([120.0, 80.0, -35.0]), jnp.asarray(1.7)
    batched = _over_fields(W.stack(fields), p, t)
    loop = [(_value(f, p, t), _jacobians(f, p, t)[0]) for f in fields]
    np.testing.assert_allclose(batched[0], np.stack([v for v, _ in loop]), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(batched[1], np.stack([g for _, g in loop]), rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------- parameters


def _param_cases():
    """(id, build(*params) -> field, params): gradients flow through construction too."""
    x, y, z, _, values = _grid(250.0)
    turb = W.FrozenTurbulence(KEY, 1.0, 100.0)
    return [
        ("linear_shear", lambda g, h: W.LinearShear([5.0, 1.0, 0.2], g, h),
         [[0.01, -0.003, 0.001], 100.0]),
        ("log_shear", lambda u, h, z0: W.LogShear(u, h, z0), [[8.0, -3.0, 0.5], 6.0, 0.05]),
        ("discrete_gust", lambda a, t0, d: W.DiscreteGust(a, t0, d), [[1.0, 2.0, 3.0], 0.5, 2.0]),
        ("travelling_gust", lambda d, l, c, s0: W.TravellingGust([1.0, 2.0, 3.0], d, l, c, s0),
         [[1.0, 2.0, 0.5], 200.0, 5.0, 3.0]),
        ("downburst", lambda c, u, r, zs, e: W.Downburst(c, u, radius=r, z_star=zs, epsilon=e),
         [[30.0, -20.0], 20.0, 700.0, 200.0, 30.0]),
        ("downburst_lambda", lambda lam: W.Downburst((30.0, -20.0), lambda_scale=lam), [0.1]),
        # sigma, L and the advection enter at call time: swap them into a built realisation
        ("turbulence", lambda s, l, u: eqx.tree_at(
            lambda f: (f.sigma, f.length_scale, f.advection_n), turb, (s, l, u)),
         [2.0, 300.0, [5.0, 1.0, 0.0]]),
        ("gridded", lambda v: W.Gridded(v, x=x, y=y, z=z), [values]),
    ]  # fmt: skip


@pytest.mark.parametrize("build,params", [c[1:] for c in _param_cases()],
                         ids=[c[0] for c in _param_cases()])  # fmt: skip
def test_parameter_gradients_match_finite_differences(build, params):
    p, t = jnp.array([300.0, 150.0, -120.0]), jnp.asarray(1.2)
    weights = jnp.array([0.3, -0.7, 1.1])
    params = [jnp.asarray(q, dtype=float) for q in params]
    loss = jax.jit(lambda ps: jnp.dot(weights, build(*ps)(p, t)))
    grads = jax.jit(jax.grad(loss))(params)
    rng = np.random.default_rng(10)
    for i, leaf in enumerate(params):
        flat = np.asarray(leaf).ravel()
        for j in rng.choice(flat.size, size=min(flat.size, 4), replace=False):
            h = 1e-6 * max(1.0, abs(flat[j]))
            bumped = []
            for sign in (1, -1):
                moved = flat.copy()
                moved[j] += sign * h
                bumped.append([jnp.asarray(moved.reshape(leaf.shape)) if k == i else q
                               for k, q in enumerate(params)])  # fmt: skip
            fd = (loss(bumped[0]) - loss(bumped[1])) / (2 * h)
            # central differences: relative truncation ~ h^2 ~ 1e-12, round-off ~ 1e-10
            np.testing.assert_allclose(np.ravel(grads[i])[j], fd, rtol=1e-6, atol=1e-9,
                                       err_msg=f"parameter {i}, element {j}")  # fmt: skip


# --------------------------------------------------------------------------- dtypes


def test_float32():
    f32 = np.float32
    p32, t32 = jnp.asarray([100.0, 50.0, -80.0], dtype=jnp.float32), jnp.float32(1.0)
    x, y, z, _, values = _grid(250.0)
    fields = [
        W.LinearShear(np.array([5, 1, 0], f32), np.array([0.01, 0, 0], f32), f32(10)),
        W.LogShear(np.array([8, -3, 0], f32), f32(6.096), f32(0.04572)),
        W.DiscreteGust(np.array([1, 2, 3], f32), f32(0.5), f32(2.0)),
        W.TravellingGust(np.array([1, 2, 3], f32), np.array([1, 0, 0], f32), f32(300.0)),
        W.Downburst(np.array([0, 0], f32), f32(20.0), radius=f32(1000), z_star=f32(200),
                    epsilon=f32(30)),
        W.FrozenTurbulence(KEY, f32(2.0), f32(300.0), advection_n=np.zeros(3, f32)),
        W.Gridded(values.astype(f32), x=x.astype(f32), y=y.astype(f32), z=z.astype(f32)),
    ]  # fmt: skip
    for field in fields:  # dtypes without compiling
        out = jax.eval_shape(lambda f: _evaluate_jit(f, p32, t32), field)
        assert all(o.dtype == jnp.float32 for o in out), type(field).__name__
    # values and derivatives against the same parameters in float64 (one sum, to compile less)
    total = sum(fields[1:], fields[0])
    total64 = jax.tree.map(lambda a: a.astype(float) if eqx.is_inexact_array(a) else a, total)
    got = _evaluate_jit(total, p32, t32)
    ref = _evaluate(total64, p32.astype(float), 1.0)
    for g, r in zip(got, ref, strict=True):
        # float32 round-off (~6e-8) amplified by at most a few hundred operations
        np.testing.assert_allclose(g, r, rtol=1e-4, atol=1e-5 * float(jnp.max(jnp.abs(r))))


# --------------------------------------------------------------------------- bad input


def _small_grid(**kwargs):
    args = dict(values=np.zeros((3, 2, 2, 3)), x=[0.0, 1.0], y=[0.0, 1.0], z=[0.0, 1.0, 2.0])
    return W.Gridded(**{**args, **kwargs})


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: W.LinearShear([1.0, 2.0], [0.0, 0.0, 0.0]), "wind_at_reference"),
        (lambda: W.LinearShear([1.0, 2.0, 0.0], [0.0, 0.0, 0.0], [1.0, 2.0]), "reference_altitude"),
        (lambda: W.LinearShear([1.0, 2.0, 0.0], [[0.0, 0.0, 0.0]] * 2), "gradient"),
        (lambda: W.LogShear([1.0, 0.0, 0.0], roughness_length=0.0), "roughness_length"),
        (lambda: W.LogShear([1.0, 0.0, 0.0], reference_altitude=0.1), "reference_altitude"),
        (lambda: W.DiscreteGust([1.0, 0.0, 0.0], 0.0, 0.0), "duration"),
        (lambda: W.DiscreteGust([1.0, 0.0, 0.0], 0.0, -1.0), "duration"),
        (lambda: W.DiscreteGust([1.0, 0.0], 0.0, 1.0), "amplitude"),
        (lambda: W.TravellingGust([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 10.0), "direction"),
        (lambda: W.TravellingGust([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], -10.0), "length"),
        (lambda: W.Downburst((0.0, 0.0), 10.0, radius=0.0), "radius"),
        (lambda: W.Downburst((0.0, 0.0, 0.0), 10.0), "center_ne"),
        (lambda: W.Downburst((0.0, 0.0)), "max_outflow"),
        (lambda: W.Downburst((0.0, 0.0), 10.0, lambda_scale=0.1), "lambda_scale"),
        (lambda: W.Downburst((0.0, 0.0), -10.0), "max_outflow"),
        (lambda: W.Downburst((0.0, 0.0), 10.0, epsilon=300.0), "epsilon"),
        (lambda: W.FrozenTurbulence(KEY, 0.0, 100.0), "sigma"),
        (lambda: W.FrozenTurbulence(KEY, 1.0, -100.0), "length_scale"),
        (lambda: W.FrozenTurbulence(KEY, 1.0, 100.0, spectrum="kolmogorov"), "spectrum"),
        (lambda: W.FrozenTurbulence(KEY, 1.0, 100.0, kappa_range=(10.0, 1.0)), "kappa_range"),
        (lambda: W.FrozenTurbulence(KEY, 1.0, 100.0, num_modes=0), "num_modes"),
        (lambda: W.FrozenTurbulence(0, 1.0, 100.0), "key"),
        (lambda: W.FrozenTurbulence(KEY, 1.0, 100.0, advection_n=(1.0, 2.0)), "advection_n"),
        (lambda: _small_grid(z=[0.0, 2.0, 1.0]), "z"),
        (lambda: _small_grid(values=np.zeros((3, 2, 2, 2))), "values"),
        (lambda: _small_grid(values=np.zeros((2, 3, 2, 3))), "values"),
        (lambda: _small_grid(t=[0.0, 1.0]), "values"),
        (lambda: _small_grid(t=[1.0, 0.0], values=np.zeros((2, 3, 2, 2, 3))), "t"),
        (lambda: _small_grid(method="quintic"), "method"),
        (lambda: _small_grid(outside="wrap"), "outside"),
        (lambda: _small_grid(z_positive="sideways"), "z_positive"),
        (lambda: W.mil_spec_turbulence("extreme", 3000.0), "intensity"),
        (lambda: W.mil_spec_turbulence("light", 100.0), "altitude"),
    ],
)  # fmt: skip
def test_bad_input_raises_value_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_construction_is_traceable():
    # value checks are skipped for traced parameters, so fields can be built under jit/vmap
    p = jnp.array([10.0, 20.0, -30.0])

    @jax.jit
    def build_and_eval(d):
        gust = W.DiscreteGust([1.0, 0.0, 0.0], 0.0, d)
        burst = W.Downburst((0.0, 0.0), 10.0 * d, radius=500.0 * d)
        turb = W.FrozenTurbulence(KEY, d, 100.0 * d)
        shear = W.LogShear([1.0, 0.0, 0.0], roughness_length=0.01 * d)
        return gust(p, 0.5) + burst(p, 0.0) + turb(p, 0.0) + shear(p, 0.0)

    eager = (
        W.DiscreteGust([1.0, 0.0, 0.0], 0.0, 2.0)(p, 0.5)
        + W.Downburst((0.0, 0.0), 20.0, radius=1000.0)(p, 0.0)
        + W.FrozenTurbulence(KEY, 2.0, 200.0)(p, 0.0)
        + W.LogShear([1.0, 0.0, 0.0], roughness_length=0.02)(p, 0.0)
    )
    np.testing.assert_allclose(build_and_eval(2.0), eager, rtol=1e-12)
