"""Sensor models for data compatibility: biases, scale factors and delays of measured signals.

With ``identify(..., sensor_errors={"alpha": ("bias", "scale"), "beta": ("delay",)})``
each named signal is modelled as measured by an imperfect sensor,

    y_meas(t) = (1 + scale) · y_model(t − delay) + bias,

and its ``bias`` (the signal's SI unit), ``scale`` (a fraction: 0.05 is 5 % too large,
0 the neutral start) and ``delay`` (s) are unknowns of the output-error fit, estimated
jointly with the model parameters, named ``"<signal>.<kind>"`` in θ (``"alpha.bias"``)
and shared by all logs (one sensor).

- A delay is applied to the simulated output at the log's sample times: it is
  interpolated at ``t − delay`` by cubic Hermite interpolation (tangents from central
  differences of the samples; error O(h³) for a sample interval h, where linear
  interpolation's O(h²) would bias the delay of a fast signal), angles unwrapped
  first. Where ``t − delay`` is before the log's first sample the first predicted value
  is taken (after its last sample, the last). The delay is not constrained: a negative
  estimate is a signal that leads the model (a sign error in the time stamps, or
  a delay that is not there).
- A bias or scale factor of a signal the initial state is built from (airspeed, α, β,
  p, q, r, roll, pitch, yaw) also corrects the logged initial value, which is a
  measurement too: the simulation starts from ``(y_meas(t0) − bias) / (1 + scale)``
  (a delay does not: ``y_model(t0 − delay)`` is the first value).
"""

import jax.numpy as jnp
import numpy as np

from ._data import ANGLES, INITIAL
from ._params import INITIAL_STATE_SCALES

KINDS = ("bias", "scale", "delay")
# Normalising scales of the sensor parameters for the solver: a bias of a signal that
# can be an initial-state offset as that offset; else (accelerations, velocities) 0.1 SI.
SCALE_SCALE = 0.01  # a fraction
DELAY_SCALE = 0.01  # s


def _refuse(what: str) -> None:
    raise ValueError(
        f"identify(sensor_errors=...): {what}; pass a dict signal -> kinds, e.g. "
        "{'alpha': ('bias', 'scale'), 'beta': ('delay',)}, with kinds among "
        f"{', '.join(KINDS)}."
    )


def sensor_names(sensor_errors, signals) -> list[str]:
    """θ's names of the sensor parameters (``"<signal>.<kind>"``, in the order given),
    or a one-line ``ValueError`` naming ``sensor_errors`` and the accepted values."""
    if not sensor_errors:
        return []
    if not isinstance(sensor_errors, dict):
        _refuse(f"got a {type(sensor_errors).__name__}")
    names = []
    for signal, kinds in sensor_errors.items():
        if signal not in signals:
            _refuse(f"{signal!r} is not among the fitted signals ({', '.join(signals)})")
        kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
        bad = [k for k in kinds if k not in KINDS]
        if bad or not kinds:
            _refuse(f"{signal!r}: unknown error kind(s) {bad}" if bad else f"{signal!r}: no kind")
        for k in kinds:
            if f"{signal}.{k}" not in names:
                names.append(f"{signal}.{k}")
    return names


def is_sensor(name: str) -> bool:
    """Whether θ's element ``name`` is a sensor parameter (``"<signal>.<kind>"``)."""
    signal, _, kind = name.rpartition(".")
    return kind in KINDS and "." not in signal and signal != ""


def sensor_scale(name: str) -> float:
    """The normalising scale of a sensor parameter (its SI unit; a fraction; s)."""
    signal, _, kind = name.rpartition(".")
    if kind == "scale":
        return SCALE_SCALE
    if kind == "delay":
        return DELAY_SCALE
    return INITIAL_STATE_SCALES.get(signal, 0.1)


def sensor_plan(names, signals) -> tuple:
    """Static ``(signal_column, kind, theta_index)`` of each sensor parameter in θ."""
    return tuple(
        (signals.index(n.rpartition(".")[0]), n.rpartition(".")[2], i)
        for i, n in enumerate(names)
        if is_sensor(n)
    )


def _hermite(time, y, x):
    """Cubic Hermite interpolation of samples ``y`` at ``time`` (n,) to ``x`` (n,),
    tangents by central differences (one-sided at the ends), ``x`` clipped to the samples."""
    x = jnp.clip(x, time[0], time[-1])
    dt = jnp.diff(time)
    slope = jnp.diff(y) / dt
    m = jnp.concatenate([slope[:1], (y[2:] - y[:-2]) / (time[2:] - time[:-2]), slope[-1:]])
    k = jnp.clip(jnp.searchsorted(time, x, side="right") - 1, 0, time.size - 2)
    h = dt[k]
    u = (x - time[k]) / h
    h00 = (1 + 2 * u) * (1 - u) ** 2
    h10 = u * (1 - u) ** 2
    h01 = u**2 * (3 - 2 * u)
    h11 = u**2 * (u - 1)
    return h00 * y[k] + h10 * h * m[k] + h01 * y[k + 1] + h11 * h * m[k + 1]


def apply_sensors(plan, signals, theta, time, pred):
    """The predicted measurements (n, s) of one log: ``pred`` through the sensor model."""
    if not plan:
        return pred
    columns = [pred[:, j] for j in range(pred.shape[1])]
    by_column: dict[int, dict[str, int]] = {}
    for j, kind, i in plan:
        by_column.setdefault(j, {})[kind] = i
    for j, kinds in by_column.items():
        y = columns[j]
        if "delay" in kinds:
            yu = jnp.unwrap(y) if signals[j] in ANGLES else y
            y = _hermite(time, yu, time - theta[kinds["delay"]])
        if "scale" in kinds:
            y = (1.0 + theta[kinds["scale"]]) * y
        if "bias" in kinds:
            y = y + theta[kinds["bias"]]
        columns[j] = y
    return jnp.stack(columns, axis=1)


def initial_plan(plan, signals) -> tuple:
    """Static ``(initial_index, kind, theta_index)`` of the biases and scale factors of
    signals the initial state is built from (``_data.INITIAL``)."""
    return tuple(
        (INITIAL.index(signals[j]), kind, i)
        for j, kind, i in plan
        if kind in ("bias", "scale") and signals[j] in INITIAL
    )


def initial_corrections(plan, theta, initial):
    """What to add to the logged initial values ``initial`` (..., 13) so that they are the
    sensor-corrected ``(v − bias) / (1 + scale)``: (..., 9), zero where uncorrected."""
    out = jnp.zeros(initial.shape[:-1] + (len(INITIAL),), initial.dtype)
    by_index: dict[int, dict[str, int]] = {}
    for j, kind, i in plan:
        by_index.setdefault(j, {})[kind] = i
    for j, kinds in by_index.items():
        v = initial[..., j]
        b = theta[kinds["bias"]] if "bias" in kinds else 0.0
        s = theta[kinds["scale"]] if "scale" in kinds else 0.0
        out = out.at[..., j].set((v - b) / (1.0 + s) - v)
    return out


def by_signal(names, values) -> dict:
    """``{(signal, kind): value}`` of the sensor parameters among ``names``."""
    return {
        tuple(n.rsplit(".", 1)): float(v)
        for n, v in zip(names, np.asarray(values, float), strict=True)
        if is_sensor(n)
    }
