"""U.S. Standard Atmosphere 1976 (DESIGN.md §6)."""

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, Scalar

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


class US76(eqx.Module):
    """U.S. Standard Atmosphere 1976, the seven layers up to 84.852 km geopotential.

    Called with a geometric altitude above mean sea level (m; on the round
    Earth the geodetic height is used); returns an ``AtmosphereState``.
    Valid from about −5 km to 86 km geometric: below sea level the first
    layer's lapse rate is extrapolated, above 86 km the top layer's. The
    model is smooth within each layer (so ``jax.grad`` works; the lapse rate
    has kinks at layer boundaries, as in the standard itself).

    Sea level: 288.15 K, 101 325 Pa, 1.225 kg/m³, 340.294 m/s.
    """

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
        temperature = tb + lapse * dh
        isothermal = lapse == 0.0
        safe_lapse = jnp.where(isothermal, 1.0, lapse)
        p_gradient = pb * (tb / jnp.where(isothermal, tb, temperature)) ** (
            G0 / (R_AIR * safe_lapse)
        )
        p_isothermal = pb * jnp.exp(-G0 * dh / (R_AIR * tb))
        pressure = jnp.where(isothermal, p_isothermal, p_gradient)
        density = pressure / (R_AIR * temperature)
        speed_of_sound = jnp.sqrt(GAMMA * R_AIR * temperature)
        return AtmosphereState(temperature, pressure, density, speed_of_sound)
