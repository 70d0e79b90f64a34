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

from .._checks import concrete
from .._custom_types import Array, Mat3, Scalar, Vec3
from .._frames import cross3, matvec3, rmatvec3, sincos, velocity_angles
from ..aircraft import Aircraft
from ..atmosphere import US76, AtmosphereState
from ..earth import AbstractEarth, FlatEarth
from ..wind import AbstractWindField, Calm
from ..wind._kinematics import WindKinematics, path_kinematics


class AbstractModel(eqx.Module):
    """Interface of a flight model integrated by ``jaxaero.simulate``."""

    aircraft: eqx.AbstractVar[Aircraft]
    earth: eqx.AbstractVar[AbstractEarth]
    atmosphere: eqx.AbstractVar[US76]

    @abc.abstractmethod
    def vector_field(self, t: Scalar, state: Any, wind: AbstractWindField, controls) -> Any:
        """Time derivative of ``state`` (same pytree structure)."""

    @abc.abstractmethod
    def outputs(self, t: Scalar, state: Any, wind: AbstractWindField, controls) -> dict:
        """Derived quantities at one time, named as the fields of ``Trajectory``."""

    @abc.abstractmethod
    def default_inputs(self) -> Any:
        """Inputs used when ``simulate(..., controls=None)``."""

    @abc.abstractmethod
    def check_state(self, state: Any) -> Any:
        """Runtime checks on an initial state (``eqx.error_if``); returns the state."""

    def event(self):
        """``cond(t, state) -> float`` whose sign change stops the integration at a
        singularity (``diffrax.RESULTS.event_occurred``), or ``None``."""
        return None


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


def initial_conditions(
    model: AbstractModel,
    *,
    position_ned=None,
    latitude=None,
    longitude=None,
    altitude=None,
    velocity_ned=None,
    airspeed=None,
    course=0.0,
    inclination=0.0,
    wind=None,
    t0=0.0,
    allow_zero_airspeed: bool = False,
):
    """Position state, air-relative speed and aerodynamic course/inclination of an initial point.

    Accepts a navigation-frame ``position_ned`` (m) or geodetic ``latitude``,
    ``longitude`` (rad) and ``altitude`` (m); and either a kinematic
    ``velocity_ned`` (local NED, m/s; converted with the wind at ``t0``) or an
    ``airspeed`` (m/s) with aerodynamic ``course`` and ``inclination`` (rad).
    """
    earth = model.earth
    if position_ned is not None:
        if latitude is not None or longitude is not None or altitude is not None:
            raise ValueError(
                "initial_state: give either position_ned or latitude/longitude/altitude, not both."
            )
        position_ned = jnp.asarray(position_ned, dtype=float)
        if position_ned.shape != (3,):
            raise ValueError(
                "initial_state: position_ned must be (north, east, down) in m, shape (3,); got "
                f"shape {position_ned.shape}."
            )
        position = earth.position_from_ned(position_ned)
    elif altitude is not None:
        lat0 = getattr(earth, "origin_latitude", 0.0)
        lon0 = getattr(earth, "origin_longitude", 0.0)
        position = earth.position_from_geodetic(
            jnp.asarray(lat0 if latitude is None else latitude, dtype=float),
            jnp.asarray(lon0 if longitude is None else longitude, dtype=float),
            jnp.asarray(altitude, dtype=float),
        )
    else:
        raise ValueError(
            "initial_state needs a position: position_ned=(north, east, down) in m, or "
            "altitude=... (m) with optional latitude/longitude (rad)."
        )
    wind = Calm() if wind is None else wind
    position_n = earth.position_n(position)
    t0 = jnp.asarray(t0, position.dtype)
    if velocity_ned is not None:
        if airspeed is not None:
            raise ValueError(
                "initial_state: give either a kinematic velocity_ned or an airspeed with "
                "aerodynamic angles (course, inclination, bank), not both."
            )
        velocity_ned = jnp.asarray(velocity_ned, dtype=position.dtype)
        if velocity_ned.shape != (3,):
            raise ValueError(
                "initial_state: velocity_ned must be (north, east, down) in m/s, shape (3,); got "
                f"shape {velocity_ned.shape}."
            )
        v_a_o = velocity_ned - earth.dcm_o_n(position) @ wind(position_n, t0)
        speed, course, inclination = velocity_angles(v_a_o)
    elif airspeed is not None:
        speed = jnp.asarray(airspeed, dtype=position.dtype)
        course = jnp.asarray(course, dtype=position.dtype)
        inclination = jnp.asarray(inclination, dtype=position.dtype)
    else:
        raise ValueError(
            "initial_state needs a velocity: velocity_ned=(vn, ve, vd) in m/s (kinematic), or "
            "airspeed=... (m/s) with course/inclination/bank (rad)."
        )
    value = concrete(speed)
    if not allow_zero_airspeed and value is not None and not np.all(value > 0):
        raise ValueError(
            "initial_state: the air-relative speed V_A = |V_K − V_W| is "
            f"{value} m/s, but the aerodynamic models need V_A > 0 (the air-relative frame is "
            "undefined at rest relative to the air). Start with some airspeed, or use the "
            "SixDofReference model, which handles V_A = 0."
        )
    return position, speed, course, inclination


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
    """``q`` with a runtime error (``eqx.error_if``) unless ``|q| = 1`` to 1e-5."""
    return eqx.error_if(
        q,
        jnp.abs(jnp.linalg.norm(q) - 1.0) > 1e-5,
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


def wind_o_at(model: AbstractModel, position: Vec3, wind, t0) -> Vec3:
    """The wind in local NED components at a position state (zero for ``wind=None``)."""
    if wind is None:
        return jnp.zeros(3, position.dtype)
    r_n = model.earth.position_n(position)
    return model.earth.dcm_o_n(position) @ wind(r_n, jnp.asarray(t0, position.dtype))


def default_earth_atmosphere(earth, atmosphere):
    """Defaults ``FlatEarth()`` and ``US76()`` and type checks for model constructors."""
    earth = FlatEarth() if earth is None else earth
    atmosphere = US76() if atmosphere is None else atmosphere
    if not isinstance(earth, AbstractEarth):
        raise ValueError(
            f"earth must be jaxaero.FlatEarth() or jaxaero.WGS84(...); got {type(earth).__name__}."
        )
    return earth, atmosphere
