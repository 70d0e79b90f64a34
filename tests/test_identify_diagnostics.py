"""Fits that diagnose themselves: ``identify`` says why a fit is no result.

One short flight (3 s at 20 Hz) of the glider of ``tests/test_identify.py`` (the
aerobatic aircraft's mass, inertia and derivatives, no engine) from its exact glide
trim through an elevator doublet and aileron and rudder doublets, with the sensor noise
of that file on every sample but the first. Four logs of the same length share one
compiled fit (six derivatives 20 % off, initial state not fitted):

- the log as flown: a sound fit, no warning, white residuals;
- with a row logged before a trim prepended (α = pitch = 0; the last row dropped): the
  first sample is named before fitting, with the ``log.slice`` that drops it, and the
  model, started from it, does not follow the log;
- with a first row in a spin (β = 1.39 rad, r = −3 rad/s): the simulation leaves the
  model's range (|β| < 80°) at once, so no residual is finite and no noise estimated;
- with slowly varying (coloured) errors added to α, q and pitch: the corrected
  standard errors come first in the report.

The invalid-state checks need no fit: they fail before anything is compiled, or are
made on the residual function itself.
"""

import dataclasses
import re
import warnings

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import optax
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
from jaxaero._identify import IdentificationWarning
from jaxaero._identify import _residuals as rs
from jaxaero._identify._data import check_first_samples
from jaxaero._identify._layout import layout_of, start_values
from jaxaero._identify._output import setup
from jaxaero._identify._report import SEPARATOR
from jaxaero.controls import Schedule
from jaxaero.io import FlightLog

RATE = 20.0  # Hz
DURATION = 3.0  # s
PARAMS = ["CL_alpha", "Cm_alpha", "Cm_q", "Cm_de", "Cl_p", "Cn_r"]
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw", "ax", "ay", "az")
COEFFICIENTS = {n: AEROBATIC[n] for n in COEFFICIENT_NAMES}


@pytest.fixture(scope="module")
def flight():
    """The true model, the log of its flight (noisy but for the first sample), the trim
    α (rad) and the noise-free log."""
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
    traj = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
    exact = FlightLog.from_trajectory(traj)
    rng = np.random.default_rng(0)
    # Noise on every sample but the first: the initial state is taken from it, and its
    # noise would stay in the attitude residuals as a constant, a coloured misfit.
    signals = {
        k: v + NOISE[k] * np.r_[0.0, rng.standard_normal(v.size - 1)] if k in NOISE else v
        for k, v in exact.signals.items()
    }
    return model, FlightLog(ts, signals, name="glide"), alpha, exact


def pretrim(log: FlightLog) -> FlightLog:
    """A row logged before a trim (α = pitch = throttle = 0, the rest as the first row)
    prepended one sample interval earlier; the last row dropped (same length)."""
    t = log.time
    signals = {
        k: np.concatenate([[0.0 if k in ("alpha", "pitch", "throttle") else v[0]], v[:-1]])
        for k, v in log.signals.items()
    }
    return FlightLog(np.concatenate([[t[0] - (t[1] - t[0])], t[:-1]]), signals, name="pretrim")


def with_first_row(log: FlightLog, name: str, **values) -> FlightLog:
    signals = {k: v.copy() for k, v in log.signals.items()}
    for k, v in values.items():
        signals[k][0] = v
    return FlightLog(log.time, signals, name=name)


def start_model(model):
    """The truth with every fitted derivative 20 % off."""
    return eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in PARAMS],
        model,
        [jnp.asarray(0.8 * COEFFICIENTS[n]) for n in PARAMS],
    )


def fit(model, log):
    """The one fit configuration of this file; returns the result and its warnings."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = identify(start_model(model), log, PARAMS, signals=SIGNALS)
    return result, [w for w in caught if issubclass(w.category, IdentificationWarning)]


@pytest.fixture(scope="module")
def sound(flight):
    return fit(flight[0], flight[1])


@pytest.fixture(scope="module")
def before_trim(flight):
    return fit(flight[0], pretrim(flight[1]))


@pytest.fixture(scope="module")
def spin(flight):
    return fit(flight[0], with_first_row(flight[1], "spin", beta=1.39, r=-3.0))


@pytest.fixture(scope="module")
def coloured(flight):
    """Slowly varying errors (random walks, 0.01 rad over the log) on α, q and pitch: what
    model error or turbulence leaves in the residuals."""
    model, log, *_ = flight
    rng = np.random.default_rng(1)
    signals = dict(log.signals)
    for k in ("alpha", "q", "pitch"):
        walk = np.cumsum(rng.standard_normal(len(log)))
        signals[k] = signals[k] + 0.01 * walk / np.abs(walk).max()
    return fit(model, FlightLog(log.time, signals, name="coloured"))


def table(text: str, first: str) -> tuple[list[str], list[list[str]]]:
    """The header cells and row cells of the table in ``text`` whose header starts with
    ``first`` (rows until the first line without the separator)."""
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith(first))
    header = [c.strip() for c in lines[start].split(SEPARATOR)]
    rows = []
    for line in lines[start + 2 :]:
        if SEPARATOR not in line:
            break
        rows.append([c.strip() for c in line.split(SEPARATOR)])
    assert all(len(r) == len(header) for r in rows), (header, rows)
    return header, rows


# --- a sound fit -----------------------------------------------------------------------


@pytest.mark.slow
def test_sound_fit_says_nothing(sound):
    """The log as flown: no warning, no diagnosis, every noise estimated (within 30 % of
    the sensor's: 60 noisy samples), the corrected errors close to the bounds."""
    res, caught = sound
    assert caught == []
    assert res.success and res.diagnostics == () and res.noise_capped == ()
    for s in SIGNALS:
        assert res.noise_std[s] == pytest.approx(NOISE[s], rel=0.3), s
    assert not res.residuals_coloured
    for name in PARAMS:
        assert abs(res.values[name] - COEFFICIENTS[name]) < 4.0 * res.stderr_corrected[name]
    text = res.report()
    assert text.splitlines()[0].endswith("converged") and "cost ½Σr² = " in text
    header, _ = table(text, "parameter")
    assert header.index("stderr (CR)") < header.index("stderr (corrected)")
    assert "the residuals look white" in text


def test_report_columns_parse_back_at_any_magnitude(sound):
    """Estimates of 1e8, negative, NaN and infinite standard errors: the table splits on
    its separator into as many cells as the header has, each the number it shows."""
    res, _ = sound
    huge = {"CL_alpha": 6.83e8, "Cm_alpha": -2.5e8, "Cm_q": -0.0123, "Cm_de": float("nan")}
    errors = {"CL_alpha": 2.0133925106e10, "Cm_alpha": 3.0, "Cm_q": np.inf, "Cm_de": 1.0}
    odd = dataclasses.replace(
        res,
        values={**res.values, **huge},
        stderr={**res.stderr, **errors},
        stderr_corrected={**res.stderr_corrected, **errors},
        start={**res.start, "Cn_r": -1.0e8},
    )
    header, rows = table(odd.report(), "parameter")
    assert header == [
        "parameter",
        "estimate",
        "stderr (CR)",
        "rel. %",
        "stderr (corrected)",
        "start",
    ]
    assert [r[0] for r in rows] == list(odd.param_names)
    for row, (key, _) in zip(rows, odd.param_index, strict=True):
        value, err, rel, corrected, start = (float(c) for c in row[1:])
        np.testing.assert_allclose(value, odd.values[key], rtol=1e-5, err_msg=key)
        np.testing.assert_allclose(err, odd.stderr[key], rtol=5e-3, err_msg=key)
        np.testing.assert_allclose(corrected, odd.stderr_corrected[key], rtol=5e-3, err_msg=key)
        np.testing.assert_allclose(start, odd.start[key], rtol=1e-5, err_msg=key)
        expected = 100.0 * odd.stderr[key] / abs(odd.values[key])
        np.testing.assert_allclose(rel, expected, rtol=5e-3, err_msg=key)
    _, noise = table(odd.report(), "signal")
    assert {r[0]: float(r[1]) for r in noise} == pytest.approx(res.noise_std, rel=1e-3)


# --- a row logged before a trim -----------------------------------------------------------


def test_row_before_trim_is_named_with_its_slice(flight, before_trim):
    """One warning, before the fit, on one line: the log, α and pitch, the value the next
    samples extrapolate back to (the trim α the log was flown from, to the noise of a
    4-sample line: 1.6 × 3 mrad), and a ``log.slice`` that leaves out that row and
    nothing else, after which the log passes the check."""
    trim_alpha = flight[2]
    log = pretrim(flight[1])
    _, caught = before_trim
    first = [str(w.message) for w in caught if "starts with a sample" in str(w.message)]
    assert len(first) == 1 and "\n" not in first[0]
    message = first[0]
    assert "log 0 ('pretrim')" in message and "alpha = 0 at t = -0.05 s" in message
    assert "pitch = 0" in message
    pattern = r"alpha = 0 at t = \S+ s where the next samples extrapolate back to (\S+) "
    back = float(re.search(pattern, message)[1])
    assert back == pytest.approx(trim_alpha, abs=4 * 1.6 * NOISE["alpha"])
    call = re.search(r"log\.slice\([^)]*\)", message)[0]
    cut = eval(call, {"log": log})  # noqa: S307 (the message's own code)
    np.testing.assert_array_equal(cut.time, log.time[1:])
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        check_first_samples([cut], flight[0], SIGNALS)


def test_noise_free_log_first_sample(flight):
    """A simulator's log is noise-free, so a jump is judged against the manoeuvre's own
    sample-to-sample changes: the log as flown passes, a row before the trim is named."""
    model, exact = flight[0], flight[3]
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        check_first_samples([exact], model, SIGNALS)
    with pytest.warns(IdentificationWarning, match=r"alpha = 0 at t = -0.05 s.*log\.slice\(0, "):
        check_first_samples([pretrim(exact)], model, SIGNALS)


def test_model_that_cannot_follow_is_no_result(before_trim):
    """Started from the row before the trim, the model cannot follow the log: the result
    says so (not converged, no cost), naming α with its residual at the start in units
    of the sensor noise (checked against the sensor's known σ, to the 30 % by which the
    log's own estimate of it may differ)."""
    res, caught = before_trim
    assert not res.success
    assert len(res.diagnostics) == 1
    message = res.diagnostics[0]
    assert "log 0 ('pretrim'): the model does not follow the log from its first samples" in message
    assert any(message in str(w.message) for w in caught)
    z = float(re.search(r"alpha by (\S+) σ", message)[1])
    fit0 = res.fits[0]
    j = res.signals.index("alpha")
    start = np.abs(fit0["measured"][1:6, j] - fit0["predicted"][1:6, j]).max()
    assert z > 10 and z == pytest.approx(start / NOISE["alpha"], rel=0.3)
    text = res.report()
    assert text.splitlines()[0].endswith("FAILED, no result:")
    assert message in text and "cost ½Σr² =" not in text and "no cost reported" in text


# --- a simulation that fails ----------------------------------------------------------------


def test_capped_noise_is_flagged_not_reported(flight, spin):
    """From the spin row the model leaves its range at once: every signal's residuals
    are not finite, so no noise is estimated (NaN in ``noise_std``, named in
    ``noise_capped``, "no estimate" in the report, never the 1e6 weight as a value), and
    the diagnosis gives the time the simulation failed: that of a plain ``simulate``
    from the same state."""
    res, caught = spin
    assert not res.success
    assert res.noise_capped == SIGNALS
    assert all(np.isnan(res.noise_std[s]) for s in SIGNALS)
    _, noise = table(res.report(), "signal")
    assert [r[0] for r in noise] == list(SIGNALS)
    assert all(r[1].startswith("no estimate") for r in noise)
    assert "1e+06" not in res.report()
    # Independently: simulate the true model from the spin row with the log's inputs.
    model, log, *_ = flight
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -float(log["altitude"][0])),
        airspeed=float(log["airspeed"][0]),
        euler=(float(log["yaw"][0]), float(log["pitch"][0]), float(log["roll"][0])),
        alpha=float(log["alpha"][0]),
        beta=1.39,
        body_rates=(float(log["p"][0]), float(log["q"][0]), -3.0),
    )
    inputs = ja.SixDofInputs(*(log[k] for k in ("elevator", "aileron", "rudder", "throttle")))
    traj = ja.simulate(
        model, y0, t1=log.time[-1], ts=log.time, controls=Schedule(log.time, inputs), throw=False
    )
    assert not bool(traj.success)
    t_fail = log.time[np.argmax(~np.isfinite(np.asarray(traj.beta)))]
    failed = [d for d in res.diagnostics if "the simulation failed" in d]
    assert len(failed) == 1 and f"at t = {t_fail:.4g} s" in failed[0]
    assert any(failed[0] in str(w.message) for w in caught)


# --- coloured residuals -----------------------------------------------------------------------


def test_coloured_residuals_put_the_corrected_errors_first(coloured):
    """Random-walk errors make the residuals coloured: the corrected standard errors
    exceed the Cramér–Rao bounds by more than 1.5 (some of them), come first in the
    table, the relative error is of them, and the report says why."""
    res, _ = coloured
    assert res.success and res.residuals_coloured
    ratio = max(res.stderr_corrected[n] / res.stderr[n] for n in PARAMS)
    assert ratio > 1.5
    text = res.report()
    header, rows = table(text, "parameter")
    assert header[2:5] == ["stderr (corrected)", "rel. %", "stderr (CR)"]
    for row, (key, _) in zip(rows, res.param_index, strict=True):
        assert float(row[2]) == pytest.approx(res.stderr_corrected[key], rel=5e-3)
        assert float(row[4]) == pytest.approx(res.stderr[key], rel=5e-3)
        assert float(row[3]) == pytest.approx(
            100 * res.stderr_corrected[key] / abs(res.values[key]), rel=5e-3
        )
    assert "stderr (corrected) comes first: the residuals are coloured" in text
    assert f"up to {ratio:.3g} times the Cramér–Rao bounds" in text


# --- invalid initial states ---------------------------------------------------------------------


@pytest.mark.runtime_errors
def test_invalid_start_is_one_line(flight):
    """An initial state the model cannot start from, as logged or at the start values of
    the offsets, is refused before fitting in one line naming the log and the reason."""
    model, log, *_ = flight
    with pytest.raises(ValueError) as e:
        identify(model, log, ["Cm_q"], estimate_initial_state=True, initial={"initial_beta": 1.5})
    message = str(e.value)
    assert "\n" not in message and "log 0 ('glide')" in message
    assert "|beta| must be below max_sideslip" in message and "beta 1.5" in message
    slow = with_first_row(log, "slow", airspeed=0.5)
    with pytest.warns(IdentificationWarning, match="airspeed = 0.5"):
        with pytest.raises(ValueError) as e:
            identify(model, slow, ["Cm_q"])
    message = str(e.value)
    assert "\n" not in message and "log 0 ('slow'): its first complete sample" in message
    assert "airspeed V_A must be > 1.0 m/s" in message and "log.slice" in message


@pytest.mark.slow
def test_invalid_trial_state_is_a_failed_residual(flight):
    """Inside the optimiser a candidate with |β| past max_sideslip is not simulated (the
    model's runtime check would end the fit): its residuals are FAILED and the result
    code failed, which Levenberg–Marquardt rejects as any step that raises the cost; a
    valid candidate next to it is simulated as usual."""
    model, log, *_ = flight
    layout = layout_of(model, PARAMS, [log], False, True)
    start = start_values(model, layout, None)
    data = setup(
        model,
        [log],
        layout,
        start,
        SIGNALS,
        ja.wind.Calm(),
        diffrax.ForwardMode(),
        1e-7,
        1e-7,
        None,
        None,
        jnp.float64,
    )
    residuals = eqx.filter_jit(rs.residuals_and_errors)
    beta = layout.names.index("initial_beta")
    sigma = jnp.ones(len(SIGNALS))
    # x is θ over its scale, 0.01 rad for initial_beta: 0.05 rad, and just past the limit.
    for offset, valid in ((0.05, True), (1.02 * model.max_sideslip, False)):
        x = jnp.zeros(len(layout.names)).at[beta].set(offset / 0.01)
        r, (errors, ok) = residuals(x, data, sigma)
        assert bool(ok) is valid
        if valid:
            assert np.all(np.isfinite(np.asarray(errors[0])))
            assert np.all(np.abs(np.asarray(r)) < rs.FAILED)
        else:
            assert np.all(np.asarray(r) == rs.FAILED)


@pytest.mark.slow
def test_reverse_mode_jacobian_equals_forward_mode(flight):
    """identify(adjoint=diffrax.RecursiveCheckpointAdjoint()) builds the residual Jacobian
    row by row with backward passes (``jax.vjp``, ``_REV_BATCH`` rows at a time); forward
    mode (the default) column by column with tangent integrations. Both differentiate the
    same discretised solve, so at a point away from the start (every parameter and
    initial state moved) the residuals and the Jacobians agree to rounding (two compiled
    programs: residuals ~2e-14 apart, Jacobians 1e-15 of the largest entry): 1e-10 of it."""
    model, log, *_ = flight
    layout = layout_of(model, PARAMS, [log], False, True)
    start = start_values(model, layout, None)

    def jacobian(adjoint):
        data = setup(model, [log], layout, start, SIGNALS, ja.wind.Calm(), adjoint, 1e-7, 1e-7,
                     None, None, jnp.float64)  # fmt: skip
        x = jnp.linspace(-0.2, 0.2, len(layout.names))
        return rs.value_and_jacobian(x, data, jnp.ones(len(SIGNALS)))

    r_fwd, j_fwd = jacobian(diffrax.ForwardMode())
    r_rev, j_rev = jacobian(diffrax.RecursiveCheckpointAdjoint())
    assert j_fwd.shape == (r_fwd.size, len(layout.names)) == j_rev.shape
    np.testing.assert_allclose(r_rev, r_fwd, rtol=0, atol=1e-10)
    scale = float(jnp.max(jnp.abs(j_fwd)))
    assert scale > 0 and np.all(np.any(np.asarray(j_fwd) != 0, axis=0))  # every column seen
    np.testing.assert_allclose(j_rev, j_fwd, rtol=0, atol=1e-10 * scale)


@pytest.mark.slow
def test_optax_path_descends(flight, sound):
    """solver=optax.adam(0.02) (Adam on the normalised parameters, 150 steps per noise round,
    two rounds: the first weighs by the noise seen at the start, the second by the noise
    re-estimated at its result): a first-order method, slow along ill-conditioned
    directions, so the check is that it gets most of the way from 20 % off (6 to 83
    standard errors here): every estimate within 4 standard errors of the
    Levenberg–Marquardt optimum of the same problem (``sound``; measured: at most 0.25)."""
    model, log, *_ = flight
    lm, _ = sound
    adam = identify(start_model(model), log, PARAMS, signals=SIGNALS, solver=optax.adam(0.02),
                    max_iterations=150, noise_rounds=2)  # fmt: skip
    assert adam.method == "output_error (optax)" and adam.iterations == 300
    for name in PARAMS:
        assert abs(adam.values[name] - lm.values[name]) < 4.0 * lm.stderr[name], name
