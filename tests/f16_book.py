"""Test oracle: the book's flat-Earth 13-state F-16 equations of motion (subroutine ``F``).

Stevens & Lewis, *Aircraft Control and Simulation*, with its simple atmosphere (``adc``,
in ft): the reference the F-16 tests compare
jaxaero's 6-DoF models and tables against (Table 3.5-2). Not part of the library.
"""

from typing import Literal, NamedTuple

import jax.numpy as jnp

from jaxaero._custom_types import Array, ArrayLike, Float, Scalar
from jaxaero.aircraft import _f16_data as data
from jaxaero.aircraft._f16_model import F16Tables, f16_aero, pdot, tgear, thrust


class F16AirData(NamedTuple):
    """Output of the book's air-data computer :func:`adc`."""

    mach: Array  #: Mach number
    qbar_psf: Array  #: dynamic pressure, lbf/ft^2
    density_slugft3: Array  #: air density, slug/ft^3
    temperature_r: Array  #: static temperature, deg Rankine


def adc(vt_fps: Scalar, altitude_ft: Scalar) -> F16AirData:
    """The book's simple atmosphere and air data (book subroutine ``ADC``).

    ``tfac = 1 - 0.703e-5 h``; temperature ``T = 519 tfac`` °R (390 °R from
    35 000 ft); density ``rho = 2.377e-3 tfac^4.14`` slug/ft³ (the exponent formula
    also above 35 000 ft, as in the book); ``M = VT / sqrt(1.4 * 1716.3 T)``;
    ``qbar = rho VT²/2``. ``vt_fps`` in ft/s, ``altitude_ft`` in ft.
    """
    tfac = 1.0 - 0.703e-5 * altitude_ft
    temperature = jnp.where(altitude_ft >= 35000.0, 390.0, 519.0 * tfac)
    rho = 2.377e-3 * tfac**4.14
    mach = vt_fps / jnp.sqrt(1.4 * 1716.3 * temperature)
    qbar = 0.5 * rho * vt_fps * vt_fps
    return F16AirData(mach, qbar, rho, temperature)


def inertia_coefficients(
    ixx: float = data.IXX_SLUGFT2,
    iyy: float = data.IYY_SLUGFT2,
    izz: float = data.IZZ_SLUGFT2,
    ixz: float = data.IXZ_SLUGFT2,
) -> tuple[float, ...]:
    """The inertia coefficients c1 ... c9 of Stevens & Lewis' body-axis moment equations.

    With ``Gamma = Ixx Izz - Ixz²``: ``c1 = ((Iyy - Izz) Izz - Ixz²)/Gamma``,
    ``c2 = (Ixx - Iyy + Izz) Ixz/Gamma``, ``c3 = Izz/Gamma``, ``c4 = Ixz/Gamma``,
    ``c5 = (Izz - Ixx)/Iyy``, ``c6 = Ixz/Iyy``, ``c7 = 1/Iyy``,
    ``c8 = (Ixx (Ixx - Iyy) + Ixz²)/Gamma``, ``c9 = Ixx/Gamma`` (slug ft² in,
    1/(slug ft²) or dimensionless out). ``Ixz`` is the product ``J_xz`` of the
    inertia matrix ``[[Ixx, 0, -Jxz], [0, Iyy, 0], [-Jxz, 0, Izz]]``.
    """
    gamma = ixx * izz - ixz**2
    return (
        ((iyy - izz) * izz - ixz**2) / gamma,
        (ixx - iyy + izz) * ixz / gamma,
        izz / gamma,
        ixz / gamma,
        (izz - ixx) / iyy,
        ixz / iyy,
        1.0 / iyy,
        (ixx * (ixx - iyy) + ixz**2) / gamma,
        ixx / gamma,
    )


def f16_state_derivative(
    x: Float[ArrayLike, "13"],
    u: Float[ArrayLike, "4"],
    xcg: Scalar = data.XCGR,
    *,
    constants: Literal["listing", "exact"] = "listing",
    smooth: bool = False,
    tables: F16Tables | None = None,
) -> Float[Array, "13"]:
    """State derivative of the book's flat-Earth 13-state F-16 model (book subroutine ``F``).

    Body axes, Euler angles, gravity 32.17 ft/s², engine angular momentum
    ``HX = 160`` slug ft²/s along body x. With ``(U, V, W) = VT (cα cβ, sβ, sα cβ)``::

        U' = R V - Q W - g sθ + (qS CX + T)/m      VT' = (U U' + V V' + W W')/VT
        V' = P W - R U + g cθ sφ + qS CY/m         α'  = (U W' - W U')/(U² + W²)
        W' = Q U - P V + g cθ cφ + qS CZ/m         β'  = (VT V' - V VT') cβ/(U² + W²)
        φ' = P + tanθ (Q sφ + R cφ),  θ' = Q cφ - R sφ,  ψ' = (Q sφ + R cφ)/cθ
        P' = (c2 P + c1 R + c4 HX) Q + qSb (c3 Cl + c4 Cn)
        Q' = (c5 P - c7 HX) R + c6 (R² - P²) + qS cbar c7 Cm
        R' = (c8 P - c2 R + c9 HX) Q + qSb (c4 Cl + c9 Cn)
        pn', pe', h' from the body-to-NED rotation (h' = U sθ - V sφ cθ - W cφ cθ)
        pow' = pdot(pow, tgear(throttle))

    **Arguments:**

    - ``x``: ``[VT ft/s, alpha rad, beta rad, phi rad, theta rad, psi rad,
      P rad/s, Q rad/s, R rad/s, north ft, east ft, altitude ft, power %]``.
    - ``u``: ``[throttle 0-1, elevator deg, aileron deg, rudder deg]``.
    - ``xcg``: centre of gravity, fraction of cbar.
    - ``constants``: ``"listing"`` (default) uses the program listing's rounded
      constants, reciprocal mass 1.57e-3 1/slug and c1 ... c9 to 4 digits
      (``_f16_data.LISTING_*``): the published check case (Table 3.5-2) and the
      trim tables were computed with them, and they reproduce them to the printed
      digits. ``"exact"`` uses ``m = 20500/32.17`` slug and c1 ... c9 computed from
      the inertias (:func:`inertia_coefficients`), as the later editions' listing
      writes them; the check case then differs by up to 4e-4 (relative) in VT', α'
      and 2e-4 in P' (see ``tests/test_f16.py``).
    - ``smooth``, ``tables``: as in :func:`f16_aero`.

    **Returns:** the 13 state derivatives, same order and units per second.
    """
    if constants == "listing":
        inv_mass = data.LISTING_INV_MASS_PER_SLUG
        c1, c2, c3, c4, c5, c6, c7, c8, c9 = data.LISTING_INERTIA_COEFFS
    elif constants == "exact":
        inv_mass = 1.0 / data.MASS_SLUG
        c1, c2, c3, c4, c5, c6, c7, c8, c9 = inertia_coefficients()
    else:
        raise ValueError(f'constants must be "listing" or "exact", not {constants!r}.')
    x = jnp.asarray(x)
    u = jnp.asarray(u)
    vt, alpha, beta, phi, theta, psi, p, q, r, _, _, alt, power = (x[i] for i in range(13))
    throttle, elevator, aileron, rudder = (u[i] for i in range(4))
    g = data.G_FTPS2
    hx = data.HX_SLUGFT2PS

    air = adc(vt, alt)
    power_dot = pdot(power, tgear(throttle))
    thrust_lbf = thrust(power, alt, air.mach, smooth=smooth, tables=tables)
    coef = f16_aero(
        alpha * data.RTOD,
        beta * data.RTOD,
        vt,
        p,
        q,
        r,
        elevator,
        aileron,
        rudder,
        xcg,
        smooth=smooth,
        tables=tables,
    )

    cbta = jnp.cos(beta)
    u_b = vt * jnp.cos(alpha) * cbta
    v_b = vt * jnp.sin(beta)
    w_b = vt * jnp.sin(alpha) * cbta
    sth, cth = jnp.sin(theta), jnp.cos(theta)
    sph, cph = jnp.sin(phi), jnp.cos(phi)
    sps, cps = jnp.sin(psi), jnp.cos(psi)
    qs = air.qbar_psf * data.S_FT2
    qsb = qs * data.B_FT

    # Force equations (body axes), then wind-axis variables.
    u_dot = r * v_b - q * w_b - g * sth + inv_mass * (qs * coef.cx + thrust_lbf)
    v_dot = p * w_b - r * u_b + g * cth * sph + inv_mass * qs * coef.cy
    w_dot = q * u_b - p * v_b + g * cth * cph + inv_mass * qs * coef.cz
    uw2 = u_b * u_b + w_b * w_b
    vt_dot = (u_b * u_dot + v_b * v_dot + w_b * w_dot) / vt
    alpha_dot = (u_b * w_dot - w_b * u_dot) / uw2
    beta_dot = (vt * v_dot - v_b * vt_dot) * cbta / uw2

    # Kinematics (Euler angles).
    phi_dot = p + (sth / cth) * (q * sph + r * cph)
    theta_dot = q * cph - r * sph
    psi_dot = (q * sph + r * cph) / cth

    # Moment equations, with the engine's gyroscopic term.
    p_dot = (c2 * p + c1 * r + c4 * hx) * q + qsb * (c3 * coef.cl + c4 * coef.cn)
    q_dot = (c5 * p - c7 * hx) * r + c6 * (r * r - p * p) + qs * data.CBAR_FT * c7 * coef.cm
    r_dot = (c8 * p - c2 * r + c9 * hx) * q + qsb * (c4 * coef.cl + c9 * coef.cn)

    # Navigation: body velocity rotated to north, east, up.
    north_dot = (
        u_b * cth * cps + v_b * (sph * cps * sth - cph * sps) + w_b * (cph * sth * cps + sph * sps)
    )
    east_dot = (
        u_b * cth * sps + v_b * (sph * sps * sth + cph * cps) + w_b * (cph * sth * sps - sph * cps)
    )
    alt_dot = u_b * sth - v_b * sph * cth - w_b * cph * cth

    return jnp.stack(
        [
            vt_dot,
            alpha_dot,
            beta_dot,
            phi_dot,
            theta_dot,
            psi_dot,
            p_dot,
            q_dot,
            r_dot,
            north_dot,
            east_dot,
            alt_dot,
            power_dot,
        ]
    )
