"""Test fixture data shared by the identification tests: the linear-derivative glider,
its sensor noise, its steady glide and the pulses of its manoeuvres. Not part of the
library."""

import dataclasses

import numpy as np

import jaxaero as ja
from jaxaero.aircraft import Aircraft, LinearAero

AIRSPEED = 50.0  # m/s
ALTITUDE = 1000.0  # m
MASS, AREA = 850.0, 10.7  # kg, m²: the aerobatic aircraft's, as in glider()

# Sensor noise standard deviations (SI): air-data vane and pitot, MEMS gyros and
# accelerometers, attitude from an AHRS, baro altitude; of the order of a small UAV's.
NOISE = dict(
    airspeed=0.2,
    alpha=0.003,
    beta=0.003,
    p=0.003,
    q=0.003,
    r=0.003,
    roll=0.003,
    pitch=0.003,
    yaw=0.003,
    ax=0.05,
    ay=0.05,
    az=0.1,
    altitude=1.0,
)
#: ``LinearAero``'s coefficients (the stall shape left out).
COEFFICIENT_NAMES = [
    f.name
    for f in dataclasses.fields(LinearAero)
    if f.name not in ("alpha_stall", "stall_sharpness")
]
#: The aerobatic aircraft's values of them.
AEROBATIC = {n: float(getattr(ja.aircraft.aerobatic().aero, n)) for n in COEFFICIENT_NAMES}


def glider(coefficients) -> Aircraft:
    """The aerobatic aircraft's mass, inertia and geometry, no engine, linear aerodynamics."""
    return Aircraft(
        mass=MASS,
        reference_area=AREA,
        span=8.0,
        chord=1.34,
        inertia=np.diag([560.0, 1050.0, 1300.0]),
        aero=LinearAero(**coefficients),
    )


def glide_trim(c, airspeed=AIRSPEED, altitude=ALTITUDE, g=9.80665, mass=MASS, area=AREA):
    """α, flight-path angle γ and elevator of the steady straight glide (q = 0, β = 0).

    Wind axes: ``L = W cos γ``, ``D = −W sin γ``, ``C_m = 0`` with the linear model;
    a fixed point in γ (converges in a few iterations: D/L is small).
    """
    qs = 0.5 * float(ja.US76()(altitude).density) * airspeed**2 * area
    gamma = 0.0
    for _ in range(50):
        cl = mass * g * np.cos(gamma) / qs
        a = np.array([[c["CL_alpha"], c["CL_de"]], [c["Cm_alpha"], c["Cm_de"]]])
        alpha, elevator = np.linalg.solve(a, [cl - c["CL0"], -c["Cm0"]])
        gamma = -np.arctan((c["CD0"] + c["CD_k"] * cl**2) / cl)
    return float(alpha), float(gamma), float(elevator)


def pulse(t, t0, t1, ramp=0.1):
    """1 between ``t0`` and ``t1`` (s), 0 outside, linear ramps of ``ramp`` s centred on both."""
    return np.clip((t - t0) / ramp + 0.5, 0, 1) * np.clip((t1 - t) / ramp + 0.5, 0, 1)


def three_two_one_one(t, start, unit, amplitude):
    """A 3-2-1-1 input: +, −, +, − pulses of 3, 2, 1, 1 ``unit`` s from ``start``."""
    edges = start + unit * np.array([0.0, 3.0, 5.0, 6.0, 7.0])
    signs = (1.0, -1.0, 1.0, -1.0)
    pulses = zip(signs, edges[:-1], edges[1:], strict=True)
    return amplitude * sum(s * pulse(t, a, b) for s, a, b in pulses)


def doublet(t, start, half, amplitude):
    """A doublet: + for ``half`` s from ``start``, then − for ``half`` s."""
    return amplitude * (pulse(t, start, start + half) - pulse(t, start + half, start + 2 * half))
