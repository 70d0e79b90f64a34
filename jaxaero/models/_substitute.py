"""Point mass with substitute attitude dynamics (paper Fig. 2).

The point-mass model's interface is exactly ``(α, β, p_cmd)``; here those
pass through low-order responses before they reach the unchanged
translational equations, so a manoeuvre designed for the point mass can be
flown with realistic attitude lag.
"""

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .._frames import dcm_from_quat_normalized, euler_from_quat, quat_derivative
from ..aircraft import Aircraft
from ..atmosphere import AbstractAtmosphere
from ..earth import AbstractEarth
from ._base import (
    POSITION_VELOCITY_KEYWORDS,
    InitialCondition,
    check_airspeed,
    check_unit_quaternion,
    default_earth_atmosphere,
    flight_path_rates,
)
from ._point_mass import (
    PointMassInputs,
    PointMassQuaternion,
    _inputs,
    _PointMassCommon,
)


class SubstituteState(eqx.Module):
    """``PointMassState`` plus the attitude ``(α, β, p)`` (rad, rad, rad/s) and, for the
    second-order response, its rate ``attitude_rate``."""

    position: jnp.ndarray
    airspeed: jnp.ndarray
    q_o_abar: jnp.ndarray
    attitude: jnp.ndarray
    attitude_rate: jnp.ndarray | None = None


class PointMassSubstitute(_PointMassCommon):
    """Point mass whose α, β and roll rate follow their commands with a lag.

    ``order=1``: ``ẋ = (x_cmd − x)/τ`` with ``time_constants`` ``τ = (τ_α, τ_β,
    τ_p)`` s. ``order=2``: ``ẍ = ω² (x_cmd − x) − 2 ζ ω ẋ`` with
    ``natural_frequencies`` ω (rad/s) and ``damping_ratios`` ζ. Commands are
    ``PointMassInputs`` (throttle passes straight through). The translational
    equations are those of ``PointMassQuaternion``, untouched. As the
    responses get faster the trajectory tends to the point mass's.
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: AbstractAtmosphere
    order: int = eqx.field(static=True)
    time_constants: jnp.ndarray
    natural_frequencies: jnp.ndarray
    damping_ratios: jnp.ndarray
    norm_gain: float
    initial_keywords: ClassVar[tuple[str, ...]] = POSITION_VELOCITY_KEYWORDS + (
        "alpha",
        "beta",
        "roll_rate",
    )

    def __init__(
        self,
        aircraft,
        *,
        earth=None,
        atmosphere=None,
        order=1,
        time_constants=(0.3, 0.3, 0.15),
        natural_frequencies=(6.0, 6.0, 10.0),
        damping_ratios=(0.7, 0.7, 0.7),
        norm_gain=1.0,
    ):
        if order not in (1, 2):
            raise ValueError(f"PointMassSubstitute(order=...) must be 1 or 2; got {order!r}.")
        self.aircraft = PointMassQuaternion(aircraft).aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)
        self.order = order
        self.time_constants = jnp.broadcast_to(jnp.asarray(time_constants, float), (3,))
        self.natural_frequencies = jnp.broadcast_to(jnp.asarray(natural_frequencies, float), (3,))
        self.damping_ratios = jnp.broadcast_to(jnp.asarray(damping_ratios, float), (3,))
        self.norm_gain = norm_gain

    def state_from(self, condition: InitialCondition) -> SubstituteState:
        """Point-mass state plus the initial ``alpha``, ``beta``, ``roll_rate``."""
        c = condition
        attitude = jnp.stack([c.alpha, c.beta, c.roll_rate])
        rate = jnp.zeros(3, attitude.dtype) if self.order == 2 else None
        return SubstituteState(c.position, c.airspeed, c.q_o_abar, attitude, rate)

    def trim_residual(self, t, state, inputs, wind, turn_rate):
        # In trim the attitude equals its command, so the applied inputs are the commands.
        dcm = dcm_from_quat_normalized(state.q_o_abar)
        return self._trim_residual(t, state, inputs, wind, turn_rate, dcm)

    def _applied(self, t, state, controls):
        command = _inputs(controls, t, state)
        a = state.attitude
        return command, PointMassInputs(
            alpha=a[0], beta=a[1], roll_rate=a[2], throttle=command.throttle
        )

    def vector_field(self, t, state, wind, controls):
        command, applied = self._applied(t, state, controls)
        dcm = dcm_from_quat_normalized(state.q_o_abar)
        tr = self._translational(t, state, dcm, applied, wind)
        dv, omega_y, omega_z = flight_path_rates(tr.accel_abar, state.airspeed)
        omega = jnp.stack([applied.roll_rate, omega_y, omega_z])
        target = jnp.stack([command.alpha, command.beta, command.roll_rate])
        if self.order == 1:
            attitude_dot = (target - state.attitude) / self.time_constants
            rate_dot = None
        else:
            w, z = self.natural_frequencies, self.damping_ratios
            attitude_dot = state.attitude_rate
            rate_dot = w**2 * (target - state.attitude) - 2.0 * z * w * state.attitude_rate
        return SubstituteState(
            position=self.earth.position_derivative(state.position, tr.velocity_o),
            airspeed=dv,
            q_o_abar=quat_derivative(state.q_o_abar, omega, self.norm_gain),
            attitude=attitude_dot,
            attitude_rate=rate_dot,
        )

    def outputs(self, t, state, wind, controls):
        _, applied = self._applied(t, state, controls)
        dcm = dcm_from_quat_normalized(state.q_o_abar)
        out = self._outputs(
            t, state, wind, lambda t, y: applied, dcm, euler_from_quat(state.q_o_abar)
        )
        return out

    def check_state(self, state):
        q = check_unit_quaternion(state.q_o_abar, "q_o_abar")
        v = check_airspeed(state.airspeed, 0.0, "PointMassSubstitute")
        return eqx.tree_at(lambda s: (s.q_o_abar, s.airspeed), state, (q, v))
