"""What every flight model shares: the interface, initial conditions and the translational terms.

The translational part (DESIGN.md §4 steps 1–3) is written once here and used
by the point-mass models, the substitute-attitude model and the sequential
6-DoF model: earth → atmosphere → wind (+ derivatives) → air data → forces →
accelerations in the intermediate aerodynamic frame Ā.
"""

import abc
from typing import Any, NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._checks import check_latitude_longitude, concrete, require_type
from .._custom_types import Array, Mat3, Scalar, Vec3
from .._deprecation import deprecated, warn
from .._frames import (
    cross3,
    dcm_b_abar,
    dcm_from_quat_normalized,
    euler_from_quat,
    matmul3_nt,
    matvec3,
    norm3,
    quat_from_aero_angles,
    quat_from_euler,
    quat_mul,
    quat_y,
    quat_z,
    rmatvec3,
    sincos,
    velocity_angles,
)
from ..aircraft import Aircraft
from ..atmosphere import US76, AbstractAtmosphere, AtmosphereState
from ..earth import AbstractEarth, FlatEarth
from ..wind import AbstractWindField, Calm
from ..wind._kinematics import WindKinematics, path_kinematics

RATE_FRAMES = ("earth", "ned", "inertial")
"""What ``initial_state(body_rates=..., rates=...)`` may mean: the body's rotation relative to
the Earth (``ω^EB_B``, default: gyro data corrected for the Earth's rotation, NASA's check
cases), to the local NED frame (``ω^OB_B``) or to inertial space (``ω^IB_B``, raw gyros)."""

_PATH_KEYWORDS = (
    "position_n",
    "latitude",
    "longitude",
    "altitude",
    "velocity_o",
    "airspeed",
    "course",
    "inclination",
    "bank",
)
ATTITUDE_KEYWORDS = ("alpha", "beta", "euler", "body_rates", "rates", "throttle")
"""The ``initial_state`` keywords of a 6-DoF attitude (and engine)."""

INITIAL_KEYWORDS = _PATH_KEYWORDS + ATTITUDE_KEYWORDS + ("roll_rate", "wind", "t0")
"""Every keyword of ``AbstractModel.initial_state``; each model honours a subset."""

RENAMED_KEYWORDS = {"position_ned": "position_n", "velocity_ned": "velocity_o"}
"""Old ``initial_state`` keyword -> new (frame suffixes: ``_n`` navigation, ``_o`` local NED);
the old names work for one release with a ``DeprecationWarning``."""

POSITION_VELOCITY_KEYWORDS = _PATH_KEYWORDS + ("wind", "t0")
"""The keywords every model honours: position, velocity and aerodynamic angles, wind, time."""


class InitialCondition(NamedTuple):
    """An initial point resolved from ``initial_state``'s keywords (model-independent).

    ``position``: the earth's position state; ``airspeed`` ``V_A`` (m/s); ``q_o_abar``
    (``q_OĀ``); ``alpha``, ``beta`` (rad); ``velocity_o``: kinematic velocity ``V_K``, local
    NED (m/s; exactly the given ``velocity_o`` when one was given); ``omega_ib_b``:
    ``ω^IB_B`` (rad/s); ``throttle`` (or None); ``roll_rate`` (rad/s).
    """

    position: Array
    airspeed: Array
    q_o_abar: Array
    alpha: Array
    beta: Array
    velocity_o: Array
    omega_ib_b: Array
    throttle: Array | None
    roll_rate: Array
    aero_angles: tuple  # (course, inclination, bank) of Ā, rad: as given where given


class Outputs(eqx.Module):
    """Derived quantities of a flight model at one time (the fields of ``Trajectory``).

    Frame suffixes: ``_n`` navigation frame N, ``_o`` local NED frame O, ``_b`` body axes.
    Positions and velocities: ``position_n`` (navigation frame, m), ``velocity_o``
    (kinematic, local NED, m/s), ``altitude`` (m), ``latitude``, ``longitude`` (rad).
    Air-relative: ``airspeed`` (m/s), ``alpha``, ``beta``, the aerodynamic ``course``,
    ``inclination``, ``bank`` (rad), ``mach``. ``load_factor``: aerodynamic plus thrust
    force along −z_Ā over m g₀. ``specific_force_b``: that force over the mass in body axes
    (m/s²), what ideal accelerometers at the c.g. read. ``wind_o``: the wind in local NED
    (m/s). ``throttle``; ``inputs`` (as applied, after saturation). 6-DoF models add
    ``body_rates`` (``ω^IB_B``, rad/s), ``euler`` (yaw, pitch, roll of the body, rad),
    ``aero_rates_b`` (``(p, q, r)_A`` the damping derivatives see, rad/s: the body's
    rotation relative to the air mass) and ``aero_in_range``; the quaternion point-mass
    model adds ``quaternion_norm``. ``position_ecef``: the Earth-fixed position (m; on a
    flat Earth, the WGS-84 point of the reported latitude, longitude and altitude). Fields
    a model does not give are ``None``.
    """

    position_n: Array
    velocity_o: Array
    altitude: Array
    latitude: Array
    longitude: Array
    airspeed: Array
    alpha: Array
    beta: Array
    course: Array
    inclination: Array
    bank: Array
    wind_o: Array
    throttle: Array
    mach: Array
    load_factor: Array
    specific_force_b: Array
    inputs: Any = None
    quaternion_norm: Array | None = None
    body_rates: Array | None = None
    euler: Array | None = None
    aero_rates_b: Array | None = None
    aero_in_range: Array | None = None
    position_ecef: Array | None = None

    position_ned = property(lambda self: _renamed(self, "position_ned", "position_n"))
    velocity_ned = property(lambda self: _renamed(self, "velocity_ned", "velocity_o"))
    wind_ned = property(lambda self: _renamed(self, "wind_ned", "wind_o"))


def _renamed(obj, old: str, new: str):
    deprecated(
        f"{type(obj).__name__}.{old} is now .{new} (frame suffixes: _n navigation, _o local "
        f"NED, _b body); {old} goes in the next release."
    )
    return getattr(obj, new)


class AbstractModel(eqx.Module):
    """Interface of a flight model: what ``simulate``, ``trim``, ``identify`` and ``sweep`` use.

    A model declares its state (``initial_state``), its dynamics (``vector_field``), its
    derived quantities (``outputs``, an ``Outputs``), its inputs (``default_inputs``,
    ``input_names``), the runtime checks of a state (``check_state``), an optional
    singularity event (``event``) and operating limits (``limits``), and what ``trim``
    needs (``trim_unknowns``, ``trim_inputs``, ``trim_residual``). Nothing outside
    ``jaxaero.models`` looks at a model's class.
    """

    aircraft: eqx.AbstractVar[Aircraft]
    earth: eqx.AbstractVar[AbstractEarth]
    atmosphere: eqx.AbstractVar[AbstractAtmosphere]
    #: The ``initial_state`` keywords this model honours (a subset of ``INITIAL_KEYWORDS``).
    initial_keywords: eqx.AbstractClassVar[tuple[str, ...]]
    #: Whether ``initial_state`` accepts ``V_A = 0`` (at rest relative to the air).
    starts_at_rest: eqx.AbstractClassVar[bool]
    #: The names of the inputs (fields of ``default_inputs()``).
    input_names: eqx.AbstractClassVar[tuple[str, ...]]

    @abc.abstractmethod
    def vector_field(self, t: Scalar, state: Any, wind: AbstractWindField, controls) -> Any:
        """Time derivative of ``state`` (same pytree structure)."""

    @abc.abstractmethod
    def outputs(self, t: Scalar, state: Any, wind: AbstractWindField, controls) -> Outputs:
        """Derived quantities at one time (an ``Outputs``)."""

    @abc.abstractmethod
    def default_inputs(self) -> Any:
        """Inputs used when ``simulate(..., controls=None)``."""

    @abc.abstractmethod
    def check_state(self, state: Any) -> Any:
        """Runtime checks on an initial state (``eqx.error_if``); returns the state."""

    @abc.abstractmethod
    def state_from(self, condition: InitialCondition) -> Any:
        """The model's state at a resolved initial point (used by ``initial_state``)."""

    @abc.abstractmethod
    def trim_inputs(self, values: dict) -> Any:
        """Trim support: the model's inputs at a trim point.

        ``values`` holds, by name, ``alpha``, ``beta``, ``bank`` (rad), ``roll_rate``
        (rad/s, the turn's roll rate about ``V_A``) and every name of ``trim_unknowns``.
        (``trim`` builds the state with ``initial_state``, passing ``alpha``, ``beta``,
        ``roll_rate``, ``throttle`` and the turn's ``body_rates`` where the model takes them.)
        """

    @abc.abstractmethod
    def trim_unknowns(self) -> dict:
        """Trim support: the inputs ``trim`` solves for, name -> default start value
        (besides ``alpha``, ``beta`` and ``bank``, which every model's trim has)."""

    @abc.abstractmethod
    def trim_residual(self, t: Scalar, state: Any, inputs: Any, wind, turn_rate) -> Array:
        """State-derivative residuals that vanish in a steady turn at ``turn_rate`` (rad/s
        about the local vertical); one entry per equation."""

    def trim_state(self, t: Scalar, state: Any, inputs: Any, wind) -> Any:
        """Trim support: the state ``trim`` returns for a state built by ``initial_state``
        at the trim point and the trimmed ``inputs``: the state itself, unless the model
        has states of its own that depend on the inputs (e.g. the FCS filters of a
        ``jaxaero.jsbsim`` model, put at rest for them)."""
        return state

    def event(self):
        """``cond(t, state) -> float``, positive in the model's valid domain, whose fall
        through zero stops the integration at a singularity (``diffrax.RESULTS
        .event_occurred``, ``Trajectory.termination_name == "singularity"``), or ``None``."""
        return None

    def limits(self, t: Scalar, state: Any, wind: AbstractWindField, controls) -> Array | None:
        """The model's own operating limits at one time, which may depend on the inputs:
        margins, one per limit (a scalar or a 1-D array: the least counts), positive
        inside, whose fall through zero ends the flight (``Trajectory.termination_name ==
        "model_limit"``; a start already outside is flagged at ``t0``), or ``None`` (the
        default: no limits, and no event for them in the compiled flight). ``wind`` is
        the prepared field and ``controls`` the callable ``(t, state) -> inputs`` that
        ``vector_field`` gets. Decide ``None`` from static fields only: it is called while
        tracing."""
        return None

    def limit_message(self, margins=None) -> str:
        """What ``simulate(..., throw=True)`` says after ``"the flight reached a limit of
        <model>[ at t = … s]: "`` when `limits` ended a flight: which limit, its values
        and what to do, one line without a final period. ``margins``: the `limits` margins
        where the flight stopped (at ``t0`` for a start beyond them), a concrete 1-D NumPy
        array, or ``None`` (the flight is traced: no values)."""
        return "its limits() margin fell to 0"

    def initial_state(
        self,
        *,
        position_n=None,
        latitude=None,
        longitude=None,
        altitude=None,
        velocity_o=None,
        airspeed=None,
        course=None,
        inclination=None,
        bank=None,
        alpha=None,
        beta=None,
        euler=None,
        body_rates=None,
        rates: str = "earth",
        throttle=None,
        roll_rate=None,
        wind=None,
        t0=0.0,
        **renamed,
    ):
        """The model's state at an initial point.

        **Arguments** (keyword-only; a model rejects those it cannot honour, see
        ``initial_keywords``):

        - position: ``position_n`` (navigation frame, m), or ``altitude`` (m) with
          optional ``latitude``, ``longitude`` (rad, within ±π/2 and ±2π; default: the
          navigation origin's);
        - velocity: ``airspeed`` ``V_A`` (m/s) with the aerodynamic ``course``,
          ``inclination``, ``bank`` (rad, default 0), or a kinematic ``velocity_o``
          (local NED, m/s; the air-relative velocity follows with ``wind`` at ``t0``);
        - 6-DoF attitude: ``alpha``, ``beta`` (rad, default 0) relative to the
          aerodynamic trajectory; or the body's ``euler = (yaw, pitch, roll)`` (rad), from
          which (with ``airspeed`` and ``alpha``, ``beta``, or with ``velocity_o``) the
          aerodynamic angles follow (an ``alpha`` or ``beta`` beyond ±90° warns: the usual
          slip is degrees);
        - ``body_rates`` (rad/s, body axes, default 0) relative to ``rates``: ``"earth"``
          (default, ``ω^EB_B``), ``"ned"`` (``ω^OB_B``) or ``"inertial"`` (``ω^IB_B``);
        - ``throttle`` (0 … 1; an engine with a state starts in equilibrium at it; a value
          beyond is saturated, with a warning);
        - ``roll_rate`` (``PointMassSubstitute``: the initial roll rate, rad/s);
        - ``wind`` (a field, default calm) and ``t0`` (s), for the air-relative velocity.

        ``position_ned`` and ``velocity_ned`` are the old names of ``position_n`` and
        ``velocity_o`` (deprecated).
        """
        given = {k: v for k, v in locals().items() if k in INITIAL_KEYWORDS}
        name = type(self).__name__
        for old, value in renamed.items():
            if old not in RENAMED_KEYWORDS:
                raise TypeError(f"{name}.initial_state() got an unexpected keyword {old!r}.")
            new = RENAMED_KEYWORDS[old]
            deprecated(
                f"initial_state({old}=...) is now initial_state({new}=...); {old} goes in the "
                "next release."
            )
            if given[new] is not None:
                raise ValueError(f"initial_state: give {new} or its old name {old}, not both.")
            given[new] = value
        refused = [
            k
            for k, v in given.items()
            if v is not None and k not in self.initial_keywords and (k, v) != ("rates", "earth")
        ]
        if refused:
            raise ValueError(
                f"{name}.initial_state does not take {', '.join(refused)}; it takes "
                f"{', '.join(self.initial_keywords)}."
            )
        condition = initial_condition(self, given)
        _warn_below_ground(self, condition.position)
        _warn_out_of_range(given)
        return self.state_from(condition)


class FlightContext(NamedTuple):
    """What a force model sees at one evaluation: air data, wind, frame rates."""

    air: AtmosphereState
    mach: Array
    dynamic_pressure: Array  # Pa
    airspeed: Array  # m/s
    altitude: Array  # m
    wind: WindKinematics
    earth_rate_o: Vec3  # ω^IE_O, rad/s
    transport_rate_o: Vec3  # ω^EO_O, rad/s


class Translational(NamedTuple):
    """Per-evaluation translational quantities (DESIGN.md §4 steps 1–3)."""

    accel_abar: Vec3  # (dV_A/dt)^O in Ā components, m/s²
    velocity_o: Vec3  # kinematic velocity V_K, local NED, m/s
    context: FlightContext
    force_abar: Vec3  # aerodynamic + thrust force, Ā components, N
    position_n: Vec3
    aux: Any  # whatever the force model returned besides the force (e.g. moments)

    @property
    def wind(self) -> WindKinematics:
        return self.context.wind

    @property
    def mach(self) -> Array:
        return self.context.mach


def air_data(model: AbstractModel, position: Vec3, airspeed: Scalar):
    """Atmosphere, Mach number, dynamic pressure and altitude at a position and airspeed."""
    _, _, altitude = model.earth.geodetic(position)
    air = model.atmosphere(altitude)
    mach = airspeed / air.speed_of_sound
    return air, mach, 0.5 * air.density * airspeed**2, altitude


def thrust_abar(thrust: Scalar, alpha: Scalar, beta: Scalar) -> Vec3:
    """Thrust along body x in Ā components, ``T M_ĀB e_x``."""
    sa, ca = sincos(alpha)
    sb, cb = sincos(beta)
    return thrust * jnp.stack([ca * cb, -ca * sb, -sa])


def translational(
    model: AbstractModel,
    t: Scalar,
    position: Vec3,
    airspeed: Scalar,
    dcm_o_abar: Mat3,
    force_abar_fn,
    wind: AbstractWindField,
    *,
    rotation: bool = False,
) -> Translational:
    """Accelerations of the air-relative motion (P 17, 19, 33, 34).

    ``force_abar_fn(context: FlightContext) -> (force_abar, aux)`` returns the
    aerodynamic plus thrust force in Ā components (N) and anything else the
    model needs from the same evaluation (e.g. moments). With ``rotation=True``
    the air's rotation is formed too (6-DoF damping). The
    acceleration relative to ``O`` is
    ``a_Ā = F_Ā/m + M_ĀO [g_O − (2 ω^IE + ω^EO) × V_K − (dV_W/dt)^O]``.
    """
    earth = model.earth
    derivatives = "rotation" if rotation else "rate"
    position_n = earth.position_n(position)
    dcm_o_n = earth.dcm_o_n(position)
    v_a_o = dcm_o_abar[:, 0] * airspeed
    # The transport rate needs V_K, which needs the wind: V_W is evaluated first.
    if earth.is_flat:
        transport = jnp.zeros(3, position.dtype)
        wk = path_kinematics(
            wind,
            position_n,
            t,
            v_a_o,
            dcm_o_n,
            transport,
            derivatives=derivatives,
            air_relative=True,
        )
    else:
        v_k_o = v_a_o + matvec3(dcm_o_n, wind(position_n, jnp.asarray(t, position.dtype)))
        transport = earth.transport_rate_o(position, v_k_o)
        wk = path_kinematics(
            wind,
            position_n,
            t,
            v_k_o,
            dcm_o_n,
            transport,
            derivatives=derivatives,
            air_relative=False,
        )
    v_k_o = wk.velocity_o
    air, mach, qbar, altitude = air_data(model, position, airspeed)
    earth_rate = earth.earth_rate_o(position)
    context = FlightContext(air, mach, qbar, airspeed, altitude, wk, earth_rate, transport)
    force_abar, aux = force_abar_fn(context)
    specific_o = earth.gravity_o(position) - wk.derivative_o
    if not earth.is_flat:
        specific_o = specific_o - cross3(2.0 * earth_rate + transport, v_k_o)
    accel_abar = force_abar / model.aircraft.mass + rmatvec3(dcm_o_abar, specific_o)
    return Translational(accel_abar, v_k_o, context, force_abar, position_n, aux)


def flight_path_rates(accel_abar: Vec3, airspeed: Scalar) -> tuple[Array, Array, Array]:
    """``dV_A/dt = a_x``, ``ω^OĀ_y = −a_z/V_A``, ``ω^OĀ_z = a_y/V_A`` (P 35–37)."""
    return accel_abar[0], -accel_abar[2] / airspeed, accel_abar[1] / airspeed


def turn_residual(tr: Translational, airspeed, dcm_o_abar: Mat3, turn_rate) -> Array:
    """Trim residual of the translational motion: ``V̇_A`` and the flight-path rates
    ``ω^OĀ_y, ω^OĀ_z`` minus those of a steady turn at ``turn_rate`` about the local
    vertical (``M_ĀO (0, 0, ψ̇)``)."""
    dv, omega_y, omega_z = flight_path_rates(tr.accel_abar, airspeed)
    turn_abar = dcm_o_abar[2] * turn_rate
    return jnp.stack([dv, omega_y - turn_abar[1], omega_z - turn_abar[2]])


def _vector(value, name: str, unit: str, dtype) -> Array:
    value = jnp.asarray(value, dtype=dtype)
    if value.shape != (3,):
        raise ValueError(
            f"initial_state: {name} must be a 3-vector ({unit}), shape (3,); got shape "
            f"{value.shape}."
        )
    return value


def _warn_out_of_range(given: dict) -> None:
    """Warn about a concrete ``alpha``/``beta`` beyond ±90° (radians are expected; the usual
    slip is degrees) and a ``throttle`` outside [0, 1] (the models saturate it)."""
    for name in ("alpha", "beta"):
        value = None if given[name] is None else concrete(given[name])
        if value is not None and value.dtype != object and np.any(np.abs(value) > np.pi / 2):
            v = float(np.ravel(value)[np.argmax(np.abs(np.ravel(value)))])
            warn(
                f"initial_state: {name} = {v:g} rad ({np.rad2deg(v):.4g}°) is beyond ±90°; "
                f"angles are in radians: for degrees pass jnp.deg2rad({v:g})."
            )
    value = None if given["throttle"] is None else concrete(given["throttle"])
    if value is not None and value.dtype != object and np.any((value < 0) | (value > 1)):
        warn(
            f"initial_state: throttle = {np.ravel(value)[0]:g} is outside [0, 1]; the engine "
            "starts at the saturated value, as the inputs are saturated in flight."
        )


def _warn_below_ground(model: AbstractModel, position) -> None:
    """Warn (once per call) about a start below sea level: the models know no terrain, and a
    positive ``down`` is the usual slip (``position_n`` is north, east, *down*)."""
    altitude = concrete(model.earth.geodetic(position)[2])
    if altitude is not None and altitude.ndim == 0 and altitude < 0.0:
        warn(
            f"initial_state: the start is {-float(altitude):.6g} m below sea level (altitude "
            f"{float(altitude):.6g} m); position_n is (north, east, down), so 1 000 m up is "
            "position_n=(0, 0, -1000). The models know no terrain: the flight is not stopped "
            "there."
        )


def initial_condition(model: AbstractModel, given: dict) -> InitialCondition:
    """Resolve ``initial_state``'s keywords (``given``: name -> value for every name of
    ``INITIAL_KEYWORDS``) to one ``InitialCondition`` (see there)."""
    (
        position_n, latitude, longitude, altitude, velocity_o, airspeed, course, inclination,
        bank, alpha, beta, euler, body_rates, rates, throttle, roll_rate, wind, t0,
    ) = (given[k] for k in INITIAL_KEYWORDS)  # fmt: skip
    earth = model.earth
    # Position.
    if position_n is not None:
        if latitude is not None or longitude is not None or altitude is not None:
            raise ValueError(
                "initial_state: give either position_n or latitude/longitude/altitude, not both."
            )
        position = earth.position_from_n(_vector(position_n, "position_n", "m", float))
    elif altitude is not None:
        lat0 = getattr(earth, "origin_latitude", 0.0)
        lon0 = getattr(earth, "origin_longitude", 0.0)
        check_latitude_longitude(latitude, longitude, "initial_state")
        position = earth.position_from_geodetic(
            jnp.asarray(lat0 if latitude is None else latitude, dtype=float),
            jnp.asarray(lon0 if longitude is None else longitude, dtype=float),
            jnp.asarray(altitude, dtype=float),
        )
    else:
        raise ValueError(
            "initial_state needs a position: position_n=(north, east, down) in m, or "
            "altitude=... (m) with optional latitude/longitude (rad)."
        )
    dtype = position.dtype
    wind = Calm() if wind is None else wind
    t0 = jnp.asarray(t0, dtype)
    dcm_o_n = earth.dcm_o_n(position)
    v_w_o = matvec3(dcm_o_n, wind(earth.position_n(position), t0))

    def scalar(v, default=0.0):
        return jnp.asarray(default if v is None else v, dtype)

    if rates not in RATE_FRAMES:
        raise ValueError(
            f"initial_state: rates must be one of {', '.join(map(repr, RATE_FRAMES))}; got "
            f"{rates!r}."
        )
    if velocity_o is not None and airspeed is not None:
        raise ValueError(
            "initial_state: give either a kinematic velocity_o or an airspeed with "
            "aerodynamic angles (course, inclination, bank), not both."
        )
    if velocity_o is None and airspeed is None:
        raise ValueError(
            "initial_state needs a velocity: velocity_o=(vn, ve, vd) in m/s (kinematic), or "
            "airspeed=... (m/s) with course/inclination/bank (rad)."
        )
    aero_angles = [
        k for k, v in (("course", course), ("inclination", inclination)) if v is not None
    ]
    if euler is not None:
        # The body attitude is given; the aerodynamic angles follow from it.
        if bank is not None:
            aero_angles.append("bank")
        if aero_angles:
            raise ValueError(
                "initial_state: euler fixes the body attitude, so the aerodynamic angles "
                f"follow from it; drop {', '.join(aero_angles)}."
            )
        yaw, pitch, roll = (
            scalar(e) for e in _vector(euler, "euler", "yaw, pitch, roll in rad", dtype)
        )
        q_o_b = quat_from_euler(yaw, pitch, roll)
        if velocity_o is not None:
            if alpha is not None or beta is not None:
                raise ValueError(
                    "initial_state: with euler and velocity_o, alpha and beta follow from them; "
                    "drop alpha/beta, or give airspeed instead of velocity_o."
                )
            v_k_o = _vector(velocity_o, "velocity_o", "m/s", dtype)
            v_a_b = rmatvec3(dcm_from_quat_normalized(q_o_b), v_k_o - v_w_o)
            speed = norm3(v_a_b)
            alpha = jnp.arctan2(v_a_b[2], v_a_b[0])
            beta = jnp.arctan2(v_a_b[1], jnp.hypot(v_a_b[0], v_a_b[2]))
        else:
            speed, alpha, beta = scalar(airspeed), scalar(alpha), scalar(beta)
        q_o_abar = quat_mul(quat_mul(q_o_b, quat_y(-alpha)), quat_z(beta))
        angles = tuple(euler_from_quat(q_o_abar))
        if velocity_o is None:
            v_k_o = dcm_from_quat_normalized(q_o_abar)[:, 0] * speed + v_w_o
    else:
        alpha, beta = scalar(alpha), scalar(beta)
        if velocity_o is not None:
            if aero_angles:
                raise ValueError(
                    f"initial_state: velocity_o fixes the flight path; drop "
                    f"{', '.join(aero_angles)} (or give airspeed instead of velocity_o)."
                )
            v_k_o = _vector(velocity_o, "velocity_o", "m/s", dtype)
            speed, course, inclination = velocity_angles(v_k_o - v_w_o)
        else:
            speed, course, inclination = scalar(airspeed), scalar(course), scalar(inclination)
        angles = (course, inclination, scalar(bank))
        q_o_abar = quat_from_aero_angles(*angles)
        if velocity_o is None:
            v_k_o = dcm_from_quat_normalized(q_o_abar)[:, 0] * speed + v_w_o
    value = concrete(speed)
    if not model.starts_at_rest and value is not None and not np.all(value > 0):
        raise ValueError(
            "initial_state: the air-relative speed V_A = |V_K − V_W| is "
            f"{value} m/s, but {type(model).__name__} needs V_A > 0 (the air-relative frame is "
            "undefined at rest relative to the air). Start with some airspeed, or use the "
            "SixDofReference model, which handles V_A = 0."
        )
    # Body rates to ω^IB_B.
    omega = (
        jnp.zeros(3, dtype)
        if body_rates is None
        else _vector(body_rates, "body_rates", "rad/s", dtype)
    )
    if rates != "inertial":
        dcm_b_o = matmul3_nt(dcm_b_abar(alpha, beta), dcm_from_quat_normalized(q_o_abar))
        frame_rate = earth.earth_rate_o(position)
        if rates == "ned":
            frame_rate = frame_rate + earth.transport_rate_o(position, v_k_o)
        omega = omega + matvec3(dcm_b_o, frame_rate)
    return InitialCondition(
        position=position,
        airspeed=speed,
        q_o_abar=q_o_abar,
        alpha=alpha,
        beta=beta,
        velocity_o=v_k_o,
        omega_ib_b=omega,
        throttle=None if throttle is None else jnp.asarray(throttle, dtype),
        roll_rate=scalar(roll_rate),
        aero_angles=angles,
    )


def model_outputs(
    model: AbstractModel,
    tr: Translational,
    position: Array,
    airspeed: Array,
    alpha: Array,
    beta: Array,
    angles: tuple,
    inputs: Any,
    force_b: Vec3,
    load_factor: Array,
    **extra,
) -> Outputs:
    """The ``Outputs`` every model gives, from one translational evaluation (``tr``) and the
    body-axis force ``force_b`` (N); ``angles``: the aerodynamic course, inclination, bank
    (rad); ``extra``: the model's own fields (``body_rates`` …)."""
    latitude, longitude, altitude = model.earth.geodetic(position)
    course, inclination, bank = angles
    return Outputs(
        position_n=tr.position_n,
        velocity_o=tr.velocity_o,
        altitude=altitude,
        latitude=latitude,
        longitude=longitude,
        airspeed=airspeed,
        alpha=alpha,
        beta=beta,
        course=course,
        inclination=inclination,
        bank=bank,
        wind_o=tr.wind.wind_o,
        throttle=inputs.throttle,
        mach=tr.mach,
        load_factor=load_factor,
        specific_force_b=force_b / model.aircraft.mass,
        inputs=inputs,
        position_ecef=model.earth.position_e(position),
        **extra,
    )


def evaluate_controls(controls, t, state, expected: type, signature: str):
    """``controls(t, state)``, with a clear error if it returns the wrong kind of inputs."""
    inputs = controls(t, state)
    if not isinstance(inputs, expected):
        raise ValueError(
            f"controls must return jaxaero.{expected.__name__}({signature}); got "
            f"{type(inputs).__name__}."
        )
    return inputs


def check_unit_quaternion(q: Array, name: str) -> Array:
    """``q`` with a runtime error (``eqx.error_if``) unless ``|q| = 1`` to 1e-5 (NaN fails)."""
    return eqx.error_if(
        q,
        ~(jnp.abs(jnp.linalg.norm(q) - 1.0) <= 1e-5),
        f"initial state: {name} must be a unit quaternion (|q| = 1); normalise it or build the "
        "state with model.initial_state(...).",
    )


def check_airspeed(airspeed: Array, minimum: float, model_name: str) -> Array:
    """``airspeed`` with a runtime error unless it exceeds ``minimum`` (m/s)."""
    return eqx.error_if(
        airspeed,
        ~(airspeed > minimum),
        f"initial state: airspeed V_A must be > {minimum} m/s for {model_name}; the "
        "air-relative frame is undefined at rest relative to the air (SixDofReference "
        "handles V_A = 0).",
    )


def check_aircraft(aircraft, model_name: str) -> None:
    """A one-line error unless ``aircraft`` is a ``jaxaero.aircraft.Aircraft``."""
    require_type(
        aircraft,
        Aircraft,
        f"{model_name}(aircraft, ...) needs a jaxaero.aircraft.Aircraft (e.g. "
        "jaxaero.aircraft.aerobatic())",
    )


def default_earth_atmosphere(earth, atmosphere):
    """Defaults ``FlatEarth()`` and ``US76()`` and type checks for model constructors."""
    earth = FlatEarth() if earth is None else earth
    atmosphere = US76() if atmosphere is None else atmosphere
    require_type(earth, AbstractEarth, "earth must be jaxaero.FlatEarth() or jaxaero.WGS84(...)")
    require_type(
        atmosphere,
        AbstractAtmosphere,
        "atmosphere must be a jaxaero.AbstractAtmosphere such as jaxaero.US76()",
        " (subclass jaxaero.AbstractAtmosphere for your own)",
    )
    return earth, atmosphere
