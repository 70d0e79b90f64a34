"""``identify``: fit aerodynamic (and other) parameters of a model to flight logs.

Two methods (Klein & Morelli, *Aircraft System Identification*, AIAA 2006, ch. 5–6):

- **Output error** (default): the model is simulated with ``jaxaero.simulate`` from
  each log's initial state with the log's inputs, and the weighted misfit
  ``J(θ) = ½ Σ_t Σ_j w_tj (y_tj − ŷ_tj(θ))² / σ_j²`` between measured and predicted
  signals is minimised (``optimistix`` Levenberg–Marquardt or Gauss–Newton, Jacobians by
  automatic differentiation *through the ODE solve*: forward mode with
  ``diffrax.ForwardMode``, or reverse mode with ``RecursiveCheckpointAdjoint``; or
  ``optax`` Adam for large problems). ``w_tj`` is 0 at masked samples. The noise
  standard deviations σ_j are not known beforehand: the first round weighs each signal
  by the noise seen in its second differences (no simulation needed; Adam starts from
  the residuals at the start values instead), then they are estimated from the
  residuals, ``σ_j² = Σ_t w_tj v_tj² / Σ_t w_tj``, and the fit is repeated with the new
  weights until they settle (the relaxation of Maine & Iliff, NASA RP-1168, and Klein &
  Morelli §6.2: the maximum-likelihood estimate with an unknown diagonal noise
  covariance).
- **Equation error** (``method="equation_error"``): linear least squares of the force
  and moment coefficients derived from the measured states on the regressors of
  ``LinearAero`` (see ``jaxaero._identify_equation``). Fast, needs no simulation, but
  biased by noise in the regressors: use it for starting values
  (``initial="equation_error"``).

**Standard errors.** From the Fisher information at the solution, ``M = Jᵀ J`` with
``J = ∂r/∂θ`` of the weighted residuals (``Σ_t S_tᵀ R⁻¹ S_t`` with the sensitivities
``S_t = ∂ŷ_t/∂θ``): the Cramér–Rao bounds ``stderr = sqrt(diag M⁻¹)``, correlation from
``M⁻¹``. These assume white measurement noise; residuals that are coloured (model
error, turbulence, smoothed sensors) make them optimistic, often by a factor of 2–5
(Klein & Morelli §6.5; Morelli & Klein, "Accuracy of aerodynamic model parameters
estimated from flight test data", JGCD 20(1), 1997). ``stderr_corrected`` applies
Morelli & Klein's correction, ``M⁻¹ [Σ_i Σ_j S_iᵀ R⁻¹ R_vv(i−j) R⁻¹ S_j] M⁻¹`` with the
residual autocorrelation ``R_vv``; for white residuals it equals the plain bound (to
sampling error).
"""

from collections.abc import Sequence
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx

from . import _identify_output as oe
from ._identify_data import ANGLES, check_signals, default_signals, log_data
from ._identify_params import (
    INITIAL_STATE_SCALES,
    WIND_NAMES,
    aero_names,
    get_value,
    model_names,
    scale_of,
)
from .models import AbstractModel, SixDofReference, SixDofSequential
from .wind import AbstractWindField, Calm

METHODS = ("output_error", "equation_error")
OPTIMIZERS = ("levenberg_marquardt", "gauss_newton", "optax")
JACOBIANS = ("fwd", "rev")


class IdentificationResult(eqx.Module):
    """The outcome of ``identify``.

    - ``values``, ``stderr``: dicts parameter name → estimate and its standard error
      (Cramér–Rao bound, see the module docstring); ``stderr_corrected``: the bound
      corrected for coloured residuals (output error only, else ``None``).
    - ``param_names``: the order of ``covariance`` and ``correlation`` (p × p arrays).
    - ``aircraft``: the fitted ``Aircraft``; ``model``: the fitted model; ``wind``: the
      wind field used (with the estimated steady wind added, if any).
    - ``start``: the start values; ``noise_std``: dict signal → estimated measurement
      noise standard deviation (SI; equation error: per coefficient equation).
    - ``cost``: ``½ Σ r²`` of the weighted residuals at the solution; ``iterations``:
      solver steps (all relaxation rounds); ``rounds``: noise-relaxation rounds;
      ``success``: the solver converged (last round) and every simulation succeeded;
      ``noise_settled``: the noise estimates changed by less than ``noise_tol`` in the
      last round (with noise-free data they keep shrinking towards the model error, and
      this stays false while the estimates are fine).
    - ``method``, ``signals``; ``fits``: per log, a dict of numpy arrays ``time``,
      ``measured``, ``predicted``, ``weight`` (n × signals), for ``report``.
    """

    values: dict
    stderr: dict
    param_names: tuple
    covariance: np.ndarray
    correlation: np.ndarray
    aircraft: Any
    model: Any
    wind: Any
    start: dict
    noise_std: dict
    cost: float
    iterations: int
    rounds: int
    success: bool
    method: str
    signals: tuple
    fits: list
    stderr_corrected: dict | None = None
    noise_settled: bool = True

    def report(self, out_dir=None) -> str:
        """A text table (estimate, standard error, relative %, start) and fit statistics.

        **Arguments:** ``out_dir``: if given, a folder (created if needed) into which
        ``fit_log<k>.png`` (measured vs model, one panel per signal) and
        ``residuals_log<k>.png`` are written for each log.

        **Returns:** the report text.
        """
        from ._identify_report import report

        return report(self, out_dir)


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


def _check_params(model, params, logs, estimate_wind, estimate_initial_state) -> list[str]:
    if isinstance(params, str):
        params = [params]
    params = list(params)
    allowed = list(model_names(model.aircraft))
    if estimate_wind:
        allowed += list(WIND_NAMES)
    unknown = [p for p in params if p not in allowed]
    if unknown:
        raise ValueError(
            f"identify: unknown parameter {', '.join(repr(u) for u in unknown)}. Allowed for "
            f"this model: {', '.join(allowed)}"
            + ("" if estimate_wind else " (and wind_north/east/down with estimate_wind=True)")
            + "."
        )
    if len(set(params)) != len(params):
        raise ValueError(f"identify: params has repeated names: {params}.")
    if estimate_wind:
        params += [w for w in WIND_NAMES if w not in params]
    if estimate_initial_state:
        suffix = (lambda k: "") if len(logs) == 1 else (lambda k: f"_log{k}")
        params += [
            f"initial_{s}{suffix(k)}" for k in range(len(logs)) for s in INITIAL_STATE_SCALES
        ]
    if not params:
        raise ValueError(
            "identify: params is empty; name the coefficients to fit, e.g. "
            "params=['Cm_alpha', 'Cm_q', 'Cm_de']."
        )
    return params


def _start_values(model, params) -> dict:
    """Start values: the model's; zero for the added steady wind and initial-state offsets."""
    start = {}
    for p in params:
        if p in WIND_NAMES or p.startswith("initial_"):
            start[p] = 0.0
        else:
            start[p] = float(get_value(model.aircraft, p))
    return start


def identify(
    model: AbstractModel,
    logs,
    params: Sequence[str],
    *,
    method: str = "output_error",
    initial: str | dict | None = None,
    signals: Sequence[str] | None = None,
    wind: AbstractWindField | None = None,
    estimate_wind: bool = False,
    estimate_initial_state: bool = False,
    optimizer: str = "levenberg_marquardt",
    jac: str = "fwd",
    max_iterations: int = 100,
    noise_rounds: int = 6,
    noise_tol: float = 0.01,
    tol: float = 1e-4,
    rtol: float = 1e-7,
    atol: float = 1e-7,
    learning_rate: float = 0.02,
    max_steps: int | None = None,
    dt: float | None = None,
    dtype=None,
) -> IdentificationResult:
    """Estimate ``params`` of ``model`` from flight logs.

    **Arguments:**

    - ``model``: ``jaxaero.SixDofSequential(aircraft)`` (or ``SixDofReference``) whose
      aircraft has ``LinearAero`` (or ``TabulatedAero``) aerodynamics; its current
      values are the start values and everything not in ``params`` stays fixed.
    - ``logs``: a ``jaxaero.io.FlightLog`` or a list of them, fitted jointly. Each needs
      the inputs ``elevator, aileron, rudder`` (and ``throttle`` if the aircraft has
      propulsion), and ``airspeed, alpha, beta, p, q, r``, the attitude (roll, pitch, yaw
      or the quaternion) and a position (north/east/down or altitude) for the initial
      state, taken at the first sample where all are valid.
    - ``params``: names to fit: ``LinearAero`` fields (``CL_alpha``, ``Cm_q``, ``Cl_p``,
      …), ``mass``, ``reference_area``, ``span``, ``chord``, ``Ixx``, ``Iyy``, ``Izz``,
      ``Ixz``; a ``ValueError`` lists the allowed names.
    - ``method``: ``"output_error"`` or ``"equation_error"`` (module docstring).
    - ``initial``: start values: ``None`` (the model's), ``"equation_error"`` (the
      aerodynamic ones from an equation-error fit), or a dict name → value.
    - ``signals``: measured signals to fit (default: every one present in all logs that
      the model predicts — airspeed, alpha, beta, p, q, r, roll, pitch, yaw, v_north,
      v_east, v_down, ax, ay, az — positions north/east/down/altitude excluded).
    - ``wind``: a fixed ``jaxaero.wind`` field (default calm).
    - ``estimate_wind``: add a steady wind (``wind_north``, ``wind_east``,
      ``wind_down``, m/s, navigation frame) to ``wind`` and fit it.
    - ``estimate_initial_state``: fit offsets ``initial_<s>`` (``_log<k>`` with several
      logs) of the initial airspeed, α, β, p, q, r, roll, pitch and yaw (SI) — advisable
      with noisy logs, whose first sample is not the true state.
    - ``optimizer``: ``"levenberg_marquardt"`` (default), ``"gauss_newton"`` (both
      ``optimistix.least_squares``) or ``"optax"`` (Adam, ``max_iterations`` steps per
      round at ``learning_rate`` in normalised parameters: each parameter is divided by
      the magnitude of its start value).
    - ``jac``: ``"fwd"`` (forward mode through the ODE solve, ``diffrax.ForwardMode``:
      one tangent integration per parameter — the right choice for least squares) or
      ``"rev"`` (reverse mode, ``RecursiveCheckpointAdjoint``: one backward pass per
      *residual*, i.e. per sample and signal, batched; only for short logs). With
      ``optimizer="optax"`` only the gradient is needed, one backward pass with ``"rev"``.
    - ``max_iterations``: solver steps per relaxation round; ``noise_rounds``: most
      relaxation rounds; ``noise_tol``: stop when no σ changes by more than this
      fraction; ``tol``: the solver's relative/absolute tolerance on the normalised
      parameters (each divided by its start magnitude) and the residuals: 1e-4 stops
      far inside the standard errors of any usable fit.
    - ``rtol``, ``atol``, ``max_steps``: for ``simulate`` (integration tolerances; step
      budget, default four steps per sample and at least 16 384).
    - ``dt``: a fixed integration step, s, instead of the adaptive controller (e.g. the
      log's sample interval: one Tsit5 step per sample, exact at the inputs' kinks, as
      the logged inputs are interpolated linearly between samples; about twice as fast;
      check the accuracy against the adaptive default for fast modes).
    - ``dtype``: of the data and parameters (default: JAX's default float).

    **Returns:** an ``IdentificationResult``.
    """
    if method not in METHODS:
        raise ValueError(f"identify: method must be one of {', '.join(METHODS)}; got {method!r}.")
    if optimizer not in OPTIMIZERS:
        raise ValueError(
            f"identify: optimizer must be one of {', '.join(OPTIMIZERS)}; got {optimizer!r}."
        )
    if jac not in JACOBIANS:
        raise ValueError(f"identify: jac must be 'fwd' or 'rev'; got {jac!r}.")
    if not isinstance(model, SixDofSequential | SixDofReference):
        raise ValueError(
            "identify: model must be a 6-DoF model, jaxaero.SixDofSequential(aircraft) or "
            f"jaxaero.SixDofReference(aircraft); got {type(model).__name__}."
        )
    if not aero_names(model.aircraft):
        raise ValueError(
            "identify: the aircraft's aerodynamics must be jaxaero.aircraft.LinearAero (or "
            f"TabulatedAero); got {type(model.aircraft.aero).__name__}."
        )
    wind = Calm() if wind is None else wind
    if not isinstance(wind, AbstractWindField):
        raise ValueError(
            f"identify(wind=...) must be a jaxaero.wind field; got {type(wind).__name__}."
        )
    if dt is not None and not float(dt) > 0:
        raise ValueError(f"identify: dt (a fixed integration step, s) must be positive; got {dt}.")
    if int(noise_rounds) < 1 or int(max_iterations) < 1:
        raise ValueError("identify: noise_rounds and max_iterations must be at least 1.")
    logs = _as_logs(logs)
    names = _check_params(model, params, logs, estimate_wind, estimate_initial_state)
    signals = check_signals(logs, default_signals(logs) if signals is None else signals)
    dtype = jnp.result_type(float) if dtype is None else dtype
    start = _start_values(model, names)

    if method == "equation_error":
        from ._identify_equation import equation_error_result

        return equation_error_result(model, logs, names, start, wind, dtype)

    if initial == "equation_error":
        from ._identify_equation import equation_error

        ee_names = [n for n in names if n in aero_names(model.aircraft)]
        if ee_names:
            start.update(equation_error(model, logs, ee_names, wind)[0])
    elif isinstance(initial, dict):
        unknown = [k for k in initial if k not in names]
        if unknown:
            raise ValueError(
                f"identify(initial=...): {unknown} are not among the fitted params {names}."
            )
        start.update({k: float(v) for k, v in initial.items()})
    elif initial is not None:
        raise ValueError(
            "identify(initial=...) must be None, 'equation_error' or a dict name -> value; "
            f"got {initial!r}."
        )
    return _output_error(
        model,
        logs,
        names,
        start,
        signals,
        wind,
        optimizer=optimizer,
        jac=jac,
        max_iterations=int(max_iterations),
        noise_rounds=int(noise_rounds),
        noise_tol=float(noise_tol),
        tol=float(tol),
        rtol=float(rtol),
        atol=float(atol),
        learning_rate=float(learning_rate),
        max_steps=max_steps,
        dt=None if dt is None else float(dt),
        dtype=dtype,
    )


def _setup(model, logs, names, start, signals, wind, jac, rtol, atol, max_steps, dt, dtype):
    data = [log_data(log, k, model.aircraft, signals, dtype) for k, log in enumerate(logs)]
    by_length: dict[int, list[int]] = {}
    for k, d in enumerate(data):
        by_length.setdefault(d.time.shape[0], []).append(k)
    groups = tuple(
        jax.tree.map(lambda *xs: jnp.stack(xs), *[data[k] for k in ks]) for ks in by_length.values()
    )
    n_max = max(by_length)
    if max_steps is None:
        max_steps = max(16384, 4 * n_max)
    allowed = model_names(model.aircraft)
    m_names = tuple(n for n in names if n in allowed)
    offset_index = -np.ones((len(logs), len(INITIAL_STATE_SCALES)), int)
    for i, n in enumerate(names):
        if n.startswith("initial_"):
            signal, _, k = n.removeprefix("initial_").partition("_log")
            offset_index[int(k) if k else 0, list(INITIAL_STATE_SCALES).index(signal)] = i
    theta_start = np.array([start[n] for n in names], float)
    return oe.Setup(
        model=model,
        wind=wind,
        theta_start=jnp.asarray(theta_start, dtype),
        scale=jnp.asarray([scale_of(n, start[n]) for n in names], dtype),
        groups=groups,
        offset_index=jnp.asarray(offset_index),
        model_names=m_names,
        model_index=tuple(names.index(n) for n in m_names),
        wind_index=tuple(names.index(n) for n in WIND_NAMES if n in names),
        group_logs=tuple(tuple(ks) for ks in by_length.values()),
        signals=tuple(signals),
        adjoint=diffrax.ForwardMode() if jac == "fwd" else diffrax.RecursiveCheckpointAdjoint(),
        rtol=rtol,
        atol=atol,
        max_steps=int(max_steps),
        dt=dt,
    )


def _noise_std(setup, errors) -> np.ndarray:
    """ML noise standard deviation per signal from the residuals of all logs (floored)."""
    num = sum(
        np.sum(np.asarray(d.weight) * np.asarray(e) ** 2, axis=(0, 1))
        for e, d in zip(errors, setup.groups, strict=True)
    )
    den = sum(np.sum(np.asarray(d.weight), axis=(0, 1)) for d in setup.groups)
    scale = sum(np.sum(np.abs(np.asarray(d.measured)), axis=(0, 1)) for d in setup.groups)
    floor = 1e-9 + 1e-7 * scale / np.maximum(den, 1.0)
    sigma = np.sqrt(num / np.maximum(den, 1.0))
    return np.where(np.isfinite(sigma), np.maximum(sigma, floor), 1e6)


def _difference_noise_std(setup) -> np.ndarray:
    """Noise standard deviation per signal from the measurements alone (floored).

    For white noise of standard deviation σ on a signal that is smooth at the sampling
    rate, the second difference ``y[i+1] − 2 y[i] + y[i−1]`` has variance 6σ² (the
    signal's own contribution, ``ÿ dt²``, is orders of magnitude smaller at flight-log
    rates). Only triples of valid samples count; angles are differenced modulo 2π. This
    is the weighting of the first output-error round: it needs no simulation, and unlike
    the residuals at the start values it is not inflated by the start values' misfit.
    A signal without three consecutive valid samples gets the spread of its values.
    """
    is_angle = np.asarray([s in ANGLES for s in setup.signals])
    num = den = total = count = spread = 0.0
    for d in setup.groups:
        m, w = np.asarray(d.measured, float), np.asarray(d.weight, float) > 0
        d2 = m[:, 2:] - 2.0 * m[:, 1:-1] + m[:, :-2]
        d2 = np.where(is_angle, np.arctan2(np.sin(d2), np.cos(d2)), d2)
        ok = w[:, 2:] & w[:, 1:-1] & w[:, :-2]
        num = num + np.sum(np.where(ok, d2, 0.0) ** 2, axis=(0, 1))
        den = den + np.sum(ok, axis=(0, 1))
        total = total + np.sum(np.where(w, np.abs(m), 0.0), axis=(0, 1))
        count = count + np.sum(w, axis=(0, 1))
        mean = np.sum(np.where(w, m, 0.0), axis=(0, 1)) / np.maximum(np.sum(w, axis=(0, 1)), 1)
        spread = spread + np.sum(np.where(w, m - mean, 0.0) ** 2, axis=(0, 1))
    floor = 1e-9 + 1e-7 * total / np.maximum(count, 1.0)
    sigma = np.where(
        den > 0, np.sqrt(num / (6.0 * np.maximum(den, 1.0))), np.sqrt(spread / np.maximum(count, 1))
    )
    return np.where(np.isfinite(sigma), np.maximum(sigma, floor), 1.0)


def _colored_correction(setup, errors, jac_rows, sigma, m_inv) -> np.ndarray:
    """Morelli & Klein's covariance for coloured residuals, ``M⁻¹ B M⁻¹`` (see module doc).

    ``B = Σ_i Σ_j H_iᵀ R_vv(i−j) H_j = (1/N) Σ_u c_u c_uᵀ`` with ``H_t = R⁻¹ S_t``,
    ``c_u = Σ_i H_iᵀ v_{i+u}`` (a cross-correlation, by FFT), per log.
    """
    p = m_inv.shape[0]
    b = np.zeros((p, p))
    row = 0
    for e, d in zip(errors, setup.groups, strict=True):
        e, w = np.asarray(e), np.asarray(d.weight)
        n_logs, n, s = e.shape
        jr = jac_rows[row : row + n_logs * n * s].reshape(n_logs, n, s, p)
        row += n_logs * n * s
        for k in range(n_logs):
            # r = w (y − ŷ)/σ, so ∂r/∂θ = −w S/σ and H = R⁻¹ S = −(∂r/∂θ)/σ.
            h = -jr[k] / sigma[None, :, None]
            v = w[k] * e[k]
            size = 2 * n
            fh = np.fft.rfft(h, n=size, axis=0)
            fv = np.fft.rfft(v, n=size, axis=0)
            c = np.fft.irfft(np.einsum("fsp,fs->fp", np.conj(fh), fv), n=size, axis=0)
            n_valid = max(float(w[k].any(axis=1).sum()), 1.0)
            b += c.T @ c / n_valid
    return m_inv @ b @ m_inv


def _output_error(
    model,
    logs,
    names,
    start,
    signals,
    wind,
    *,
    optimizer,
    jac,
    max_iterations,
    noise_rounds,
    noise_tol,
    tol,
    rtol,
    atol,
    learning_rate,
    max_steps,
    dt,
    dtype,
):
    setup = _setup(model, logs, names, start, signals, wind, jac, rtol, atol, max_steps, dt, dtype)
    x = jnp.zeros(len(names), dtype)
    if optimizer == "optax":
        errors, _ = oe.evaluate(x, setup)
        sigma = _noise_std(setup, errors)
    else:
        # The least-squares solve returns the misfit at its solution, so this path
        # compiles one program (the Jacobian's) and needs no separate simulation.
        sigma = _difference_noise_std(setup)
    if optimizer == "levenberg_marquardt":
        solver = optx.LevenbergMarquardt(rtol=tol, atol=tol)
    elif optimizer == "gauss_newton":
        solver = optx.GaussNewton(rtol=tol, atol=tol)
    else:
        solver = optax.adam(learning_rate)
    iterations, rounds, noise_settled = 0, 0, False
    j, j_sigma = None, sigma
    for rounds in range(1, noise_rounds + 1):  # noqa: B007 (reported after the loop)
        if optimizer == "optax":
            x, _ = oe.solve_optax(x, setup, jnp.asarray(sigma, dtype), solver, jac, max_iterations)
            steps, ok = max_iterations, True
        else:
            x, ok, steps, _, j, errors, sims_ok = oe.solve_least_squares(
                x, setup, jnp.asarray(sigma, dtype), solver, jac, max_iterations
            )
            j_sigma = sigma
        iterations += int(steps)
        if optimizer == "optax":
            errors, sims_ok = oe.evaluate(x, setup)
        new_sigma = _noise_std(setup, errors)
        change = np.max(np.abs(new_sigma / sigma - 1.0))
        sigma = new_sigma
        if change < noise_tol:
            noise_settled = True
            break
    if j is None:
        _, j = oe.value_and_jacobian(x, setup, jnp.asarray(sigma, dtype), jac)
        j_sigma = sigma
    # r = w (y − ŷ)/σ: a Jacobian formed with the previous round's σ is rescaled to the final σ.
    n_signals = len(signals)
    j = np.asarray(j, float) * np.tile(j_sigma / sigma, j.shape[0] // n_signals)[:, None]
    scale = np.asarray(setup.scale, float)
    j_theta = j / scale[None, :]
    r = np.concatenate(
        [
            (np.asarray(d.weight) * np.asarray(e) / sigma).reshape(-1)
            for e, d in zip(errors, setup.groups, strict=True)
        ]
    )
    r = np.where(np.isfinite(r), r, oe._FAILED)
    fisher = j_theta.T @ j_theta
    cov = np.linalg.pinv(fisher)
    stderr = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    corr = cov / np.outer(np.where(stderr > 0, stderr, 1.0), np.where(stderr > 0, stderr, 1.0))
    cov_c = _colored_correction(setup, errors, j_theta, sigma, cov)
    stderr_c = np.sqrt(np.clip(np.diag(cov_c), 0.0, None))
    theta = np.asarray(setup.theta_start + setup.scale * x, float)
    fitted_model, fitted_wind, _ = oe.parameters(setup, jnp.asarray(theta, dtype))
    fits = []
    for e, d, ks in zip(errors, setup.groups, setup.group_logs, strict=True):
        for i, k in enumerate(ks):
            measured = np.asarray(d.measured[i], float)
            fits.append(
                (
                    k,
                    dict(
                        time=np.asarray(d.time[i], float),
                        measured=measured,
                        predicted=measured - np.asarray(e[i], float),
                        weight=np.asarray(d.weight[i], float),
                    ),
                )
            )
    fits = [f for _, f in sorted(fits, key=lambda kf: kf[0])]
    return IdentificationResult(
        values=dict(zip(names, theta.tolist(), strict=True)),
        stderr=dict(zip(names, stderr.tolist(), strict=True)),
        param_names=tuple(names),
        covariance=cov,
        correlation=corr,
        aircraft=fitted_model.aircraft,
        model=fitted_model,
        wind=fitted_wind,
        start=dict(start),
        noise_std=dict(zip(signals, sigma.tolist(), strict=True)),
        cost=float(0.5 * np.sum(r**2)),
        iterations=iterations,
        rounds=rounds,
        success=bool(ok and bool(sims_ok) and np.all(np.isfinite(theta))),
        noise_settled=noise_settled,
        method="output_error" + ("" if optimizer == "levenberg_marquardt" else f" ({optimizer})"),
        signals=tuple(signals),
        fits=fits,
        stderr_corrected=dict(zip(names, stderr_c.tolist(), strict=True)),
    )
