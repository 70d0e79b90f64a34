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
    residual below tolerance, inputs within their limits and the aerodynamic data in
    range; ``message``: why not, if not.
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
    tol: float = 1e-8,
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
      (aerodynamic flight-path angle, rad, climb positive), ``turn_rate`` (rad/s about
      the local vertical, right positive).
    - ``course`` (aerodynamic course, rad, default 0) or ``heading`` (the body's yaw
      angle, rad: the course is then solved for).
    - ``hold``: the constraints, unknown name → value. Default ``{"beta": 0.0}``
      (coordinated); ``{"bank": 0.0, "aileron": 0.0, "rudder": 0.0}`` trims wings level
      with neutral lateral controls and the sideslip free, as NASA's check cases trim. A
      given ``hold`` replaces the default (add ``"beta": 0.0`` to keep coordination).
    - ``wind`` (a field; default calm), ``t0`` (s).
    - ``initial_guess``: start values, a dict name → value (or, as before, a tuple
      ``(α, bank, *inputs)``).
    - ``tol`` (residual norm accepted), ``max_steps``, ``throw`` (raise ``ValueError``
      if no trim is found, else return ``success=False`` with a ``message``).
    - ``flight_path_angle``, ``position_ned``: the old names of ``inclination`` and
      ``position_n`` (deprecated).

    **Returns:** a ``TrimResult`` whose ``state`` is an initial state of ``model``.
    """
    if flight_path_angle is not None:
        deprecated("trim(flight_path_angle=...) is now trim(inclination=...) (rad).")
        inclination = flight_path_angle
    if position_ned is not None:
        deprecated("trim(position_ned=...) is now trim(position_n=...) (navigation frame, m).")
        position_n = position_ned
    if not isinstance(model, AbstractModel):
        raise ValueError(
            f"trim: model must be a jaxaero model (an AbstractModel); got {type(model).__name__}."
        )
    if not airspeed > 0:
        raise ValueError(f"trim: airspeed must be positive (m/s); got {airspeed}.")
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
    jac0, _, num_steps, residual, state, inputs, values, in_range = _solve(
        model, wind, position_n, airspeed_, gamma, psi_dot, t0_, course_, heading_,
        held_values, x0, tuple(free), int(max_steps),
    )  # fmt: skip
    # At the start values (inputs inside their limits, so no saturation hides a column).
    _check_determined(jac0, free, held, name)
    norm = float(jnp.linalg.norm(residual))
    message = ""
    if not (np.isfinite(norm) and norm < tol):
        message = (
            f"trim: no steady flight found at airspeed {float(airspeed):.2f} m/s, altitude "
            f"{-float(position_n[2]):.0f} m, inclination {float(gamma):.3f} rad, turn rate "
            f"{float(turn_rate):.3f} rad/s with hold={held} (residual {norm:.3g} after "
            f"{int(num_steps)} steps). The aircraft may be below its stall speed, "
            "need more thrust than it has, or more control deflection than its limits; try "
            "another speed, another hold, or pass initial_guess=..."
        )
    else:
        message = _limits_message(model, values, in_range)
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


@eqx.filter_jit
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
    out = model.outputs(t0, state, wind, lambda t, y: inputs)
    return (
        jac0,
        sol.value,
        sol.stats["num_steps"],
        residual,
        state,
        inputs,
        values,
        out.aero_in_range,
    )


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


def _limits_message(model, values, in_range) -> str:
    """Why a converged trim is not a usable one (inputs beyond limits, data out of range)."""
    problems = []
    throttle = values.get("throttle")
    if throttle is not None and not 0.0 <= float(throttle) <= 1.0:
        problems.append(f"throttle {float(throttle):.3f} beyond [0, 1]")
    limits = model.aircraft.deflection_limits
    if limits is not None:
        for k, surface in enumerate(("elevator", "aileron", "rudder")):
            if surface in values and abs(float(values[surface])) > float(limits[k]) * (1 + 1e-9):
                problems.append(
                    f"{surface} {float(values[surface]):.4f} rad beyond ±{float(limits[k]):.4f}"
                )
    if in_range is not None and not bool(in_range):
        problems.append(f"alpha {float(values['alpha']):.3f} rad outside the aerodynamic data")
    if not problems:
        return ""
    return "trim: the steady flight found is not flyable: " + "; ".join(problems) + "."
