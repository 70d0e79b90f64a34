"""6-DoF models: the sequential aerodynamic-quaternion model (P 24–30, 38, 40–43) and the
classical parallel rigid body as its independent reference (DESIGN.md §5)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array
from .._frames import (
    cross3,
    dcm_b_abar,
    dcm_from_quat_normalized,
    dot3,
    euler_from_quat,
    matmul3_nt,
    matvec3,
    norm3,
    quat_derivative,
    quat_from_aero_angles,
    quat_from_euler,
    quat_mul,
    quat_y,
    quat_z,
    rmatvec3,
    sincos,
)
from ..aircraft import Aircraft
from ..aircraft._aero import AeroInput
from ..atmosphere import G0, US76
from ..earth import AbstractEarth
from ..wind import AbstractWindField
from ..wind._kinematics import aerodynamic_rates, path_kinematics
from ._base import (
    AbstractModel,
    FlightContext,
    air_data,
    check_airspeed,
    check_unit_quaternion,
    default_earth_atmosphere,
    evaluate_controls,
    flight_path_rates,
    initial_conditions,
    translational,
    wind_o_at,
)


class SixDofInputs(eqx.Module):
    """Inputs of the 6-DoF models: surface deflections (rad) and throttle (0 … 1).

    Sign conventions are those of the aircraft's aerodynamic model (for the
    built-in aircraft: positive elevator nose-down, positive aileron rolls
    left, positive rudder yaws left). Commands beyond the aircraft's
    ``deflection_limits`` are saturated, throttle to [0, 1].
    """

    elevator: Array = eqx.field(converter=jnp.asarray, default=0.0)
    aileron: Array = eqx.field(converter=jnp.asarray, default=0.0)
    rudder: Array = eqx.field(converter=jnp.asarray, default=0.0)
    throttle: Array = eqx.field(converter=jnp.asarray, default=0.0)


class SixDofState(eqx.Module):
    """State of ``SixDofSequential`` (13 numbers, plus the engine state if any).

    ``position`` (earth's position state), ``airspeed`` ``V_A`` (m/s),
    ``q_o_abar`` (``q_OĀ``), ``alpha``, ``beta`` (rad), ``body_rates``
    ``ω^IB_B`` (rad/s), ``engine`` (propulsion state, e.g. F-16 power %, or None).
    """

    position: Array
    airspeed: Array
    q_o_abar: Array
    alpha: Array
    beta: Array
    body_rates: Array
    engine: Array | None = None


class SixDofReferenceState(eqx.Module):
    """State of ``SixDofReference``: ``position``, kinematic velocity ``V_K`` in body axes
    (m/s), ``q_o_b`` (``q_OB``), ``body_rates`` ``ω^IB_B`` (rad/s), ``engine``."""

    position: Array
    velocity_b: Array
    q_o_b: Array
    body_rates: Array
    engine: Array | None = None


def _inputs(controls, t, state) -> SixDofInputs:
    return evaluate_controls(
        controls,
        t,
        state,
        SixDofInputs,
        "elevator=..., aileron=..., rudder=..., throttle=... (rad, 0..1)",
    )


def saturate(aircraft: Aircraft, inputs: SixDofInputs) -> SixDofInputs:
    """Clip deflections to the aircraft's ``deflection_limits`` and throttle to [0, 1]."""
    throttle = jnp.clip(inputs.throttle, 0.0, 1.0)
    if aircraft.deflection_limits is None:
        return SixDofInputs(inputs.elevator, inputs.aileron, inputs.rudder, throttle)
    lim = aircraft.deflection_limits
    return SixDofInputs(
        jnp.clip(inputs.elevator, -lim[0], lim[0]),
        jnp.clip(inputs.aileron, -lim[1], lim[1]),
        jnp.clip(inputs.rudder, -lim[2], lim[2]),
        throttle,
    )


def _check_inertia(aircraft: Aircraft, name: str):
    if aircraft.inertia is None or aircraft.span is None or aircraft.chord is None:
        raise ValueError(
            f"{name} needs an aircraft with inertia (3×3, kg m²), span and chord (m); "
            "e.g. jaxaero.aircraft.aerobatic() or jaxaero.aircraft.f16()."
        )


def forces_and_moments(
    aircraft, inputs, alpha, beta, ctx: FlightContext, omega_ob_b, dcm_b_o, engine
):
    """Body-axis force (aero + thrust, N) and moment about the c.g. (N m), and the range flag.

    The aerodynamic rates seen by the damping derivatives are
    ``(p, q, r)_A = ω^OB_B − M_BO ω_W`` (P 24), ``ω_W = ½ curl V_W`` (jacfwd).
    """
    p, q, r = aerodynamic_rates(omega_ob_b, dcm_b_o, ctx.wind.rotation_o)
    # The rate terms are non-dimensionalised by V_A; at V_A = 0 (reference model from rest)
    # q̄ = 0 multiplies them, so any finite stand-in speed gives the right (zero) force.
    speed = jnp.where(ctx.airspeed > 1e-6, ctx.airspeed, 1.0)
    air = AeroInput(
        alpha,
        beta,
        speed,
        ctx.mach,
        p,
        q,
        r,
        inputs.elevator,
        inputs.aileron,
        inputs.rudder,
        ctx.altitude,
    )
    c = aircraft.aero.body_coefficients(air, aircraft.span, aircraft.chord)
    qs = ctx.dynamic_pressure * aircraft.reference_area
    aero_force_b = qs * jnp.stack([c.cx, c.cy, c.cz])
    thrust = aircraft.thrust(
        inputs.throttle,
        ctx.airspeed,
        ctx.air.density,
        mach=ctx.mach,
        altitude=ctx.altitude,
        state=engine,
    )
    force_b = aero_force_b + jnp.stack([thrust, jnp.zeros_like(thrust), jnp.zeros_like(thrust)])
    moment_b = qs * jnp.stack([aircraft.span * c.cl, aircraft.chord * c.cm, aircraft.span * c.cn])
    moment_b = moment_b - cross3(aircraft.cg.astype(moment_b.dtype), aero_force_b)
    return force_b, moment_b, aircraft.aero.in_range(air)


def rotational_acceleration(aircraft: Aircraft, omega_ib_b, moment_b) -> Array:
    """``dω^IB_B/dt = I⁻¹ (M_B − ω × (I ω + h_engine))`` (P 30), rad/s²."""
    h = jnp.zeros(3, omega_ib_b.dtype)
    if aircraft.propulsion is not None:
        h = h.at[0].set(aircraft.propulsion.angular_momentum)
    inertia = aircraft.inertia
    rhs = moment_b - cross3(omega_ib_b, matvec3(inertia, omega_ib_b) + h)
    # Closed-form 3×3 inverse (adjugate / determinant): a LAPACK solve per evaluation is
    # slow in large CPU batches (OpenBLAS threads spin; measured 10-30x on 1000 flights).
    a, b, c = inertia[0], inertia[1], inertia[2]
    bc = cross3(b, c)
    # adjugate = [b×c, c×a, a×b] as columns.
    return (bc * rhs[0] + cross3(c, a) * rhs[1] + cross3(a, b) * rhs[2]) / dot3(a, bc)


def _engine_rate(aircraft, engine, throttle):
    if engine is None or aircraft.propulsion is None:
        return None
    return aircraft.propulsion.state_derivative(engine, throttle)


def _body_rates_inertial(model, position, v_k_o, dcm_b_o, body_rates):
    """``ω^IB_B`` from rates relative to local NED, ``ω^OB_B`` (P 28, 29)."""
    earth = model.earth
    frame_rate = earth.earth_rate_o(position) + earth.transport_rate_o(position, v_k_o)
    return jnp.asarray(body_rates, position.dtype) + matvec3(dcm_b_o, frame_rate)


class _SixDofCommon(AbstractModel):
    def default_inputs(self) -> SixDofInputs:
        return SixDofInputs()

    def _engine0(self, throttle):
        if self.aircraft.propulsion is None:
            return None
        return self.aircraft.propulsion.initial_state(throttle)


class SixDofSequential(_SixDofCommon):
    """The sequential 6-DoF model with aerodynamic quaternions (DESIGN.md §5).

    State ``SixDofState(position, airspeed, q_o_abar, alpha, beta, body_rates,
    engine)``. The translational part is the point-mass model's (air-relative
    states, wind derivative along the path); the attitude is described
    relative to the aerodynamic trajectory by α and β:
    ``ω^OB_B = ω^IB_B − M_BO (ω^IE + ω^EO)``, ``ω^OB_Ā = M_ĀB ω^OB_B``,
    ``α̇ = (ω^OB_Ā,y − ω^OĀ_y)/cos β``, ``β̇ = −(ω^OB_Ā,z − ω^OĀ_z)``,
    ``ω^OĀ_x = ω^OB_Ā,x − tan β (ω^OB_Ā,y − ω^OĀ_y)`` (P 38, 40–43), and Euler's
    equation for ``ω^IB_B``. Damping uses the aerodynamic rates with the air's
    rotation ``½ curl V_W`` (P 24, 25).

    Singular at ``V_A = 0`` and ``β = ±90°``: the integration stops with
    ``diffrax.RESULTS.event_occurred`` (``Trajectory.success`` false) when
    ``|β|`` exceeds ``max_sideslip`` (default 80°) or ``V_A`` falls below
    ``min_airspeed`` (default 1 m/s), instead of producing NaN.
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: US76
    norm_gain: float
    max_sideslip: float
    min_airspeed: float

    def __init__(
        self,
        aircraft,
        *,
        earth=None,
        atmosphere=None,
        norm_gain=1.0,
        max_sideslip=1.3962634015954636,  # 80°
        min_airspeed=1.0,
    ):
        if not isinstance(aircraft, Aircraft):
            raise ValueError(
                f"SixDofSequential(aircraft, ...) needs a jaxaero.aircraft.Aircraft; got "
                f"{type(aircraft).__name__}."
            )
        _check_inertia(aircraft, "SixDofSequential")
        self.aircraft = aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)
        self.norm_gain = norm_gain
        self.max_sideslip = float(max_sideslip)
        self.min_airspeed = float(min_airspeed)

    def initial_state(
        self, *, bank=0.0, alpha=0.0, beta=0.0, body_rates=(0.0, 0.0, 0.0), throttle=0.0, **kwargs
    ) -> SixDofState:
        """Initial state: the point-mass keywords (position, ``velocity_ned`` or ``airspeed``
        with aerodynamic ``course``/``inclination``/``bank``, ``wind``, ``t0``) plus
        ``alpha``, ``beta`` (rad), ``body_rates`` ``ω^OB_B`` relative to local NED (rad/s)
        and ``throttle`` (for the engine state, in equilibrium)."""
        position, airspeed, course, inclination = initial_conditions(self, **kwargs)
        dtype = position.dtype
        q = quat_from_aero_angles(course, inclination, jnp.asarray(bank, dtype))
        alpha, beta = jnp.asarray(alpha, dtype), jnp.asarray(beta, dtype)
        dcm_o_abar = dcm_from_quat_normalized(q)
        dcm_b_o = dcm_b_abar(alpha, beta) @ dcm_o_abar.T
        v_w_o = wind_o_at(self, position, kwargs.get("wind"), kwargs.get("t0", 0.0))
        v_k_o = dcm_o_abar[:, 0] * airspeed + v_w_o
        rates = _body_rates_inertial(self, position, v_k_o, dcm_b_o, body_rates)
        return SixDofState(position, airspeed, q, alpha, beta, rates, self._engine0(throttle))

    def _evaluate(self, t, state: SixDofState, wind, controls):
        inputs = saturate(self.aircraft, _inputs(controls, t, state))
        dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
        dcm_b_a = dcm_b_abar(state.alpha, state.beta)
        dcm_b_o = matmul3_nt(dcm_b_a, dcm_o_abar)

        def force_fn(ctx):
            omega_ob_b = state.body_rates - matvec3(
                dcm_b_o, ctx.earth_rate_o + ctx.transport_rate_o
            )
            force_b, moment_b, in_range = forces_and_moments(
                self.aircraft,
                inputs,
                state.alpha,
                state.beta,
                ctx,
                omega_ob_b,
                dcm_b_o,
                state.engine,
            )
            return rmatvec3(dcm_b_a, force_b), (force_b, moment_b, omega_ob_b, in_range)

        tr = translational(
            self, t, state.position, state.airspeed, dcm_o_abar, force_fn, wind, rotation=True
        )
        return inputs, dcm_o_abar, dcm_b_a, tr

    def vector_field(self, t, state: SixDofState, wind: AbstractWindField, controls):
        inputs, _, dcm_b_a, tr = self._evaluate(t, state, wind, controls)
        _, moment_b, omega_ob_b, _ = tr.aux
        dv, omega_y, omega_z = flight_path_rates(tr.accel_abar, state.airspeed)
        omega_ob_a = rmatvec3(dcm_b_a, omega_ob_b)
        pitch_gap = omega_ob_a[1] - omega_y
        sin_beta, cos_beta = sincos(state.beta)
        alpha_dot = pitch_gap / cos_beta
        beta_dot = -(omega_ob_a[2] - omega_z)
        omega_x = omega_ob_a[0] - sin_beta / cos_beta * pitch_gap
        omega_o_abar = jnp.stack([omega_x, omega_y, omega_z])
        return SixDofState(
            position=self.earth.position_derivative(state.position, tr.velocity_o),
            airspeed=dv,
            q_o_abar=quat_derivative(state.q_o_abar, omega_o_abar, self.norm_gain),
            alpha=alpha_dot,
            beta=beta_dot,
            body_rates=rotational_acceleration(self.aircraft, state.body_rates, moment_b),
            engine=_engine_rate(self.aircraft, state.engine, inputs.throttle),
        )

    def outputs(self, t, state, wind, controls):
        inputs, dcm_o_abar, dcm_b_a, tr = self._evaluate(t, state, wind, controls)
        force_b, _, _, in_range = tr.aux
        q_o_b = quat_mul(quat_mul(state.q_o_abar, quat_z(-state.beta)), quat_y(state.alpha))
        return _six_dof_outputs(
            self,
            state.position,
            tr,
            state.airspeed,
            state.alpha,
            state.beta,
            state.q_o_abar,
            q_o_b,
            state.body_rates,
            inputs,
            force_b,
            in_range,
        )

    def event(self):
        def cond(t, y):
            return jnp.minimum(
                jnp.cos(y.beta) - np.cos(self.max_sideslip), y.airspeed - self.min_airspeed
            )

        return cond

    def check_state(self, state: SixDofState) -> SixDofState:
        q = check_unit_quaternion(state.q_o_abar, "q_o_abar")
        v = check_airspeed(state.airspeed, self.min_airspeed, "SixDofSequential")
        b = eqx.error_if(
            state.beta,
            ~(jnp.abs(state.beta) < self.max_sideslip),
            "initial state: |beta| must be below max_sideslip (the model is singular at 90°).",
        )
        return eqx.tree_at(lambda s: (s.q_o_abar, s.airspeed, s.beta), state, (q, v, b))


def _six_dof_outputs(
    model,
    position,
    tr,
    airspeed,
    alpha,
    beta,
    q_o_abar,
    q_o_b,
    body_rates,
    inputs,
    force_b,
    in_range,
):
    latitude, longitude, altitude = model.earth.geodetic(position)
    angles = euler_from_quat(q_o_abar)
    return dict(
        position_ned=tr.position_n,
        velocity_ned=tr.velocity_o,
        altitude=altitude,
        latitude=latitude,
        longitude=longitude,
        airspeed=airspeed,
        alpha=alpha,
        beta=beta,
        course=angles[0],
        inclination=angles[1],
        bank=angles[2],
        wind_ned=tr.wind.wind_o,
        throttle=inputs.throttle,
        mach=tr.mach,
        load_factor=-force_b[2] / (model.aircraft.mass * G0),
        body_rates=body_rates,
        euler=euler_from_quat(q_o_b),
        inputs=inputs,
        aero_in_range=in_range,
    )


class _ReferenceTerms(eqx.Module):
    """Per-evaluation quantities of the reference model (so outputs reuse the vector field's)."""

    inputs: SixDofInputs
    tr: object
    alpha: Array
    beta: Array
    airspeed: Array
    force_b: Array
    moment_b: Array
    omega_ob_b: Array
    accel_b: Array
    in_range: Array


class _PathLike(eqx.Module):
    position_n: Array
    velocity_o: Array
    wind: object
    mach: Array


class SixDofReference(_SixDofCommon):
    """Classical parallel 6-DoF rigid body: the independent reference of DESIGN.md §5.

    State ``SixDofReferenceState(position, velocity_b, q_o_b, body_rates, engine)``:
    kinematic velocity in body axes, body attitude ``q_OB``, ``ω^IB_B``.
    ``V_A = V_K − V_W``, ``α = atan2(w_A, u_A)``, ``β = asin(v_A/|V_A|)``;
    ``(dV_K/dt)^B = F_B/m + M_BO [g − (2ω^IE + ω^EO) × V_K] − ω^OB × V_K``. It needs
    no time derivative of the wind at all (only its rotation for damping), so
    its agreement with ``SixDofSequential`` proves the wind-derivative terms;
    and it handles ``V_A = 0`` (a body dropped from rest in still air).
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: US76
    norm_gain: float

    def __init__(self, aircraft, *, earth=None, atmosphere=None, norm_gain=1.0):
        if not isinstance(aircraft, Aircraft):
            raise ValueError(
                f"SixDofReference(aircraft, ...) needs a jaxaero.aircraft.Aircraft; got "
                f"{type(aircraft).__name__}."
            )
        _check_inertia(aircraft, "SixDofReference")
        self.aircraft = aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)
        self.norm_gain = norm_gain

    def initial_state(
        self,
        *,
        bank=0.0,
        alpha=0.0,
        beta=0.0,
        body_rates=(0.0, 0.0, 0.0),
        euler=None,
        throttle=0.0,
        **kwargs,
    ) -> SixDofReferenceState:
        """Initial state: the keywords of ``SixDofSequential.initial_state``, or a kinematic
        ``velocity_ned`` with body ``euler=(yaw, pitch, roll)`` (rad); ``V_A = 0`` allowed."""
        position, airspeed, course, inclination = initial_conditions(
            self, allow_zero_airspeed=True, **kwargs
        )
        dtype = position.dtype
        if euler is not None:
            q_o_b = quat_from_euler(*(jnp.asarray(e, dtype) for e in euler))
        else:
            q_o_abar = quat_from_aero_angles(course, inclination, jnp.asarray(bank, dtype))
            q_o_b = quat_mul(
                quat_mul(q_o_abar, quat_z(-jnp.asarray(beta, dtype))),
                quat_y(jnp.asarray(alpha, dtype)),
            )
        dcm_o_b = dcm_from_quat_normalized(q_o_b)
        v_w_o = wind_o_at(self, position, kwargs.get("wind"), kwargs.get("t0", 0.0))
        if kwargs.get("velocity_ned") is not None:
            v_k_o = jnp.asarray(kwargs["velocity_ned"], dtype)
        else:
            v_a_o = quat_from_aero_angles(course, inclination, 0.0)
            v_k_o = dcm_from_quat_normalized(v_a_o)[:, 0] * airspeed + v_w_o
        rates = _body_rates_inertial(self, position, v_k_o, dcm_o_b.T, body_rates)
        return SixDofReferenceState(
            position, dcm_o_b.T @ v_k_o, q_o_b, rates, self._engine0(throttle)
        )

    def _evaluate(self, t, state: SixDofReferenceState, wind, controls) -> _ReferenceTerms:
        earth = self.earth
        inputs = saturate(self.aircraft, _inputs(controls, t, state))
        dcm_o_b = dcm_from_quat_normalized(state.q_o_b)
        dcm_b_o = dcm_o_b.T
        v_k_o = matvec3(dcm_o_b, state.velocity_b)
        position_n = earth.position_n(state.position)
        dcm_o_n = earth.dcm_o_n(state.position)
        transport = earth.transport_rate_o(state.position, v_k_o)
        earth_rate = earth.earth_rate_o(state.position)
        # The air's rotation for the damping; the total derivative is not used.
        wk = path_kinematics(wind, position_n, t, v_k_o, dcm_o_n, transport, derivatives="rotation")
        v_a_b = state.velocity_b - matvec3(dcm_b_o, wk.wind_o)
        airspeed = norm3(v_a_b)
        alpha = jnp.arctan2(v_a_b[2], v_a_b[0])
        beta = jnp.arctan2(v_a_b[1], jnp.hypot(v_a_b[0], v_a_b[2]))
        air, mach, qbar, altitude = air_data(self, state.position, airspeed)
        ctx = FlightContext(air, mach, qbar, airspeed, altitude, wk, earth_rate, transport)
        omega_ob_b = state.body_rates - matvec3(dcm_b_o, earth_rate + transport)
        force_b, moment_b, in_range = forces_and_moments(
            self.aircraft, inputs, alpha, beta, ctx, omega_ob_b, dcm_b_o, state.engine
        )
        specific_o = earth.gravity_o(state.position)
        if not earth.is_flat:
            specific_o = specific_o - cross3(2.0 * earth_rate + transport, v_k_o)
        accel_b = (
            force_b / self.aircraft.mass
            + matvec3(dcm_b_o, specific_o)
            - cross3(omega_ob_b, state.velocity_b)
        )
        tr = _PathLike(position_n, v_k_o, wk, mach)
        return _ReferenceTerms(
            inputs, tr, alpha, beta, airspeed, force_b, moment_b, omega_ob_b, accel_b, in_range
        )

    def vector_field(self, t, state: SixDofReferenceState, wind, controls):
        e = self._evaluate(t, state, wind, controls)
        return SixDofReferenceState(
            position=self.earth.position_derivative(state.position, e.tr.velocity_o),
            velocity_b=e.accel_b,
            q_o_b=quat_derivative(state.q_o_b, e.omega_ob_b, self.norm_gain),
            body_rates=rotational_acceleration(self.aircraft, state.body_rates, e.moment_b),
            engine=_engine_rate(self.aircraft, state.engine, e.inputs.throttle),
        )

    def outputs(self, t, state, wind, controls):
        e = self._evaluate(t, state, wind, controls)
        q_o_abar = quat_mul(quat_mul(state.q_o_b, quat_y(-e.alpha)), quat_z(e.beta))
        return _six_dof_outputs(
            self,
            state.position,
            e.tr,
            e.airspeed,
            e.alpha,
            e.beta,
            q_o_abar,
            state.q_o_b,
            state.body_rates,
            e.inputs,
            e.force_b,
            e.in_range,
        )

    def event(self):
        return None

    def check_state(self, state: SixDofReferenceState) -> SixDofReferenceState:
        return eqx.tree_at(lambda s: s.q_o_b, state, check_unit_quaternion(state.q_o_b, "q_o_b"))
