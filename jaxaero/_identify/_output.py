"""Output error: maximum likelihood with an unknown diagonal noise covariance.

The model is simulated from each log's initial state with the log's inputs
(``_residuals``), and the weighted misfit ``J(θ) = ½ Σ_t Σ_j w_tj (y_tj − ŷ_tj(θ))² / σ_j²``
between measured and predicted signals is minimised (Klein & Morelli, *Aircraft System
Identification*, AIAA 2006, ch. 6); ``w_tj`` is 0 at masked samples. The noise standard
deviations σ_j are not known beforehand: the first round weighs each signal by the noise
seen in its second differences (no simulation needed; an optax solver starts from the
residuals at the start values instead), then they are estimated from the residuals,
``σ_j² = Σ_t w_tj v_tj² / Σ_t w_tj``, and the fit is repeated with the new weights until
they settle (the relaxation of Maine & Iliff, NASA RP-1168, and Klein & Morelli §6.2).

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

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx

from . import _residuals as rs
from ._data import ANGLES, MAD_TO_SIGMA, IdentificationWarning, log_data
from ._layout import Layout
from ._params import INITIAL_STATE_SCALES, WIND_NAMES, extra_scale, plan, scale_of
from ._result import IdentificationResult, result_from
from ._sensors import by_signal, initial_plan, sensor_plan, sensor_scale


def setup(
    model,
    logs,
    layout: Layout,
    start,
    signals,
    wind,
    adjoint,
    rtol,
    atol,
    max_steps,
    dt0,
    dtype,
    sensors=(),
) -> rs.Setup:
    """The logs as arrays (logs of equal length batched) and how θ maps onto the model;
    ``sensors``: the names in ``layout.extra`` of the sensor parameters (``_sensors``)."""
    data = [log_data(log, k, model, signals, dtype) for k, log in enumerate(logs)]
    by_length: dict[int, list[int]] = {}
    for k, d in enumerate(data):
        by_length.setdefault(d.time.shape[0], []).append(k)
    groups = tuple(
        jax.tree.map(lambda *xs: jnp.stack(xs), *[data[k] for k in ks]) for ks in by_length.values()
    )
    n_max = max(by_length)
    if max_steps is None:
        max_steps = max(16384, 4 * n_max)
    names = layout.names
    offset_index = -np.ones((len(logs), len(INITIAL_STATE_SCALES)), int)
    for i, n in enumerate(names):
        if n.startswith("initial_") and n in layout.extra:
            signal, _, k = n.removeprefix("initial_").partition("_log")
            offset_index[int(k) if k else 0, list(INITIAL_STATE_SCALES).index(signal)] = i
    scale = [scale_of(model, e) for e in layout.entries]
    extra = [sensor_scale(n) if n in sensors else extra_scale(n) for n in layout.extra]
    scale = np.concatenate(scale + [np.asarray(extra, float)])
    sensor = sensor_plan([n if n in sensors else "" for n in names], list(signals))
    initial_sensor = initial_plan(sensor, list(signals))
    return rs.Setup(
        model=model,
        wind=wind,
        theta_start=jnp.asarray(start, dtype),
        scale=jnp.asarray(scale, dtype),
        groups=groups,
        offset_index=jnp.asarray(offset_index),
        plan=plan(layout.entries, layout.offsets),
        wind_index=tuple(names.index(n) for n in WIND_NAMES if n in layout.extra),
        group_logs=tuple(tuple(ks) for ks in by_length.values()),
        signals=tuple(signals),
        adjoint=adjoint,
        rtol=rtol,
        atol=atol,
        max_steps=int(max_steps),
        dt0=dt0,
        offsets_fitted=bool(np.any(offset_index >= 0)) or bool(initial_sensor),
        sensors=sensor,
        initial_sensors=initial_sensor,
    )


NOISE_CAP = 1e6  # the weight's σ of a signal whose residuals are not finite (no estimate)


def _noise_std(setup, errors) -> tuple[np.ndarray, np.ndarray]:
    """ML noise standard deviation per signal from the residuals of all logs (floored),
    and whether it is an estimate: a signal with a residual that is not finite (its
    simulation failed) gets ``NOISE_CAP``, which weighs it out of the next round."""
    num = sum(
        np.sum(np.asarray(d.weight) * np.asarray(e) ** 2, axis=(0, 1))
        for e, d in zip(errors, setup.groups, strict=True)
    )
    den = sum(np.sum(np.asarray(d.weight), axis=(0, 1)) for d in setup.groups)
    scale = sum(np.sum(np.abs(np.asarray(d.measured)), axis=(0, 1)) for d in setup.groups)
    floor = 1e-9 + 1e-7 * scale / np.maximum(den, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        sigma = np.sqrt(num / np.maximum(den, 1.0))
    estimated = np.isfinite(sigma)
    return np.where(estimated, np.maximum(sigma, floor), NOISE_CAP), estimated


def difference_noise_std(setup) -> np.ndarray:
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
            # The residuals the solver saw: FAILED (in σ) where the prediction is not finite.
            with np.errstate(invalid="ignore"):
                v = np.where(np.isfinite(e[k]), w[k] * e[k], w[k] * rs.FAILED * sigma)
            size = 2 * n
            fh = np.fft.rfft(h, n=size, axis=0)
            fv = np.fft.rfft(v, n=size, axis=0)
            c = np.fft.irfft(np.einsum("fsp,fs->fp", np.conj(fh), fv), n=size, axis=0)
            n_valid = max(float(w[k].any(axis=1).sum()), 1.0)
            b += c.T @ c / n_valid
    return m_inv @ b @ m_inv


START_SAMPLES = 5  # the samples after the initial one that are a log's start
START_SIGMAS = 10.0  # a residual there this many times the log's noise: not followed


def _log_noise(setup, measured, weight) -> np.ndarray:
    """A robust measure of each signal's sample-to-sample noise in one log (n, s).

    The median absolute second difference (÷ √6, the white-noise factor, as in
    ``difference_noise_std`` but unmoved by a few jumps), floored at a hundredth of the
    signal's spread (standard deviation) over the log and at 100 times the integration
    tolerance (``atol + rtol·|y|``): a noise-free log's small misfits (integration
    error; a flat Earth against a simulator's round one) are no alarm.
    """
    is_angle = np.asarray([s in ANGLES for s in setup.signals])
    w = weight > 0
    d2 = measured[2:] - 2.0 * measured[1:-1] + measured[:-2]
    d2 = np.where(is_angle, np.arctan2(np.sin(d2), np.cos(d2)), d2)
    ok = w[2:] & w[1:-1] & w[:-2]
    out = []
    for j in range(measured.shape[1]):
        d = np.abs(d2[ok[:, j], j])
        sigma = MAD_TO_SIGMA * float(np.median(d)) / np.sqrt(6.0) if d.size else 0.0
        y = measured[w[:, j], j]
        y = np.unwrap(y) if is_angle[j] else y
        size = float(np.mean(np.abs(y))) if y.size else 0.0
        spread = float(np.std(y)) if y.size else 0.0
        out.append(max(sigma, 0.01 * spread, 100.0 * (setup.atol + setup.rtol * size) + 1e-9))
    return np.asarray(out)


def fit_diagnostics(setup, errors, labels) -> list[str]:
    """What went wrong where a fit cannot be a result, one message per log and kind.

    - The simulation failed (``|β|`` reached ``max_sideslip``, the airspeed
      ``min_airspeed``, the step budget ran out): its predictions are not finite from
      some time on, so there are no residuals to fit and no noise to estimate there.
    - The model does not follow the log from its first samples: within the
      ``START_SAMPLES`` samples after the initial one, some residual exceeds
      ``START_SIGMAS`` times the log's own sample-to-sample noise (``_log_noise``, not
      the fitted σ, which such a misfit inflates). The initial state is the first
      sample, so the misfit there is noise unless that sample, the model or its start
      values are wrong. Judged at the solution.
    """
    messages = []
    for e, d, ks in zip(errors, setup.groups, setup.group_logs, strict=True):
        for i, k in enumerate(ks):
            err = np.asarray(e[i], float)
            time = np.asarray(d.time[i], float)
            measured, weight = np.asarray(d.measured[i], float), np.asarray(d.weight[i], float)
            failed = ~np.all(np.isfinite(err), axis=1)
            if failed.any():
                messages.append(
                    f"{labels[k]}: the simulation failed at t = {time[np.argmax(failed)]:.4g} s "
                    "(its predictions are not finite from there on: the model left its valid "
                    "range, e.g. |beta| reached max_sideslip, or the integration ran out of "
                    "steps), so the residuals there are not finite and no noise is estimated"
                )
            n = min(START_SAMPLES + 1, time.size)
            with np.errstate(invalid="ignore"):
                z = np.abs(err[1:n]) * (weight[1:n] > 0) / _log_noise(setup, measured, weight)
            # Not finite: the simulation failed, said above.
            z = np.where(np.isfinite(z), z, 0.0).max(axis=0)
            worst = sorted(
                ((z[j], s) for j, s in enumerate(setup.signals) if z[j] > START_SIGMAS),
                reverse=True,
            )
            if not worst:
                continue
            shown = ", ".join(f"{s} by {v:.3g} σ" for v, s in worst[:6])
            shown += f" and {len(worst) - 6} more signals" if len(worst) > 6 else ""
            messages.append(
                f"{labels[k]}: the model does not follow the log from its first samples: by "
                f"t = {time[n - 1]:.4g} s it is off {shown} (σ: the log's own noise, at least "
                "1 % of the signal's spread); the initial state is taken from the first sample "
                "(logged before a trim?), or the start values are too far off; cut the log, "
                "start nearer, or fit the initial state (estimate_initial_state=True)"
            )
    return messages


def output_error(
    setup: rs.Setup,
    layout: Layout,
    start,
    solver,
    *,
    max_iterations: int,
    noise_rounds: int,
    noise_tol: float,
    labels=None,
    sigma=None,
    iterations: int = 0,
    method: str = "output_error",
    diagnostics: tuple = (),
) -> IdentificationResult:
    """The fit with ``solver`` (an optimistix least-squares solver or an optax
    transformation), relaxing the noise estimates over at most ``noise_rounds`` rounds of
    at most ``max_iterations`` steps; ``labels``: the logs' names for the diagnostics
    (``fit_diagnostics``), each also an ``IdentificationWarning``; ``sigma``: the first
    round's noise σ per signal (default: from the measurements' second differences);
    ``iterations``: solver steps taken before (a multiple-shooting start), counted in
    the result's; ``method``: its name in the result; ``diagnostics``: messages of that
    start, kept in the result's where this fit does not succeed."""
    if labels is None:
        labels = [f"log {k}" for k in range(sum(len(ks) for ks in setup.group_logs))]
    dtype = setup.theta_start.dtype
    first_order = isinstance(solver, optax.GradientTransformation)
    x = jnp.zeros(len(layout.names), dtype)
    if sigma is not None:
        sigma = np.asarray(sigma, float)
    elif first_order:
        errors, _ = rs.evaluate(x, setup)
        sigma, _ = _noise_std(setup, errors)
    else:
        # The least-squares solve returns the misfit at its solution, so this path
        # compiles one program (the Jacobian's) and needs no separate simulation.
        sigma = difference_noise_std(setup)
    rounds, noise_settled = 0, False
    j, j_sigma = None, sigma
    for rounds in range(1, noise_rounds + 1):  # noqa: B007 (reported after the loop)
        if first_order:
            x, _ = rs.solve_optax(x, setup, jnp.asarray(sigma, dtype), solver, max_iterations)
            steps, ok = max_iterations, True
            errors, sims_ok = rs.evaluate(x, setup)
        else:
            x, ok, steps, _, j, errors, sims_ok = rs.solve_least_squares(
                x, setup, jnp.asarray(sigma, dtype), solver, max_iterations
            )
            j_sigma = sigma
        iterations += int(steps)
        new_sigma, estimated = _noise_std(setup, errors)
        change = np.max(np.abs(new_sigma / sigma - 1.0))
        sigma = new_sigma
        if change < noise_tol:
            noise_settled = True
            break
    if j is None:
        _, j = rs.value_and_jacobian(x, setup, jnp.asarray(sigma, dtype))
        j_sigma = sigma
    # r = w (y − ŷ)/σ: a Jacobian formed with the previous round's σ is rescaled to the final σ.
    n_signals = len(setup.signals)
    j = np.asarray(j, float) * np.tile(j_sigma / sigma, j.shape[0] // n_signals)[:, None]
    j = np.where(np.isfinite(j), j, 0.0)
    scale = np.asarray(setup.scale, float)
    j_theta = j / scale[None, :]
    r = np.concatenate(
        [
            (np.asarray(d.weight) * np.asarray(e) / sigma).reshape(-1)
            for e, d in zip(errors, setup.groups, strict=True)
        ]
    )
    r = np.where(np.isfinite(r), r, rs.FAILED)
    cov = np.linalg.pinv(j_theta.T @ j_theta)
    cov_c = _colored_correction(setup, errors, j_theta, sigma, cov)
    # No sensitivity at all (a column of zeros): no information, an infinite variance.
    blind = ~np.any(j_theta != 0.0, axis=0)
    cov[blind, blind] = cov_c[blind, blind] = np.inf
    theta = np.asarray(setup.theta_start + setup.scale * x, float)
    fitted_model, fitted_wind, _ = rs.parameters(setup, jnp.asarray(theta, dtype))
    fits = {}
    for e, d, ks in zip(errors, setup.groups, setup.group_logs, strict=True):
        for i, k in enumerate(ks):
            measured = np.asarray(d.measured[i], float)
            fits[k] = dict(
                time=np.asarray(d.time[i], float),
                measured=measured,
                predicted=measured - np.asarray(e[i], float),
                weight=np.asarray(d.weight[i], float),
            )
    if first_order:
        label = " (optax)"
    else:
        label = "" if isinstance(solver, optx.LevenbergMarquardt) else f" ({type(solver).__name__})"
    found = fit_diagnostics(setup, errors, labels)
    for message in found:
        warnings.warn(f"identify: {message}", IdentificationWarning, stacklevel=3)
    converged = bool(ok and bool(sims_ok) and np.all(np.isfinite(theta)))
    if not converged and not found:
        warnings.warn(
            f"identify: the fit did not converge ({iterations} solver steps, the last round "
            f"stopped after {int(steps)} of max_iterations = {max_iterations}); the values are "
            "where the solver stopped: start nearer (initial=..., or multiple shooting, "
            "segment_duration=...) or allow more steps (max_iterations=...).",
            IdentificationWarning,
            stacklevel=3,
        )
    capped = [s for s, e in zip(setup.signals, estimated, strict=True) if not e]
    noise = np.where(estimated, sigma, np.nan)
    return result_from(
        layout,
        theta,
        cov,
        start,
        fitted_model,
        covariance_corrected=cov_c,
        wind=fitted_wind,
        noise_std=dict(zip(setup.signals, noise.tolist(), strict=True)),
        noise_capped=tuple(capped),
        sensor_errors=by_signal(
            [n if i in {p[2] for p in setup.sensors} else "" for i, n in enumerate(layout.names)],
            theta,
        ),
        diagnostics=tuple(found) + (tuple(diagnostics) if found or not converged else ()),
        cost=float(0.5 * np.sum(r**2)),
        iterations=iterations,
        rounds=rounds,
        success=converged and not found,
        noise_settled=noise_settled,
        method=method + label,
        signals=setup.signals,
        fits=[fits[k] for k in sorted(fits)],
    )
