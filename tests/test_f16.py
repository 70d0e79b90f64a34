"""The Stevens & Lewis F-16 model against the book's published numbers.

References: B. L. Stevens, F. L. Lewis (and E. N. Johnson, 3rd ed.), *Aircraft
Control and Simulation*: Table 3.5-2 (check case of the state equations), §3.6
(trim: steady level flight at 502 ft/s, the speed sweep of Table 3.6-2 and the
coordinated-turn example). Table sources and their cross-checks are described in
``jaxaero/aircraft/_f16_data.py``.

**Why public implementations disagree on P-dot and R-dot of Table 3.5-2.** The
check case was computed with the program of the book's first edition (Stevens'
1992 MATLAB ``f16.m`` keeps it), which (i) uses a rounded reciprocal mass
RM = 1.57e-3 1/slug (m = 636.94 slug, not 20500/32.17 = 637.24) and the inertia
coefficients c1 ... c9 of the moment equations rounded to 4 digits, and (ii) reads
the CL table printed there and in the 3rd edition's Appendix A. Many public
implementations carry a second CL table instead (AeroBenchVV — which otherwise
keeps the 1992 constants — and its ports, gym_socks, ...;
``_f16_data.CL_TABLE_ALT``) that differs at alpha = 15-25 deg, exactly where the
check case (alpha = 28.6 deg, |beta| = 11.5 deg) interpolates: their Cl is
0.00093 larger, and they print P-dot = 12.829 (+1.6 %) and R-dot = 0.5841
(+0.5 %) with the other eleven derivatives unchanged. Copies that also read
DLDR(alpha 30, beta -10) as 0.000 instead of -0.002 print 12.656 and 0.5814.
Implementations that write the moment equations with the exact inertia
expressions (XPQ, XQR, GAM of the later editions' listing) miss P-dot, Q-dot,
R-dot by 2e-4, 7e-5, 1e-4 relative, and with m = W/g also VT-dot, alpha-dot,
beta-dot by 4e-4, 2e-4, 1e-5 — visible at the printed precision, but small. It is
not the sign convention of Ixz (flipping it takes R-dot from 0.58 to 0.165), nor
the engine momentum term (HX = 0 moves Q-dot in the third digit, P-dot by
2e-4 only), nor floating-point precision (float32 agrees to 3e-7).
``test_check_case_variants`` and ``test_check_case_rules_out_ixz_sign_and_engine_momentum``
compute each variant.
"""

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from f16_book import adc, f16_state_derivative, inertia_coefficients

from jaxaero.aircraft import _f16_data as data
from jaxaero.aircraft._f16_model import (
    BOOK_TABLES,
    F16Tables,
    cl,
    cm,
    cn,
    cx,
    cz,
    damp,
    dlda,
    dldr,
    dnda,
    dndr,
    f16_aero,
    pdot,
    tgear,
    thrust,
)

# Table 3.5-2: state, controls, xcg and the published derivatives.
CHECK_X = np.array(
    [500.0, 0.5, -0.2, -1.0, 1.0, -1.0, 0.7, -0.8, 0.9, 1000.0, 900.0, 10000.0, 90.0]
)
CHECK_U = np.array([0.9, 20.0, -15.0, -20.0])
CHECK_XCG = 0.4
PUBLISHED = np.array(
    [
        -75.23724, -0.8813491, -0.4759990, 2.505734, 0.3250820, 2.145926,
        12.62679, 0.9649671, 0.5809759, 342.4439, -266.7707, 248.1241, -58.68999,
    ]
)  # fmt: skip
#: One unit in the 7th (last printed) significant digit of each published value.
PUBLISHED_UNIT = 10.0 ** (np.floor(np.log10(np.abs(PUBLISHED))) - 6)
#: Tolerance of the check case: 3 units of the last printed digit (relative <= 3e-6).
#: (The Fortran listing is single precision.) We see at most 1.8 units (Q-dot).
CHECK_TOL_UNITS = 3.0

_deriv = jax.jit(f16_state_derivative, static_argnames=("constants", "smooth"))


def _units_off(xd):
    return np.abs(np.asarray(xd) - PUBLISHED) / PUBLISHED_UNIT


def test_check_case_table_3_5_2():
    """All 13 derivatives of Table 3.5-2 to within 3 units of the 7th significant digit."""
    xd = _deriv(CHECK_X, CHECK_U, CHECK_XCG)
    assert xd.shape == (13,) and xd.dtype == jnp.float64
    units = _units_off(xd)
    assert np.all(units <= CHECK_TOL_UNITS), units


@pytest.mark.parametrize(
    "variant, expected",
    [
        # The other CL table in circulation: P-dot, R-dot off in the 2nd-3rd digit.
        ("cl_alt", {6: 12.82897, 8: 0.5841226}),
        # DLDR(alpha=30, beta=-10) = 0.000 instead of -0.002, alone and with the other CL.
        ("dldr_zero", {6: 12.45345, 8: 0.5782781}),
        ("cl_alt+dldr_zero", {6: 12.65563, 8: 0.5814248}),
        # Exact mass and inertia coefficients instead of the listing's rounded ones.
        (
            "exact",
            {0: -75.20961, 1: -0.8811922, 2: -0.4760058, 6: 12.62427, 7: 0.9649047, 8: 0.5809157},
        ),
    ],
)
def test_check_case_variants(variant, expected):
    """The published numbers are missed, in the places stated, by each alternative."""
    tables, constants = BOOK_TABLES, "listing"
    if "cl_alt" in variant:
        tables = tables._replace(cl=data.CL_TABLE_ALT)
    if "dldr_zero" in variant:
        dldr_table = data.DLDR_TABLE.copy()
        dldr_table[2, 8] = 0.0
        tables = tables._replace(dldr=dldr_table)
    if variant == "exact":
        constants = "exact"
    xd = np.asarray(_deriv(CHECK_X, CHECK_U, CHECK_XCG, constants=constants, tables=tables))
    units = _units_off(xd)
    for i, value in expected.items():
        assert xd[i] == pytest.approx(value, rel=1e-6)
        assert units[i] > 10 * CHECK_TOL_UNITS
    others = [i for i in range(13) if i not in expected]
    assert np.all(units[others] <= CHECK_TOL_UNITS)


def _moment_rates(xd_ref_inputs, c, hx):
    """P-dot, Q-dot, R-dot of the check case with inertia coefficients ``c`` and momentum ``hx``."""
    coef, qbar = xd_ref_inputs
    c1, c2, c3, c4, c5, c6, c7, c8, c9 = c
    p, q, r = CHECK_X[6:9]
    qs = qbar * data.S_FT2
    qsb = qs * data.B_FT
    p_dot = (c2 * p + c1 * r + c4 * hx) * q + qsb * (c3 * coef.cl + c4 * coef.cn)
    q_dot = (c5 * p - c7 * hx) * r + c6 * (r * r - p * p) + qs * data.CBAR_FT * c7 * coef.cm
    r_dot = (c8 * p - c2 * r + c9 * hx) * q + qsb * (c4 * coef.cl + c9 * coef.cn)
    return np.array([p_dot, q_dot, r_dot])


def test_check_case_rules_out_ixz_sign_and_engine_momentum():
    """Neither the sign of Ixz nor the HX term explains the P-dot/R-dot disagreement."""
    alpha, beta = CHECK_X[1] * data.RTOD, CHECK_X[2] * data.RTOD
    coef = jax.jit(f16_aero)(alpha, beta, 500.0, *CHECK_X[6:9], *CHECK_U[1:], CHECK_XCG)
    inputs = (coef, adc(500.0, 10000.0).qbar_psf)
    listing = _moment_rates(inputs, data.LISTING_INERTIA_COEFFS, data.HX_SLUGFT2PS)
    np.testing.assert_allclose(listing, PUBLISHED[6:9], rtol=3e-6)
    # The listing's rounded c1..c9 are the exact ones to 4 digits.
    np.testing.assert_allclose(data.LISTING_INERTIA_COEFFS, inertia_coefficients(), rtol=6e-4)
    flipped = _moment_rates(inputs, inertia_coefficients(ixz=-data.IXZ_SLUGFT2), data.HX_SLUGFT2PS)
    assert flipped[2] == pytest.approx(0.165, abs=1e-3)  # R-dot collapses
    no_hx = _moment_rates(inputs, data.LISTING_INERTIA_COEFFS, 0.0)
    assert no_hx[1] == pytest.approx(0.96748, abs=1e-4)  # Q-dot moves in the 3rd digit
    assert abs(no_hx[0] - PUBLISHED[6]) < 1e-3  # P-dot barely moves: the CL table is the cause


# ---------------------------------------------------------------------------
# Trim
# ---------------------------------------------------------------------------


def _level_state(y, vt, h):
    """Wings-level, non-climbing flight: theta = alpha, power = tgear(throttle)."""
    throttle, elevator, alpha = y
    zero = jnp.zeros_like(alpha)
    x = jnp.stack(
        [vt, alpha, zero, zero, alpha, zero, zero, zero, zero, zero, zero, h, tgear(throttle)]
    )
    return x, jnp.stack([throttle, elevator, zero, zero])


def _level_residual(y, args):
    vt, h, xcg = args
    x, u = _level_state(y, vt, h)
    xd = f16_state_derivative(x, u, xcg)
    return xd[jnp.array([0, 1, 7])]  # VT-dot, alpha-dot, Q-dot


@jax.jit
def _solve_level(vt, h, xcg, y0):
    sol = optx.root_find(
        _level_residual, optx.Newton(rtol=1e-12, atol=1e-12), y0, args=(vt, h, xcg), max_steps=60
    )
    return sol.value, sol.result


@pytest.mark.slow
def test_trim_level_502():
    """§3.6: VT 502 ft/s, h 0, xcg 0.35 -> alpha 0.03691 rad, throttle 0.1385, el -0.7588 deg."""
    y, result = _solve_level(502.0, 0.0, 0.35, jnp.array([0.2, 0.0, 0.03]))
    assert result == optx.RESULTS.successful
    throttle, elevator, alpha = np.asarray(y)
    # Half a unit of the last printed digit, plus 20 % for the book's simplex trimmer.
    assert alpha == pytest.approx(0.03691, abs=0.6e-5)
    assert throttle == pytest.approx(0.1385, abs=0.6e-4)
    assert elevator == pytest.approx(-0.7588, abs=0.6e-4)
    x, u = _level_state(y, 502.0, 0.0)
    assert np.max(np.abs(np.asarray(f16_state_derivative(x, u, 0.35))[[0, 1, 2, 6, 7, 8]])) < 1e-9


@pytest.mark.parametrize(
    "row",
    [("150", "0.619", "34.6", "0.173"), ("300", "0.122", "8.49", "-0.591"),
     ("500", "0.137", "2.14", "-0.756"), ("800", "0.378", "-0.045", "-0.943")],
)  # fmt: skip
def test_trim_level_speed_sweep(row):
    """Table 3.6-2 (3rd ed.; h = 0, xcg = 0.35), as quoted in FlightMechanicsSimulator.jl's tests.

    Columns: VT ft/s, throttle, alpha deg, elevator deg, printed to the decimals shown;
    tolerance 0.6 of a unit in the last printed decimal.
    """

    def unit(text):
        return 10.0 ** -len(text.split(".")[1])

    vt, throttle, alpha_deg, elevator = (float(v) for v in row)
    y0 = jnp.array([0.3, 0.0, 0.8 * np.deg2rad(alpha_deg)])
    y, result = _solve_level(vt, 0.0, 0.35, y0)
    assert result == optx.RESULTS.successful
    got_throttle, got_elevator, got_alpha = np.asarray(y)
    assert abs(got_throttle - throttle) <= 0.6 * unit(row[1])
    assert abs(np.rad2deg(got_alpha) - alpha_deg) <= 0.6 * unit(row[2])
    assert abs(got_elevator - elevator) <= 0.6 * unit(row[3])


# Coordinated turn, psi-dot = 0.3 rad/s, VT = 502 ft/s, h = 0, gamma = 0, xcg = 0.35
# (§3.6 example, 3rd ed. p. 192; quoted identically by FlightMechanicsSimulator.jl and
# the archimedes F-16 example tests).
TURN = dict(
    throttle=8.349601e-1, elevator=-1.481766, aileron=9.553108e-2, rudder=-4.118124e-1,
    alpha=2.392628e-1, beta=5.061803e-4, phi=1.366289, theta=5.000808e-2,
    p=-1.499617e-2, q=2.933811e-1, r=6.084932e-2, power=6.412363e1,
)  # fmt: skip
TURN_RATE, TURN_VT = 0.3, 502.0


def _turn_state(y):
    """The book's coordinated-turn and rate-of-climb constraints (eqs. 3.6-5/3.6-7, gamma = 0)."""
    throttle, elevator, aileron, rudder, alpha, beta = y
    g_turn = TURN_RATE * TURN_VT / data.G_FTPS2
    a = 1.0 - g_turn * jnp.tan(alpha) * jnp.sin(beta)
    phi = jnp.arctan(g_turn * jnp.cos(beta) / (jnp.cos(alpha) * a))
    theta = jnp.arctan(
        (jnp.sin(phi) * jnp.sin(beta) + jnp.cos(phi) * jnp.sin(alpha) * jnp.cos(beta))
        / (jnp.cos(alpha) * jnp.cos(beta))
    )
    p = -TURN_RATE * jnp.sin(theta)
    q = TURN_RATE * jnp.sin(phi) * jnp.cos(theta)
    r = TURN_RATE * jnp.cos(phi) * jnp.cos(theta)
    zero = jnp.zeros_like(alpha)
    x = jnp.stack(
        [TURN_VT + zero, alpha, beta, phi, theta, zero, p, q, r, zero, zero, zero, tgear(throttle)]
    )
    return x, jnp.stack([throttle, elevator, aileron, rudder])


def _turn_residual(y, args):
    x, u = _turn_state(y)
    return f16_state_derivative(x, u, 0.35)[jnp.array([0, 1, 2, 6, 7, 8])]


def test_trim_coordinated_turn():
    """The published turn trim: constraints, equilibrium, and a Newton solve that finds it again."""
    names = ("throttle", "elevator", "aileron", "rudder", "alpha", "beta")
    published = np.array([TURN[k] for k in names])
    x, u = _turn_state(published)
    x = np.asarray(x)
    np.testing.assert_allclose(
        x[[3, 4, 6, 7, 8, 12]],
        [TURN[k] for k in ("phi", "theta", "p", "q", "r", "power")],
        rtol=1e-6,
    )
    # The published point is an equilibrium of this model (book trimmer's accuracy).
    xd = np.asarray(f16_state_derivative(x, u, 0.35))
    assert abs(xd[0]) < 1e-5 and np.max(np.abs(xd[[1, 2, 6, 7, 8, 11, 12]])) < 1e-4
    assert xd[5] == pytest.approx(TURN_RATE, rel=1e-6)

    y0 = jnp.array([0.8, -1.0, 0.0, 0.0, 0.2, 0.0])
    sol = jax.jit(
        lambda y0: optx.root_find(_turn_residual, optx.Newton(rtol=1e-12, atol=1e-12), y0)
    )(y0)
    assert sol.result == optx.RESULTS.successful
    got = np.asarray(sol.value)
    np.testing.assert_allclose(got[[0, 1, 4]], published[[0, 1, 4]], rtol=1e-5)
    np.testing.assert_allclose(got[[2, 3]], published[[2, 3]], atol=2e-5)  # deg
    np.testing.assert_allclose(got[5], published[5], atol=1e-6)  # rad


# ---------------------------------------------------------------------------
# Tables and lookups
# ---------------------------------------------------------------------------


def test_tables_spot_values_second_sources():
    """Breakpoint values as printed in the book's Appendix A (3rd ed.) and Stevens' 1992 f16.m.

    Also checks the air data, thrust and thrust-vs-throttle numbers computed by two
    independent implementations: the Morelli-based check quoted in
    FlightMechanicsSimulator.jl (Mach 0.46436, qbar 219.72 psf, thrust 1.5912e4 lbf at
    the check case) and that package's F-16 engine test (N at 10 000 ft, 500 ft/s).
    """
    assert float(cx(-10.0, -24.0)) == pytest.approx(-0.099)
    assert float(cx(45.0, 24.0)) == pytest.approx(0.040)
    assert float(cz(25.0, 0.0, 0.0)) == pytest.approx(-1.646)
    assert float(cm(0.0, 0.0)) == pytest.approx(-0.009)
    assert float(cl(25.0, 15.0)) == pytest.approx(-0.049)  # CL_TABLE_ALT: -0.054
    assert float(cl(25.0, -15.0)) == pytest.approx(0.049)  # odd in beta
    assert float(cn(45.0, 30.0)) == pytest.approx(-0.001)
    assert float(dlda(20.0, 30.0)) == pytest.approx(-0.003)
    assert float(dldr(30.0, -10.0)) == pytest.approx(-0.002)
    assert float(dnda(35.0, -20.0)) == pytest.approx(0.016)
    assert float(dndr(-10.0, 30.0)) == pytest.approx(-0.062)
    np.testing.assert_allclose(
        damp(-5.0), [-0.110, 0.852, -0.108, -25.8, -0.026, -0.359, -0.540, -0.363, 0.052]
    )
    assert float(thrust(0.0, 10000.0, 0.6)) == pytest.approx(-710.0)
    assert float(thrust(50.0, 50000.0, 1.0)) == pytest.approx(2310.0)
    assert float(thrust(100.0, 0.0, 1.0)) == pytest.approx(28886.0)
    for (name, row, col), (kept, _, _) in data.TRANSCRIPTION_VARIANTS.items():
        assert getattr(data, name)[row, col] == kept

    air = adc(500.0, 10000.0)
    assert float(air.mach) == pytest.approx(0.46436, abs=5e-6)
    assert float(air.qbar_psf) == pytest.approx(219.72, abs=5e-3)
    assert float(thrust(90.0, 10000.0, air.mach)) == pytest.approx(1.5912e4, abs=0.5)
    lbf_per_newton = 1.0 / 4.4482216152605
    for throttle, newton in [
        (0.0, -940.891895587440),
        (0.5, 27059.3382493741),
        (1.0, 77931.4105074207),
    ]:
        t = float(thrust(tgear(throttle), 10000.0, air.mach))
        assert t == pytest.approx(newton * lbf_per_newton, rel=1e-5)


def _book_segment(s, lo, hi):
    """The book's index logic: K = INT(S) clamped, DA = S - K, L = K + INT(SIGN(1.1, DA))."""
    k = min(max(int(s), lo), hi)
    da = s - k
    return k, da, k + (1 if da >= 0.0 else -1)


def _book_interp2(a, k, da, l, m, db, n):
    """``a`` indexed [first, second] with the book's (offset) indices."""
    v = a[k, m] + abs(da) * (a[l, m] - a[k, m])
    w = a[k, n] + abs(da) * (a[l, n] - a[k, n])
    return v + (w - v) * abs(db)


def _book_lookups(alpha, beta, el, alt, mach):
    """Direct transcription of the book's CX, CZ, CL, DLDA, DAMP, THRUST index arithmetic."""
    k, da, l = _book_segment(0.2 * alpha, -1, 8)
    k, l = k + 2, l + 2
    m, de, n = _book_segment(el / 12.0, -1, 1)
    out = {"cx": _book_interp2(data.CX_TABLE.T, k, da, l, m + 2, de, n + 2)}
    base = data.CZ_TABLE[k] + abs(da) * (data.CZ_TABLE[l] - data.CZ_TABLE[k])
    out["cz"] = base * (1 - (beta / 57.3) ** 2) - 0.19 * (el / 25.0)
    s = 0.2 * abs(beta)
    mb = min(max(int(s), 1), 5)  # IF(M.EQ.0) M=1; IF(M.GE.6) M=5
    db = s - mb
    nb = mb + (1 if db >= 0.0 else -1)
    out["cl"] = _book_interp2(data.CL_TABLE.T, k, da, l, mb, db, nb) * (1.0 if beta >= 0 else -1.0)
    s = 0.1 * beta
    mc = int(s)
    mc = -2 if mc == -3 else min(mc, 2)
    dc = s - mc
    nc = mc + (1 if dc >= 0.0 else -1)
    out["dlda"] = _book_interp2(data.DLDA_TABLE.T, k, da, l, mc + 3, dc, nc + 3)
    out["damp"] = data.DAMP_TABLE[:, k] + abs(da) * (data.DAMP_TABLE[:, l] - data.DAMP_TABLE[:, k])
    i = min(int(1e-4 * alt), 4)
    dh = 1e-4 * alt - i
    mm = min(int(5.0 * mach), 4)
    dm = 5.0 * mach - mm
    b = data.THRUST_MIL_TABLE.T  # [altitude, mach] as the book's B(I, M)
    s_, t_ = (
        b[i, mm] * (1 - dh) + b[i + 1, mm] * dh,
        b[i, mm + 1] * (1 - dh) + b[i + 1, mm + 1] * dh,
    )
    out["thrust_mil"] = s_ + (t_ - s_) * dm
    return out


def test_lookups_reproduce_book_index_arithmetic():
    """Linear lookups equal the book's INT/SIGN algorithm, inside the tables and beyond them."""
    rng = np.random.default_rng(0)
    for _ in range(60):
        alpha = rng.uniform(-20.0, 55.0)
        beta = rng.uniform(-39.0, 39.0)
        el = rng.uniform(-30.0, 30.0)
        alt = rng.uniform(-5000.0, 60000.0)
        mach = rng.uniform(0.0, 1.2)
        ref = _book_lookups(alpha, beta, el, alt, mach)
        assert float(cx(alpha, el)) == pytest.approx(ref["cx"], abs=1e-12)
        assert float(cz(alpha, beta, el)) == pytest.approx(ref["cz"], abs=1e-12)
        assert float(cl(alpha, beta)) == pytest.approx(ref["cl"], abs=1e-12)
        assert float(dlda(alpha, beta)) == pytest.approx(ref["dlda"], abs=1e-12)
        np.testing.assert_allclose(damp(alpha), ref["damp"], atol=1e-12)
        assert float(thrust(50.0, alt, mach)) == pytest.approx(ref["thrust_mil"], rel=1e-12)


def test_engine_pieces():
    """TGEAR, PDOT branches as in the book."""
    assert float(tgear(0.77)) == pytest.approx(64.94 * 0.77)
    assert float(tgear(0.9)) == pytest.approx(217.38 * 0.9 - 117.38)
    assert float(pdot(90.0, 78.262)) == pytest.approx(5.0 * (78.262 - 90.0))  # both above 50
    assert float(pdot(20.0, 80.0)) == pytest.approx((1.9 - 0.036 * 40.0) * 40.0)  # target 60
    assert float(pdot(40.0, 80.0)) == pytest.approx(20.0)  # target 60, rtau(20) = 1
    assert float(pdot(70.0, 30.0)) == pytest.approx(5.0 * (40.0 - 70.0))  # target 40
    assert float(pdot(20.0, 30.0)) == pytest.approx(10.0)  # small step: rtau = 1


def test_smooth_lookups_interpolate_and_are_c1():
    """The smooth option passes through the table values, is C¹, and extrapolates linearly."""
    el, alpha = np.meshgrid(data.ELEVATOR_DEG, data.ALPHA_DEG, indexing="ij")
    at_nodes = jax.jit(jax.vmap(lambda a, e: cx(a, e, smooth=True)))(alpha.ravel(), el.ravel())
    np.testing.assert_allclose(at_nodes.reshape(el.shape), data.CX_TABLE, atol=1e-12)
    beta = np.concatenate([-data.ABS_BETA_DEG[:0:-1], data.ABS_BETA_DEG])
    cl_nodes = jax.jit(jax.vmap(lambda b: cl(25.0, b, smooth=True)))(beta)
    np.testing.assert_allclose(cl_nodes[6:], data.CL_TABLE[:, 7], atol=1e-12)
    np.testing.assert_allclose(cl_nodes[:7], -data.CL_TABLE[::-1, 7], atol=1e-12)

    eps = 1e-7
    around = np.array([25.0 - eps, 25.0 + eps])
    d_smooth = jax.jit(jax.vmap(jax.grad(lambda a: cm(a, 5.0, smooth=True))))(around)
    d_linear = jax.jit(jax.vmap(jax.grad(lambda a: cm(a, 5.0))))(around)
    assert float(d_smooth[0]) == pytest.approx(float(d_smooth[1]), abs=1e-6)
    assert abs(float(d_linear[0] - d_linear[1])) > 1e-4
    d_beta = jax.jit(jax.vmap(jax.grad(lambda b: cl(20.0, b, smooth=True))))(np.array([-eps, eps]))
    assert float(d_beta[0]) == pytest.approx(float(d_beta[1]), abs=1e-6)
    # Beyond the table the smooth lookup is linear (zero second difference).
    far = jax.jit(jax.vmap(lambda a: cz(a, 0.0, 0.0, smooth=True)))(np.array([55.0, 60.0, 65.0]))
    assert abs(float(far[0] - 2 * far[1] + far[2])) < 1e-12
    # The smooth model is a different model: it runs, but is not the check case.
    xd = _deriv(CHECK_X, CHECK_U, CHECK_XCG, smooth=True)
    assert np.all(np.isfinite(xd)) and np.max(_units_off(xd)) > 100.0


# ---------------------------------------------------------------------------
# JAX transformations
# ---------------------------------------------------------------------------


def _batch(n=6, seed=1):
    rng = np.random.default_rng(seed)
    scale_x = np.array([50, 0.1, 0.05, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 100, 100, 3000, 10])
    xs = CHECK_X + scale_x * rng.standard_normal((n, 13))
    us = CHECK_U + np.array([0.05, 3.0, 3.0, 3.0]) * rng.standard_normal((n, 4))
    return xs, us


def test_vmap_equals_loop():
    xs, us = _batch()
    batched = jax.jit(jax.vmap(f16_state_derivative, in_axes=(0, 0, None)))(xs, us, CHECK_XCG)
    looped = np.stack([np.asarray(_deriv(x, u, CHECK_XCG)) for x, u in zip(xs, us, strict=True)])
    np.testing.assert_allclose(batched, looped, rtol=1e-12, atol=1e-12)

    alpha = np.rad2deg(xs[:, 1])
    beta = np.rad2deg(xs[:, 2])
    args = (alpha, beta, xs[:, 0], xs[:, 6], xs[:, 7], xs[:, 8], us[:, 1], us[:, 2], us[:, 3])
    coeffs = jax.jit(jax.vmap(f16_aero))(*args)
    aero = jax.jit(f16_aero)
    for k in range(len(xs)):
        single = aero(*(a[k] for a in args))
        np.testing.assert_allclose(np.array([c[k] for c in coeffs]), np.array(single), rtol=1e-12)


def test_vmap_over_tables():
    """Tables are pytree leaves: a batch of scaled Cm tables is one vmapped call."""
    scales = jnp.array([0.9, 1.0, 1.1])
    batch = jax.vmap(lambda s: BOOK_TABLES._replace(cm=s * jnp.asarray(data.CM_TABLE)))(scales)
    cms = jax.vmap(lambda t: cm(10.0, 3.0, tables=t))(batch)
    np.testing.assert_allclose(cms, scales * float(cm(10.0, 3.0)), rtol=1e-12)


def test_table_gradient_is_the_interpolation_weights():
    """d cm / d table is the bilinear weights, nonzero on the four surrounding points only.

    The lookups contract the tables with dense weight vectors (no gather/scatter), so
    this checks the weights themselves: at alpha = 12.5 deg (halfway between 10 and 15)
    and elevator = 3 deg (a quarter of the way from 0 to 12) they are (0.5, 0.5) x
    (0.75, 0.25).
    """
    g = jax.grad(lambda t: cm(12.5, 3.0, tables=BOOK_TABLES._replace(cm=t)))(
        jnp.asarray(data.CM_TABLE)
    )
    expected = np.zeros(np.shape(data.CM_TABLE))  # (elevator 5, alpha 12)
    i_alpha = 4  # breakpoints -10, -5, 0, 5, 10, 15, ...: 10 deg is index 4
    i_el = 2  # elevator -24, -12, 0, 12, 24 deg
    expected[i_el, i_alpha : i_alpha + 2] = 0.5 * (1 - 0.25)
    expected[i_el + 1, i_alpha : i_alpha + 2] = 0.5 * 0.25
    np.testing.assert_allclose(g, expected, atol=1e-15)


def test_lookup_of_an_array_is_refused():
    with pytest.raises(ValueError, match="jax.vmap"):
        cm(jnp.array([1.0, 2.0]), 0.0)


def test_jacobian_matches_central_differences():
    """jax.jacfwd of the state derivative vs central differences, away from breakpoints."""
    x0 = CHECK_X.copy()
    x0[11] = 12000.0  # 10 000 ft is a thrust-table breakpoint
    u0 = CHECK_U.copy()

    def f(z):
        return f16_state_derivative(z[:13], z[13:], CHECK_XCG)

    z0 = np.concatenate([x0, u0])
    jac = np.asarray(jax.jit(jax.jacfwd(f))(z0))
    assert np.all(np.isfinite(jac))
    steps = 1e-6 * np.maximum(1.0, np.abs(z0))
    shifts = np.diag(steps)
    f_batch = jax.jit(jax.vmap(f))
    fd = (
        (np.asarray(f_batch(z0 + shifts)) - np.asarray(f_batch(z0 - shifts))) / (2 * steps[:, None])
    ).T
    scale = np.maximum(1.0, np.abs(jac))
    np.testing.assert_allclose(jac / scale, fd / scale, atol=1e-6)

    grad_cl = jax.grad(lambda b: f16_aero(20.0, b, 500.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0).cl)
    assert float(grad_cl(0.0)) == pytest.approx(data.CL_TABLE[1, 6] / 5.0)  # right at beta = 0


def test_misuse_raises():
    with pytest.raises(ValueError, match="constants"):
        f16_state_derivative(CHECK_X, CHECK_U, constants="book")
    bad = BOOK_TABLES._replace(cz=np.zeros(11))
    with pytest.raises(ValueError, match="F16Tables.cz"):
        cz(0.0, 0.0, 0.0, tables=bad)
    assert isinstance(BOOK_TABLES, F16Tables)
