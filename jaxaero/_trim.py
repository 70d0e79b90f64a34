"""Trim: steady straight, climbing or turning flight of any model, solved with AD Jacobians.

``trim`` knows no model class: it asks the model for its unknowns
(``AbstractModel.trim_unknowns``), its inputs at a point (``trim_inputs``), its state
(``initial_state``) and its steady-flight residual (``trim_residual``).
"""

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._compile import jit
from ._deprecation import deprecated
from ._frames import (
    dcm_b_abar,
    dcm_from_quat,
    euler_from_quat,
    quat_from_aero_angles,
    quat_mul,
    quat_y,
    quat_z,
)
from .aircraft import AeroInput
from .earth import STANDARD_GRAVITY
from .models import AbstractModel
from .wind import Calm

#: Unknowns every model's trim has (rad), before the model's own inputs.
ATTITUDE_UNKNOWNS = ("alpha", "beta", "bank")
COORDINATED = {"beta": 0.0}
"""The default ``hold``: zero sideslip (a coordinated turn; bank and lateral inputs free)."""


class TrimResult(eqx.Module):
    """A trimmed flight condition.

    ``state``: the model's initial state in trim; ``inputs``: the trimmed inputs;
    ``alpha``, ``beta``, ``bank`` (rad) and ``course`` (rad, aerodynamic); ``values``:
    every trim unknown by name (held and solved); ``held``: the constraints held (name →
    value); ``residual``: the model's steady-flight residual at the solution (6-DoF
    sequential: ``V̇_A, α̇, β̇, ṗ, q̇, ṙ``; point mass: ``V̇_A`` and the two flight-path
    rate errors; plus the heading error when a heading was asked for); ``success``:
    residual below tolerance, inputs within their limits (throttle in [0, 1], surfaces
    within ``aircraft.deflection_limits``), α inside the aerodynamic data's range
    (``aero.in_range``) and before the stall (the lift still rising with α); ``message``:
    why not, if not, and what to try.
    """

    state: Any
    inputs: Any
    alpha: jax.Array
    beta: jax.Array
    bank: jax.Array
    course: jax.Array
    residual: jax.Array
    success: jax.Array
    values: dict
    held: dict
    message: str = eqx.field(static=True, default="")


def _wrap(angle):
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


def trim(
    model: AbstractModel,
    *,
    airspeed: float,
    altitude: float | None = None,
    inclination: float = 0.0,
    turn_rate: float = 0.0,
    course: float | None = None,
    heading: float | None = None,
    hold: dict | None = None,
    position_n=None,
    wind=None,
    t0: float = 0.0,
    initial_guess=None,
    tol: float | None = None,
    max_steps: int = 256,
    throw: bool = True,
    flight_path_angle: float | None = None,
    position_ned=None,
) -> TrimResult:
    """Trim ``model`` for steady flight at an airspeed, altitude, inclination and turn rate.

    Unknowns: α, β, bank and the model's inputs (``model.trim_unknowns()``; 6-DoF:
    elevator, aileron, rudder, throttle; point mass: throttle), less those held by
    ``hold``. Residuals: the model's ``trim_residual`` (6-DoF sequential: ``V̇_A = α̇ =
    β̇ = 0`` and ``ω̇ = 0`` with the body turning at ``turn_rate`` about the local
    vertical; point mass: ``V̇_A = 0`` and the flight-path rates of the steady turn).
    Solved by Levenberg–Marquardt (``optimistix``) with Jacobians by AD.

    **Arguments:**

    - ``airspeed`` (m/s), ``altitude`` (m; or ``position_n``, m), ``inclination``
      (aerodynamic flight-path angle, rad, climb positive, in [−π/2, π/2]: anything else
      is refused), ``turn_rate`` (rad/s about the local vertical, right positive).
    - ``course`` (aerodynamic course, rad, default 0) or ``heading`` (the body's yaw
      angle, rad: the course is then solved for).
    - ``hold``: the constraints, unknown name → value. Default ``{"beta": 0.0}``
      (coordinated); ``{"bank": 0.0, "aileron": 0.0, "rudder": 0.0}`` trims wings level
      with neutral lateral controls and the sideslip free, as NASA's check cases trim. A
      given ``hold`` replaces the default (add ``"beta": 0.0`` to keep coordination).
    - ``wind`` (a field; default calm), ``t0`` (s).
    - ``initial_guess``: start values, a dict name → value (or, as before, a tuple
      ``(α, bank, *inputs)``).
    - ``tol`` (residual norm accepted; default 1e-8 in float64, 1e-5 in float32, what
      the solver reaches in each), ``max_steps``, ``throw`` (raise ``ValueError`` if no
      usable trim is found, else return ``success=False`` with a ``message``).
    - ``flight_path_angle``, ``position_ned``: the old names of ``inclination`` and
      ``position_n`` (deprecated).

    A trim that balances the equations but cannot be flown is no success either: one
    with the throttle outside [0, 1] or a surface beyond its deflection limit, with α
    outside the aerodynamic data, or past the stall (where the lift falls as α grows:
    the "trim" of a point mass far below its stall speed hangs on its propeller at
    α ≈ 90°). The message names each input or angle, its range, and what to try (for a
    stall, the 1-g stall speed at that altitude).

    **Returns:** a ``TrimResult`` whose ``state`` is an initial state of ``model``.
    """
    inclination_name = "inclination"
    if flight_path_angle is not None:
        deprecated("trim(flight_path_angle=...) is now trim(inclination=...) (rad).")
        inclination, inclination_name = flight_path_angle, "flight_path_angle"
    if position_ned is not None:
        deprecated("trim(position_ned=...) is now trim(position_n=...) (navigation frame, m).")
        position_n = position_ned
    if not isinstance(model, AbstractModel):
        raise ValueError(
            f"trim: model must be a jaxaero model (an AbstractModel); got {type(model).__name__}."
        )
    if not (airspeed > 0 and np.isfinite(float(airspeed))):
        raise ValueError(f"trim: airspeed must be positive and finite (m/s); got {airspeed}.")
    _check_inclination(inclination, inclination_name)
    if course is not None and heading is not None:
        raise ValueError("trim: give course or heading, not both (heading solves for the course).")
    if position_n is None:
        if altitude is None:
            raise ValueError("trim needs altitude=... (m) or position_n=(north, east, down).")
        position_n = (0.0, 0.0, -float(altitude))
    wind = Calm() if wind is None else wind
    position = model.earth.position_from_n(jnp.asarray(position_n, dtype=float))
    dtype = position.dtype
    position_n = model.earth.position_n(position)
    airspeed_, gamma, psi_dot, t0_ = (
        jnp.asarray(v, dtype) for v in (airspeed, inclination, turn_rate, t0)
    )
    course_ = jnp.asarray(0.0 if course is None else course, dtype)

    own = dict(model.trim_unknowns())
    unknowns = list(ATTITUDE_UNKNOWNS) + list(own) + (["course"] if heading is not None else [])
    held = dict(COORDINATED if hold is None else hold)
    name = type(model).__name__
    for key in held:
        if key not in unknowns:
            raise ValueError(
                f"trim: hold names {key!r}, which is not an unknown of {name}; its unknowns are "
                f"{', '.join(unknowns)}."
            )
    free = [u for u in unknowns if u not in held]
    bank0 = float(np.arctan(float(airspeed) * float(turn_rate) / 9.80665))
    guesses = {"alpha": 0.05, "beta": 0.0, "bank": bank0, **own}
    if heading is not None:
        guesses["course"] = float(heading)
    if isinstance(initial_guess, dict):
        bad = [k for k in initial_guess if k not in free]
        if bad:
            raise ValueError(
                f"trim(initial_guess=...): {bad} are not free unknowns; the free unknowns are "
                f"{', '.join(free)}."
            )
        guesses.update({k: float(v) for k, v in initial_guess.items()})
    elif initial_guess is not None:
        order = [u for u in ["alpha", "bank", *own] if u in free]
        if len(initial_guess) != len(order):
            raise ValueError(
                f"trim(initial_guess=...): a tuple needs {len(order)} values ({', '.join(order)}); "
                f"got {len(initial_guess)}. A dict name -> value is clearer."
            )
        guesses.update(zip(order, map(float, initial_guess), strict=True))

    x0 = jnp.asarray([guesses[k] for k in free], dtype)
    held_values = {k: jnp.asarray(v, dtype) for k, v in held.items()}
    heading_ = None if heading is None else jnp.asarray(heading, dtype)
    # One compiled program per model structure and set of free unknowns: repeated trims
    # (another speed, altitude or hold value) reuse it instead of re-tracing the solve.
    jac0, _, num_steps, residual, state, inputs, values, in_range, lift_slope = _solve(
        model, wind, position_n, airspeed_, gamma, psi_dot, t0_, course_, heading_,
        held_values, x0, tuple(free), int(max_steps),
    )  # fmt: skip
    # At the start values (inputs inside their limits, so no saturation hides a column).
    _check_determined(jac0, free, held, name)
    norm = float(jnp.linalg.norm(residual))
    if tol is None:
        tol = 1e-8 if jnp.finfo(dtype).bits >= 64 else 1e-5
    message = ""
    if not (np.isfinite(norm) and norm < tol):
        stall = _stall_speed(model, position_n, airspeed_)
        below = stall is not None and float(airspeed) < stall
        message = (
            f"trim: no steady flight found at airspeed {float(airspeed):.2f} m/s, altitude "
            f"{-float(position_n[2]):.0f} m, inclination {float(gamma):.3f} rad, turn rate "
            f"{float(turn_rate):.3f} rad/s with hold={held} (residual {norm:.3g} after "
            f"{int(num_steps)} steps). "
            + (
                f"The airspeed is below the aircraft's 1-g stall speed here (about {stall:.0f} "
                "m/s): try a higher airspeed."
                if below
                else "The aircraft may be below its stall speed, need more thrust than it has, "
                "or more control deflection than its limits; try another speed, another hold, "
                "or pass initial_guess=..."
            )
        )
    else:
        message = _limits_message(model, values, in_range, lift_slope, position_n, airspeed_)
    success = not message
    if not success and throw:
        raise ValueError(message)
    return TrimResult(
        state=state,
        inputs=inputs,
        alpha=values["alpha"],
        beta=values["beta"],
        bank=values["bank"],
        course=jnp.asarray(values.get("course", course_)),
        residual=residual,
        success=jnp.asarray(success),
        values={k: v for k, v in values.items() if k != "roll_rate"},
        held={k: float(v) for k, v in held.items()},
        message=message,
    )


@jit
def _solve(
    model, wind, position_n, airspeed, gamma, psi_dot, t0, course, heading, held, x0, free,
    max_steps,
):  # fmt: skip
    """The trim solve for the unknowns ``free`` from ``x0``; ``held`` fixes the others.

    **Returns:** the Jacobian at ``x0``, the solution, the solver's steps, the residual,
    state, inputs and unknowns at the solution, and whether its aerodynamic data are in
    range (``None`` if the model does not say).
    """

    def point(x):
        values = dict(held)
        values.update({k: x[i] for i, k in enumerate(free)})
        chi = values.get("course", course)
        alpha, beta, bank = values["alpha"], values["beta"], values["bank"]
        q_o_abar = quat_from_aero_angles(chi, gamma, bank)
        turn_abar = dcm_from_quat(q_o_abar)[2] * psi_dot  # M_ĀO (0, 0, ψ̇)
        values["roll_rate"] = turn_abar[0]
        inputs = model.trim_inputs(values)
        keywords = {k: values[k] for k in ("alpha", "beta", "roll_rate", "throttle") if k in values}
        if "body_rates" in model.initial_keywords:
            keywords.update(body_rates=dcm_b_abar(alpha, beta) @ turn_abar, rates="ned")
        keywords = {k: v for k, v in keywords.items() if k in model.initial_keywords}
        state = model.initial_state(
            position_n=position_n,
            airspeed=airspeed,
            course=chi,
            inclination=gamma,
            bank=bank,
            wind=wind,
            t0=t0,
            **keywords,
        )
        residual = model.trim_residual(t0, state, inputs, wind, psi_dot)
        if heading is not None:
            q_o_b = quat_mul(quat_mul(q_o_abar, quat_z(-beta)), quat_y(alpha))
            yaw = euler_from_quat(q_o_b)[0]
            residual = jnp.concatenate([residual, _wrap(yaw - heading)[None]])
        return residual, (state, inputs, values)

    n_equations = jax.eval_shape(lambda x: point(x)[0], x0).shape[0]
    if len(free) > n_equations:
        raise ValueError(
            f"trim: {len(free)} unknowns ({', '.join(free)}) but {type(model).__name__} gives "
            f"{n_equations} equations; hold {len(free) - n_equations} more, e.g. "
            "hold={'beta': 0.0} (coordinated) or {'bank': 0.0, 'aileron': 0.0, 'rudder': 0.0} "
            "(wings level)."
        )
    jac0 = jax.jacfwd(lambda x: point(x)[0])(x0)
    solver = optx.LevenbergMarquardt(rtol=1e-12, atol=1e-12)
    sol = optx.least_squares(lambda x, _: point(x)[0], solver, x0, max_steps=max_steps, throw=False)
    residual, (state, inputs, values) = point(sol.value)
    state = model.trim_state(t0, state, inputs, wind)
    out = model.outputs(t0, state, wind, lambda t, y: inputs)
    aero = model.aircraft.aero
    in_range = out.aero_in_range
    if in_range is None:  # a point mass: its aerodynamics at neutral controls, no rotation
        zero = jnp.zeros_like(out.alpha)
        air = AeroInput(out.alpha, out.beta, out.airspeed, out.mach, zero, zero, zero, zero,
                        zero, zero, out.altitude)  # fmt: skip
        in_range = aero.in_range(air)
    # dC_L/dα at the solution (controls neutral): negative past the stall.
    lift_slope = jax.grad(lambda a: aero.wind_axis_coefficients(a, out.beta, out.mach)[2])(
        out.alpha
    )
    return (
        jac0,
        sol.value,
        sol.stats["num_steps"],
        residual,
        state,
        inputs,
        values,
        in_range,
        lift_slope,
    )


def _check_inclination(inclination, name: str) -> None:
    """Refuse a flight-path angle outside [−π/2, π/2] (or not finite) before any tracing."""
    try:
        gamma = float(inclination)
    except (TypeError, ValueError):
        raise ValueError(
            f"trim: {name} must be a number (the flight-path angle, rad); got {inclination!r}."
        ) from None
    if not (np.isfinite(gamma) and abs(gamma) <= np.pi / 2 * (1 + 1e-12)):
        raise ValueError(
            f"trim: {name} must be a flight-path angle in [-pi/2, pi/2] rad (climb positive); "
            f"got {gamma} rad ({np.degrees(gamma):.1f} deg). Angles are in radians: "
            f"{name}=np.radians(3.0) is a 3 degree climb."
        )


#: α grid (rad) on which the maximum lift coefficient is looked for.
_ALPHA_GRID = np.linspace(-np.pi / 2, np.pi / 2, 361)


@jit
def _lift_curve(model, position_n, airspeed):
    """``C_L`` on ``_ALPHA_GRID`` (β = 0, controls neutral), whether each α is inside the
    aerodynamic data, and the air density (kg/m³) at ``position_n``."""
    _, _, altitude = model.earth.geodetic(model.earth.position_from_n(position_n))
    air = model.atmosphere(altitude)
    mach = airspeed / air.speed_of_sound
    aero = model.aircraft.aero
    alphas = jnp.asarray(_ALPHA_GRID, airspeed.dtype)
    zero = jnp.zeros_like(airspeed)

    def at(a):
        inside = aero.in_range(
            AeroInput(a, zero, airspeed, mach, zero, zero, zero, zero, zero, zero, altitude)
        )
        return aero.wind_axis_coefficients(a, zero, mach)[2], inside

    cl, inside = jax.vmap(at)(alphas)
    return cl, inside, air.density


def _stall_speed(model, position_n, airspeed) -> float | None:
    """The 1-g stall speed (m/s) at the trim's altitude, ``sqrt(2 m g₀ / (ρ S C_L,max))``
    with ``C_L,max`` the largest lift coefficient inside the aerodynamic data (thrust not
    counted); ``None`` for a body without lift, or where it cannot be computed."""
    try:
        cl, inside, density = _lift_curve(model, position_n, airspeed)
    except Exception:  # a diagnostic only: never hide the trim's own message
        return None
    cl, inside = np.asarray(cl, float), np.asarray(inside, bool)
    cl_max = float(np.max(np.where(inside & np.isfinite(cl), cl, -np.inf)))
    aircraft = model.aircraft
    if not cl_max > 0:
        return None
    speed = np.sqrt(
        2.0 * float(aircraft.mass) * STANDARD_GRAVITY
        / (float(density) * float(aircraft.reference_area) * cl_max)
    )  # fmt: skip
    return float(speed) if np.isfinite(speed) else None


def _check_determined(jac, free, held, name):
    """Raise if the residuals leave an unknown undetermined (a null direction of ∂r/∂x)."""
    jac = np.asarray(jac, float)
    if not np.all(np.isfinite(jac)):
        return  # a failed trim; reported by the residual
    norms = np.linalg.norm(jac, axis=0)
    scale = max(float(norms.max()), 1e-300)
    if np.any(norms <= 1e-12 * scale):
        culprit = free[int(np.argmin(norms))]
    else:
        _, s, vt = np.linalg.svd(jac / norms, full_matrices=False)
        if s[-1] > 1e-9 * s[0]:
            return
        culprit = free[int(np.argmax(np.abs(vt[-1])))]
    raise ValueError(
        f"trim: {culprit} is left undetermined by hold={held}: {name}'s steady-flight "
        f"equations do not fix it; hold it too, e.g. hold={{**{held}, {culprit!r}: 0.0}}."
    )


def _limits_message(model, values, in_range, lift_slope, position_n, airspeed) -> str:
    """Why a converged trim is not a usable one (inputs beyond their limits, α outside the
    aerodynamic data or past the stall), with what to try; ``""`` if it is usable."""
    problems = []
    alpha = float(values["alpha"])
    throttle = values.get("throttle")
    if throttle is not None and float(throttle) > 1.0:
        problems.append(
            f"throttle {float(throttle):.3f} beyond [0, 1] (more thrust than the engine has)"
        )
    elif throttle is not None and float(throttle) < 0.0:
        problems.append(
            f"throttle {float(throttle):.3f} beyond [0, 1] (negative thrust: the flight "
            "needs a brake; try a steeper descent or a lower airspeed)"
        )
    limits = model.aircraft.deflection_limits
    if limits is not None:
        for k, surface in enumerate(("elevator", "aileron", "rudder")):
            if surface in values and abs(float(values[surface])) > float(limits[k]) * (1 + 1e-9):
                problems.append(
                    f"{surface} {float(values[surface]):.4f} rad beyond ±{float(limits[k]):.4f}"
                )
    outside = in_range is not None and not bool(in_range)
    if outside:
        problems.append(f"alpha {alpha:.3f} rad outside the aerodynamic data's range")
    stalled = lift_slope is not None and float(lift_slope) < 0.0
    if stalled:
        problems.append(
            f"alpha {alpha:.3f} rad ({np.degrees(alpha):.0f} deg) is past the stall (the lift "
            f"falls as alpha grows, dC_L/dalpha = {float(lift_slope):.2f} /rad)"
        )
    if not problems:
        return ""
    if stalled or (outside and alpha > 0):
        stall = _stall_speed(model, position_n, airspeed)
        advice = (
            f"The aircraft's 1-g stall speed here is about {stall:.0f} m/s: try a higher airspeed."
            if stall is not None and float(airspeed) < 1.3 * stall
            else "Try a higher airspeed, a gentler turn or climb."
        )
    else:
        advice = "Try another airspeed, inclination or turn rate, or another hold."
    return "trim: the steady flight found is not flyable: " + "; ".join(problems) + ". " + advice
