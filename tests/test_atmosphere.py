"""The atmosphere interface and its models against published tables and hand formulas.

References typed here, independent of the library's constants:

- U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562): R* = 8.31432 J/(mol K),
  M0 = 28.9644 kg/kmol, γ = 1.4; sea level 288.15 K, 101 325 Pa, 1.2250 kg/m³,
  340.294 m/s; Table I at 5000 m geometric: 255.676 K, 5.4048e4 Pa.
- Stevens & Lewis, *Aircraft Control and Simulation*, subroutine ADC: ρ0 = 2.377e-3
  slug/ft³, tfac = 1 − 0.703e-5 h (h in ft), T = 519 tfac °R (390 °R from 35 000 ft),
  ρ = ρ0 tfac^4.14, a = sqrt(1.4 · 1716.3 T) ft/s.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

R_AIR = 8.31432 / 28.9644e-3  # J/(kg K), US76's R*/M0
GAMMA = 1.4

# US76 Table I, geometric 5000 m, printed to 6 and 5 significant digits.
Z_5KM, T_5KM, P_5KM = 5000.0, 255.676, 5.4048e4
T_TABLE_ATOL = 5e-4  # K, half a unit of the table's last printed digit
P_TABLE_RTOL = 1e-5  # 0.5 Pa in 54 048 Pa, the table's last printed digit


# --- US76 with a temperature offset ------------------------------------------------------


def test_us76_hot_day_at_sea_level():
    """ISA + 15 K at 0 m: T = 303.15 K, standard pressure, ρ = p/(R T), a = sqrt(γ R T).

    All exact arithmetic on the standard's sea-level values: agreement to rounding (1e-12).
    """
    air = ja.US76(temperature_offset=15.0)(0.0)
    t, p = 288.15 + 15.0, 101325.0
    np.testing.assert_allclose(air.temperature, t, rtol=1e-12)
    np.testing.assert_allclose(air.pressure, p, rtol=1e-12)
    np.testing.assert_allclose(air.density, p / (R_AIR * t), rtol=1e-12)
    np.testing.assert_allclose(air.speed_of_sound, np.sqrt(GAMMA * R_AIR * t), rtol=1e-12)
    # Four-digit cross-check: 101325 / (287.053 · 303.15) = 1.1644 kg/m³.
    np.testing.assert_allclose(air.density, 1.1644, rtol=1e-4)


def test_us76_hot_day_at_5km_against_table():
    """ISA + 15 K at 5000 m geometric from US76 Table I (T 255.676 K, p 54 048 Pa).

    Tolerances: the table's printed precision (0.5 mK, 0.5 Pa), carried into ρ and a.
    """
    air = ja.US76(temperature_offset=15.0)(Z_5KM)
    t = T_5KM + 15.0
    np.testing.assert_allclose(air.temperature, t, atol=T_TABLE_ATOL)
    np.testing.assert_allclose(air.pressure, P_5KM, rtol=P_TABLE_RTOL)
    np.testing.assert_allclose(air.density, P_5KM / (R_AIR * t), rtol=P_TABLE_RTOL + 2e-6)
    np.testing.assert_allclose(air.speed_of_sound, np.sqrt(GAMMA * R_AIR * t), rtol=1e-6)


def test_us76_zero_offset_is_the_standard_exactly():
    """ΔT = 0 (given explicitly, also as a traced leaf under jit) is bit-identical to US76()."""
    h = jnp.linspace(-2000.0, 86000.0, 1001)
    standard = jax.vmap(ja.US76())(h)
    explicit = jax.vmap(ja.US76(temperature_offset=0.0))(h)
    for a, b in zip(standard, explicit, strict=True):
        np.testing.assert_array_equal(a, b)
    jitted = jax.jit(jax.vmap(lambda atm, z: atm(z), in_axes=(None, 0)))
    for a, b in zip(jitted(ja.US76(), h), jitted(ja.US76(temperature_offset=0.0), h), strict=True):
        np.testing.assert_array_equal(a, b)


def test_us76_offset_keeps_float32():
    """A float32 altitude gives float32 air even with a float64 offset (x64 is on here).

    The float32 values agree with the float64 ones to float32 rounding (1e-6 relative).
    """
    atm = ja.US76(temperature_offset=jnp.asarray(-12.5, jnp.float64))
    air32 = atm(jnp.float32(3000.0))
    air64 = atm(3000.0)
    for a, b in zip(air32, air64, strict=True):
        assert a.dtype == jnp.float32
        np.testing.assert_allclose(a, b, rtol=1e-6)


def test_us76_density_gradient_with_respect_to_offset():
    """``jax.grad`` of ρ = p/(R T) in ΔT is −p/(R T²), and of a = sqrt(γ R T) is a/(2 T).

    The pressure does not depend on ΔT, so these are exact derivatives: 1e-10 relative.
    """
    h, offset = 3000.0, 10.0

    def density(dt):
        return ja.US76(temperature_offset=dt)(h).density

    def speed_of_sound(dt):
        return ja.US76(temperature_offset=dt)(h).speed_of_sound

    air = ja.US76(temperature_offset=offset)(h)
    t, p = float(air.temperature), float(air.pressure)
    np.testing.assert_allclose(jax.grad(density)(offset), -p / (R_AIR * t**2), rtol=1e-10)
    a = np.sqrt(GAMMA * R_AIR * t)
    np.testing.assert_allclose(jax.grad(speed_of_sound)(offset), a / (2.0 * t), rtol=1e-10)


def test_us76_vmap_over_offsets():
    """A batch of hot and cold days at 5000 m: T = T_table + ΔT, p = p_table, ρ = p/(R T).

    Built inside ``jax.vmap`` and as one batched module under ``eqx.filter_vmap``; table
    tolerances as in ``test_us76_hot_day_at_5km_against_table``.
    """
    offsets = jnp.array([-30.0, -10.0, 0.0, 5.0, 15.0, 35.0])
    inside = jax.vmap(lambda dt: ja.US76(temperature_offset=dt)(Z_5KM))(offsets)
    batched = eqx.filter_vmap(lambda atm: atm(Z_5KM))(ja.US76(temperature_offset=offsets))
    t = T_5KM + np.asarray(offsets)
    for air in (inside, batched):
        assert air.temperature.shape == offsets.shape
        np.testing.assert_allclose(air.temperature, t, atol=T_TABLE_ATOL)
        np.testing.assert_allclose(air.pressure, P_5KM, rtol=P_TABLE_RTOL)
        np.testing.assert_allclose(air.density, P_5KM / (R_AIR * t), rtol=P_TABLE_RTOL + 3e-6)
    for a, b in zip(inside, batched, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-15)


@pytest.mark.parametrize("offset", [float("nan"), float("inf"), -200.0])
def test_us76_rejects_bad_offsets(offset):
    with pytest.raises(ValueError, match="temperature_offset"):
        ja.US76(temperature_offset=offset)


# --- ConstantAtmosphere ------------------------------------------------------------------


def test_constant_atmosphere_defaults_are_us76_sea_level_everywhere():
    """Defaults: the published US76 sea level (1.2250 kg/m³ to 1e-4, 340.294 m/s to 1e-6)."""
    atm = ja.ConstantAtmosphere()
    for h in (-500.0, 0.0, 3000.0, 20000.0, 80000.0):
        air = atm(h)
        np.testing.assert_allclose(air.temperature, 288.15, rtol=1e-15)
        np.testing.assert_allclose(air.pressure, 101325.0, rtol=1e-15)
        np.testing.assert_allclose(air.density, 1.2250, rtol=1e-4)
        np.testing.assert_allclose(air.speed_of_sound, 340.294, rtol=1e-6)
        np.testing.assert_allclose(air.density, 101325.0 / (R_AIR * 288.15), rtol=1e-12)


def test_constant_atmosphere_matches_us76_where_built_from_it():
    """Built from US76's T and p at 1000 m, its density there is US76's: same p/(R T), 1e-12."""
    ref = ja.US76()(1000.0)
    atm = ja.ConstantAtmosphere(temperature=ref.temperature, pressure=ref.pressure)
    for h in (0.0, 1000.0, 9000.0):
        air = atm(h)
        np.testing.assert_allclose(air.density / ref.density, 1.0, rtol=1e-12)
        np.testing.assert_allclose(air.speed_of_sound / ref.speed_of_sound, 1.0, rtol=1e-12)


def test_constant_atmosphere_dtype_and_batch():
    atm = ja.ConstantAtmosphere(temperature=250.0, pressure=60000.0)
    assert atm(jnp.float32(100.0)).density.dtype == jnp.float32
    assert atm(100).density.dtype == jnp.float64  # an integer altitude is promoted
    rho = jax.vmap(atm)(jnp.linspace(0.0, 5000.0, 4))
    np.testing.assert_allclose(rho.density, 60000.0 / (R_AIR * 250.0), rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs", [dict(temperature=-5.0), dict(temperature=0.0), dict(pressure=-1.0)]
)
def test_constant_atmosphere_rejects_non_positive(kwargs):
    with pytest.raises(ValueError, match="must be finite and positive"):
        ja.ConstantAtmosphere(**kwargs)


# --- Stevens & Lewis ---------------------------------------------------------------------

FT = 0.3048  # m, exact (international foot)
SLUG = 0.45359237 * 9.80665 / FT  # kg: 1 lbf s²/ft, from the exact pound and g0
SLUG_PER_FT3 = SLUG / FT**3  # kg/m³ per slug/ft³, 515.37882


@pytest.mark.parametrize("h_ft", [0.0, 10000.0, 30000.0, 40000.0])
def test_stevens_lewis_atmosphere_is_the_book_formula(h_ft):
    """The book's ADC formulas in book units, converted here.

    1e-8 relative: the library's slug (14.5939029 kg) is rounded at the 9th digit.
    """
    tfac = 1.0 - 0.703e-5 * h_ft
    t_rankine = 390.0 if h_ft >= 35000.0 else 519.0 * tfac
    rho = 2.377e-3 * tfac**4.14 * SLUG_PER_FT3
    a = np.sqrt(1.4 * 1716.3 * t_rankine) * FT
    air = ja.atmosphere.StevensLewisAtmosphere()(h_ft * FT)
    np.testing.assert_allclose(air.temperature, t_rankine * 5.0 / 9.0, rtol=1e-12)
    np.testing.assert_allclose(air.density, rho, rtol=1e-8)
    np.testing.assert_allclose(air.speed_of_sound, a, rtol=1e-12)
    np.testing.assert_allclose(air.pressure, rho * 287.05287 * t_rankine * 5.0 / 9.0, rtol=1e-8)


def test_stevens_lewis_sea_level_density():
    """ρ0 = 2.377e-3 slug/ft³ is 1.22506 kg/m³ (to the 6 digits printed here)."""
    air = ja.StevensLewisAtmosphere()(0.0)
    np.testing.assert_allclose(air.density, 1.22506, rtol=1e-5)


def test_old_stevens_lewis_name_is_deprecated():
    with pytest.warns(DeprecationWarning, match=r"jaxaero\.atmosphere\.StevensLewisAtmosphere"):
        cls = ja.aircraft.StevensLewisAtmosphere
    assert cls is ja.atmosphere.StevensLewisAtmosphere is ja.StevensLewisAtmosphere
    assert issubclass(cls, ja.AbstractAtmosphere)
    with pytest.raises(AttributeError):
        ja.aircraft.NoSuchAtmosphere  # noqa: B018


# --- the interface -----------------------------------------------------------------------


class ColdThinAir(ja.AbstractAtmosphere):
    """A user atmosphere: 250 K and 60 kPa everywhere, its air data typed by hand."""

    temperature: float = eqx.field(converter=jnp.asarray, default=250.0)

    def __call__(self, altitude):
        z = jnp.asarray(altitude)
        t = self.temperature.astype(z.dtype) + jnp.zeros_like(z)
        p = jnp.full_like(t, 60000.0)
        return ja.AtmosphereState(t, p, p / (R_AIR * t), jnp.sqrt(GAMMA * R_AIR * t))


def test_abstract_atmosphere_cannot_be_instantiated():
    with pytest.raises(TypeError):
        ja.AbstractAtmosphere()
    for cls in (ja.US76, ja.ConstantAtmosphere, ja.atmosphere.StevensLewisAtmosphere):
        assert issubclass(cls, ja.AbstractAtmosphere)


@pytest.mark.slow
def test_user_atmosphere_flies():
    """A user subclass flown for 1 s is the atmosphere the model uses.

    The Mach number is airspeed over the user's hand-typed speed of sound (1e-12), and the
    flight equals one through ``ConstantAtmosphere`` with the same T and p (the two give
    the same ρ and a to rounding; 1e-9 relative covers the solver's response to it).
    """
    aircraft = ja.aircraft.aerobatic()
    ts = jnp.linspace(0.0, 1.0, 11)
    controls = ja.PointMassInputs(alpha=0.05, beta=0.0, roll_rate=0.0, throttle=0.8)

    def fly(atmosphere):
        model = ja.PointMassQuaternion(aircraft, atmosphere=atmosphere)
        y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=60.0)
        tr = ja.simulate(model, y0, t1=1.0, ts=ts, controls=controls, rtol=1e-10, atol=1e-10)
        assert tr.success
        return tr

    user = fly(ColdThinAir())
    a = np.sqrt(GAMMA * R_AIR * 250.0)
    np.testing.assert_allclose(user.mach, user.airspeed / a, rtol=1e-12)
    same = fly(ja.ConstantAtmosphere(temperature=250.0, pressure=60000.0))
    np.testing.assert_allclose(user.position_n, same.position_n, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(user.velocity_o, same.velocity_o, rtol=1e-9, atol=1e-9)
