"""Flat Earth and the rotating WGS-84 ellipsoid (DESIGN.md §6).

An earth fixes how the position is represented in the state and supplies
everything the equations of motion need from it:

- ``FlatEarth``: the position state is the navigation-frame NED position
  ``r_N`` (m); the local frame ``O`` equals ``N``; constant gravity; no
  rotation.
- ``WGS84``: the position state is the Earth-fixed (ECEF) position ``r_E`` (m),
  integrated as ``dr_E/dt = M_EO V_K``: no singularity at the poles or at the
  date line (a latitude/longitude state has one, in the longitude rate
  ``V_E / ((N + h) cos φ)``). Geodetic coordinates are recovered from it
  where needed; gravitation with J2 plus the centrifugal term; Earth rate
  ``ω^IE`` and transport rate ``ω^EO`` (the local NED frame itself turns ever
  faster near a pole, ``−V_E tan φ / (N + h)`` about the vertical, and is
  undefined exactly on one).

Wind fields are always evaluated in the navigation frame ``N``: a fixed NED
frame at ``(origin_latitude, origin_longitude)`` at sea level.
"""

import abc

import equinox as eqx
import jax.numpy as jnp

from .._checks import check_latitude_longitude
from .._custom_types import Array, Mat3, Scalar, Vec3
from .._deprecation import deprecated

# WGS-84 (NIMA TR8350.2), with J2 as in DESIGN.md §6 (NESC check cases).
WGS84_SEMI_MAJOR_AXIS = 6378137.0  # m
WGS84_FLATTENING = 1.0 / 298.257223563
WGS84_ROTATION_RATE = 7.292115e-5  # rad/s
WGS84_GM = 3.986004418e14  # m³/s²
WGS84_J2 = 1.08262982e-3
STANDARD_GRAVITY = 9.80665  # m/s²


def dcm_e_o(latitude: Scalar, longitude: Scalar) -> Mat3:
    """``M_EO``: local NED components to ECEF components (columns: north, east, down)."""
    sp, cp = jnp.sin(latitude), jnp.cos(latitude)
    sl, cl = jnp.sin(longitude), jnp.cos(longitude)
    z = jnp.zeros_like(sp)
    return jnp.stack(
        [
            jnp.stack([-sp * cl, -sl, -cp * cl]),
            jnp.stack([-sp * sl, cl, -cp * sl]),
            jnp.stack([cp, z, -sp]),
        ]
    )


class AbstractEarth(eqx.Module):
    """Interface of an earth model. ``position`` is the earth's own position state."""

    @abc.abstractmethod
    def position_n(self, position: Vec3) -> Vec3:
        """Navigation-frame NED position (m) of a position state."""

    @abc.abstractmethod
    def position_from_n(self, position_n: Vec3) -> Vec3:
        """Position state of a navigation-frame NED position (m)."""

    def position_from_ned(self, position_ned: Vec3) -> Vec3:
        """Deprecated name of ``position_from_n``."""
        deprecated(
            "earth.position_from_ned is now earth.position_from_n (frame suffix _n: navigation "
            "frame); the old name goes in the next release."
        )
        return self.position_from_n(position_ned)

    @abc.abstractmethod
    def position_from_geodetic(self, latitude: Scalar, longitude: Scalar, altitude: Scalar) -> Vec3:
        """Position state of a geodetic latitude, longitude (rad) and height (m)."""

    @abc.abstractmethod
    def geodetic(self, position: Vec3) -> tuple[Array, Array, Array]:
        """Latitude (rad), longitude (rad), altitude (m) of a position state."""

    @abc.abstractmethod
    def position_e(self, position: Vec3) -> Vec3:
        """Earth-fixed (ECEF, WGS-84 axes) position (m) of a position state."""

    @abc.abstractmethod
    def dcm_o_n(self, position: Vec3) -> Mat3:
        """``M_ON``: navigation-frame components to local NED components."""

    @abc.abstractmethod
    def gravity_o(self, position: Vec3) -> Vec3:
        """Gravity (gravitation plus centrifugal), local NED, m/s²."""

    @abc.abstractmethod
    def earth_rate_o(self, position: Vec3) -> Vec3:
        """``ω^IE_O``, rad/s."""

    @abc.abstractmethod
    def transport_rate_o(self, position: Vec3, velocity_o: Vec3) -> Vec3:
        """``ω^EO_O`` for a kinematic velocity ``velocity_o`` (local NED, m/s), rad/s."""

    @abc.abstractmethod
    def position_derivative(self, position: Vec3, velocity_o: Vec3) -> Vec3:
        """Rate of the position state for a kinematic velocity (local NED, m/s)."""

    @property
    @abc.abstractmethod
    def is_flat(self) -> bool:
        """Whether ``O = N`` everywhere and the Earth does not rotate."""


class FlatEarth(AbstractEarth):
    """Flat, non-rotating Earth with constant gravity.

    **Arguments:**

    - ``gravity``: m/s², default 9.80665.
    - ``origin_latitude``, ``origin_longitude``: rad, the geodetic point under
      the navigation-frame origin, used only to report latitude and longitude
      (offset by the position along WGS-84 meridian and prime-vertical radii).
    """

    gravity: float = STANDARD_GRAVITY
    origin_latitude: float = 0.0
    origin_longitude: float = 0.0

    def __check_init__(self):
        if isinstance(self.gravity, int | float) and self.gravity <= 0:
            raise ValueError(f"FlatEarth(gravity=...) must be positive (m/s²); got {self.gravity}.")
        check_latitude_longitude(
            self.origin_latitude, self.origin_longitude, "FlatEarth", "origin_"
        )

    @property
    def is_flat(self) -> bool:
        return True

    def position_n(self, position):
        return position

    def position_from_n(self, position_n):
        return jnp.asarray(position_n)

    def position_from_geodetic(self, latitude, longitude, altitude):
        m, n = _radii(jnp.asarray(self.origin_latitude))
        north = (jnp.asarray(latitude) - self.origin_latitude) * m
        east = (jnp.asarray(longitude) - self.origin_longitude) * n * jnp.cos(self.origin_latitude)
        return jnp.stack([north, east, -jnp.asarray(altitude)])

    def geodetic(self, position):
        m, n = _radii(jnp.asarray(self.origin_latitude, position.dtype))
        latitude = self.origin_latitude + position[0] / m
        longitude = self.origin_longitude + position[1] / (n * jnp.cos(self.origin_latitude))
        return latitude, longitude, -position[2]

    def position_e(self, position):
        # The WGS-84 point of the reported latitude, longitude and altitude.
        return WGS84().ecef(*self.geodetic(position))

    def dcm_o_n(self, position):
        return jnp.eye(3, dtype=position.dtype)

    def gravity_o(self, position):
        return jnp.zeros(3, position.dtype).at[2].set(self.gravity)

    def earth_rate_o(self, position):
        return jnp.zeros(3, position.dtype)

    def transport_rate_o(self, position, velocity_o):
        return jnp.zeros_like(velocity_o)

    def position_derivative(self, position, velocity_o):
        return velocity_o


def _radii(latitude):
    """Meridian (M) and prime-vertical (N) radii of curvature of WGS-84, m."""
    a, f = WGS84_SEMI_MAJOR_AXIS, WGS84_FLATTENING
    e2 = f * (2.0 - f)
    w = 1.0 - e2 * jnp.sin(latitude) ** 2
    return a * (1.0 - e2) / w**1.5, a / jnp.sqrt(w)


class WGS84(AbstractEarth):
    """Rotating ellipsoidal Earth: WGS-84 with J2 gravitation by default.

    The position state is the ECEF position ``r_E`` (m), non-singular over the
    poles and across the date line (NESC check cases 15 and 16). Gravitation is the J2 field
    ``−GM r/|r|³ [1 + 3/2 J2 (a/|r|)² (1 − 5 z²/|r|²)]`` (and ``(3 − 5 z²/|r|²)``
    for the polar component), plus the centrifugal acceleration ``−ω^IE × (ω^IE × r)``.

    **Arguments:**

    - ``origin_latitude``, ``origin_longitude``: rad; the navigation frame
      ``N`` (in which wind fields are evaluated and ``position_n`` is
      reported) is the NED frame at this point, at sea level.
    - ``semi_major_axis``, ``flattening``, ``rotation_rate``, ``gm``, ``j2``:
      the ellipsoid's constants (WGS-84 by default). ``spherical_earth``
      builds the sphere of NESC check cases 4 and 5 with these.
    """

    origin_latitude: float = 0.0
    origin_longitude: float = 0.0
    semi_major_axis: float = WGS84_SEMI_MAJOR_AXIS
    flattening: float = WGS84_FLATTENING
    rotation_rate: float = WGS84_ROTATION_RATE
    gm: float = WGS84_GM
    j2: float = WGS84_J2

    def __check_init__(self):
        check_latitude_longitude(self.origin_latitude, self.origin_longitude, "WGS84", "origin_")
        for name in ("semi_major_axis", "gm"):
            value = getattr(self, name)
            if isinstance(value, int | float) and value <= 0:
                raise ValueError(f"WGS84({name}=...) must be positive; got {value}.")
        if isinstance(self.flattening, int | float) and not 0.0 <= self.flattening < 1.0:
            raise ValueError(f"WGS84(flattening=...) must be in [0, 1); got {self.flattening}.")

    @property
    def is_flat(self) -> bool:
        return False

    @property
    def _e2(self):
        return self.flattening * (2.0 - self.flattening)

    def radii(self, latitude: Scalar) -> tuple[Array, Array]:
        """Meridian and prime-vertical radii of curvature (m) at a geodetic latitude."""
        w = 1.0 - self._e2 * jnp.sin(latitude) ** 2
        a = self.semi_major_axis
        return a * (1.0 - self._e2) / w**1.5, a / jnp.sqrt(w)

    def ecef(self, latitude: Scalar, longitude: Scalar, altitude: Scalar) -> Vec3:
        """ECEF position (m) of a geodetic point."""
        _, n = self.radii(latitude)
        cp = jnp.cos(latitude)
        return jnp.stack(
            [
                (n + altitude) * cp * jnp.cos(longitude),
                (n + altitude) * cp * jnp.sin(longitude),
                (n * (1.0 - self._e2) + altitude) * jnp.sin(latitude),
            ]
        )

    def geodetic_from_ecef(self, r_e: Vec3) -> tuple[Array, Array, Array]:
        """Geodetic latitude, longitude (rad) and height (m) of an ECEF point (Bowring's
        iteration, 4 steps: below 1e-14 rad from the surface to orbit), defined at the poles
        (longitude there: ``atan2(y, x)`` of the point's own tiny offset)."""
        x, y, z = r_e
        a = self.semi_major_axis
        e2 = self._e2
        p = jnp.hypot(x, y)
        longitude = jnp.arctan2(y, x)
        latitude = jnp.arctan2(z, p * (1.0 - e2))
        for _ in range(4):
            _, n = self.radii(latitude)
            # Height along the normal: well defined at every latitude (n + h > 0).
            altitude = p * jnp.cos(latitude) + z * jnp.sin(latitude) - a * a / n
            latitude = jnp.arctan2(z, p * (1.0 - e2 * n / (n + altitude)))
        _, n = self.radii(latitude)
        altitude = p * jnp.cos(latitude) + z * jnp.sin(latitude) - a * a / n
        return latitude, longitude, altitude

    def _origin(self):
        lat0 = jnp.asarray(self.origin_latitude)
        lon0 = jnp.asarray(self.origin_longitude)
        return self.ecef(lat0, lon0, jnp.zeros_like(lat0)), dcm_e_o(lat0, lon0)

    def _geo(self, position):
        return self.geodetic_from_ecef(position)

    def position_n(self, position):
        r0_e, m_e_n = self._origin()
        return m_e_n.T.astype(position.dtype) @ (position - r0_e.astype(position.dtype))

    def position_from_n(self, position_n):
        r0_e, m_e_n = self._origin()
        position_n = jnp.asarray(position_n)
        return r0_e.astype(position_n.dtype) + m_e_n.astype(position_n.dtype) @ position_n

    def position_from_geodetic(self, latitude, longitude, altitude):
        return self.ecef(jnp.asarray(latitude), jnp.asarray(longitude), jnp.asarray(altitude))

    def geodetic(self, position):
        return self._geo(position)

    def position_e(self, position):
        return position

    def dcm_o_n(self, position):
        _, m_e_n = self._origin()
        lat, lon, _ = self._geo(position)
        return dcm_e_o(lat, lon).T @ m_e_n.astype(position.dtype)

    def gravitation_e(self, r_e: Vec3) -> Vec3:
        """J2 gravitation (m/s², ECEF) at an ECEF point."""
        r2 = jnp.dot(r_e, r_e)
        r = jnp.sqrt(r2)
        z2_r2 = r_e[2] ** 2 / r2
        k = 1.5 * self.j2 * self.semi_major_axis**2 / r2
        scale = -self.gm / (r2 * r)
        return (
            scale
            * r_e
            * jnp.stack(
                [
                    1.0 + k * (1.0 - 5.0 * z2_r2),
                    1.0 + k * (1.0 - 5.0 * z2_r2),
                    1.0 + k * (3.0 - 5.0 * z2_r2),
                ]
            )
        )

    def gravity_o(self, position):
        lat, lon, _ = self._geo(position)
        omega = jnp.asarray([0.0, 0.0, self.rotation_rate], position.dtype)
        g_e = self.gravitation_e(position) - jnp.cross(omega, jnp.cross(omega, position))
        return dcm_e_o(lat, lon).T @ g_e

    def earth_rate_o(self, position):
        lat, _, _ = self._geo(position)
        return self.rotation_rate * jnp.stack([jnp.cos(lat), jnp.zeros_like(lat), -jnp.sin(lat)])

    def transport_rate_o(self, position, velocity_o):
        # ω^EO_O = (λ̇ cos φ, −φ̇, −λ̇ sin φ), with λ̇ cos φ = V_E/(N + h): no division by cos φ
        # except in the vertical component, which is the NED frame's own turn near a pole.
        lat, _, h = self._geo(position)
        m, n = self.radii(lat)
        east = velocity_o[1] / (n + h)
        return jnp.stack([east, -velocity_o[0] / (m + h), -east * jnp.tan(lat)])

    def position_derivative(self, position, velocity_o):
        lat, lon, _ = self._geo(position)
        return dcm_e_o(lat, lon) @ velocity_o


def spherical_earth(radius: float, gm: float, rotation_rate: float = 0.0, **origin: float) -> WGS84:
    """A spherical Earth with point-mass gravitation (NESC check cases 4 and 5).

    Returns a ``WGS84`` earth with zero flattening and J2 and the given
    constants (SI units; rotation rate in rad/s).
    """
    return WGS84(
        semi_major_axis=radius, flattening=0.0, rotation_rate=rotation_rate, gm=gm, j2=0.0, **origin
    )
