"""``simulate``: integrate a flight model through a wind field with diffrax."""

from typing import Any, ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.flatten_util import ravel_pytree

from ._checks import concrete
from ._custom_types import Array
from .controls import AbstractControls, ConstantInputs
from .models import AbstractModel, Outputs
from .wind import AbstractWindField, Calm

TERMINATIONS = ("none", "ground_contact", "left_atmosphere", "singularity", "model_limit")
"""The names of ``Trajectory.termination``'s codes, by code."""
GROUND_CONTACT, LEFT_ATMOSPHERE, SINGULARITY, MODEL_LIMIT = 1, 2, 3, 4


class Trajectory(eqx.Module):
    """A simulated flight, sampled at ``ts`` (leading axis of every field).

    ``outputs``: the model's derived quantities at each sample, a ``jaxaero.Outputs`` whose
    fields (``position_n``, ``velocity_o``, ``altitude``, ``airspeed``, ``alpha``, ``euler``,
    … see there) are also read directly: ``trajectory.altitude`` is
    ``trajectory.outputs.altitude``. ``state``: the raw model state. ``result``: diffrax's
    result code (``success`` is a boolean view); ``stats``: solver statistics (number of
    steps, …).

    ``termination``: why the flight ended before ``t1``, an int32 code (per element under
    vmap), named by ``termination_name`` (``TERMINATIONS[code]``): ``0`` ``"none"`` (no
    event: it reached ``t1``, or the solver failed, see ``result``), ``1``
    ``"ground_contact"`` (the altitude fell below ``simulate``'s ``ground_altitude``), ``2``
    ``"left_atmosphere"`` (outside the atmosphere's ``altitude_range``), ``3``
    ``"singularity"`` (the model's own event, e.g. ``SixDofSequential`` at ``|β| →
    90°``), ``4`` ``"model_limit"`` (one of the model's operating limits,
    ``AbstractModel.limits``, e.g. a ``jaxaero.jsbsim`` turboprop's propeller torque at
    its ``ielumaxtorque``, where JSBSim's torque limiter would take the throttle). For
    each of these ``result`` is ``diffrax.RESULTS.event_occurred`` and ``success`` is
    false. ``t_end``: the time the integration stopped, s (``t1``, the event's time,
    found by a root finder, or where the solver gave up).

    Under ``jax.vmap`` with ``throw=False`` every element carries its own ``result``: a
    failed trajectory is flagged there (its samples after the failure are ``inf``), never
    silently filled with plausible numbers.
    """

    ts: Array
    state: Any
    result: Any
    stats: dict
    outputs: Outputs
    termination: Array
    t_end: Array

    #: The names of the ``termination`` codes, by code.
    TERMINATIONS: ClassVar[tuple[str, ...]] = TERMINATIONS

    def __getattr__(self, name: str):
        # Only reached when normal lookup fails: forward the output names to ``outputs``.
        if name.startswith("__") or name == "outputs":
            raise AttributeError(name)
        try:
            return getattr(self.outputs, name)
        except AttributeError:
            raise AttributeError(f"Trajectory has no field {name!r}") from None

    @property
    def success(self) -> Array:
        """Boolean (per element under vmap): did the flight reach ``t1``?"""
        return self.result == diffrax.RESULTS.successful

    @property
    def termination_name(self):
        """The name of ``termination`` (``"none"``, ``"ground_contact"``, …); under vmap a
        NumPy array of names, one per element."""
        codes = np.asarray(self.termination)
        names = np.asarray(TERMINATIONS, dtype=object)[codes]
        return str(names) if codes.ndim == 0 else names


def _as_controls(model: AbstractModel, controls):
    if controls is None:
        return ConstantInputs(model.default_inputs())
    if (isinstance(controls, eqx.Module) and not callable(controls)) or isinstance(controls, dict):
        return ConstantInputs(controls)  # an inputs object, or a dict (JSBSim's properties)
    if not callable(controls):
        raise ValueError(
            "controls must be a callable (t, state) -> inputs (e.g. a jaxaero.controls.Schedule or "
            f"a lambda), an inputs object (or dict), or None; got {type(controls).__name__}."
        )
    return controls


def simulate(
    model: AbstractModel,
    y0,
    *,
    t1,
    t0=0.0,
    wind: AbstractWindField | None = None,
    controls=None,
    ts=None,
    solver: diffrax.AbstractSolver | None = None,
    rtol: float = 1e-6,
    atol: float = 1e-6,
    dt0=None,
    max_steps: int = 16384,
    adjoint: diffrax.AbstractAdjoint | None = None,
    throw: bool = True,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    ground_altitude=0.0,
) -> Trajectory:
    """Fly ``model`` from ``y0`` at ``t0`` to ``t1`` through ``wind``.

    **Arguments:**

    - ``model``: a flight model (``PointMassQuaternion``, ``PointMassAngles``, …).
    - ``y0``: its initial state, e.g. from ``model.initial_state(...)``; every number finite.
    - ``t1``, ``t0``: final and initial time, s; finite, ``t1 > t0``.
    - ``wind``: a wind field (``jaxaero.wind``), default calm. Its ``prepared()``
      form is what is integrated (per-field constants, such as the turbulence's
      wave vectors, formed once per flight). One field: a batch (``jaxaero.wind.stack``)
      is mapped over with ``jax.vmap``.
    - ``controls``: ``(t, state) -> inputs`` (a ``jaxaero.controls.AbstractControls``
      such as a ``Schedule`` or an ``Autopilot``, or any callable), constant
      inputs (an inputs object, or for ``jaxaero.jsbsim`` models a dict of properties),
      or ``None`` (the model's default inputs). Use the same callable object across
      calls to reuse the compiled code. The ``breakpoints`` of an
      ``AbstractControls`` are passed to the default PID controller as step times
      (``step_ts``, not ``jump_ts``), so that steps end on the inputs' kinks; a
      plain callable has none.
    - ``ts``: save times, s (default ``[t0, t1]``): finite, sorted, within ``[t0, t1]``.
    - ``solver``: a diffrax solver, default ``diffrax.Tsit5()`` (adaptive
      explicit Runge–Kutta 5(4)). For large vmapped batches of a small model
      (point mass), ``jaxaero.UnrolledTsit5()`` is the same method, faster
      under ``vmap`` (about 1.3x for 10 000 point-mass flights), at about twice
      the compile time.
    - ``rtol``, ``atol``: tolerances of the PID step-size controller (state
      units: m, m/s, quaternion components; rad for angles); ``rtol >= 0``, ``atol > 0``.
    - ``dt0``: initial step, s (default chosen by diffrax).
    - ``max_steps``: step budget.
    - ``adjoint``: diffrax adjoint (default ``RecursiveCheckpointAdjoint``,
      for ``jax.grad``/``jax.jacrev``); use ``diffrax.ForwardMode()`` for
      ``jax.jacfwd``/``jax.jvp``. (``BacksolveAdjoint`` and ``ImplicitAdjoint`` take no
      events: with them the flight domain below is checked at the start only.)
    - ``throw``: raise on solver failure or a named termination (``True``) or report it
      in ``Trajectory.result`` and ``Trajectory.termination`` (``False``; use this under
      ``vmap``).
    - ``stepsize_controller``: replaces the default
      ``diffrax.PIDController(rtol, atol, step_ts=controls.breakpoints)``, e.g.
      ``diffrax.ConstantStepSize()`` with ``dt0`` for fixed steps. (A ``Schedule``
      is continuous, only its slope jumps at the breakpoints: the steps end on them,
      which keeps the error control from stumbling over the kinks, and the solver's
      first-same-as-last stage stays valid across them. Pass ``jump_ts`` yourself for
      controls that jump in value.)
    - ``ground_altitude``: m, default 0 (sea level: the models know no terrain). Pass a
      lower value for an airfield below sea level, a higher one for high ground, ``None``
      for no ground at all.

    **The flight domain.** A flight ends early, with a named ``Trajectory.termination``
    (``result`` ``diffrax.RESULTS.event_occurred``, ``success`` false), when it reaches
    the ground (the altitude falls below ``ground_altitude``, by the position's round-off:
    1 mm in float64: ``"ground_contact"``),
    leaves the atmosphere's ``altitude_range`` (US76: −5 km to 86 km:
    ``"left_atmosphere"``), reaches the model's singularity (e.g. ``SixDofSequential``
    at ``|β| → 90°``: ``"singularity"``) or one of the model's operating limits, which
    may depend on the inputs (``model.limits``, e.g. a ``jaxaero.jsbsim`` turboprop's
    torque limit: ``"model_limit"``); the time of contact is found by a root finder
    (``Trajectory.t_end``). With ``throw=True`` each raises a one-line error naming the
    cause and the time (for a model limit: which, its values, and what to do). A start
    below ``ground_altitude`` or outside the atmosphere's range (beyond the position's
    round-off, 1 mm in float64) is refused: a ``ValueError`` when the values are known at
    trace time; under ``jit``/``vmap`` an ``eqx.error_if`` with ``throw=True``, and with
    ``throw=False`` the flight is flagged with that termination at ``t0`` (its later
    samples ``inf``). A start already beyond a model limit is flagged ``"model_limit"`` at
    ``t0`` (its later samples ``inf``; with ``throw=True`` the one-line error, at
    ``t = t0``). A model without limits (``limits`` returns ``None``) has no event for
    them.

    **Invalid input** (NaN or inf in ``y0`` or ``ts``, a non-physical aircraft parameter
    such as a negative mass reached through ``eqx.tree_at`` or a ``vmap``) raises a
    one-line ``ValueError`` when the values are known at trace time and an
    ``eqx.error_if`` otherwise, also under ``vmap`` with ``throw=False``: it is a mistake
    in the inputs, not an outcome of the flight, and it stops the whole batch.

    **Returns:** a ``Trajectory``.
    """
    if not isinstance(model, AbstractModel):
        raise ValueError(
            "simulate(model, y0, ...): model must be a jaxaero model such as "
            f"jaxaero.PointMassQuaternion(...); got {type(model).__name__}."
        )
    try:
        jax.eval_shape(model.check_state, y0)
    except AttributeError as e:
        raise ValueError(
            f"simulate: y0 is a {type(y0).__name__}, which {type(model).__name__} cannot fly "
            f"({e}); build it with this model's initial_state(...)."
        ) from None
    _check_finite_state(y0)
    model = eqx.tree_at(lambda m: m.aircraft, model, model.aircraft.check())
    t0_c, t1_c = concrete(t0), concrete(t1)
    for name, value in (("t0", t0_c), ("t1", t1_c)):
        if value is not None and not (value.ndim == 0 and np.isfinite(value)):
            raise ValueError(f"simulate: {name} must be a finite time (s); got {value}.")
    if t0_c is not None and t1_c is not None and not t1_c > t0_c:
        raise ValueError(f"simulate: t1 must be greater than t0; got t0={t0}, t1={t1}.")
    wind = Calm() if wind is None else wind
    if not isinstance(wind, AbstractWindField):
        raise ValueError(
            "simulate(wind=...) must be a jaxaero.wind field (e.g. jaxaero.wind.Constant(...)); "
            f"got {type(wind).__name__}."
        )
    if (
        stepsize_controller is not None
        and dt0 is None
        and not isinstance(stepsize_controller, diffrax.AbstractAdaptiveStepSizeController)
    ):
        raise ValueError("simulate: a non-adaptive stepsize_controller needs dt0 (the step, s).")
    if stepsize_controller is None:
        _check_tolerance("rtol", rtol, "rtol >= 0 (0: absolute error only; default 1e-6)", 0)
        _check_tolerance("atol", atol, "atol > 0 (default 1e-6)", 1)
    if max_steps is None or int(max_steps) <= 0:
        raise ValueError(f"simulate: max_steps must be a positive integer; got {max_steps}.")
    dtype = jnp.result_type(*jax.tree.leaves(y0))
    # Tolerances as arrays, not Python floats: a float is a static argument of the compiled
    # program, so every new value would compile the flight again. Traced ones are checked
    # in the program; concrete ones were checked above.
    tolerances_traced = concrete(rtol) is None or concrete(atol) is None
    if stepsize_controller is None:
        rtol, atol = jnp.asarray(rtol, dtype), jnp.asarray(atol, dtype)
    t0 = jnp.asarray(t0, dtype)
    t1 = jnp.asarray(t1, dtype)
    ends_only = ts is None
    ts = jnp.stack([t0, t1]) if ts is None else jnp.asarray(ts, dtype)
    if ts.ndim != 1:
        raise ValueError(f"simulate: ts must be a 1-D array of save times; got shape {ts.shape}.")
    if not ends_only:
        ends = concrete(jnp.stack([t0, t1]))
        ts_c = concrete(ts)
        _check_ts(ts_c, ends)
        ends_only = ends is not None and ts_c is not None and np.array_equal(ts_c, ends)
    ground_text = _ground_text(ground_altitude)
    if ground_altitude is not None:
        ground_c = concrete(ground_altitude)
        if ground_c is not None and not (ground_c.ndim == 0 and np.isfinite(ground_c)):
            raise ValueError(
                "simulate: ground_altitude must be a finite altitude (m; default 0, sea level) "
                f"or None for no ground; got {ground_altitude!r}."
            )
        ground_altitude = jnp.asarray(ground_altitude, dtype)
    _check_start_domain(model, y0, ground_altitude)
    tr, end_limits = _simulate(
        model,
        y0,
        t0,
        t1,
        wind,
        _as_controls(model, controls),
        ts,
        diffrax.Tsit5() if solver is None else solver,
        rtol,
        atol,
        dt0,
        int(max_steps),
        diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint,
        throw,
        stepsize_controller,
        ends_only,
        ground_altitude,
        ground_text,
        tolerances_traced,
    )
    if throw:
        tr = _raise_on_termination(model, tr, ground_text, end_limits)
    return tr


# --------------------------------------------------------------------------------------
# Checks of the inputs (trace-time ValueError on concrete values).


def _path_name(path) -> str:
    return "y0" + jax.tree_util.keystr(path)


def _check_finite_state(y0) -> None:
    """A one-line ValueError if a concrete leaf of ``y0`` holds NaN or inf."""
    for path, leaf in jax.tree_util.tree_flatten_with_path(y0)[0]:
        value = concrete(leaf)
        if value is not None and value.dtype != object and not np.all(np.isfinite(value)):
            raise ValueError(
                f"simulate: {_path_name(path)} holds NaN or inf ({value.tolist()}); build y0 "
                "with model.initial_state(...) from finite values."
            )


def _check_tolerance(name: str, value, rule: str, strict: int) -> None:
    v = concrete(value)
    if v is None:
        return
    ok = v.dtype != object and v.ndim == 0 and np.isfinite(v) and (v > 0 if strict else v >= 0)
    if not ok:
        raise ValueError(f"simulate: {name} must be finite with {rule}; got {value!r}.")


def _check_ts(ts_c, ends) -> None:
    """Refuse concrete save times that are not finite, not sorted or outside ``[t0, t1]``."""
    if ts_c is None:
        return
    if not np.all(np.isfinite(ts_c)):
        raise ValueError(f"simulate: ts must be finite save times (s); got {ts_c.tolist()}.")
    if np.any(np.diff(ts_c) < 0):
        raise ValueError("simulate: ts must be sorted (non-decreasing); pass np.sort(ts).")
    if ends is not None and ts_c.size and (ts_c[0] < ends[0] or ts_c[-1] > ends[1]):
        raise ValueError(
            f"simulate: ts must lie within [t0, t1] = [{ends[0]:g}, {ends[1]:g}] s; got "
            f"{ts_c[0]:g} … {ts_c[-1]:g}: drop the times outside, or widen t0/t1."
        )


def _check_wind_shape(model, wind, y0, t0) -> None:
    """One field, returning a float 3-vector at one point; a stacked batch is named."""
    hint = (
        "a batch of fields (jaxaero.wind.stack) is mapped over, one field per flight: "
        "jax.vmap(lambda w: jaxaero.simulate(..., wind=w))(batch)"
    )

    def at_start(w, y, t):
        return w.prepared()(model.earth.position_n(y.position), t)

    try:
        out = eqx.filter_eval_shape(at_start, wind, y0, t0)
    except (ValueError, TypeError) as e:
        message = str(e).splitlines()[0] if str(e) else type(e).__name__
        if message.startswith("wind."):
            raise
        raise ValueError(
            f"simulate: wind ({type(wind).__name__}) cannot be evaluated at one point "
            f"({message[:120]}); {hint}."
        ) from None
    if out.shape != (3,):
        raise ValueError(
            f"simulate: wind ({type(wind).__name__}) returned shape {out.shape} at one point, "
            f"not (3,); {hint}."
        )
    if not jnp.issubdtype(out.dtype, jnp.floating):
        raise ValueError(
            f"simulate: wind ({type(wind).__name__}) returned {out.dtype} values; a wind field "
            "returns floats (m/s)."
        )


def _altitude_tolerance(position) -> Array:
    """The position's round-off in altitude (m): 1 mm, more in float32 far from the origin."""
    eps = jnp.finfo(position.dtype).eps
    return 1e-3 + 16.0 * eps * jnp.max(jnp.abs(position))


def _domain_margins(model, state, ground_altitude):
    """``(ground margin or None, atmosphere margin or None)``, m: positive inside the flight
    domain (the altitude above ``ground_altitude``; the distance inside the atmosphere's
    ``altitude_range``), each padded by the position's round-off."""
    altitude = model.earth.geodetic(state.position)[2]
    tol = _altitude_tolerance(state.position)
    ground = None if ground_altitude is None else altitude - ground_altitude + tol
    lowest, highest = model.atmosphere.altitude_range
    atmosphere = None
    if np.isfinite(lowest) or np.isfinite(highest):
        atmosphere = jnp.minimum(altitude - lowest, highest - altitude) + tol
    return ground, atmosphere


def _ground_text(ground_altitude) -> str:
    if ground_altitude is None:
        return "none"
    value = concrete(ground_altitude)
    return f"{float(value):g} m" if value is not None and value.ndim == 0 else "as given"


def _range_text(model) -> str:
    lowest, highest = model.atmosphere.altitude_range
    return f"{type(model.atmosphere).__name__}.altitude_range ({lowest:g} to {highest:g} m)"


def _start_messages(model, ground_text: str, altitude: str = "") -> dict:
    """Per termination code, the one-line refusal of a start outside the flight domain
    (``altitude``: e.g. ``" (altitude -3 m)"`` where it is known)."""
    return {
        GROUND_CONTACT: (
            f"simulate: the start{altitude} is below ground_altitude ({ground_text}); start "
            "higher, or pass a lower ground_altitude (e.g. an airfield below sea level; "
            "None: no ground)."
        ),
        LEFT_ATMOSPHERE: (
            f"simulate: the start{altitude} is outside {_range_text(model)}; start inside "
            "it, or use an atmosphere defined there."
        ),
    }


def _check_start_domain(model, y0, ground_altitude) -> None:
    """Refuse a concrete start below ``ground_altitude`` or outside the atmosphere."""
    ground, atmosphere = _domain_margins(model, y0, ground_altitude)
    altitude = concrete(model.earth.geodetic(y0.position)[2])
    ground = None if ground is None else concrete(ground)
    atmosphere = None if atmosphere is None else concrete(atmosphere)
    where = (
        f" (altitude {float(altitude):g} m)" if altitude is not None and altitude.size == 1 else ""
    )
    for code, margin in ((GROUND_CONTACT, ground), (LEFT_ATMOSPHERE, atmosphere)):
        if margin is not None and not np.all(margin > 0):
            raise ValueError(_start_messages(model, _ground_text(ground_altitude), where)[code])


def _termination_messages(model, ground_text: str, limits=None) -> dict:
    """Per termination code, its one-line error (``{t}``: where the time goes; ``limits``:
    the model's limit margins where the flight stopped, concrete, or ``None``)."""
    limit = model.limit_message(limits).replace("{", "{{").replace("}", "}}")
    return {
        GROUND_CONTACT: (
            "simulate: the flight reached the ground (altitude below ground_altitude = "
            f"{ground_text}){{t}}; pass a lower ground_altitude for an "
            "airfield below sea level, or throw=False to keep the partial trajectory."
        ),
        LEFT_ATMOSPHERE: (
            f"simulate: the flight left {_range_text(model)}{{t}}; use an atmosphere "
            "defined there, or throw=False to keep the partial trajectory."
        ),
        SINGULARITY: (
            "simulate: the flight reached the model's singularity and was stopped{t} (for "
            "SixDofSequential: |beta| >= max_sideslip or airspeed <= min_airspeed). Use "
            "SixDofReference for such flight, or throw=False to keep the partial trajectory."
        ),
        MODEL_LIMIT: (
            f"simulate: the flight reached a limit of {type(model).__name__}{{t}}: {limit}; "
            "or throw=False to keep the partial trajectory."
        ),
    }


def _raise_on_termination(model, tr: Trajectory, ground_text: str, limits=None) -> Trajectory:
    """With ``throw=True``: a one-line error for a named termination (with its time when
    the trajectory is concrete, else an ``eqx.error_if``); ``limits``: the model's limit
    margins where the flight stopped, or ``None`` (a model without limits)."""
    code = concrete(tr.termination)
    limits_c = None if limits is None else concrete(limits)
    if code is not None:
        for k in np.unique(code[code > 0]):
            t_end = np.asarray(tr.t_end)[code == k].ravel()[0]
            at = None
            if k == MODEL_LIMIT and limits_c is not None:
                at = limits_c.reshape(code.shape + (-1,))[code == k][0]
            message = _termination_messages(model, ground_text, at)[int(k)]
            raise RuntimeError(message.format(t=f" at t = {float(t_end):.6g} s"))
        return tr
    messages = _termination_messages(model, ground_text)
    if limits is None:
        messages.pop(MODEL_LIMIT)
    for k, message in messages.items():
        tr = eqx.error_if(tr, tr.termination == k, message.format(t=""))
    return tr


@eqx.filter_jit
def _simulate(
    model,
    y0,
    t0,
    t1,
    wind,
    controls,
    ts,
    solver,
    rtol,
    atol,
    dt0,
    max_steps,
    adjoint,
    throw,
    stepsize_controller,
    ends_only,
    ground_altitude,
    ground_text,
    tolerances_traced,
):
    t1 = eqx.error_if(t1, ~(t1 > t0), "simulate: t1 must be greater than t0.")
    y0 = jax.tree_util.tree_map_with_path(
        lambda path, x: eqx.error_if(
            x,
            ~jnp.all(jnp.isfinite(x)),
            f"simulate: {_path_name(path)} holds NaN or inf; build y0 with "
            "model.initial_state(...) from finite values.",
        ),
        y0,
    )
    y0 = model.check_state(y0)
    if not ends_only:
        ts = eqx.error_if(ts, ~jnp.all(jnp.isfinite(ts)), "simulate: ts must be finite (s).")
        ts = eqx.error_if(
            ts, jnp.any(ts[1:] < ts[:-1]), "simulate: ts must be sorted (non-decreasing)."
        )
        ts = eqx.error_if(
            ts,
            jnp.any(ts < t0) | jnp.any(ts > t1),
            "simulate: ts must lie within [t0, t1]; drop the times outside, or widen t0/t1.",
        )
    if tolerances_traced and stepsize_controller is None:
        rtol = eqx.error_if(rtol, ~(rtol >= 0), "simulate: rtol must be >= 0.")
        atol = eqx.error_if(atol, ~(atol > 0), "simulate: atol must be > 0.")
    # At trace time (once per compiled program, not per call): one field, a float 3-vector.
    _check_wind_shape(model, wind, y0, t0)
    # Per-field constants (e.g. turbulence wave vectors) once, not at every evaluation.
    wind = wind.prepared()
    if throw:
        w0 = wind(model.earth.position_n(y0.position), t0)
        y0 = eqx.error_if(
            y0,
            ~jnp.all(jnp.isfinite(w0)),
            "simulate: the wind field returned NaN or inf at the initial position and time; "
            "check its parameters.",
        )

    # The flight domain at the start: refused with throw, else flagged (traced values;
    # concrete ones were refused at trace time). A start beyond the model's own limits
    # (which depend on the inputs: an outcome, not bad input) is flagged, and raised with
    # its values after the flight (`_raise_on_termination`).
    ground0, atmosphere0 = _domain_margins(model, y0, ground_altitude)
    start_messages = _start_messages(model, ground_text)
    start_code = jnp.zeros((), jnp.int32)
    limits0 = model.limits(t0, y0, wind, controls)  # None: no limits, no event for them
    if limits0 is not None:
        limits0 = jnp.asarray(limits0)
        start_code = jnp.where(~(jnp.min(limits0) > 0), MODEL_LIMIT, start_code)
    for code, margin in ((LEFT_ATMOSPHERE, atmosphere0), (GROUND_CONTACT, ground0)):
        if margin is None:
            continue
        outside = ~(margin > 0)
        if throw:
            y0 = eqx.error_if(y0, outside, start_messages[code])
        start_code = jnp.where(outside, code, start_code)

    if stepsize_controller is None:
        # Breakpoints of continuous, piecewise-linear controls: steps end on them, but
        # they are not jumps (``jump_ts`` would re-evaluate the first stage after each,
        # and under vmap, where any lane's jump re-evaluates every lane, nearly every step).
        step_ts = controls.breakpoints if isinstance(controls, AbstractControls) else None
        if step_ts is not None:
            step_ts = jnp.asarray(step_ts, t0.dtype)
        stepsize_controller = diffrax.PIDController(rtol=rtol, atol=atol, step_ts=step_ts)

    # The solver sees one flat array: per-leaf solver work (stages, error norm, saving)
    # then costs one kernel instead of one per state component.
    y0_flat, unravel = ravel_pytree(y0)

    def vf(t, y, args):
        return ravel_pytree(model.vector_field(t, unravel(y), wind, controls))[0]

    # Events: the ground, the atmosphere's range, the model's singularity and its own
    # limits, each a real condition positive inside; the first sign change ends the
    # flight, at the time the root finder places it.
    singular = model.event()

    def margins(t, state, limits=None):
        """``(code, margin)`` of each way the flight can end: positive inside (``limits``:
        the model's limit margins at ``(t, state)`` where already known)."""
        ground, atmosphere = _domain_margins(model, state, ground_altitude)
        out = [(GROUND_CONTACT, ground), (LEFT_ATMOSPHERE, atmosphere)]
        out.append((SINGULARITY, None if singular is None else singular(t, state)))
        if limits0 is not None:
            limits = model.limits(t, state, wind, controls) if limits is None else limits
            out.append((MODEL_LIMIT, jnp.min(jnp.asarray(limits))))
        return [(code, m) for code, m in out if m is not None]

    event = None
    # BacksolveAdjoint and ImplicitAdjoint take no events: with them only the start is checked.
    takes_events = not isinstance(adjoint, diffrax.BacksolveAdjoint | diffrax.ImplicitAdjoint)
    if takes_events and margins(t0, y0, limits0):
        # One condition, the least margin (fewer branches in the root find: compile time);
        # which one it was is read from the state where the flight stopped. The event time
        # to about sqrt(eps) s (1.5e-8 s in float64), by bisection on the last step (where
        # the margin changed sign): Newton's method there linearises the condition, which
        # inside jax.shard_map fails equinox's closure-conversion check ("called with
        # different dynamic arguments"; the basis vector lacks the manual mesh's sharding),
        # and bisection's program is the smaller one.
        tol = float(np.sqrt(np.finfo(t0.dtype).eps))
        float_dtype = jnp.result_type(float)
        event = diffrax.Event(
            # In the default float dtype: diffrax pads the condition with a Python 0.0 in
            # its root find, which must have the same dtype (a float32 flight under x64).
            lambda t, y, args, **kw: _least(margins(t, unravel(y))).astype(float_dtype),
            root_finder=optx.Bisection(rtol=0.0, atol=tol),
            direction=False,
        )

    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vf),
        solver,
        t0,
        t1,
        dt0,
        y0_flat,
        # Saving only the ends (ts = [t0, t1], the default) needs no interpolation loop in
        # every step; a flight that did not reach t1 is then marked as SaveAt(ts) marks it.
        # A second save (t1=True) is where the integration stopped.
        saveat=diffrax.SaveAt(t0=True, t1=True)
        if ends_only
        else diffrax.SaveAt(subs=(diffrax.SubSaveAt(ts=ts), diffrax.SubSaveAt(t1=True))),
        stepsize_controller=stepsize_controller,
        max_steps=max_steps,
        adjoint=adjoint,
        throw=throw,
        event=event,
    )
    if ends_only:
        sol_ts, sol_ys = sol.ts, sol.ys
        t_end, y_end = sol_ts[-1], sol_ys[-1]
    else:
        (sol_ts, t_end), (sol_ys, y_end) = sol.ts, sol.ys
        t_end, y_end = t_end[0], y_end[0]
    termination = jnp.zeros((), jnp.int32)
    end_limits = limits0  # the model's limit margins where the flight stopped (the message)
    if event is not None:
        if limits0 is not None:
            end_limits = jnp.asarray(model.limits(t_end, unravel(y_end), wind, controls))
        ends = margins(t_end, unravel(y_end), end_limits)
        values = jnp.stack([m for _, m in ends])
        which = jnp.asarray([code for code, _ in ends], jnp.int32)[jnp.argmin(values)]
        termination = jnp.where(sol.event_mask, which, termination)
    termination = jnp.where(start_code > 0, start_code, termination)
    t_end = jnp.where(start_code > 0, t0, t_end)
    if end_limits is not None:
        end_limits = jnp.where(start_code > 0, limits0, end_limits)
    result = diffrax.RESULTS.where(termination > 0, diffrax.RESULTS.event_occurred, sol.result)
    if ends_only:
        reached = result == diffrax.RESULTS.successful
        sol_ts = jnp.stack([sol_ts[0], jnp.where(reached, sol_ts[1], jnp.inf)])
        sol_ys = jnp.stack([sol_ys[0], jnp.where(reached, sol_ys[1], jnp.inf)])
    else:
        # A start outside the domain (flagged, throw=False): nothing after t0.
        after = (start_code > 0) & (sol_ts > t0)
        sol_ts = jnp.where(after, jnp.inf, sol_ts)
        sol_ys = jnp.where(after[:, None], jnp.inf, sol_ys)
    ys = jax.vmap(unravel)(sol_ys)
    outputs = jax.vmap(lambda t, y: model.outputs(t, y, wind, controls))(sol_ts, ys)
    trajectory = Trajectory(
        ts=sol_ts,
        state=ys,
        result=result,
        stats={k: sol.stats[k] for k in ("num_steps", "num_accepted_steps", "num_rejected_steps")},
        outputs=outputs,
        termination=termination,
        t_end=t_end,
    )
    return trajectory, end_limits


def _least(margins):
    values = [m for _, m in margins]
    out = values[0]
    for m in values[1:]:
        out = jnp.minimum(out, m)
    return out
