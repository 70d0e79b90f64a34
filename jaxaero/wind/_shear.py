"""Altitude shear: linear and MIL-F-8785C logarithmic wind profiles.

Both fields depend on the altitude ``h = -position_n[2]`` only (metres above
the navigation frame's origin, i.e. above sea level on a flat Earth).
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._checks import concrete, require_positive, require_shape
from .._custom_types import Scalar, Vec3, VecLike
from ._base import AbstractWindField


class LinearShear(AbstractWindField):
    r"""Wind varying linearly with altitude.

    $$V_{W,N}(h) = V_{\mathrm{ref}} + G\,(h - h_{\mathrm{ref}}),\qquad h = -r_{N,z},$$

    with $V_{\mathrm{ref}}$ and $G$ NED 3-vectors, so every component (north,
    east and down) can vary with altitude. The field is affine, hence C^∞; its
    gradient matrix is $\partial V_W/\partial r_N = -G\,e_z^\top$.

    **Arguments:**

    - ``wind_at_reference``: wind at ``reference_altitude``, NED components,
      m/s, shape (3,).
    - ``gradient``: $dV_W/dh$ per metre of altitude (positive up), NED
      components, 1/s, shape (3,). E.g. ``(0.01, 0, 0)`` adds 1 m/s of
      northward wind per 100 m of climb.
    - ``reference_altitude``: $h_{\mathrm{ref}}$, m (default 0).
    """

    wind_at_reference: VecLike = eqx.field(converter=jnp.asarray)
    gradient: VecLike = eqx.field(converter=jnp.asarray)
    reference_altitude: Scalar = eqx.field(converter=jnp.asarray, default=0.0)

    def __check_init__(self):
        require_shape(self.wind_at_reference, (3,), "LinearShear(wind_at_reference=...)")
        require_shape(self.gradient, (3,), "LinearShear(gradient=...)")
        require_shape(self.reference_altitude, (), "LinearShear(reference_altitude=...)")

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        altitude = -position_n[2]
        return self.wind_at_reference + self.gradient * (altitude - self.reference_altitude)


_E = math.e


class LogShear(AbstractWindField):
    r"""MIL-F-8785C logarithmic wind-shear profile (its "wind shear" model).

    $$V_W(h) = V_{\mathrm{ref}}\,\frac{F(h)}{\ln(h_{\mathrm{ref}}/z_0)},\qquad
    F(h) = \begin{cases} \ln(h/z_0), & h \ge h_b = e\,z_0,\\
    2s^2 - s^3,\ s = h/h_b, & 0 \le h < h_b,\\
    0, & h < 0, \end{cases}$$

    with $h = -r_{N,z}$ the altitude above the ground (the navigation frame's
    ``h = 0`` plane). Above the blend altitude $h_b = e\,z_0$ this is exactly the
    specification's profile $u = u_{20}\ln(h/z_0)/\ln(20\,\mathrm{ft}/z_0)$. Below
    it the logarithm (which would go to $-\infty$ at $h = 0$ and reverse the
    wind below $z_0$) is replaced by the cubic $2s^2 - s^3$, the unique cubic
    with $F(0) = F'(0) = 0$, $F(h_b) = \ln e = 1$ and $F'(h_b) = 1/h_b$: so the
    wind decreases monotonically to zero at the ground, is zero below it, and
    the profile is C¹ everywhere (C^∞ except at $h = 0$ and $h = h_b$). For the
    default $z_0$ the blend altitude is $e \times 0.0457 \approx 0.12$ m, far
    below any altitude of interest. (MIL-F-8785C states the profile for
    3 ft ≤ h ≤ 1000 ft.)

    **Arguments:**

    - ``wind_at_reference``: wind at ``reference_altitude``, NED components,
      m/s, shape (3,) (horizontal in practice: the down component scales the
      same way).
    - ``reference_altitude``: $h_{\mathrm{ref}}$, m; the specification's 20 ft
      = 6.096 m (default). Must be > ``roughness_length``.
    - ``roughness_length``: $z_0$, m; MIL-F-8785C gives $z_0$ = 0.15 ft
      (0.04572 m, the default) for Category C (terminal) flight phases and
      2.0 ft (0.6096 m) for all others.
    """

    wind_at_reference: VecLike = eqx.field(converter=jnp.asarray)
    reference_altitude: Scalar = eqx.field(converter=jnp.asarray, default=6.096)
    roughness_length: Scalar = eqx.field(converter=jnp.asarray, default=0.04572)

    def __check_init__(self):
        require_shape(self.wind_at_reference, (3,), "LogShear(wind_at_reference=...)")
        require_shape(self.reference_altitude, (), "LogShear(reference_altitude=...)")
        require_shape(self.roughness_length, (), "LogShear(roughness_length=...)")
        require_positive(self.roughness_length, "LogShear(roughness_length=...) (m)")
        h_ref, z0 = concrete(self.reference_altitude), concrete(self.roughness_length)
        if h_ref is not None and z0 is not None and not np.all(h_ref > _E * z0):
            raise ValueError(
                "LogShear(reference_altitude=...) must be above e * roughness_length (the "
                f"logarithmic part of the profile); got reference_altitude={h_ref}, "
                f"roughness_length={z0}."
            )

    def __call__(self, position_n: Vec3, t: Scalar) -> Vec3:
        altitude = -position_n[2]
        z0 = self.roughness_length
        h_blend = _E * z0
        # Safe arguments keep both branches finite, so jacfwd through `where` is too.
        h_log = jnp.maximum(altitude, h_blend)
        s = jnp.clip(altitude / h_blend, 0.0, 1.0)
        profile = jnp.where(altitude >= h_blend, jnp.log(h_log / z0), s * s * (2.0 - s))
        return self.wind_at_reference * (profile / jnp.log(self.reference_altitude / z0))
