"""Sensor models for data compatibility: ``identify(..., sensor_errors=...)``.

One short flight (3 s at 20 Hz) of the glider of ``tests/glider_case.py`` from its glide
trim through an elevator doublet and aileron and rudder doublets, as in
``tests/test_identify_diagnostics.py``, logged by imperfect sensors: α reads
``1.05 α + 0.02 rad``, q reads ``q − 0.01 rad/s`` and p is 40 ms late, plus the
sensor noise of ``glider_case`` on every sample but the first. Six derivatives start
20 % off.

- Fitted with the matching ``sensor_errors``, each injected error and each derivative
  is recovered within 3 of its Cramér–Rao standard errors (measured: α bias
  0.0206 ± 0.0023 rad, α scale 0.047 ± 0.018, q bias −0.0103 ± 0.0004 rad/s, p delay
  40.3 ± 0.5 ms; derivatives within 1 σ). The delay is on p, which the aileron doublet
  excites well; a 40 ms delay of β, barely excited in 3 s, has a standard error of
  6.5 ms (without noise it is recovered to 0.05 ms, the interpolation's error).
- Fitted without, the derivatives are off by many of their standard errors (CL_alpha
  by 55 σ, 17 %): the feature matters.
"""

import warnings

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from glider_case import (
    AEROBATIC,
    AIRSPEED,
    ALTITUDE,
    COEFFICIENT_NAMES,
    NOISE,
    glide_trim,
    glider,
    pulse,
)

import jaxaero as ja
from jaxaero import identify
from jaxaero._identify._sensors import _hermite
from jaxaero.controls import Schedule
from jaxaero.io import FlightLog

RATE = 20.0  # Hz
DURATION = 3.0  # s
PARAMS = ["CL_alpha", "Cm_alpha", "Cm_q", "Cm_de", "Cl_p", "Cn_r"]
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw", "ax", "ay", "az")
COEFFICIENTS = {n: AEROBATIC[n] for n in COEFFICIENT_NAMES}
ALPHA_BIAS, ALPHA_SCALE = 0.02, 0.05  # rad, fraction
Q_BIAS = -0.01  # rad/s
DELAY = 0.04  # s
DELAYED = "p"  # the roll-rate gyro
SENSORS = {"alpha": ("bias", "scale"), "q": ("bias",), DELAYED: ("delay",)}
TRUTH = {
    ("alpha", "bias"): ALPHA_BIAS,
    ("alpha", "scale"): ALPHA_SCALE,
    ("q", "bias"): Q_BIAS,
    (DELAYED, "delay"): DELAY,
}


def _simulate(model, y0, schedule, ts):
    traj = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
    return FlightLog.from_trajectory(traj)


@pytest.fixture(scope="module")
def flight():
    """The true model and the log of its flight through the imperfect sensors."""
    model = ja.SixDofSequential(glider(COEFFICIENTS))
    alpha, gamma, elevator0 = glide_trim(COEFFICIENTS)
    ts = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    de = elevator0 + 0.03 * (pulse(ts, 0.3, 0.9) - pulse(ts, 0.9, 1.5))
    da = 0.04 * (pulse(ts, 1.5, 2.0) - pulse(ts, 2.0, 2.5))
    dr = 0.04 * (pulse(ts, 2.0, 2.5) - pulse(ts, 2.5, 3.0))
    schedule = Schedule(ts, ja.SixDofInputs(de, da, dr, 0.0 * ts))
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -ALTITUDE), airspeed=AIRSPEED, inclination=gamma, alpha=alpha
    )
    # One simulation at the log's times and at those 40 ms earlier, for the late p
    # (before the start: the start value).
    late = ts >= DELAY
    grid, where = np.unique(np.concatenate([ts, ts[late] - DELAY]), return_inverse=True)
    both = _simulate(model, y0, schedule, grid)
    exact = FlightLog(ts, {k: v[where[: ts.size]] for k, v in both.signals.items()})
    late_values = both[DELAYED][where[ts.size :]]
    delayed = np.concatenate([np.full((~late).sum(), exact[DELAYED][0]), late_values])
    sensed = dict(exact.signals)
    sensed["alpha"] = (1.0 + ALPHA_SCALE) * exact["alpha"] + ALPHA_BIAS
    sensed["q"] = exact["q"] + Q_BIAS
    sensed[DELAYED] = delayed
    rng = np.random.default_rng(0)
    signals = {
        k: v + NOISE[k] * np.r_[0.0, rng.standard_normal(v.size - 1)] if k in NOISE else v
        for k, v in sensed.items()
    }
    return model, FlightLog(ts, signals, name="sensed")


def start_model(model):
    """The truth with every fitted derivative 20 % off."""
    return eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in PARAMS],
        model,
        [jnp.asarray(0.8 * COEFFICIENTS[n]) for n in PARAMS],
    )


def fit(model, log, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(start_model(model), log, PARAMS, signals=SIGNALS, **kwargs)


@pytest.fixture(scope="module")
def with_sensors(flight):
    return fit(*flight, sensor_errors=SENSORS)


@pytest.fixture(scope="module")
def without_sensors(flight):
    return fit(*flight)


def z_scores(result) -> dict:
    """(estimate − truth) / stderr of each derivative."""
    return {n: (result.values[n] - COEFFICIENTS[n]) / result.stderr[n] for n in PARAMS}


@pytest.mark.slow
def test_injected_sensor_errors_recovered(with_sensors):
    r = with_sensors
    assert r.success, r.report()
    assert set(r.sensor_errors) == set(TRUTH)
    for (signal, kind), truth in TRUTH.items():
        name = f"{signal}.{kind}"
        value, err = r.sensor_errors[signal, kind], r.stderr[name]
        assert value == pytest.approx(r.values[name])
        assert 0 < err < 0.5 * abs(truth), (name, value, err)  # identified at all
        assert abs(value - truth) < 3 * err, (name, value, truth, err)
    for n, z in z_scores(r).items():
        assert abs(z) < 3, (n, r.values[n], COEFFICIENTS[n], r.stderr[n])


@pytest.mark.slow
def test_sensor_errors_in_report(with_sensors):
    text = with_sensors.report()
    for signal, kind in TRUTH:
        assert f"{signal}.{kind}" in text
    assert "y_meas(t) = (1 + scale)" in text


@pytest.mark.slow
def test_without_sensor_errors_biased(with_sensors, without_sensors):
    """Ignoring the sensors' errors moves the derivatives by many standard errors."""
    ignored, modelled = z_scores(without_sensors), z_scores(with_sensors)
    worst_ignored = max(abs(z) for z in ignored.values())
    worst_modelled = max(abs(z) for z in modelled.values())
    assert worst_ignored > 10, ignored
    assert worst_ignored > 3 * worst_modelled, (ignored, modelled)
    relative = {
        n: abs(r.values[n] / COEFFICIENTS[n] - 1.0) for r in (without_sensors,) for n in PARAMS
    }
    assert max(relative.values()) > 0.05, relative  # more than 5 % off, not just noise


def test_hermite_delay_interpolation():
    """The delayed output: cubic Hermite of 20 Hz samples of a 1.5 Hz sine at t − 40 ms
    is within 2.5e-3 of the unit amplitude (measured 1.8e-3; linear interpolation
    1.8e-2), and the first value before t0."""
    t = np.arange(0.0, 3.0 + 1e-9, 0.05)
    y = np.sin(2 * np.pi * 1.5 * t)
    got = np.asarray(_hermite(jnp.asarray(t), jnp.asarray(y), jnp.asarray(t - DELAY)))
    late = t >= DELAY
    exact = np.sin(2 * np.pi * 1.5 * (t[late] - DELAY))
    assert np.max(np.abs(got[late] - exact)) < 2.5e-3
    assert np.all(got[~late] == y[0])
    linear = np.interp(t[late] - DELAY, t, y)
    assert np.max(np.abs(linear - exact)) > 5 * np.max(np.abs(got[late] - exact))


@pytest.mark.parametrize(
    "sensor_errors, match",
    [
        ({"altitude": ("bias",)}, r"'altitude' is not among the fitted signals"),
        ({"alpha": ("offset",)}, r"unknown error kind\(s\) \['offset'\]"),
        ({"alpha": ()}, r"'alpha': no kind"),
        ([("alpha", "bias")], r"got a list"),
    ],
)
def test_bad_sensor_errors(flight, sensor_errors, match):
    model, log = flight
    with pytest.raises(ValueError, match=r"sensor_errors=.*" + match) as info:
        identify(model, log, ["Cm_q"], signals=("alpha", "q"), sensor_errors=sensor_errors)
    message = str(info.value)
    assert "\n" not in message and "bias, scale, delay" in message


def test_sensor_errors_need_output_error(flight):
    model, log = flight
    with pytest.raises(ValueError, match=r"sensor_errors=.*needs method='output_error'"):
        identify(model, log, ["Cm_q"], method="equation_error", sensor_errors={"q": ("bias",)})
