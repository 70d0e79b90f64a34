"""The output-error residuals: simulate every log with the candidate parameters, weigh the misfit.

The measurement model is the simulation itself: ``jaxaero.simulate`` of any
``jaxaero.AbstractModel`` from the logged initial state with the logged inputs, sampled
at the log's times, each signal read from the ``Trajectory`` (``_data.SOURCES``;
accelerometers are its ``specific_force_b``, the aerodynamic plus thrust force over the
mass in body axes). Residuals ``(y − ŷ)/σ`` per signal, zero where a sample is masked;
angle residuals are wrapped to (−π, π].

Logs of equal length are simulated together under ``jax.vmap``; groups of different
lengths are concatenated.
"""

import threading

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import optax
import optimistix as optx

from .._compile import jit
from .._frames import euler_from_quat, quat_from_euler, quat_mul, quat_y, quat_z
from .._simulate import simulate
from ..wind import Calm, Constant
from ._data import ANGLES, INITIAL, LogData, column
from ._params import apply
from ._sensors import apply_sensors, initial_corrections

FAILED = 1e3  # residual (in σ) of a sample the solver could not reach


class Setup(eqx.Module):
    """Everything the residual needs: the model, the logs and how θ maps onto them.

    ``theta = theta_start + scale * x`` (x is what the solver sees, of order 1).
    ``plan``: how θ's model parameters are put into the model (``_params.plan``);
    ``wind_index``: positions of the steady-wind components (or empty);
    ``offset_index`` (n_logs, 9): position in θ of each initial-state offset, −1 if fixed.
    ``groups``: ``LogData`` batched over logs of equal length, with ``group_logs``
    the log numbers in each; ``offsets_fitted``: some initial-state offset is fitted,
    or a sensor correction moves the initial state (then a candidate's initial state can
    be invalid, see ``predict``). ``sensors``: the sensor parameters in θ
    (``_sensors.sensor_plan``: signal column, kind, position), ``initial_sensors`` those
    that correct the logged initial state (``_sensors.initial_plan``).

    Multiple shooting (``_shooting``): each row of ``groups`` is then one segment of a
    log, ``group_logs`` numbers the segments, and ``defects`` holds per group the
    ``(row, next_row)`` pairs of consecutive segments of one log, whose continuity
    defects join the residual; ``defect_plan``: per state signal compared at the joins,
    ``(INITIAL index, column in signals or −1, scale)`` (the defect is divided by the
    signal's noise σ where it is fitted, else by ``scale``); ``segment_columns``: per
    group, per row, the position in θ of the segment's own offsets (``defect_plan``'s
    signals, in its order), −1 for a log's first segment (whose offsets are the
    single-shooting ones). All empty: single shooting.
    """

    model: eqx.Module
    wind: eqx.Module
    theta_start: jnp.ndarray
    scale: jnp.ndarray
    groups: tuple
    offset_index: jnp.ndarray
    plan: tuple = eqx.field(static=True)
    wind_index: tuple = eqx.field(static=True)
    group_logs: tuple = eqx.field(static=True)
    signals: tuple = eqx.field(static=True)
    adjoint: diffrax.AbstractAdjoint = eqx.field(static=True)
    rtol: float = eqx.field(static=True)
    atol: float = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    dt0: float | None = eqx.field(static=True, default=None)
    offsets_fitted: bool = eqx.field(static=True, default=False)
    sensors: tuple = eqx.field(static=True, default=())
    initial_sensors: tuple = eqx.field(static=True, default=())
    defects: tuple = eqx.field(static=True, default=())
    defect_plan: tuple = eqx.field(static=True, default=())
    segment_columns: tuple = eqx.field(static=True, default=())


def model_and_wind(setup: Setup, theta):
    """The model and wind with ``theta`` substituted (only its single-shooting unknowns,
    the first ones, are read)."""
    model = apply(setup.model, setup.plan, theta)
    wind = setup.wind
    if setup.wind_index:
        steady = Constant(jnp.stack([theta[i] for i in setup.wind_index]))
        wind = steady if isinstance(wind, Calm) else wind + steady
    return model, wind


def parameters(setup: Setup, theta):
    """The model and wind with ``theta`` substituted, and the initial-state offsets (n_logs, 9)."""
    model, wind = model_and_wind(setup, theta)
    idx = setup.offset_index
    offsets = jnp.where(idx >= 0, theta[jnp.clip(idx, 0, None)], 0.0)
    return model, wind, offsets


def initial_state(model, wind, data: LogData, offsets):
    """The model's state at the first sample: logged air data, attitude and rates plus offsets.

    Each keyword is passed where the model takes it (``model.initial_keywords``): the
    body attitude ``euler`` with α, β (a 6-DoF model), else the attitude of the
    air-relative velocity that follows from them (course, inclination, bank); the
    gyros' body rates, relative to the Earth (``rates="earth"``, the default).
    """
    v = data.initial
    airspeed, alpha, beta, p, q, r, roll, pitch, yaw = (v[j] + offsets[j] for j in range(9))
    takes = model.initial_keywords
    keywords = dict(position_n=v[9:12], airspeed=airspeed, wind=wind, t0=data.time[0])
    if "euler" in takes:
        keywords.update(euler=jnp.stack([yaw, pitch, roll]), alpha=alpha, beta=beta)
    else:
        q_o_abar = quat_mul(
            quat_mul(quat_from_euler(yaw, pitch, roll), quat_y(-alpha)), quat_z(beta)
        )
        keywords.update(
            zip(("course", "inclination", "bank"), euler_from_quat(q_o_abar), strict=True)
        )
        keywords.update({k: x for k, x in (("alpha", alpha), ("beta", beta)) if k in takes})
    if "body_rates" in takes:
        keywords["body_rates"] = jnp.stack([p, q, r])
    if "throttle" in takes:
        keywords["throttle"] = v[12]
    return model.initial_state(**keywords)


def initial_state_ok(model, state, t0, airspeed):
    """Whether ``model`` can start from ``state`` (traceable; under ``vmap`` per log).

    What the models' runtime checks (``model.check_state``, run by ``simulate``) require
    of a state built by ``initial_state``: every component finite, the airspeed
    positive, and the model's singularity condition (``model.event()``, e.g.
    ``SixDofSequential``'s ``|β| < max_sideslip`` and ``V_A > min_airspeed``) not met.
    """
    finite = [jnp.all(jnp.isfinite(x)) for x in jax.tree.leaves(state)]
    ok = jnp.all(jnp.stack(finite)) & (airspeed > 0)
    condition = model.event()
    if condition is not None:
        ok = ok & (condition(t0, state) > 0)
    return ok


def _why_invalid(model, state, t0, airspeed) -> str | None:
    """Why ``model`` cannot start from ``state`` (its runtime check's message), or None."""
    try:
        model.check_state(state)
    except eqx.EquinoxRuntimeError as e:
        lines = [ln for ln in str(e).splitlines() if "EquinoxRuntimeError: " in ln]
        return lines[0].split("EquinoxRuntimeError: ", 1)[1] if lines else str(e).strip()
    if not bool(initial_state_ok(model, state, t0, airspeed)):
        return "a component is not finite, or the state is at the model's singularity"
    return None


def check_initial_states(setup: Setup, labels) -> None:
    """A one-line ``ValueError`` if a log's initial state, as logged or with the start
    values of the fitted offsets, is one the model cannot start from (``labels``: the
    logs' names for the message). Evaluated eagerly, before anything is compiled."""
    model, wind, offsets = parameters(setup, setup.theta_start)
    name = type(model).__name__
    for data, logs in zip(setup.groups, setup.group_logs, strict=True):
        for i, k in enumerate(logs):
            d = jax.tree.map(lambda a, i=i: a[i], data)
            cases = [("logged", jnp.zeros_like(offsets[k]))]
            if setup.offsets_fitted:
                cases.append(("start", offsets[k]))
            for case, o in cases:
                airspeed, alpha, beta = (float(d.initial[j] + o[j]) for j in range(3))
                t0 = float(d.time[0])
                why = _why_invalid(model, initial_state(model, wind, d, o), d.time[0], airspeed)
                if why is None:
                    continue
                state = f"airspeed {airspeed:.4g} m/s, alpha {alpha:.4g} rad, beta {beta:.4g} rad"
                if case == "logged":
                    raise ValueError(
                        f"identify: {labels[k]}: its first complete sample (t = {t0:.6g} s) is "
                        f"no state {name} can start from ({why.rstrip('.')}; {state}); "
                        "cut the log to where the aircraft flies (log.slice(t0, t1))."
                    )
                raise ValueError(
                    f"identify: {labels[k]}: with the start values of the initial-state "
                    f"offsets its initial state is no state {name} can start from "
                    f"({why.rstrip('.')}; {state}); start the offsets (initial_<signal>, "
                    "initial=...) nearer zero."
                )


def predict(setup: Setup, model, wind, data: LogData, offsets):
    """Predicted signals (n, s) of one log and whether its simulation succeeded.

    With fitted initial-state offsets, a solver's trial step can ask for an initial
    state the model cannot start from (``|β|`` past ``max_sideslip``, say), which the
    model's runtime check in ``simulate`` would turn into an error that ends the fit.
    Such a state is not simulated: the log's own initial state is (valid, as ``identify``
    checks before fitting), and the prediction is NaN with a failed result, so that the
    residuals are ``FAILED`` and the solver rejects the step.
    """
    y0 = initial_state(model, wind, data, offsets)
    t0 = data.time[0]
    start_ok = True
    if setup.offsets_fitted:
        start_ok = initial_state_ok(model, y0, data.time[0], data.initial[0] + offsets[0])
        logged = initial_state(model, wind, data, jnp.zeros_like(offsets))
        y0 = jax.tree.map(lambda a, b: jnp.where(start_ok, a, b), y0, logged)
    traj = simulate(
        model,
        y0,
        t0=data.time[0],
        t1=data.time[-1],
        ts=data.time,
        wind=wind,
        controls=data.schedule,
        adjoint=setup.adjoint,
        throw=False,
        rtol=setup.rtol,
        atol=setup.atol,
        max_steps=setup.max_steps,
        dt0=setup.dt0,
        stepsize_controller=None if setup.dt0 is None else diffrax.ConstantStepSize(),
        # A log is replayed as flown: a landing, or a barometric altitude noisy below 0 m,
        # is data, not a failed flight.
        ground_altitude=None,
    )
    pred = jnp.stack([column(traj, s) for s in setup.signals], axis=1)
    # The state signals at the last sample: a segment's end, compared with the next
    # segment's start (multiple shooting; nothing is computed for single shooting).
    end = jnp.stack([column(traj, INITIAL[j])[-1] for j, _, _ in setup.defect_plan] or [t0])
    if setup.offsets_fitted:
        pred = jnp.where(start_ok, pred, jnp.nan)
        end = jnp.where(start_ok, end, jnp.nan)
    return pred, traj.success & start_ok, end


def _wrap(d):
    return jnp.arctan2(jnp.sin(d), jnp.cos(d))


def errors(setup: Setup, x):
    """Per group: measured − predicted (n_logs_in_group, n, s), 0 where masked; and success.

    The prediction is of the measurement: the simulated signal through the sensor
    model where ``sensor_errors`` are fitted (``_sensors``)."""
    errs, ok, _ = errors_and_defects(setup, x)
    return errs, ok


def row_errors(setup: Setup, model, wind, theta, data: LogData, offsets):
    """One row's (a log's, or a shooting segment's) measured − predicted (n, s), 0 where
    masked, whether its simulation succeeded, and its state signals (``defect_plan``) at
    its last sample and at its start (the logged values plus offsets, as simulated from).

    ``theta``: the unknowns the sensor parameters are read from (their positions are
    single-shooting ones); ``offsets`` (9,): the row's initial-state offsets."""
    if setup.initial_sensors:  # the logged initial values are measurements too
        offsets = offsets + initial_corrections(setup.initial_sensors, theta, data.initial)
    pred, success, end = predict(setup, model, wind, data, offsets)
    which = jnp.asarray([j for j, _, _ in setup.defect_plan], int)
    start = (data.initial[:9] + offsets)[which]
    if setup.sensors:
        pred = apply_sensors(setup.sensors, setup.signals, theta, data.time, pred)
    is_angle = jnp.asarray([s in ANGLES for s in setup.signals])
    e = data.measured - pred
    e = jnp.where(is_angle, _wrap(e), e)
    e = jnp.where(data.weight > 0, e, 0.0)
    return e, success, end, start


def wrapped_defects(setup: Setup, d):
    """Continuity defects ``d`` (..., d) with the angles among them wrapped to (−π, π]."""
    angles = jnp.asarray([INITIAL[j] in ANGLES for j, _, _ in setup.defect_plan], bool)
    return jnp.where(angles, _wrap(d), d)


def errors_and_defects(setup: Setup, x):
    """``errors(setup, x)`` and, per group, the continuity defects (n_pairs, d) of
    multiple shooting: a segment's state signals at its end minus the next segment's at
    its start (``Setup.defects``, ``Setup.defect_plan``; angles wrapped), unscaled."""
    theta = setup.theta_start + setup.scale * x
    model, wind, offsets = parameters(setup, theta)
    out, ok, defects = [], [], []
    pairs = setup.defects or ((),) * len(setup.groups)
    for data, logs, pair in zip(setup.groups, setup.group_logs, pairs, strict=True):
        o = offsets[jnp.asarray(logs)]
        if len(logs) == 1:  # no vmap: a batched while loop selects on every carry
            one = jax.tree.map(lambda a: a[0], data)
            e, success, end, start = row_errors(setup, model, wind, theta, one, o[0])
            e, success, end, start = e[None], success[None], end[None], start[None]
        else:
            e, success, end, start = jax.vmap(
                lambda d, o: row_errors(setup, model, wind, theta, d, o)
            )(data, o)
        if pair:
            rows, following = (jnp.asarray(i) for i in zip(*pair, strict=True))
            defects.append(wrapped_defects(setup, end[rows] - start[following]))
        else:
            defects.append(jnp.zeros((0, len(setup.defect_plan)), e.dtype))
        out.append(e)
        ok.append(success)
    return out, jnp.all(jnp.concatenate(ok)), defects


def defect_scale(setup: Setup, sigma):
    """What each continuity defect is divided by (d,): the noise σ of its signal where
    that is fitted, else the plan's fixed scale (``Setup.defect_plan``)."""
    return jnp.stack(
        [sigma[c] if c >= 0 else jnp.asarray(v, sigma.dtype) for _, c, v in setup.defect_plan]
    )


def residuals_and_errors(x, setup: Setup, sigma):
    """The weighted residual vector ``w (y − ŷ)/σ`` of all logs (what is least-squared),
    and ``errors(setup, x)`` it was formed from; with multiple shooting, followed by the
    continuity defects over their scale (``defect_scale``)."""
    errs, ok, defects = errors_and_defects(setup, x)
    out = []
    for e, data in zip(errs, setup.groups, strict=True):
        r = data.weight * e / sigma
        out.append(jnp.where(jnp.isfinite(r), r, FAILED).reshape(-1))
    if setup.defect_plan:
        scale = defect_scale(setup, sigma)
        for d in defects:
            r = d / scale
            out.append(jnp.where(jnp.isfinite(r), r, FAILED).reshape(-1))
    return jnp.concatenate(out), (errs, ok)


def residuals(x, setup: Setup, sigma):
    """The weighted residual vector ``w (y − ŷ)/σ`` of all logs."""
    return residuals_and_errors(x, setup, sigma)[0]


_REV_BATCH = 64  # residuals per batched backward pass (bounds the memory of reverse mode)


def _value_and_jacobian(x, setup: Setup, sigma):
    """The residuals, ``∂r/∂x`` (n_residuals, n_params) and the errors, by forward or
    reverse mode as ``setup.adjoint`` differentiates the ODE solve.

    Forward mode costs one tangent integration per parameter; reverse mode one backward
    pass per residual (n_samples × n_signals of them, batched ``_REV_BATCH`` at a time
    to bound memory), so it only pays for short logs with many parameters.
    """

    def fn(x):
        return residuals_and_errors(x, setup, sigma)

    if not isinstance(setup.adjoint, diffrax.ForwardMode):
        r, vjp, aux = jax.vjp(fn, x, has_aux=True)
        rows = jax.lax.map(
            lambda i: vjp(jax.nn.one_hot(i, r.size, dtype=r.dtype))[0],
            jnp.arange(r.size),
            batch_size=_REV_BATCH,
        )
        return r, rows, aux

    def fn_aux(x):
        r, aux = fn(x)
        return r, (r, aux)

    j, (r, aux) = jax.jacfwd(fn_aux, has_aux=True)(x)
    return r, j, aux


def _materialised(setup: Setup, sigma, jacobian=None):
    """The residual function with a JVP that forms the whole Jacobian once.

    optimistix linearises the residual and applies the linear map several times per
    step (the damped solve, the predicted reduction); each application of a linearised
    ODE solve is another copy of the tangent integration in the compiled program. Here
    the Jacobian is computed once per linearisation (``jacfwd`` through
    ``diffrax.ForwardMode``, or ``jacrev`` through ``RecursiveCheckpointAdjoint``) and
    the linear map is a matrix product: a program a third the size, and the Jacobian at
    the solution comes back with the solver state.

    ``jacobian(x, setup, sigma) -> (r, ∂r/∂x, (errors, ok))`` forms them instead of
    ``_value_and_jacobian`` (multiple shooting's block-sparse one, ``_shooting``).

    Returns ``fn(x) -> (r, errors, ok)`` (``ok`` as a float, 1 where every simulation
    succeeded); ``errors`` and ``ok`` are carried as auxiliary outputs (zero tangents),
    so the misfit at the solution needs no further simulation.
    """
    jacobian = _value_and_jacobian if jacobian is None else jacobian

    @jax.custom_jvp
    def fn(x):
        r, (errs, ok) = residuals_and_errors(x, setup, sigma)
        return r, errs, ok.astype(r.dtype)

    @fn.defjvp
    def fn_jvp(primals, tangents):
        (x,), (t,) = primals, tangents
        r, j, (errs, ok) = jacobian(x, setup, sigma)
        ok = ok.astype(r.dtype)
        return (r, errs, ok), (j @ t, jax.tree.map(jnp.zeros_like, errs), jnp.zeros_like(ok))

    return fn


@jit
def solve_least_squares(x0, setup: Setup, sigma, solver, max_steps: int, jacobian=None):
    """One optimistix least-squares solve at fixed weights; ``jacobian``: as for
    ``_materialised`` (a module-level function, so that the compiled solve is reused).

    **Returns:** ``(x, converged, steps, residuals, jacobian, errors, simulations_ok)`` at
    the solution (``errors`` as from ``errors(setup, x)``).
    """
    fn = _materialised(setup, sigma, jacobian)

    def fn_aux(x, args):
        r, errs, ok = fn(x)
        return r, (errs, ok)

    sol = optx.least_squares(
        fn_aux,
        solver,
        x0,
        has_aux=True,
        options={"jac": "fwd"},
        max_steps=max_steps,
        throw=False,
    )
    info = sol.state.f_info
    errs, ok = sol.state.aux  # at the accepted point, as f_info
    return (
        sol.value,
        sol.result == optx.RESULTS.successful,
        sol.stats["num_steps"],
        info.residual,
        info.jac.as_matrix(),
        errs,
        ok > 0.5,
    )


def compile_in_background(x0, setup: Setup, sigma, solver, max_steps: int) -> threading.Thread:
    """Start compiling ``solve_least_squares(x0, setup, sigma, solver, max_steps)`` in a
    thread, and return it (``join`` it before that call).

    Only the arguments' shapes, dtypes and static parts matter, so a later stage's solve
    (the single-shooting polish after multiple shooting) is traced while the stage before
    it is compiled, and compiled while that runs: XLA's compilation and the solve run
    without Python's global interpreter lock, tracing holds it (so it starts once the
    stage before is traced: two traces at once only take turns). The call then finds the
    program in JAX's caches. Where it does not (an error here, which is dropped: the call
    itself compiles and raises it; or a JAX setting local to the calling thread, such as
    a ``jax.default_device`` context, that changes the program), it compiles it as
    without this."""

    def work():
        try:
            solve_least_squares.lower(x0, setup, sigma, solver, max_steps).compile()
        except Exception:  # noqa: BLE001 (the call compiles again and raises it there)
            pass

    thread = threading.Thread(target=work, name="jaxaero-identify-compile", daemon=True)
    thread.start()
    return thread


@jit
def solve_optax(x0, setup: Setup, sigma, optimizer, steps: int):
    """``steps`` optax updates of ``½‖r‖²`` at fixed weights: (x, final cost)."""

    def cost(x):
        r = residuals(x, setup, sigma)
        return 0.5 * jnp.sum(r**2)

    forward = isinstance(setup.adjoint, diffrax.ForwardMode)
    grad = jax.jacfwd(cost) if forward else jax.grad(cost)

    def step(carry, _):
        x, state = carry
        updates, state = optimizer.update(grad(x), state, x)
        return (optax.apply_updates(x, updates), state), None

    (x, _), _ = jax.lax.scan(step, (x0, optimizer.init(x0)), None, length=steps)
    return x, cost(x)


@jit
def value_and_jacobian(x, setup: Setup, sigma):
    """The residuals and ``∂r/∂x`` at ``x`` (for the optax path's standard errors)."""
    return _value_and_jacobian(x, setup, sigma)[:2]


@jit
def evaluate(x, setup: Setup):
    """Measured − predicted per group, and whether every simulation succeeded."""
    return errors(setup, x)
