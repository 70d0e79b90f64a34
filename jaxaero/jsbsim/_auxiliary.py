"""JSBSim's ``FGAuxiliary`` quantities that need more than the air data: the calibrated
airspeed (``velocities/vc-kts``) and the load factors at the pilot's eyepoint
(``accelerations/n-pilot-[xyz]-norm``)."""

import math

import jax.numpy as jnp

from .._frames import cross3

#: ``FGAtmosphere``'s standard day at sea level: pressure (psf), temperature (°R) and the
#: gas constant of air (ft²/(s² °R), ``Rstar / Mair``); γ = ``SHRatio``.
STD_SL_PRESSURE = 2116.228
STD_SL_TEMPERATURE = 518.67
R_AIR = 8.31432 / (1.8 * 0.3048**2) / 28.9645e-3
GAMMA = 1.4
STD_SL_SOUNDSPEED = math.sqrt(GAMMA * R_AIR * STD_SL_TEMPERATURE)  # ft/s
STD_SL_DENSITY = STD_SL_PRESSURE / (R_AIR * STD_SL_TEMPERATURE)  # slug/ft³ (StdDaySLdensity)
FPS_TO_KTS = 3600.0 * 0.3048 / 1852.0
#: The accelerations the load factors are built from: JSBSim's names.
PILOT_PROPERTIES = tuple(f"accelerations/n-pilot-{a}-norm" for a in "xyz")


def pitot_total_pressure(mach, pressure):
    """``FGAuxiliary::PitotTotalPressure``: isentropic below Mach 1, Rayleigh's pitot
    formula above (γ = 1.4), in the unit of ``pressure``."""
    subsonic = pressure * (1.0 + 0.2 * mach**2) ** 3.5
    m = jnp.maximum(mach, 1.0)
    coeff = 1.2**3.5 * 6.0**2.5
    supersonic = pressure * coeff * m**7 / (7.0 * m * m - 1.0) ** 2.5
    return jnp.where(mach < 1.0, subsonic, supersonic)


def mach_from_impact_pressure(qc, pressure):
    """``FGAuxiliary::MachFromImpactPressure`` (AFFTC-TIH-99-01 eqs. 4.12, 4.17):
    ``M = sqrt(5 ((q_c/p + 1)^(2/7) − 1))``, and above Mach 1 JSBSim's 10 fixed-point
    steps of Rayleigh's formula ``M = k sqrt(A (1 − 1/(7 M²))^2.5)``."""
    a = qc / pressure + 1.0
    m = jnp.sqrt(5.0 * jnp.maximum(a ** (2.0 / 7.0) - 1.0, 0.0))
    coeff = 1.2 ** (-1.75) * (1.2 / 1.4) ** (-1.25)
    s = jnp.maximum(m, 1.0)
    for _ in range(10):
        s = coeff * jnp.sqrt(a * (1.0 - 1.0 / (7.0 * s * s)) ** 2.5)
    return jnp.where(m > 1.0, s, m)


def calibrated_airspeed_fps(mach, pressure_psf):
    """``velocities/vc-fps`` (``FGAuxiliary::VcalibratedFromMach``): the speed that gives
    the pitot's impact pressure ``q_c = p_t(M, p) − p`` at the standard sea level,
    ``a_SL M(q_c, p_SL)``; 0 at Mach 0."""
    qc = pitot_total_pressure(mach, pressure_psf) - pressure_psf
    return STD_SL_SOUNDSPEED * mach_from_impact_pressure(qc, STD_SL_PRESSURE)


def pilot_load_factors(specific_force_b, omega_ib_b, omega_dot_ib_b, eyepoint_b, gravity):
    """``accelerations/n-pilot-[xyz]-norm`` (``FGAuxiliary::Run``): the specific force at
    the eyepoint over standard gravity, ``(F/m + ω̇ × r + ω × (ω × r)) / g₀`` in body axes
    (``F``: every force but gravity; ``ω``, ``ω̇``: the inertial body rate and its
    derivative; ``r``: the eyepoint from the c.g.). Level flight: ``n_z ≈ −1``.
    Units: those of ``specific_force_b``, ``eyepoint_b`` and ``gravity`` together."""
    r = eyepoint_b
    a = specific_force_b + cross3(omega_dot_ib_b, r) + cross3(omega_ib_b, cross3(omega_ib_b, r))
    n = a / gravity
    return dict(zip(PILOT_PROPERTIES, (n[0], n[1], n[2]), strict=True))
