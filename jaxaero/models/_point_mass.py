"""Point-mass models: aerodynamic quaternions (P 31–39, 44) and the angle reference (P 16, 22)."""

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .._custom_types import Array
from .._frames import (
    dcm_b_abar,
    dcm_from_quat,
    dcm_from_quat_normalized,
    euler_from_quat,
    matvec3,
    quat_derivative,
    quat_from_aero_angles,
)
from ..aircraft import Aircraft
from ..atmosphere import G0, AbstractAtmosphere
from ..earth import AbstractEarth
from ..wind import AbstractWindField
from ._base import (
    POSITION_VELOCITY_KEYWORDS,
    AbstractModel,
    InitialCondition,
    Outputs,
    check_aircraft,
    check_airspeed,
    check_unit_quaternion,
    default_earth_atmosphere,
    evaluate_controls,
    flight_path_rates,
    model_outputs,
    thrust_abar,
    translational,
    turn_residual,
)


class PointMassInputs(eqx.Module):
    """Inputs of the point-mass models (all scalars; default 0).

    - ``alpha``, ``beta``: angle of attack and sideslip, rad;
    - ``roll_rate``: ``p_cmd = ω^OĀ_Ā,x``, the roll rate about the air-relative
      velocity, rad/s (P 39);
    - ``throttle``: 0 … 1; a command beyond is saturated in flight (``Outputs.inputs``
      and ``Outputs.throttle`` show it as applied), as in the 6-DoF models.
    """

    alpha: Array = eqx.field(converter=jnp.asarray, default=0.0)
    beta: Array = eqx.field(converter=jnp.asarray, default=0.0)
    roll_rate: Array = eqx.field(converter=jnp.asarray, default=0.0)
    throttle: Array = eqx.field(converter=jnp.asarray, default=0.0)


class PointMassState(eqx.Module):
    """State of ``PointMassQuaternion``.

    - ``position``: the earth's position state (flat Earth: NED position in
      the navigation frame, m; WGS84: ``(a φ, a λ, h)``, m);
    - ``airspeed``: ``V_A``, m/s;
    - ``q_o_abar``: ``q_OĀ``, attitude of the intermediate aerodynamic frame
      relative to local NED (scalar-first unit quaternion).
    """

    position: Array
    airspeed: Array
    q_o_abar: Array


class PointMassAnglesState(eqx.Module):
    """State of ``PointMassAngles``: position, ``V_A`` and ``χ_A, γ_A, μ_A`` (rad)."""

    position: Array
    airspeed: Array
    course: Array
    inclination: Array
    bank: Array


def _point_mass_force(aircraft: Aircraft, inputs: PointMassInputs):
    def force_abar(ctx):
        cd, cy, cl = aircraft.aero.wind_axis_coefficients(inputs.alpha, inputs.beta, ctx.mach)
        aero = ctx.dynamic_pressure * aircraft.reference_area * jnp.stack([-cd, cy, -cl])
        thrust = aircraft.thrust(
            inputs.throttle, ctx.airspeed, ctx.air.density, mach=ctx.mach, altitude=ctx.altitude
        )
        return aero + thrust_abar(thrust, inputs.alpha, inputs.beta), None

    return force_abar


def _inputs(controls, t, state) -> PointMassInputs:
    """The commanded inputs, throttle saturated to [0, 1] (as the 6-DoF models do)."""
    inputs = evaluate_controls(
        controls, t, state, PointMassInputs, "alpha=..., beta=..., roll_rate=..., throttle=..."
    )
    return eqx.tree_at(lambda i: i.throttle, inputs, jnp.clip(inputs.throttle, 0.0, 1.0))


class _PointMassCommon(AbstractModel):
    initial_keywords: ClassVar[tuple[str, ...]] = POSITION_VELOCITY_KEYWORDS
    starts_at_rest: ClassVar[bool] = False
    input_names: ClassVar[tuple[str, ...]] = ("alpha", "beta", "roll_rate", "throttle")

    def default_inputs(self) -> PointMassInputs:
        return PointMassInputs()

    def trim_unknowns(self) -> dict:
        return {"throttle": 0.5}

    def trim_inputs(self, values) -> PointMassInputs:
        # α, β and the roll rate of the turn are the point mass's inputs; throttle is solved.
        return PointMassInputs(
            alpha=values["alpha"],
            beta=values["beta"],
            roll_rate=values["roll_rate"],
            throttle=values["throttle"],
        )

    def _trim_residual(self, t, state, inputs, wind, turn_rate, dcm_o_abar):
        tr = self._translational(t, state, dcm_o_abar, inputs, wind)
        return turn_residual(tr, state.airspeed, dcm_o_abar, turn_rate)

    def _translational(self, t, state, dcm_o_abar, inputs, wind):
        force = _point_mass_force(self.aircraft, inputs)
        return translational(self, t, state.position, state.airspeed, dcm_o_abar, force, wind)

    def _outputs(self, t, state, wind, controls, dcm_o_abar, angles, quaternion_norm=None):
        inputs = _inputs(controls, t, state)
        tr = self._translational(t, state, dcm_o_abar, inputs, wind)
        return model_outputs(
            self,
            tr,
            state.position,
            state.airspeed,
            inputs.alpha,
            inputs.beta,
            angles,
            inputs,
            matvec3(dcm_b_abar(inputs.alpha, inputs.beta), tr.force_abar),
            load_factor=-tr.force_abar[2] / (self.aircraft.mass * G0),
            quaternion_norm=quaternion_norm,
        )


class PointMassQuaternion(_PointMassCommon):
    """Point-mass model with aerodynamic quaternions (DESIGN.md §4): no singularity at ±90°.

    State ``PointMassState(position, airspeed, q_o_abar)``; inputs
    ``PointMassInputs(alpha, beta, roll_rate, throttle)``. Per evaluation:
    ``V_K = M_OĀ (V_A, 0, 0) + V_W``; forces in Ā; ``a_Ā = F_Ā/m − M_ĀO (dV_W/dt)^O
    + …`` (P 19, 33, 34); ``dV_A/dt = a_x``, ``ω^OĀ = (p_cmd, −a_z/V_A, a_y/V_A)``
    (P 35–39); ``dq/dt = ½ Ξ(q) ω^OĀ + k ε q`` (P 31, 32). No angle is ever
    recovered from ``q`` inside the dynamics; the model is singular only at
    ``V_A = 0``.

    **Arguments:**

    - ``aircraft``: a ``jaxaero.aircraft.Aircraft`` (uses mass, reference
      area, ``aero.wind_axis_coefficients`` and the thrust model).
    - ``earth``: ``FlatEarth()`` (default) or ``WGS84(...)``.
    - ``atmosphere``: ``US76()`` (default).
    - ``norm_gain``: ``k`` of the norm-keeping term, 1/s (default 1).
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: AbstractAtmosphere
    norm_gain: float

    def __init__(self, aircraft, *, earth=None, atmosphere=None, norm_gain: float = 1.0):
        check_aircraft(aircraft, "PointMassQuaternion")
        self.aircraft = aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)
        self.norm_gain = norm_gain

    def state_from(self, condition: InitialCondition) -> PointMassState:
        c = condition
        return PointMassState(position=c.position, airspeed=c.airspeed, q_o_abar=c.q_o_abar)

    def trim_residual(self, t, state, inputs, wind, turn_rate):
        dcm = dcm_from_quat_normalized(state.q_o_abar)
        return self._trim_residual(t, state, inputs, wind, turn_rate, dcm)

    def vector_field(self, t, state: PointMassState, wind: AbstractWindField, controls):
        inputs = _inputs(controls, t, state)
        dcm = dcm_from_quat_normalized(state.q_o_abar)
        tr = self._translational(t, state, dcm, inputs, wind)
        dv, omega_y, omega_z = flight_path_rates(tr.accel_abar, state.airspeed)
        omega_o_abar = jnp.stack([inputs.roll_rate * jnp.ones_like(dv), omega_y, omega_z])
        return PointMassState(
            position=self.earth.position_derivative(state.position, tr.velocity_o),
            airspeed=dv,
            q_o_abar=quat_derivative(state.q_o_abar, omega_o_abar, self.norm_gain),
        )

    def outputs(self, t, state, wind, controls) -> Outputs:
        angles = euler_from_quat(state.q_o_abar)
        dcm = dcm_from_quat_normalized(state.q_o_abar)
        norm = jnp.linalg.norm(state.q_o_abar)
        return self._outputs(t, state, wind, controls, dcm, angles, quaternion_norm=norm)

    def check_state(self, state: PointMassState) -> PointMassState:
        q = check_unit_quaternion(state.q_o_abar, "q_o_abar")
        v = check_airspeed(state.airspeed, 0.0, "the aerodynamic point-mass model")
        return eqx.tree_at(lambda s: (s.q_o_abar, s.airspeed), state, (q, v))


class PointMassAngles(_PointMassCommon):
    """Reference point-mass model with aerodynamic flight-path angles (P 16, 22).

    State ``PointMassAnglesState(position, airspeed, course, inclination, bank)``.
    With ``a_A = M_AĀ a_Ā``: ``dχ_A/dt = a_A,y/(V_A cos γ_A)``,
    ``dγ_A/dt = −a_A,z/V_A``, ``dμ_A/dt = p_cmd + χ̇_A sin γ_A``. Singular at
    ``γ_A = ±90°``: kept as a cross-check of ``PointMassQuaternion`` and to show
    that failure. Same arguments as ``PointMassQuaternion``.
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: AbstractAtmosphere

    def __init__(self, aircraft, *, earth=None, atmosphere=None):
        check_aircraft(aircraft, "PointMassAngles")
        self.aircraft = aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)

    def state_from(self, condition: InitialCondition) -> PointMassAnglesState:
        c = condition
        course, inclination, bank = c.aero_angles
        return PointMassAnglesState(
            position=c.position,
            airspeed=c.airspeed,
            course=course,
            inclination=inclination,
            bank=bank,
        )

    def trim_residual(self, t, state, inputs, wind, turn_rate):
        return self._trim_residual(t, state, inputs, wind, turn_rate, self._dcm(state))

    @staticmethod
    def _dcm(state):
        return dcm_from_quat(quat_from_aero_angles(state.course, state.inclination, state.bank))

    def vector_field(self, t, state: PointMassAnglesState, wind, controls):
        inputs = _inputs(controls, t, state)
        tr = self._translational(t, state, self._dcm(state), inputs, wind)
        a = tr.accel_abar
        cm, sm = jnp.cos(state.bank), jnp.sin(state.bank)
        a_y = cm * a[1] - sm * a[2]
        a_z = sm * a[1] + cm * a[2]
        course_rate = a_y / (state.airspeed * jnp.cos(state.inclination))
        return PointMassAnglesState(
            position=self.earth.position_derivative(state.position, tr.velocity_o),
            airspeed=a[0],
            course=course_rate,
            inclination=-a_z / state.airspeed,
            bank=inputs.roll_rate + course_rate * jnp.sin(state.inclination),
        )

    def outputs(self, t, state, wind, controls) -> Outputs:
        angles = (state.course, state.inclination, state.bank)
        return self._outputs(t, state, wind, controls, self._dcm(state), angles)

    def check_state(self, state):
        v = check_airspeed(state.airspeed, 0.0, "the aerodynamic point-mass model")
        return eqx.tree_at(lambda s: s.airspeed, state, v)
