"""``identify``: fit aerodynamic (and other) parameters of a model to flight logs."""

import dataclasses
from collections.abc import Callable, Sequence

import diffrax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx

from ..models import AbstractModel
from ..wind import AbstractWindField, Calm
from ._data import (
    _label,
    check_first_samples,
    check_log_lengths,
    check_signals,
    default_signals,
    provided_signals,
)
from ._equation import equation_error, equation_error_result, regressor_names
from ._filter import DEFAULT_LENGTH_SCALE, FilterSetup, filter_error, substeps_for
from ._layout import layout_of, start_values
from ._options import DEFAULT_ADJOINT, DEFAULT_SOLVER, check_options, replace_deprecated
from ._output import difference_noise_std, output_error, setup
from ._residuals import check_initial_states, compile_in_background
from ._result import IdentificationResult
from ._sensors import sensor_names
from ._shooting import shooting_stage

METHODS = ("output_error", "equation_error", "filter_error")


def _as_logs(logs) -> list:
    if isinstance(logs, Sequence) and not isinstance(logs, str):
        logs = list(logs)
    else:
        logs = [logs]
    if not logs:
        raise ValueError("identify: logs is empty; pass a jaxaero.io.FlightLog or a list of them.")
    for k, log in enumerate(logs):
        if not all(hasattr(log, a) for a in ("time", "mask", "has", "signals")):
            raise ValueError(
                f"identify: logs[{k}] is a {type(log).__name__}; pass jaxaero.io.FlightLog "
                "objects (e.g. FlightLog.from_csv(path, columns=...))."
            )
    return logs


def _check_filter_options(**given: bool) -> None:
    """A one-line ``ValueError`` for an output-error option passed with filter error."""
    for name, passed in given.items():
        if passed:
            raise ValueError(
                f"identify({name}=...) does not apply to method='filter_error' (it fits by its "
                "own forward-mode sensitivities through fixed RK4 steps of at most dt0 between "
                f"samples); leave {name} out, or use method='output_error'."
            )


def identify(
    model: AbstractModel,
    logs,
    params: str | Callable | Sequence[str | Callable],
    *,
    method: str = "output_error",
    initial: str | dict | None = None,
    signals: Sequence[str] | None = None,
    wind: AbstractWindField | None = None,
    estimate_wind: bool = False,
    estimate_initial_state: bool = False,
    sensor_errors: dict[str, Sequence[str]] | None = None,
    segment_duration: float | None = None,
    solver: optx.AbstractGaussNewton | optax.GradientTransformation = DEFAULT_SOLVER,
    adjoint: diffrax.AbstractAdjoint = DEFAULT_ADJOINT,
    max_iterations: int = 100,
    noise_rounds: int = 6,
    noise_tol: float = 0.01,
    rtol: float = 1e-7,
    atol: float = 1e-7,
    max_steps: int | None = None,
    dt0: float | None = None,
    dtype=None,
    optimizer: str | None = None,
    jac: str | None = None,
    tol: float | None = None,
    learning_rate: float | None = None,
    dt: float | None = None,
    turbulence_scale: float | None = None,
) -> IdentificationResult:
    """Estimate ``params`` of ``model`` from flight logs.

    Three methods (Klein & Morelli, *Aircraft System Identification*, AIAA 2006, ch. 5–6;
    Maine & Iliff, NASA RP-1168, 1986):

    - **Output error** (default): the model is simulated from each log's initial state
      (or, with ``segment_duration``, from the start of each segment: multiple
      shooting) with the log's inputs, and the misfit between measured and predicted signals,
      each weighed by its measurement noise, is minimised; the noise is estimated along
      (maximum likelihood with an unknown diagonal noise covariance). Standard errors are
      the Cramér–Rao bounds (``stderr``, which assume white noise), ``stderr_corrected``
      those corrected for coloured residuals (Morelli & Klein, JGCD 20(1), 1997): the
      ones to quote where they differ markedly, as the report does.
    - **Equation error** (``method="equation_error"``): linear least squares of the force
      and moment coefficients derived from the measured states on the regressors of
      ``LinearAero`` (the forces from the accelerometers, or, in a log without them, from
      the differentiated airspeed, α, β, rates and attitude). Fast, needs no simulation,
      but biased by noise in the regressors: use it for start values
      (``initial="equation_error"``).
    - **Filter error** (``method="filter_error"``), for logs flown in turbulence: an
      extended Kalman filter runs through the model (``jax.lax.scan`` of RK4 steps between
      samples, covariances from ``jax.jacfwd`` of the vector field), the gusts its process
      noise: a random walk with the increments of an isotropic Dryden field of intensity
      σ_t (estimated) and scale length ``turbulence_scale``, entering the model as a gust
      ramp along the flight path (so with the gust rates that go with it), and the gusts'
      gradient across the path (``½ ∂u/∂z``, the pitch gust that a ramp along the path
      lacks) as three augmented filter states, a Gauss–Markov process of rms σ_g
      (estimated too) acting through the damping derivatives. The cost is the
      innovations' negative log-likelihood
      ``J = ½ Σ_k [ν_kᵀ S_k⁻¹ ν_k + ln det S_k]``, ``ν_k = z_k − h(y⁻_k)`` the one-step
      prediction errors, ``S_k`` their covariance. Minimised in rounds: σ_t and σ_g by
      1-D searches of J, θ by Levenberg–Marquardt on ``S_k^{-1/2} ν_k`` at the round's gains;
      the measurement noise from the signals' second differences (held). Standard
      errors: the Cramér–Rao bounds of that Gauss–Newton information; the result also
      carries ``turbulence_sigma`` and its ``turbulence_stderr``,
      ``turbulence_gradient_sigma`` and ``turbulence_gradient_stderr``. Output error in
      turbulence chases the gust response and its bounds are far too small; filter error
      stays within them (``tests/test_identify_filter.py``,
      ``benchmarks/identify_turbulence.py``). In calm air it agrees with output error.
      The formulation and its assumptions: ``jaxaero/_identify/_filter.py``.

    **Arguments:**

    - ``model``: any ``jaxaero.AbstractModel``, e.g. ``jaxaero.SixDofSequential(aircraft)``
      with any aerodynamics and propulsion; its current values are the start values and
      everything not in ``params`` stays fixed. Give it the Earth the log was flown in
      (``earth=jaxaero.WGS84(origin_latitude=...)`` for a JSBSim log or a real flight): on
      a flat Earth the Coriolis acceleration, 13 % of the side force of small lateral
      manoeuvres at 47° N, biases the side-force derivatives of a fit without lateral
      accelerometers (C_Y_β −2.8 %; ``benchmarks/identify_earth.py``).
    - ``logs``: a ``jaxaero.io.FlightLog`` or a list of them, fitted jointly. Each needs
      the model's inputs (``model.input_names``: ``elevator, aileron, rudder`` and
      ``throttle`` for a 6-DoF model, throttle only if the aircraft has propulsion), and
      for the initial state ``airspeed, alpha, beta``, the attitude (roll, pitch, yaw or
      the quaternion), ``p, q, r`` if the model takes body rates, and a position
      (north/east/down or altitude), taken at the first sample where all are valid.
    - ``params``: what to fit, each a path into the model pytree
      (``"aircraft.aero.Cm_q"``, ``"aircraft.propulsion.max_thrust"``, ``"aircraft.mass"``;
      a whole array leaf ``"aircraft.aero.Cm"``, fitted element-wise; an index into one,
      ``"aircraft.aero.Cm[3]"``, ``"aircraft.aero.Cm[2:5]"``, ``"aircraft.inertia[0, 2]"``),
      a short name (``LinearAero``'s coefficients ``Cm_q``, ``Cl_p``, …, also those of a
      ``TabulatedAero``'s ``linear`` part; ``mass``, ``reference_area``, ``span``,
      ``chord``; ``Ixx``, ``Iyy``, ``Izz``, ``Ixz``), or a selector in the
      ``equinox.tree_at`` style, ``lambda m: (m.aircraft.aero.Cm_q, m.aircraft.aero.CL[0])``,
      or a list of these. The inertia tensor stays symmetric: (i, j) and (j, i) are one
      unknown. Only floating-point leaves can be fitted; an unknown path is refused with
      the nearest valid ones.
    - ``method``: ``"output_error"``, ``"equation_error"`` or ``"filter_error"``.
    - ``initial``: start values: ``None`` (the model's), ``"equation_error"`` (the
      ``LinearAero`` coefficients among ``params`` from an equation-error fit), or a dict
      key → value (a key of ``values``, with a value of its shape, or an element of
      ``param_names``).
    - ``signals``: measured signals to fit (default: every one present in all logs that
      the model predicts — airspeed, alpha, beta, p, q, r, roll, pitch, yaw, v_north,
      v_east, v_down, ax, ay, az — positions north/east/down/altitude excluded). A
      signal the model's outputs do not give (a point-mass model has no body rates or
      attitude) is refused.
    - ``wind``: a fixed ``jaxaero.wind`` field (default calm).
    - ``estimate_wind``: add a steady wind (``wind_north``, ``wind_east``,
      ``wind_down``, m/s, navigation frame) to ``wind`` and fit it.
    - ``estimate_initial_state``: fit offsets ``initial_<s>`` (``_log<k>`` with several
      logs) of the initial airspeed, α, β, p, q, r (if the model takes body rates), roll,
      pitch and yaw (SI) — advisable with noisy logs, whose first sample is not the true
      state.
    - ``sensor_errors`` (output and filter error): a dict fitted signal → error kinds among
      ``"bias"``, ``"scale"``, ``"delay"``, e.g. ``{"alpha": ("bias", "scale"),
      "q": ("bias",), "beta": ("delay",)}``, for data compatibility: the signal is
      modelled as measured by ``y_meas(t) = (1 + scale) · y_model(t − delay) + bias``,
      bias in the signal's SI unit, scale a fraction (0.05: reads 5 % high), delay in s,
      all starting from 0 (or ``initial``, keys ``"alpha.bias"`` etc.), fitted jointly
      with ``params``, one set shared by all logs. The delayed output is a cubic Hermite
      interpolation of the simulated samples at ``t − delay``, the first value before
      the first sample; the delay is not constrained to be positive. A bias or scale of
      a signal the initial state is built from also corrects its logged initial value,
      ``(y_meas(t0) − bias)/(1 + scale)``. Their estimates are in the result's
      ``sensor_errors`` (``(signal, kind) → value``) and, named ``"alpha.bias"``, in
      ``values``, ``stderr`` and the report. An unknown signal or kind is refused.
    - ``segment_duration`` (output error): ``None`` (default) for single shooting, each
      log simulated whole from its first sample; or a length in seconds (e.g. ``2.0``)
      for **multiple shooting**: each log is cut into segments of about that length
      (a whole number of samples, equal lengths; at least 5 samples each), whose initial
      states are extra unknowns (offsets ``s_k`` of airspeed, α, β, p, q, r, roll, pitch,
      yaw, seeded with the measured values at the segment's first sample), simulated
      together under one ``jax.vmap``; the continuity defects (a segment's end minus the
      next one's start, over the signal's noise σ, or over a tenth of its initial-state
      scale where the signal is not fitted) join the residuals. A segment is too short
      to drift far from the log, so the fit converges from start values far outside
      single shooting's basin (handbook or DATCOM estimates 30 % off: 20 of 20 starts
      in ``benchmarks/bench_identify.py --rough-start``). It is followed by a
      single-shooting polish from its estimate (with the noise it estimated), so the
      result — values, cost, ``diagnostics`` — is the classical output-error fit, and the
      standard errors are that fit's Cramér–Rao bounds of the parameters alone: the
      segment states are nuisance unknowns, eliminated by the continuity constraints
      (which is what single shooting's sensitivities are; equivalently the Schur
      complement over them of the multiple-shooting information matrix at zero
      defects). Costs a second compilation (the polish's, in a background thread while
      the multiple-shooting solve, once traced, compiles and runs) and, per step and
      segment, one tangent
      integration per parameter and per state of that segment (9; the Jacobian is
      block-sparse and formed segment by segment, with the default forward mode). Use
      it when the start values are rough, the log is long against the aircraft's slow
      modes (phugoid, spiral) or the model is unstable; a segment of 1–3 s (a few short-period or
      roll-mode time constants) suits a light aircraft. Every segment start must be a
      valid state (refused otherwise, naming the segment); a segment whose simulation
      fails during the fit is warned about (``IdentificationWarning``, naming the log,
      the segment and its time span, and what to try). Not with an optax ``solver``.
    - ``solver``: an ``optimistix`` least-squares solver of the Gauss–Newton family
      (default ``optx.LevenbergMarquardt(rtol=1e-4, atol=1e-4)``; ``optx.GaussNewton``,
      ``optx.Dogleg``), whose tolerances apply to the parameters normalised by their
      start magnitudes and to the residuals (1e-4 stops far inside the standard errors
      of any usable fit); or an ``optax.GradientTransformation`` (e.g.
      ``optax.adam(0.02)``: ``max_iterations`` steps per round on the normalised
      parameters).
    - ``adjoint``: how the ODE solve is differentiated: ``diffrax.ForwardMode()``
      (default; one tangent integration per parameter, the right choice for least
      squares) or ``diffrax.RecursiveCheckpointAdjoint()`` (reverse mode: one backward
      pass per *residual*, i.e. per sample and signal, batched; only for short logs; with
      an optax solver only the gradient is needed, one backward pass).
    - ``max_iterations``: solver steps per noise round; ``noise_rounds``: most rounds of
      re-estimating the noise; ``noise_tol``: stop when no noise estimate changes by more
      than this fraction.
    - ``rtol``, ``atol``, ``max_steps``: for ``simulate`` (integration tolerances; step
      budget, default four steps per sample and at least 16 384).
    - ``dt0``: a fixed integration step, s, instead of the adaptive controller (e.g. the
      log's sample interval: one Tsit5 step per sample, exact at the inputs' kinks, as
      the logged inputs are interpolated linearly between samples; about twice as fast;
      check the accuracy against the adaptive default for fast modes).
      With filter error: the longest RK4 step between samples (default 0.05 s, the
      interval cut into equal steps no longer).
    - ``dtype``: of the data and parameters (default: JAX's default float).
    - ``turbulence_scale`` (filter error): the Dryden scale length ``L_u``, m (default
      533.4 m, MIL-HDBK-1797's 1750 ft); only σ_t²/L is identified. Filter error takes
      ``params``, ``initial``, ``signals``, ``wind``, ``estimate_wind``,
      ``estimate_initial_state``, ``sensor_errors`` (bias and scale; a delay is not
      causal in a filter), ``max_iterations`` (Levenberg–Marquardt steps per round),
      ``noise_rounds`` (rounds), ``noise_tol`` (on σ_t), ``dt0`` and ``dtype``;
      ``segment_duration``, ``solver``, ``adjoint``, ``rtol``, ``atol`` and ``max_steps``
      are refused with it (one line naming the argument).
    - Deprecated (warn; to be removed): ``optimizer`` (``"levenberg_marquardt"``,
      ``"gauss_newton"``, ``"optax"``), ``tol`` and ``learning_rate`` (use ``solver``),
      ``jac`` (``"fwd"``, ``"rev"``: use ``adjoint``), ``dt`` (use ``dt0``).

    **Diagnostics** (output error), so that a fit that fails says why:

    - Logs too short for the fit are refused before anything is compiled (both methods),
      in one line naming the log and the numbers: a log with fewer than ``MIN_SAMPLES``
      (10) samples from its first complete initial state, or logs that hold no
      more valid measured values (samples × fitted signals, less masked ones) than there
      are unknowns (the free parameters, plus one noise level per fitted signal).
    - Before fitting, each log's first samples are compared with the ones after them
      (``_data.first_sample_jumps``): a first sample that jumps against what the next
      ones extrapolate back to, by many times the signal's own sample-to-sample noise
      (a row logged before a trim, with α, pitch, throttle still 0), gets an
      ``IdentificationWarning`` (a ``UserWarning``) naming the log, the signals and the
      ``log.slice(t0, t1)`` that drops it. A warning, not an error, as real data may
      start in a step input; ``warnings.simplefilter("error", IdentificationWarning)``
      makes it one.
    - An initial state the model cannot start from (``|β| ≥ max_sideslip``, an
      airspeed below ``min_airspeed``), as logged or at the start values of the
      offsets, is a ``ValueError`` before anything is compiled. A solver's trial step
      to such a state is not simulated but rejected (its residuals are the largest).
    - After the fit, a simulation that failed, or a model that does not follow a log
      from its first samples (residuals there many times the log's noise), is listed in
      the result's ``diagnostics`` (and warned), makes ``success`` false, and heads the
      report in place of a cost; noise that could not be estimated is in
      ``noise_capped`` (NaN in ``noise_std``).

    A fit that does not converge says so: ``success`` is false, the report's first
    line reads "NOT converged" (or "FAILED, no result" with ``diagnostics``), and an
    ``IdentificationWarning`` is issued.

    **Returns:** an ``IdentificationResult``.

    **Example** (start values 30 % off; multiple shooting over 2 s segments)::

        import jaxaero as ja

        log = ja.FlightLog.from_csv("flight.csv", columns=...)
        start = ja.SixDofSequential(my_aircraft)  # its aero: handbook estimates
        res = ja.identify(
            start,
            log,
            ["CL_alpha", "Cm_alpha", "Cm_q", "Cm_de", "Cl_p", "Cn_beta", "Cn_r"],
            segment_duration=2.0,
        )
        print(res.report())  # estimates, Cramér–Rao bounds, noise
    """
    solver, adjoint, dt0 = replace_deprecated(
        solver,
        adjoint,
        dt0,
        optimizer=optimizer,
        tol=tol,
        learning_rate=learning_rate,
        jac=jac,
        dt=dt,
    )
    check_options(solver, adjoint)
    if method not in METHODS:
        raise ValueError(f"identify: method must be one of {', '.join(METHODS)}; got {method!r}.")
    if method == "filter_error":
        _check_filter_options(
            solver=solver is not DEFAULT_SOLVER,
            adjoint=adjoint is not DEFAULT_ADJOINT,
            rtol=rtol != 1e-7,
            atol=atol != 1e-7,
            max_steps=max_steps is not None,
        )
        if sensor_errors and any(
            "delay" in ((k,) if isinstance(k, str) else tuple(k)) for k in sensor_errors.values()
        ):
            raise ValueError(
                "identify(sensor_errors=...): a 'delay' needs method='output_error' (a delayed "
                "output is not causal in a filter); with method='filter_error' fit 'bias' and "
                "'scale' only."
            )
        if turbulence_scale is not None and not (
            isinstance(turbulence_scale, int | float) and 0 < turbulence_scale < np.inf
        ):
            raise ValueError(
                "identify(turbulence_scale=...) must be a positive length in m (the Dryden "
                "scale length L_u, e.g. 533.4), or None for that default; got "
                f"{turbulence_scale!r}."
            )
    elif turbulence_scale is not None:
        raise ValueError(
            "identify(turbulence_scale=...) is the filter's turbulence model: it needs "
            f"method='filter_error'; got method={method!r}."
        )
    if not isinstance(model, AbstractModel):
        raise ValueError(
            "identify: model must be a jaxaero model (a jaxaero.AbstractModel such as "
            f"jaxaero.SixDofSequential(aircraft)); got {type(model).__name__}."
        )
    wind = Calm() if wind is None else wind
    if not isinstance(wind, AbstractWindField):
        raise ValueError(
            f"identify(wind=...) must be a jaxaero.wind field; got {type(wind).__name__}."
        )
    if dt0 is not None and not float(dt0) > 0:
        raise ValueError(
            f"identify: dt0 (a fixed integration step, s) must be positive; got {dt0}."
        )
    if int(noise_rounds) < 1 or int(max_iterations) < 1:
        raise ValueError("identify: noise_rounds and max_iterations must be at least 1.")
    logs = _as_logs(logs)
    layout = layout_of(model, params, logs, estimate_wind, estimate_initial_state)
    dtype = jnp.result_type(float) if dtype is None else dtype

    if segment_duration is not None:
        if method != "output_error":
            raise ValueError(
                "identify(segment_duration=...) (multiple shooting) needs "
                f"method='output_error'; got method={method!r}."
            )
        if isinstance(solver, optax.GradientTransformation):
            raise ValueError(
                "identify(segment_duration=...) (multiple shooting) needs a least-squares "
                "solver (the default optx.LevenbergMarquardt, optx.GaussNewton, optx.Dogleg); "
                "got an optax transformation."
            )
        if not (isinstance(segment_duration, int | float) and 0 < segment_duration < np.inf):
            raise ValueError(
                "identify(segment_duration=...) must be a positive number of seconds (e.g. "
                f"2.0), or None for single shooting; got {segment_duration!r}."
            )
    if sensor_errors and method == "equation_error":
        raise ValueError(
            "identify(sensor_errors=...) needs method='output_error' or 'filter_error' (the "
            f"sensor model is applied to the predicted outputs); got method={method!r}."
        )
    if method == "equation_error":
        check_log_lengths(logs, model, None, len(layout.names))
        return equation_error_result(model, logs, layout, start_values(model, layout, None), wind)

    provided = provided_signals(model, wind)
    signals = check_signals(
        logs, default_signals(logs, provided) if signals is None else signals, model, provided
    )
    sensors = sensor_names(sensor_errors, signals)
    layout = layout._replace(extra=layout.extra + sensors, names=layout.names + sensors)
    check_log_lengths(logs, model, signals, len(layout.names))
    check_first_samples(logs, model, signals)
    if initial == "equation_error":
        start = start_values(model, layout, None)
        ee = regressor_names(model, layout.entries)
        if ee:
            values = equation_error(model, logs, list(ee.values()), wind)[0]
            start = start_values(model, layout, {k: values[n] for k, n in ee.items()})
    elif initial is None or isinstance(initial, dict):
        start = start_values(model, layout, initial)
    else:
        raise ValueError(
            "identify(initial=...) must be None, 'equation_error' or a dict key -> value; "
            f"got {initial!r}."
        )
    data = setup(
        model,
        logs,
        layout,
        start,
        signals,
        wind,
        adjoint,
        float(rtol),
        float(atol),
        max_steps,
        None if dt0 is None else float(dt0),
        dtype,
        sensors=tuple(sensors),
    )
    labels = [_label(log, k) for k, log in enumerate(logs)]
    check_initial_states(data, labels)
    options = dict(
        max_iterations=int(max_iterations),
        noise_rounds=int(noise_rounds),
        noise_tol=float(noise_tol),
        labels=labels,
    )
    if method == "filter_error":
        fs = FilterSetup(
            data,
            float(DEFAULT_LENGTH_SCALE if turbulence_scale is None else turbulence_scale),
            substeps_for(data, dt0),
        )
        return filter_error(fs, layout, start, **options)
    if segment_duration is None:
        return output_error(data, layout, start, solver, **options)
    polish_threads = []  # the polish's solve, compiled in a thread (compile_in_background)

    def compile_polish():  # called once the shooting solve is traced
        if not isinstance(solver, optax.GradientTransformation):  # output_error's solve
            dtype = data.theta_start.dtype
            x0, sigma0 = jnp.zeros(len(layout.names), dtype), jnp.zeros(len(data.signals), dtype)
            thread = compile_in_background(x0, data, sigma0, solver, int(max_iterations))
            polish_threads.append(thread)

    theta, sigma, steps, messages = shooting_stage(
        data,
        logs,
        model,
        segment_duration,
        solver,
        difference_noise_std(data),
        traced=compile_polish,
        **options,
    )
    for thread in polish_threads:
        thread.join()
    polish = dataclasses.replace(data, theta_start=jnp.asarray(theta, data.theta_start.dtype))
    return output_error(
        polish,
        layout,
        start,
        solver,
        sigma=sigma,
        iterations=steps,
        method=f"output_error, multiple shooting ({segment_duration:g} s segments) + polish",
        diagnostics=tuple(messages),
        **options,
    )
