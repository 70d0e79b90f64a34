"""``simulate``: integrate a flight model through a wind field with diffrax."""

from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from ._checks import concrete
from ._custom_types import Array
from .controls import AbstractControls, ConstantInputs
from .models import AbstractModel, Outputs
from .wind import AbstractWindField, Calm


class Trajectory(eqx.Module):
    """A simulated flight, sampled at ``ts`` (leading axis of every field).

    ``outputs``: the model's derived quantities at each sample, a ``jaxaero.Outputs`` whose
    fields (``position_n``, ``velocity_o``, ``altitude``, ``airspeed``, ``alpha``, ``euler``,
    … see there) are also read directly: ``trajectory.altitude`` is
    ``trajectory.outputs.altitude``. ``state``: the raw model state. ``result``: diffrax's
    result code (``success`` is a boolean view); ``stats``: solver statistics (number of
    steps, …).

    Under ``jax.vmap`` with ``throw=False`` every element carries its own ``result``: a
    failed trajectory is flagged there (its samples after the failure are ``inf``), never
    silently filled with plausible numbers.
    """

    ts: Array
    state: Any
    result: Any
    stats: dict
    outputs: Outputs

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
        """Boolean (per element under vmap): did the solver succeed?"""
        return self.result == diffrax.RESULTS.successful


def _as_controls(model: AbstractModel, controls):
    if controls is None:
        return ConstantInputs(model.default_inputs())
    if isinstance(controls, eqx.Module) and not callable(controls):
        return ConstantInputs(controls)
    if not callable(controls):
        raise ValueError(
            "controls must be a callable (t, state) -> inputs (e.g. a jaxaero.controls.Schedule or "
            f"a lambda), an inputs object, or None; got {type(controls).__name__}."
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
) -> Trajectory:
    """Fly ``model`` from ``y0`` at ``t0`` to ``t1`` through ``wind``.

    **Arguments:**

    - ``model``: a flight model (``PointMassQuaternion``, ``PointMassAngles``, …).
    - ``y0``: its initial state, e.g. from ``model.initial_state(...)``.
    - ``t1``, ``t0``: final and initial time, s; ``t1 > t0``.
    - ``wind``: a wind field (``jaxaero.wind``), default calm. Its ``prepared()``
      form is what is integrated (per-field constants, such as the turbulence's
      wave vectors, formed once per flight).
    - ``controls``: ``(t, state) -> inputs`` (a ``jaxaero.controls.AbstractControls``
      such as a ``Schedule`` or an ``Autopilot``, or any callable), constant
      inputs, or ``None`` (all inputs zero). Use the same callable object across
      calls to reuse the compiled code. The ``breakpoints`` of an
      ``AbstractControls`` are passed to the default PID controller as step times
      (``step_ts``, not ``jump_ts``), so that steps end on the inputs' kinks; a
      plain callable has none.
    - ``ts``: save times, s (default ``[t0, t1]``).
    - ``solver``: a diffrax solver, default ``diffrax.Tsit5()`` (adaptive
      explicit Runge–Kutta 5(4)). For large vmapped batches of a small model
      (point mass), ``jaxaero.UnrolledTsit5()`` is the same method, faster
      under ``vmap`` (about 1.3x for 10 000 point-mass flights), at about twice
      the compile time.
    - ``rtol``, ``atol``: tolerances of the PID step-size controller (state
      units: m, m/s, quaternion components; rad for angles).
    - ``dt0``: initial step, s (default chosen by diffrax).
    - ``max_steps``: step budget.
    - ``adjoint``: diffrax adjoint (default ``RecursiveCheckpointAdjoint``,
      for ``jax.grad``/``jax.jacrev``); use ``diffrax.ForwardMode()`` for
      ``jax.jacfwd``/``jax.jvp``.
    - ``throw``: raise on solver failure (``True``) or report it in
      ``Trajectory.result`` (``False``; use this under ``vmap``). A model's
      singularity event (e.g. ``SixDofSequential`` at ``|β| → 90°``) ends the
      flight with ``diffrax.RESULTS.event_occurred``; with ``throw=True`` that
      raises too.
    - ``stepsize_controller``: replaces the default
      ``diffrax.PIDController(rtol, atol, step_ts=controls.breakpoints)``, e.g.
      ``diffrax.ConstantStepSize()`` with ``dt0`` for fixed steps. (A ``Schedule``
      is continuous, only its slope jumps at the breakpoints: the steps end on them,
      which keeps the error control from stumbling over the kinks, and the solver's
      first-same-as-last stage stays valid across them. Pass ``jump_ts`` yourself for
      controls that jump in value.)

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
    t0_c, t1_c = concrete(t0), concrete(t1)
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
    if max_steps is None or int(max_steps) <= 0:
        raise ValueError(f"simulate: max_steps must be a positive integer; got {max_steps}.")
    dtype = jnp.result_type(*jax.tree.leaves(y0))
    t0 = jnp.asarray(t0, dtype)
    t1 = jnp.asarray(t1, dtype)
    ends_only = ts is None
    ts = jnp.stack([t0, t1]) if ts is None else jnp.asarray(ts, dtype)
    if ts.ndim != 1:
        raise ValueError(f"simulate: ts must be a 1-D array of save times; got shape {ts.shape}.")
    if not ends_only:
        ends = concrete(jnp.stack([t0, t1]))
        ts_c = concrete(ts)
        ends_only = ends is not None and ts_c is not None and np.array_equal(ts_c, ends)
    return _simulate(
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
    )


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
):
    t1 = eqx.error_if(t1, ~(t1 > t0), "simulate: t1 must be greater than t0.")
    y0 = model.check_state(y0)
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

    condition = model.event()
    event = None
    if condition is not None:
        event = diffrax.Event(lambda t, y, args, **kwargs: condition(t, unravel(y)))

    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vf),
        solver,
        t0,
        t1,
        dt0,
        y0_flat,
        # Saving only the ends (ts = [t0, t1], the default) needs no interpolation loop in
        # every step; a flight that did not reach t1 is then marked as SaveAt(ts) marks it.
        saveat=diffrax.SaveAt(t0=True, t1=True) if ends_only else diffrax.SaveAt(ts=ts),
        stepsize_controller=stepsize_controller,
        max_steps=max_steps,
        adjoint=adjoint,
        throw=throw,
        event=event,
    )
    sol_ts, sol_ys = sol.ts, sol.ys
    if ends_only:
        reached = sol.result == diffrax.RESULTS.successful
        sol_ts = jnp.stack([sol_ts[0], jnp.where(reached, sol_ts[1], jnp.inf)])
        sol_ys = jnp.stack([sol_ys[0], jnp.where(reached, sol_ys[1], jnp.inf)])
    ys = jax.vmap(unravel)(sol_ys)
    if throw and event is not None:
        ys = eqx.error_if(
            ys,
            sol.result == diffrax.RESULTS.event_occurred,
            "simulate: the flight reached the model's singularity and was stopped (for "
            "SixDofSequential: |beta| >= max_sideslip or airspeed <= min_airspeed). Use "
            "SixDofReference for such flight, or throw=False to keep the partial trajectory.",
        )
    outputs = jax.vmap(lambda t, y: model.outputs(t, y, wind, controls))(sol_ts, ys)
    return Trajectory(
        ts=sol_ts,
        state=ys,
        result=sol.result,
        stats={k: sol.stats[k] for k in ("num_steps", "num_accepted_steps", "num_rejected_steps")},
        outputs=outputs,
    )
