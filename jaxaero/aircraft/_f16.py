"""The Stevens & Lewis F-16 as a jaxaero ``Aircraft`` (SI at this layer).

The tables and book-unit functions live in ``_f16_model`` / ``_f16_data``;
this module converts units at the boundary and plugs them into the model
interfaces: ``F16Aero`` (``AbstractAero``), ``F16Engine`` (``AbstractPropulsion``
with the first-order power lag as engine state and the engine's angular
momentum). The book's simple atmosphere, for reproducing the book's check case,
is ``jaxaero.atmosphere.StevensLewisAtmosphere``.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._checks import check_positive
from .._frames import dcm_b_abar, rmatvec3
from . import _f16_data as data
from . import _f16_model as book
from ._aero import AbstractAero, AeroInput, BodyCoefficients
from ._aircraft import Aircraft
from ._propulsion import AbstractPropulsion

FT = 0.3048  # m
SLUG = 14.5939029  # kg
LBF = 4.4482216152605  # N
SLUG_FT2 = SLUG * FT**2  # kg m²
DEG = np.pi / 180.0

ALPHA_RANGE_DEG = (-10.0, 45.0)
BETA_RANGE_DEG = (-30.0, 30.0)


class F16Aero(AbstractAero):
    """Stevens & Lewis F-16 aerodynamics (body-axis coefficient build-up of the book).

    Tables cover α ∈ [−10°, 45°], |β| ≤ 30°; outside, the book's linear
    **extrapolation** is used and ``in_range`` is false (flagged in
    ``Trajectory.aero_in_range``). Controls in rad with the book's signs
    (positive elevator gives nose-down moment; positive aileron a negative
    rolling moment; positive rudder a negative yawing moment). ``xcg``
    (fraction of c̄) moves the moment reference as in the book. ``smooth``
    switches the book's piecewise-linear lookups to C¹ cubics (better for
    gradient methods; the book's check case uses linear). The tables are
    pytree leaves (``tables``), so they can be fitted or batched.
    """

    xcg: jnp.ndarray = eqx.field(converter=jnp.asarray)
    tables: book.F16Tables
    smooth: bool = eqx.field(static=True, default=False)

    def body_coefficients(self, air: AeroInput, span, chord) -> BodyCoefficients:
        c = book.f16_aero(
            air.alpha / DEG,
            air.beta / DEG,
            air.airspeed / FT,
            air.p,
            air.q,
            air.r,
            air.elevator / DEG,
            air.aileron / DEG,
            air.rudder / DEG,
            self.xcg,
            smooth=self.smooth,
            tables=self.tables,
        )
        return c

    def wind_axis_coefficients(self, alpha, beta, mach):
        zero = jnp.zeros_like(jnp.asarray(alpha))
        air = AeroInput(alpha, beta, zero + 100.0, mach, zero, zero, zero, zero, zero, zero, zero)
        c = self.body_coefficients(air, 1.0, 1.0)
        f_abar = rmatvec3(dcm_b_abar(alpha, beta), jnp.stack([c.cx, c.cy, c.cz]))
        return -f_abar[0], f_abar[1], -f_abar[2]

    def in_range(self, air: AeroInput):
        a, b = air.alpha / DEG, air.beta / DEG
        return (
            (a >= ALPHA_RANGE_DEG[0])
            & (a <= ALPHA_RANGE_DEG[1])
            & (b >= BETA_RANGE_DEG[0])
            & (b <= BETA_RANGE_DEG[1])
        )


class F16Engine(AbstractPropulsion):
    """The F-16's afterburning turbofan of the book: throttle gearing, power lag, thrust tables.

    Engine state: power level, percent (0–100); ``state_derivative`` is the
    book's ``PDOT``; thrust is ``THRUST(power, altitude, Mach)`` converted to N.
    Angular momentum 160 slug ft²/s along body x. With ``state=None`` (point-mass
    models) the steady power ``TGEAR(throttle)`` is used. The thrust tables are the
    ``tables`` leaves (``thrust_idle``, ``thrust_mil``, ``thrust_max`` of an ``F16Tables``),
    so they can be fitted or differentiated like the aerodynamic ones.
    """

    tables: book.F16Tables = book.BOOK_TABLES
    smooth: bool = eqx.field(static=True, default=False)

    def thrust(self, throttle, airspeed, density, *, mach=None, altitude=None, state=None):
        power = book.tgear(throttle) if state is None else state
        return LBF * book.thrust(power, altitude / FT, mach, smooth=self.smooth, tables=self.tables)

    def initial_state(self, throttle):
        return book.tgear(jnp.asarray(throttle))

    def state_derivative(self, state, throttle):
        return book.pdot(state, book.tgear(throttle))

    @property
    def angular_momentum(self) -> float:
        return data.HX_SLUGFT2PS * SLUG_FT2


def f16(xcg: float = 0.35, *, smooth: bool = False, listing_mass: bool = False) -> Aircraft:
    """The Stevens & Lewis F-16 (after NASA TP-1538), SI units.

    Weight 20 500 lbf; inertia ``Ixx = 9496, Iyy = 55814, Izz = 63100,
    Ixz = 982 slug ft²`` (``I = [[Ixx, 0, −Ixz], [0, Iyy, 0], [−Ixz, 0, Izz]]``);
    S = 300 ft², b = 30 ft, c̄ = 11.32 ft. Aerodynamics ``F16Aero`` (tables of
    the book; ``xcg`` as a fraction of c̄, reference 0.35), engine ``F16Engine``.
    Control limits of the book (elevator ±25°, aileron ±21.5°, rudder ±30°)
    are applied by saturation.

    ``listing_mass=True`` uses the book program's rounded ``1/m = 1.57e-3
    1/slug`` (with which Table 3.5-2 was computed) instead of ``W/g``.
    """
    check_positive("xcg", xcg, "f16")
    mass = (1.0 / data.LISTING_INV_MASS_PER_SLUG if listing_mass else data.MASS_SLUG) * SLUG
    ixz = data.IXZ_SLUGFT2
    inertia = SLUG_FT2 * np.array(
        [[data.IXX_SLUGFT2, 0.0, -ixz], [0.0, data.IYY_SLUGFT2, 0.0], [-ixz, 0.0, data.IZZ_SLUGFT2]]
    )
    return Aircraft(
        mass=mass,
        reference_area=data.S_FT2 * FT**2,
        span=data.B_FT * FT,
        chord=data.CBAR_FT * FT,
        inertia=inertia,
        aero=F16Aero(xcg=xcg, tables=book.BOOK_TABLES, smooth=smooth),
        propulsion=F16Engine(tables=book.BOOK_TABLES, smooth=smooth),
        deflection_limits=(25.0 * DEG, 21.5 * DEG, 30.0 * DEG),
    )
