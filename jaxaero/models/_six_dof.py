"""6-DoF models: the sequential aerodynamic-quaternion model (P 24–30, 38, 40–43) and the
classical parallel rigid body as its independent reference (DESIGN.md §5)."""

from typing import ClassVar, NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array, Mat3, Vec3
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
    quat_mul,
    quat_y,
    quat_z,
    rmatvec3,
    sincos,
)
from ..aircraft import Aircraft
from ..aircraft._aero import AeroInput
from ..atmosphere import G0, AbstractAtmosphere
from ..earth import AbstractEarth
from ..wind import AbstractWindField
from ..wind._kinematics import aerodynamic_rates, path_kinematics
from ._base import (
    ATTITUDE_KEYWORDS,
    POSITION_VELOCITY_KEYWORDS,
    AbstractModel,
    FlightContext,
    InitialCondition,
    Outputs,
    air_data,
    check_aircraft,
    check_airspeed,
    check_unit_quaternion,
    default_earth_atmosphere,
    evaluate_controls,
    flight_path_rates,
    model_outputs,
    translational,
)

SIX_DOF_KEYWORDS = POSITION_VELOCITY_KEYWORDS + ATTITUDE_KEYWORDS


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

    @property
    def dcm_o_b(self) -> Mat3:
        """``M_OB = M_OĀ M_ĀB``: body axes to local NED (both 6-DoF states have it)."""
        return matmul3_nt(
            dcm_from_quat_normalized(self.q_o_abar), dcm_b_abar(self.alpha, self.beta)
        )


class SixDofReferenceState(eqx.Module):
    """State of ``SixDofReference``: ``position``, kinematic velocity ``V_K`` in body axes
    (m/s), ``q_o_b`` (``q_OB``), ``body_rates`` ``ω^IB_B`` (rad/s), ``engine``."""

    position: Array
    velocity_b: Array
    q_o_b: Array
    body_rates: Array
    engine: Array | None = None

    @property
    def dcm_o_b(self) -> Mat3:
        """``M_OB``: body axes to local NED (both 6-DoF states have it)."""
        return dcm_from_quat_normalized(self.q_o_b)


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
    if aircraft.inertia is None:
        raise ValueError(
            f"{name} needs an aircraft with an inertia tensor (3×3, kg m²), e.g. "
            "jaxaero.aircraft.Sphere(..., inertia=...) or jaxaero.aircraft.aerobatic()."
        )
    if aircraft.aero.has_moments and (aircraft.span is None or aircraft.chord is None):
        raise ValueError(
            f"{name}: the aircraft's {type(aircraft.aero).__name__} aerodynamics have moments, "
            "which need the reference span and chord (m): Aircraft(..., span=..., chord=...)."
        )


def _reference_lengths(aircraft: Aircraft, dtype):
    # Aerodynamics without moments (a sphere) need no span or chord: any length does.
    one = jnp.ones((), dtype)
    span = one if aircraft.span is None else aircraft.span
    chord = one if aircraft.chord is None else aircraft.chord
    return span, chord


def forces_and_moments(
    aircraft, inputs, alpha, beta, ctx: FlightContext, omega_eb_b, dcm_b_o, engine
):
    """Body-axis force (aero + thrust, N), moment about the c.g. (N m), the aerodynamic
    rates (rad/s) and the range flag.

    The damping derivatives see the body's rotation relative to the air mass,
    ``(p, q, r)_A = ω^EB_B − M_BO ω_W`` (DESIGN.md §3), with ``ω_W = ½ curl V_W``
    (jacfwd) and ``ω^EB_B`` the rate relative to the Earth.
    """
    rates_a = aerodynamic_rates(omega_eb_b, dcm_b_o, ctx.wind.rotation_o)
    p, q, r = rates_a[0], rates_a[1], rates_a[2]
    span, chord = _reference_lengths(aircraft, rates_a.dtype)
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
    c = aircraft.aero.body_coefficients(air, span, chord)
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
    moment_b = qs * jnp.stack([span * c.cl, chord * c.cm, span * c.cn])
    moment_b = moment_b - cross3(aircraft.cg.astype(moment_b.dtype), aero_force_b)
    return force_b, moment_b, rates_a, aircraft.aero.in_range(air)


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


class _SixDofCommon(AbstractModel):
    initial_keywords: ClassVar[tuple[str, ...]] = SIX_DOF_KEYWORDS
    input_names: ClassVar[tuple[str, ...]] = ("elevator", "aileron", "rudder", "throttle")

    def default_inputs(self) -> SixDofInputs:
        return SixDofInputs()

    def trim_unknowns(self) -> dict:
        return {"elevator": 0.0, "aileron": 0.0, "rudder": 0.0, "throttle": 0.5}

    def trim_inputs(self, values) -> SixDofInputs:
        return SixDofInputs(*(values[n] for n in self.input_names))

    def _throttle0(self, condition: InitialCondition):
        # Saturated to [0, 1] as the inputs are in flight (initial_state warns beyond).
        return 0.0 if condition.throttle is None else jnp.clip(condition.throttle, 0.0, 1.0)

    def _engine0(self, throttle):
        if self.aircraft.propulsion is None:
            return None
        return self.aircraft.propulsion.initial_state(throttle)


class AngleRates(NamedTuple):
    """The rates of the sequential model's air-relative states (`angle_rates`)."""

    airspeed: Array  # dV_A/dt, m/s²
    alpha: Array  # dα/dt, rad/s
    beta: Array  # dβ/dt, rad/s
    omega_o_abar: Vec3  # ω^OĀ_Ā, rad/s


def angle_rates(tr, state: SixDofState, dcm_b_a, omega_ob_b) -> AngleRates:
    """``V̇_A``, ``α̇``, ``β̇`` and ``ω^OĀ_Ā`` from the translational part ``tr`` of one
    evaluation (``translational``: they depend on the force through ``tr.accel_abar``),
    ``dcm_b_a`` body from aerodynamic axes and ``omega_ob_b`` the body rate relative to
    local NED (P 35–43): ``α̇ = (ω^OB_Ā,y − ω^OĀ_y)/cos β``, ``β̇ = −(ω^OB_Ā,z − ω^OĀ_z)``,
    ``ω^OĀ_x = ω^OB_Ā,x − tan β (ω^OB_Ā,y − ω^OĀ_y)``."""
    dv, omega_y, omega_z = flight_path_rates(tr.accel_abar, state.airspeed)
    omega_ob_a = rmatvec3(dcm_b_a, omega_ob_b)
    pitch_gap = omega_ob_a[1] - omega_y
    sin_beta, cos_beta = sincos(state.beta)
    alpha_dot = pitch_gap / cos_beta
    beta_dot = -(omega_ob_a[2] - omega_z)
    omega_x = omega_ob_a[0] - sin_beta / cos_beta * pitch_gap
    return AngleRates(dv, alpha_dot, beta_dot, jnp.stack([omega_x, omega_y, omega_z]))


def sequential_derivative(model, state: SixDofState, tr, dcm_b_a, moment_b, omega_ob_b, engine):
    """``d state/dt`` of the sequential 6-DoF equations (DESIGN.md §5) from one evaluation:
    ``tr`` the translational part (``translational``), ``dcm_b_a`` body from aerodynamic
    axes, ``moment_b`` about the c.g. (N m), ``omega_ob_b`` the body rate relative to local
    NED, ``engine`` the engine state's rate (or None). Shared by every model on these
    equations (``SixDofSequential``, ``jaxaero.jsbsim``'s)."""
    rates = angle_rates(tr, state, dcm_b_a, omega_ob_b)
    return SixDofState(
        position=model.earth.position_derivative(state.position, tr.velocity_o),
        airspeed=rates.airspeed,
        q_o_abar=quat_derivative(state.q_o_abar, rates.omega_o_abar, model.norm_gain),
        alpha=rates.alpha,
        beta=rates.beta,
        body_rates=rotational_acceleration(model.aircraft, state.body_rates, moment_b),
        engine=engine,
    )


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
    ``diffrax.RESULTS.event_occurred`` (``Trajectory.success`` false, termination
    ``"singularity"``) when
    ``|β|`` exceeds ``max_sideslip`` (default 80°) or ``V_A`` falls below
    ``min_airspeed`` (default 1 m/s), instead of producing NaN.
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: AbstractAtmosphere
    norm_gain: float
    max_sideslip: float
    min_airspeed: float
    starts_at_rest: ClassVar[bool] = False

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
        check_aircraft(aircraft, "SixDofSequential")
        _check_inertia(aircraft, "SixDofSequential")
        self.aircraft = aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)
        self.norm_gain = norm_gain
        self.max_sideslip = float(max_sideslip)
        self.min_airspeed = float(min_airspeed)

    def state_from(self, condition: InitialCondition) -> SixDofState:
        c = condition
        return SixDofState(
            c.position,
            c.airspeed,
            c.q_o_abar,
            c.alpha,
            c.beta,
            c.omega_ib_b,
            self._engine0(self._throttle0(c)),
        )

    def trim_residual(self, t, state: SixDofState, inputs, wind, turn_rate):
        # The turn is in the state (body rates); steady means V_A, α, β and ω^IB_B constant.
        d = self.vector_field(t, state, wind, lambda t, y: inputs)
        return jnp.concatenate([jnp.stack([d.airspeed, d.alpha, d.beta]), d.body_rates])

    def _evaluate(self, t, state: SixDofState, wind, controls):
        inputs = saturate(self.aircraft, _inputs(controls, t, state))
        dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
        dcm_b_a = dcm_b_abar(state.alpha, state.beta)
        dcm_b_o = matmul3_nt(dcm_b_a, dcm_o_abar)

        def force_fn(ctx):
            # ω^EB_B for the aerodynamics (relative to the air mass, DESIGN.md §3); ω^OB_B
            # (relative to local NED) for the attitude kinematics (P 28, 29).
            omega_eb_b = state.body_rates - matvec3(dcm_b_o, ctx.earth_rate_o)
            omega_ob_b = omega_eb_b - matvec3(dcm_b_o, ctx.transport_rate_o)
            force_b, moment_b, rates_a, in_range = forces_and_moments(
                self.aircraft,
                inputs,
                state.alpha,
                state.beta,
                ctx,
                omega_eb_b,
                dcm_b_o,
                state.engine,
            )
            aux = (force_b, moment_b, omega_ob_b, rates_a, in_range)
            return rmatvec3(dcm_b_a, force_b), aux

        tr = translational(
            self, t, state.position, state.airspeed, dcm_o_abar, force_fn, wind, rotation=True
        )
        return inputs, dcm_o_abar, dcm_b_a, tr

    def vector_field(self, t, state: SixDofState, wind: AbstractWindField, controls):
        inputs, _, dcm_b_a, tr = self._evaluate(t, state, wind, controls)
        _, moment_b, omega_ob_b, _, _ = tr.aux
        return sequential_derivative(
            self, state, tr, dcm_b_a, moment_b, omega_ob_b,
            _engine_rate(self.aircraft, state.engine, inputs.throttle),
        )  # fmt: skip

    def outputs(self, t, state, wind, controls) -> Outputs:
        inputs, dcm_o_abar, dcm_b_a, tr = self._evaluate(t, state, wind, controls)
        force_b, _, _, rates_a, in_range = tr.aux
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
            rates_a,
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
    rates_a,
    in_range,
):
    return model_outputs(
        model,
        tr,
        position,
        airspeed,
        alpha,
        beta,
        euler_from_quat(q_o_abar),
        inputs,
        force_b,
        load_factor=-force_b[2] / (model.aircraft.mass * G0),
        body_rates=body_rates,
        euler=euler_from_quat(q_o_b),
        aero_rates_b=rates_a,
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
    rates_a: Array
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
    atmosphere: AbstractAtmosphere
    norm_gain: float
    starts_at_rest: ClassVar[bool] = True

    def __init__(self, aircraft, *, earth=None, atmosphere=None, norm_gain=1.0):
        check_aircraft(aircraft, "SixDofReference")
        _check_inertia(aircraft, "SixDofReference")
        self.aircraft = aircraft
        self.earth, self.atmosphere = default_earth_atmosphere(earth, atmosphere)
        self.norm_gain = norm_gain

    def state_from(self, condition: InitialCondition) -> SixDofReferenceState:
        c = condition
        q_o_b = quat_mul(quat_mul(c.q_o_abar, quat_z(-c.beta)), quat_y(c.alpha))
        velocity_b = rmatvec3(dcm_from_quat_normalized(q_o_b), c.velocity_o)
        engine = self._engine0(self._throttle0(c))
        return SixDofReferenceState(c.position, velocity_b, q_o_b, c.omega_ib_b, engine)

    def trim_residual(self, t, state: SixDofReferenceState, inputs, wind, turn_rate):
        # Steady: the body-axis velocity and ω^IB_B constant (the attitude turns with ψ̇).
        d = self.vector_field(t, state, wind, lambda t, y: inputs)
        return jnp.concatenate([d.velocity_b, d.body_rates])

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
        omega_eb_b = state.body_rates - matvec3(dcm_b_o, earth_rate)
        omega_ob_b = omega_eb_b - matvec3(dcm_b_o, transport)
        force_b, moment_b, rates_a, in_range = forces_and_moments(
            self.aircraft, inputs, alpha, beta, ctx, omega_eb_b, dcm_b_o, state.engine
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
            inputs,
            tr,
            alpha,
            beta,
            airspeed,
            force_b,
            moment_b,
            omega_ob_b,
            accel_b,
            rates_a,
            in_range,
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

    def outputs(self, t, state, wind, controls) -> Outputs:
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
            e.rates_a,
            e.in_range,
        )

    def event(self):
        return None

    def check_state(self, state: SixDofReferenceState) -> SixDofReferenceState:
        return eqx.tree_at(lambda s: s.q_o_b, state, check_unit_quaternion(state.q_o_b, "q_o_b"))
