"""``IdentificationResult``: what ``identify`` returns, and how it is assembled."""

from typing import Any

import equinox as eqx
import numpy as np

from ._layout import Layout
from ._report import COLOURED_RATIO, report, stderr_ratios


class IdentificationResult(eqx.Module):
    """The outcome of ``identify``.

    - ``values``: dict parameter → estimate, keyed by each item of ``params`` as given
      (a short name, or a path with its index; a selector's items by the paths of the
      leaves it picks, e.g. ``"aircraft.aero.Cm[2:5]"``): a float for one element, an
      array of the selection's shape for several (a whole leaf: the leaf's shape).
    - Standard errors, dicts keyed as ``values``: ``stderr`` is the Cramér–Rao bound,
      which assumes white measurement noise; ``stderr_corrected`` (output error only,
      else ``None``) is corrected for the residuals' autocorrelation (Morelli & Klein,
      see ``identify``). Where they differ markedly (``residuals_coloured``: some
      parameter's corrected error is 1.5 times its bound or more) the residuals are
      coloured (model error, turbulence, filtered sensors), the bounds are optimistic
      and ``stderr_corrected`` are the ones to quote; ``report`` then shows them first.
      A parameter the logs carry no information on (its sensitivity is exactly zero,
      e.g. a term the model ignores, such as a ``TabulatedAero``'s
      ``linear.Cm_alpha``) gets an infinite standard error and keeps its start value.
    - ``param_names``: the fitted elements, in the order of ``covariance`` and
      ``correlation`` (p × p arrays, from the Cramér–Rao bound): ``"aircraft.aero.Cm[3]"``,
      ``"aircraft.mass"``, ``"wind_north"``, …; ``param_index``: for each, the key of
      ``values`` it belongs to and its position in that (flattened) value; ``theta``:
      the estimates in this order.
    - ``aircraft``: the fitted ``Aircraft``; ``model``: the fitted model; ``wind``: the
      wind field used (with the estimated steady wind added, if any).
    - ``start``: the start values; ``noise_std``: dict signal → estimated measurement
      noise standard deviation (SI; equation error: per coefficient equation), NaN for
      a signal in ``noise_capped``: those whose residuals are not finite (where a
      simulation failed), which have no estimate (they were weighed with a σ of
      ``1e6``, i.e. left out).
    - ``cost``: ``½ Σ r²`` of the weighted residuals at the solution (filter error: the
      innovations' negative log-likelihood ``½ Σ_k (ν_kᵀ S_k⁻¹ ν_k + ln det S_k)``); ``iterations``:
      solver steps (all relaxation rounds); ``rounds``: noise-relaxation rounds;
      ``success``: the solver converged (last round), every simulation succeeded and
      there are no ``diagnostics``; ``noise_settled``: the noise estimates changed by
      less than ``noise_tol`` in the last round (with noise-free data they keep
      shrinking towards the model error, and this stays false while the estimates are
      fine).
    - ``diagnostics``: why the fit is no result, one sentence per log and cause (each
      also an ``IdentificationWarning``): a simulation that failed (and when), or a
      model that does not follow a log from its first samples (the signals, and their
      residuals there in units of the log's own noise). Empty for a sound fit.
    - ``sensor_errors``: dict ``(signal, kind) → estimate`` of the fitted sensor errors
      (``identify(sensor_errors=...)``: ``("alpha", "bias")``, rad; ``("alpha",
      "scale")``, a fraction; ``("beta", "delay")``, s), shared by all logs; they are also
      elements of θ named ``"alpha.bias"`` etc., keys of ``values``, ``stderr``,
      ``stderr_corrected`` and ``start`` and rows of the report. Empty without them.
    - ``method``, ``signals``; ``fits``: per log, a dict of numpy arrays ``time``,
      ``measured``, ``predicted``, ``weight`` (n × signals), for ``report``
      (``predicted``: the model's prediction of the measurement, through the sensor
      model where sensor errors are fitted; filter error: the filter's one-step
      prediction at each sample, before that sample's update).
    - Filter error only (else ``None``): ``turbulence_sigma``, the estimated turbulence
      intensity σ_t (m/s, rms per gust component of an isotropic Dryden field of scale
      length ``turbulence_length_scale``, m), and its Cramér–Rao ``turbulence_stderr``;
      at the floor (1e-3 m/s) the air was calm (its standard error is then ``inf``);
      ``turbulence_gradient_sigma``, the rms of the air's rotation from the gusts'
      gradients across the flight path (rad/s, per component: ``½ ∂u/∂z``, u along the
      path), and its ``turbulence_gradient_stderr``.
    """

    values: dict
    stderr: dict
    param_names: tuple
    param_index: tuple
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
    noise_capped: tuple = ()
    diagnostics: tuple = ()
    sensor_errors: dict = eqx.field(default_factory=dict)
    turbulence_sigma: float | None = None
    turbulence_stderr: float | None = None
    turbulence_length_scale: float | None = None
    turbulence_gradient_sigma: float | None = None
    turbulence_gradient_stderr: float | None = None

    @property
    def theta(self) -> np.ndarray:
        """The estimates in ``param_names`` order (p,): the vector ``covariance`` is of."""
        return np.asarray([np.ravel(self.values[k])[i] for k, i in self.param_index], float)

    @property
    def residuals_coloured(self) -> bool:
        """Whether the coloured-residual correction changes the standard errors markedly:
        some parameter's ``stderr_corrected`` is ``COLOURED_RATIO`` (1.5) times its
        ``stderr`` or more (then quote ``stderr_corrected``); false without them."""
        if self.stderr_corrected is None:
            return False
        return bool(np.any(stderr_ratios(self) >= COLOURED_RATIO))

    def report(self, out_dir=None) -> str:
        """A text table (estimate, standard errors, relative %, start), the noise, the
        diagnostics and fit statistics; columns separated by ``" | "``, the corrected
        standard errors first where the residuals are coloured (``residuals_coloured``).

        **Arguments:** ``out_dir``: if given, a folder (created if needed) into which
        ``fit_log<k>.png`` (measured vs model, one panel per signal) and
        ``residuals_log<k>.png`` are written for each log.

        **Returns:** the report text.
        """
        return report(self, out_dir)


def result_from(
    layout: Layout,
    theta,
    covariance: np.ndarray,
    start,
    model,
    covariance_corrected: np.ndarray | None = None,
    **fields,
) -> IdentificationResult:
    """The result of a fit whose estimates are ``theta`` (in ``layout.names`` order) with
    ``covariance`` (an infinite variance: no information): standard errors and
    correlation from it, dicts keyed as ``params`` by ``layout``; ``fields``: the rest."""
    covariance = np.asarray(covariance, float)
    stderr = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    norm = np.where((stderr > 0) & np.isfinite(stderr), stderr, 1.0)
    corr = np.where(np.isfinite(covariance), covariance, 0.0) / np.outer(norm, norm)
    blind = ~np.isfinite(stderr)
    corr[blind, blind] = 1.0
    corrected = None
    if covariance_corrected is not None:
        corrected = layout.by_key(np.sqrt(np.clip(np.diag(covariance_corrected), 0.0, None)))
    return IdentificationResult(
        values=layout.by_key(theta),
        stderr=layout.by_key(stderr),
        param_names=tuple(layout.names),
        param_index=layout.index(),
        covariance=covariance,
        correlation=corr,
        aircraft=model.aircraft,
        model=model,
        start=layout.by_key(start),
        stderr_corrected=corrected,
        **fields,
    )
