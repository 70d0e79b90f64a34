"""Atmosphere models: the interface, U.S. Standard Atmosphere 1976 and others (DESIGN.md §6).

An atmosphere maps a geometric altitude above mean sea level (m) to the air's
temperature, pressure, density and speed of sound (``AtmosphereState``, SI).
``AbstractAtmosphere`` is the interface the flight models call; ``US76`` (with an
optional hot/cold-day temperature offset) is the default, ``ConstantAtmosphere``
the same air everywhere, ``StevensLewisAtmosphere`` the F-16 book's simple model.
"""

import abc
from typing import ClassVar, NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive, concrete
from .._custom_types import Array, Scalar

# U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF, NOAA-S/T 76-1562), Tables 1 and 4.
G0 = 9.80665  # m/s², standard gravity
R_STAR = 8.31432  # J/(mol K), gas constant as adopted by US76
M0 = 28.9644e-3  # kg/mol, sea-level molecular weight of air
R_AIR = R_STAR / M0  # 287.0531 J/(kg K)
GAMMA = 1.4
R0_GEOPOTENTIAL = 6356766.0  # m, effective Earth radius of the geopotential definition
P_SEA_LEVEL = 101325.0  # Pa
T_SEA_LEVEL = 288.15  # K
RHO_SEA_LEVEL = P_SEA_LEVEL / (R_AIR * T_SEA_LEVEL)  # 1.225 kg/m³

# Geopotential base altitudes (m) and temperature lapse rates (K/m) of the seven layers.
_H_BASE = np.array([0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0])
_LAPSE = np.array([-6.5e-3, 0.0, 1.0e-3, 2.8e-3, 0.0, -2.8e-3, -2.0e-3])


def _layer_bases():
    t_base = [T_SEA_LEVEL]
    p_base = [P_SEA_LEVEL]
    for i in range(len(_H_BASE) - 1):
        dh = _H_BASE[i + 1] - _H_BASE[i]
        t0, p0, lapse = t_base[-1], p_base[-1], _LAPSE[i]
        t1 = t0 + lapse * dh
        if lapse == 0.0:
            p1 = p0 * np.exp(-G0 * dh / (R_AIR * t0))
        else:
            p1 = p0 * (t0 / t1) ** (G0 / (R_AIR * lapse))
        t_base.append(t1)
        p_base.append(p1)
    return np.array(t_base), np.array(p_base)


_T_BASE, _P_BASE = _layer_bases()


class AtmosphereState(NamedTuple):
    """Air properties at one point: SI units."""

    temperature: Array  # K
    pressure: Array  # Pa
    density: Array  # kg/m³
    speed_of_sound: Array  # m/s


def geopotential_altitude(altitude: Scalar) -> Array:
    """Geopotential altitude ``H = r0 z / (r0 + z)`` (m) of a geometric altitude ``z`` (m)."""
    return R0_GEOPOTENTIAL * altitude / (R0_GEOPOTENTIAL + altitude)


# The standard's coldest temperature, at its top (84.852 km geopotential, 86 km geometric).
_H_TOP = 84852.0  # m, geopotential
_T_TOP = float(_T_BASE[-1] + _LAPSE[-1] * (_H_TOP - _H_BASE[-1]))  # 186.946 K


def _float_altitude(altitude: Scalar) -> Array:
    """``altitude`` as a floating-point array (integers promoted, float32 kept)."""
    h = jnp.asarray(altitude)
    return h.astype(jnp.result_type(h.dtype, float))


class AbstractAtmosphere(eqx.Module):
    r"""The atmosphere interface: air properties as a function of altitude.

    This is *the* way to supply your own atmosphere: subclass it, hold the
    physical parameters as array fields (so that they can be vmapped over and
    differentiated) and implement ``__call__`` for a single altitude. Every
    flight model accepts one as ``atmosphere=`` and evaluates it at the
    aircraft's geometric altitude above mean sea level (the geodetic height on
    the round Earth). Keep it smooth (C¹) in the altitude where you want
    ``jax.grad`` through a flight, and return the altitude's dtype so that
    float32 flights stay float32.

    For example an isothermal atmosphere,
    $p = p_0 \exp(-g_0 z / (R T))$, $\rho = p / (R T)$, $a = \sqrt{\gamma R T}$::

        import equinox as eqx
        import jax.numpy as jnp
        import jaxaero as ja
        from jaxaero.atmosphere import G0, GAMMA, R_AIR

        class Isothermal(ja.AbstractAtmosphere):
            temperature: float = eqx.field(converter=jnp.asarray, default=288.15)  # K
            surface_pressure: float = eqx.field(converter=jnp.asarray, default=101325.0)  # Pa

            def __call__(self, altitude):
                z = jnp.asarray(altitude)
                t = self.temperature.astype(z.dtype) + jnp.zeros_like(z)
                p = self.surface_pressure.astype(z.dtype) * jnp.exp(-G0 * z / (R_AIR * t))
                return ja.AtmosphereState(t, p, p / (R_AIR * t), jnp.sqrt(GAMMA * R_AIR * t))

        model = ja.PointMassQuaternion(ja.aircraft.aerobatic(), atmosphere=Isothermal())

    ``altitude_range``: the geometric altitudes (m, ``(lowest, highest)``, Python floats)
    between which the atmosphere is defined; ``jaxaero.simulate`` refuses a start outside
    them and ends a flight that leaves them (termination ``"left_atmosphere"``). Default
    ``(-inf, inf)`` (defined everywhere); override it as a class variable.
    """

    altitude_range: ClassVar[tuple[float, float]] = (-np.inf, np.inf)

    @abc.abstractmethod
    def __call__(self, altitude: Scalar) -> AtmosphereState:
        """The air at one altitude.

        **Arguments:**

        - ``altitude``: geometric altitude above mean sea level, m (a scalar).

        **Returns:** an ``AtmosphereState``: temperature (K), pressure (Pa), density
        (kg/m³) and speed of sound (m/s), in the altitude's floating-point dtype.
        """


class US76(AbstractAtmosphere):
    r"""U.S. Standard Atmosphere 1976, the seven layers up to 84.852 km geopotential.

    Called with a geometric altitude above mean sea level (m; on the round
    Earth the geodetic height is used); returns an ``AtmosphereState``.
    Defined from −5 km (the standard's tables start there; below sea level the first
    layer's lapse rate is extrapolated) to 86 km geometric (``altitude_range``; above it
    the top layer's lapse rate would take the temperature below zero, and ``simulate``
    ends a flight that leaves the range with termination ``"left_atmosphere"``). The
    model is smooth within each layer (so ``jax.grad`` works; the lapse rate
    has kinks at layer boundaries, as in the standard itself).

    Sea level: 288.15 K, 101 325 Pa, 1.225 kg/m³, 340.294 m/s.

    A hot or cold day is the standard with a temperature offset $\Delta T$ (ISA + ΔT):

    $$T = T_\mathrm{std}(h) + \Delta T,\quad p = p_\mathrm{std}(h),\quad
    \rho = \frac{p}{R T},\quad a = \sqrt{\gamma R T},$$

    with $T_\mathrm{std}$, $p_\mathrm{std}$ the standard's values at the geopotential
    altitude $h$ of the geometric altitude and $R$ = ``R_AIR``, $\gamma$ = ``GAMMA``.
    This is the convention of performance charts (pressure altitude and ISA
    deviation): the pressure at an altitude is the standard one, so the altitude
    plays the part of pressure altitude, and for $\Delta T \ne 0$ the profile is not
    in hydrostatic balance ($dp/dz \ne -\rho g$). (JSBSim's temperature bias instead
    holds the sea-level pressure and integrates the pressure hydrostatically with
    the offset temperatures.) With $\Delta T = 0$ the numbers are those of the
    standard, bit for bit.

    **Arguments:**

    - ``temperature_offset``: $\Delta T$, K, default 0 (an array leaf: vmap over it,
      differentiate with respect to it). Finite and above −186.946 K (minus the
      standard's coldest temperature, at 86 km), so that the temperature stays
      positive.
    """

    temperature_offset: Scalar = eqx.field(converter=jnp.asarray, default=0.0)
    altitude_range: ClassVar[tuple[float, float]] = (-5000.0, 86000.0)

    def __check_init__(self):
        offset = concrete(self.temperature_offset)
        if offset is not None and (
            offset.dtype == object or not np.all(np.isfinite(offset)) or np.any(offset <= -_T_TOP)
        ):
            raise ValueError(
                "US76: temperature_offset (K) must be finite and greater than "
                f"{-_T_TOP:.3f} K, so that the temperature stays positive up to 86 km; "
                f"got {self.temperature_offset!r}."
            )

    def __call__(self, altitude: Scalar) -> AtmosphereState:
        h = geopotential_altitude(jnp.asarray(altitude))
        dtype = h.dtype

        def layer(values):
            # The layer's constant, by comparisons and selects: the same numbers as a
            # searchsorted + gather, several times cheaper in large batches on CPU.
            out = jnp.asarray(values[0], dtype)
            for base, value in zip(_H_BASE[1:], values[1:], strict=True):
                out = jnp.where(h >= base, jnp.asarray(value, dtype), out)
            return out

        hb, lapse, tb, pb = layer(_H_BASE), layer(_LAPSE), layer(_T_BASE), layer(_P_BASE)
        dh = h - hb
        t_standard = tb + lapse * dh
        isothermal = lapse == 0.0
        safe_lapse = jnp.where(isothermal, 1.0, lapse)
        p_gradient = pb * (tb / jnp.where(isothermal, tb, t_standard)) ** (
            G0 / (R_AIR * safe_lapse)
        )
        p_isothermal = pb * jnp.exp(-G0 * dh / (R_AIR * tb))
        pressure = jnp.where(isothermal, p_isothermal, p_gradient)
        temperature = t_standard + jnp.asarray(self.temperature_offset).astype(dtype)
        density = pressure / (R_AIR * temperature)
        speed_of_sound = jnp.sqrt(GAMMA * R_AIR * temperature)
        return AtmosphereState(temperature, pressure, density, speed_of_sound)


class ConstantAtmosphere(AbstractAtmosphere):
    r"""The same air at every altitude.

    $$T = T_c,\quad p = p_c,\quad \rho = \frac{p_c}{R T_c},\quad a = \sqrt{\gamma R T_c}$$

    with $R$ = ``R_AIR`` and $\gamma$ = ``GAMMA`` of ``US76``. The defaults are the
    US76 sea level (288.15 K, 101 325 Pa: 1.225 kg/m³, 340.294 m/s). Useful to
    separate the effect of the density gradient from the rest of a flight.

    **Arguments:**

    - ``temperature``: $T_c$, K, finite and positive, default 288.15.
    - ``pressure``: $p_c$, Pa, finite and positive, default 101 325.

    Defined at every altitude (``altitude_range`` is ``(-inf, inf)``).
    """

    temperature: Scalar = eqx.field(converter=jnp.asarray, default=T_SEA_LEVEL)
    pressure: Scalar = eqx.field(converter=jnp.asarray, default=P_SEA_LEVEL)

    def __check_init__(self):
        check_positive("temperature", self.temperature, "ConstantAtmosphere", "K")
        check_positive("pressure", self.pressure, "ConstantAtmosphere", "Pa")

    def __call__(self, altitude: Scalar) -> AtmosphereState:
        h = _float_altitude(altitude)
        zero = jnp.zeros_like(h)
        temperature = self.temperature.astype(h.dtype) + zero
        pressure = self.pressure.astype(h.dtype) + zero
        density = pressure / (R_AIR * temperature)
        speed_of_sound = jnp.sqrt(GAMMA * R_AIR * temperature)
        return AtmosphereState(temperature, pressure, density, speed_of_sound)


# Units of the Stevens & Lewis book.
_FT = 0.3048  # m
_SLUG = 14.5939029  # kg


class StevensLewisAtmosphere(AbstractAtmosphere):
    """The Stevens & Lewis F-16 book's simple atmosphere (subroutine ``ADC``), SI in and out.

    With ``h`` the altitude in ft and ``tfac = 1 − 0.703e-5 h``:
    ``T = 519 tfac °R`` (390 °R from 35 000 ft),
    ``ρ = 2.377e-3 tfac^4.14 slug/ft³`` (the formula also above 35 000 ft, as in the
    book); speed of sound ``sqrt(1.4 · 1716.3 T) ft/s``; pressure ``ρ R T`` with
    ``R = 287.05287 J/(kg K)``. Use it to reproduce the book's numbers (the F-16
    check case); ``US76`` is the standard. Defined up to 43 km (``altitude_range``;
    ``tfac`` reaches 0 at 43.36 km, where the density vanishes).
    """

    altitude_range: ClassVar[tuple[float, float]] = (-np.inf, 43000.0)

    def __call__(self, altitude: Scalar) -> AtmosphereState:
        h_ft = jnp.asarray(altitude) / _FT
        tfac = 1.0 - 0.703e-5 * h_ft
        temperature_r = jnp.where(h_ft >= 35000.0, 390.0, 519.0 * tfac)
        rho = 2.377e-3 * tfac**4.14 * _SLUG / _FT**3
        a = jnp.sqrt(1.4 * 1716.3 * temperature_r) * _FT
        temperature = temperature_r * 5.0 / 9.0
        return AtmosphereState(temperature, rho * 287.05287 * temperature, rho, a)
