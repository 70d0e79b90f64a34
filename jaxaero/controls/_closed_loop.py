"""Closed loops around a schedule: a point-mass-command autopilot and a small SAS."""

from typing import Any

import jax.numpy as jnp

from .._custom_types import Array, Scalar
from .._frames import dcm_b_abar, dcm_from_quat_normalized
from ..aircraft import LinearAero
from ..models import SixDofInputs
from ._base import AbstractControls, _breakpoints_of


class Autopilot(AbstractControls):
    """A simple differentiable autopilot: fly point-mass commands with a 6-DoF model.

    ``guidance(t, state) -> PointMassInputs`` (e.g. ``loop()`` or
    ``half_cuban_eight()``) gives commanded α, β, roll rate about the
    air-relative velocity and throttle; the autopilot returns
    ``SixDofInputs``::

        δe = δe_ff + k_α (α − α_cmd) + k_q (q − q_ff)
        δa = δa_ff − k_p (p_cmd − p_w),     p_w = (M_ĀB ω)_x  (roll rate about V_A)
        δr = −k_β (β − β_cmd) + k_r r

    where ``q_ff = −a_z/V_A`` is the flight-path pitch rate the point mass
    would have at ``α_cmd`` (lift, thrust and gravity at the current state;
    the model's aircraft, atmosphere and earth are used), and
    ``δe_ff = −(Cm0 + Cm_alpha α_cmd + Cm_q q̂_ff)/Cm_de`` holds that rate
    when the aerodynamics are a ``LinearAero`` (zero otherwise), so the
    steady pull needs no α error; likewise ``δa_ff = −Cl_p p̂_cmd/Cl_da``.
    Signs follow the built-in aircraft (``Cm_de, Cl_da, Cn_dr < 0``); the default gains suit
    ``jaxaero.aircraft.aerobatic()`` between about 40 and 100 m/s. α, β come
    from a ``SixDofSequential`` state; for a ``SixDofReference`` state they
    are computed from the body velocity without wind (kinematic angles).
    Smooth except for the aircraft's saturation, so the closed loop can be
    differentiated. ``breakpoints`` are the guidance's (a ``Schedule``'s times;
    none for a plain callable), so ``simulate`` ends steps on its kinks.
    """

    guidance: object
    model: object
    k_alpha: Array
    k_q: Array
    k_p: Array
    k_beta: Array
    k_r: Array

    def __init__(self, guidance, model, *, k_alpha=4.0, k_q=0.15, k_p=0.3, k_beta=1.0, k_r=0.2):
        if not callable(guidance):
            raise ValueError(
                "Autopilot(guidance, model): guidance must be a callable "
                "(t, state) -> PointMassInputs, e.g. jaxaero.controls.loop()."
            )
        if not hasattr(model, "aircraft") or not hasattr(model, "atmosphere"):
            raise ValueError(
                "Autopilot(guidance, model): model must be a 6-DoF model, e.g. "
                "jaxaero.SixDofSequential(aircraft)."
            )
        self.guidance = guidance
        self.model = model
        self.k_alpha, self.k_q, self.k_p = (jnp.asarray(k) for k in (k_alpha, k_q, k_p))
        self.k_beta, self.k_r = jnp.asarray(k_beta), jnp.asarray(k_r)

    @property
    def breakpoints(self) -> Array | None:
        """The guidance's breakpoints, s (``None`` if it has none)."""
        return _breakpoints_of(self.guidance)

    def __call__(self, t: Scalar, state) -> SixDofInputs:
        aircraft, model = self.model.aircraft, self.model
        cmd = self.guidance(t, state)
        if hasattr(state, "alpha"):
            alpha, beta, airspeed = state.alpha, state.beta, state.airspeed
            dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
        else:
            v = state.velocity_b
            airspeed = jnp.linalg.norm(v)
            alpha = jnp.arctan2(v[2], v[0])
            beta = jnp.arctan2(v[1], jnp.hypot(v[0], v[2]))
            dcm_o_abar = dcm_from_quat_normalized(state.q_o_b) @ dcm_b_abar(alpha, beta)
        p, q, r = state.body_rates
        # Flight-path pitch rate of the point mass at the commanded α (P 35).
        altitude = model.earth.geodetic(state.position)[2]
        air = model.atmosphere(altitude)
        qbar_s = 0.5 * air.density * airspeed**2 * aircraft.reference_area
        _, _, cl = aircraft.aero.wind_axis_coefficients(
            cmd.alpha, cmd.beta, airspeed / air.speed_of_sound
        )
        thrust = aircraft.thrust(
            cmd.throttle,
            airspeed,
            air.density,
            mach=airspeed / air.speed_of_sound,
            altitude=altitude,
        )
        gravity_abar = dcm_o_abar.T @ model.earth.gravity_o(state.position)
        a_z = -(qbar_s * cl + thrust * jnp.sin(cmd.alpha)) / aircraft.mass + gravity_abar[2]
        q_ff = -a_z / airspeed
        elevator = self.k_alpha * (alpha - cmd.alpha) + self.k_q * (q - q_ff)
        aero = aircraft.aero
        if isinstance(aero, LinearAero):
            q_hat = q_ff * aircraft.chord / (2.0 * airspeed)
            elevator = elevator - (aero.Cm0 + aero.Cm_alpha * cmd.alpha + aero.Cm_q * q_hat) / (
                aero.Cm_de
            )
        roll_wind = (dcm_b_abar(alpha, beta).T @ state.body_rates)[0]
        aileron = -self.k_p * (cmd.roll_rate - roll_wind)
        if isinstance(aero, LinearAero):
            # Steady roll at p_cmd: Cl_p p̂ + Cl_da δa = 0.
            p_hat = cmd.roll_rate * aircraft.span / (2.0 * airspeed)
            aileron = aileron - aero.Cl_p * p_hat / aero.Cl_da
        rudder = -self.k_beta * (beta - cmd.beta) + self.k_r * r
        return SixDofInputs(
            elevator=elevator, aileron=aileron, rudder=rudder, throttle=cmd.throttle
        )


class StabilityAugmentation(AbstractControls):
    """Open-loop inputs about trim plus a small stability augmentation system (SAS).

    ``schedule(t, state) -> SixDofInputs`` (e.g. a ``Schedule`` about the trim
    inputs) is fed back with body rates and attitude::

        δe = δe_s + k_q q + k_θ (θ − θ_ref)
        δa = δa_s + k_p p + k_φ φ
        δr = δr_s + k_r r

    (the F-16's signs: positive elevator pitches nose-down, positive aileron
    rolls left, positive rudder yaws left). θ, φ are the body pitch and roll
    angles (z-y-x Euler angles, as ``Trajectory.euler``), from the bottom row of
    ``M_OB = M_OĀ M_ĀB``: ``sin θ = −(M_OB)₃₁``, ``tan φ = (M_OB)₃₂/(M_OB)₃₃``;
    (the state's ``dcm_o_b``).
    ``breakpoints`` are the schedule's.

    **Arguments:**

    - ``schedule``: the open-loop inputs, ``(t, state) -> SixDofInputs``.
    - ``theta_ref``: reference pitch angle, rad (level trim: the trim α).
    - ``gains``: ``(k_q, k_θ, k_p, k_φ, k_r)``; rad of deflection per rad/s or rad.
    """

    schedule: Any
    theta_ref: Array
    gains: Array

    def __init__(self, schedule, theta_ref, gains):
        if not callable(schedule):
            raise ValueError(
                "StabilityAugmentation(schedule, theta_ref, gains): schedule must be a "
                "callable (t, state) -> SixDofInputs, e.g. a jaxaero.controls.Schedule about "
                "the trim inputs."
            )
        gains = jnp.asarray(gains)
        if gains.shape != (5,):
            raise ValueError(
                "StabilityAugmentation: gains must be the five numbers (k_q, k_theta, k_p, k_phi, "
                f"k_r); got shape {gains.shape}."
            )
        self.schedule = schedule
        self.theta_ref = jnp.asarray(theta_ref)
        self.gains = gains

    @property
    def breakpoints(self) -> Array | None:
        """The schedule's breakpoints, s (``None`` if it has none)."""
        return _breakpoints_of(self.schedule)

    def __call__(self, t: Scalar, state) -> SixDofInputs:
        u = self.schedule(t, state)
        k_q, k_theta, k_p, k_phi, k_r = (self.gains[i] for i in range(5))
        down_b = state.dcm_o_b[2]  # bottom row of M_OB: the down axis in body components
        theta = -jnp.arcsin(jnp.clip(down_b[0], -1.0, 1.0))
        phi = jnp.arctan2(down_b[1], down_b[2])
        p, q, r = (state.body_rates[i] for i in range(3))
        return SixDofInputs(
            elevator=u.elevator + k_q * q + k_theta * (theta - self.theta_ref),
            aileron=u.aileron + k_p * p + k_phi * phi,
            rudder=u.rudder + k_r * r,
            throttle=u.throttle,
        )
