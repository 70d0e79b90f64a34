"""Multiple shooting (``identify(segment_duration=...)``): convergence from a rough start.

The log is the issue-16 kind, shortened for the test budget: the glider of
``tests/jsbsim_linear`` (the aerobatic aircraft's mass, inertia and geometry, the linear
derivatives ``TRUTH``) flies 12 s from an untrimmed start (42 m/s, 2 000 m, α = 0,
level: a large phugoid) through a 3-2-1-1 elevator input and aileron and rudder
doublets, sampled noise-free at 25 Hz; airspeed, α, β, p, q, r and the Euler angles are
fitted (no accelerometers). 14 derivatives start 30 % off the truth with random signs
(seeded). The 20-start, 20-s version is ``benchmarks/bench_identify.py --rough-start``.

Every fit here uses ``noise_rounds=2``: the log is noise-free, so the noise estimates
only shrink towards the integration error round after round and never settle; later
rounds refine digits far inside the tolerances below and do not decide convergence.
Single and multiple shooting get the same options.
"""

import threading
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from glider_case import doublet, glide_trim, glider, three_two_one_one

import jaxaero as ja
from jaxaero import identify
from jaxaero._identify import IdentificationWarning, _residuals, _shooting
from jaxaero.controls import Schedule
from jaxaero.io import FlightLog

# tests/test_identify.py's JSBSIM_COEFFICIENTS (tests/jsbsim_linear/.../linear.xml).
TRUTH = dict(CL0=0.1, CL_alpha=4.8, CL_q=4.0, CL_de=0.4, CD0=0.03, CD_k=0.06)
TRUTH.update(CY_beta=-0.35, CY_p=-0.04, CY_r=0.2, CY_dr=0.18, Cl_beta=-0.06, Cl_p=-0.45)
TRUTH.update(Cl_r=0.1, Cl_da=-0.25, Cl_dr=0.015, Cm0=0.02, Cm_alpha=-0.6, Cm_q=-12.0)
TRUTH.update(Cm_de=-1.2, Cn_beta=0.07, Cn_p=-0.03, Cn_r=-0.11, Cn_da=-0.01, Cn_dr=-0.07)
PARAMS = ["CL0", "CL_alpha", "CL_q", "CD0", "CD_k", "Cm0", "Cm_alpha", "Cm_q", "Cm_de"]
PARAMS += ["CY_beta", "Cl_beta", "Cl_p", "Cl_r", "Cn_beta"]
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw")
AIRSPEED, ALTITUDE, RATE, DURATION = 42.0, 2000.0, 25.0, 12.0
SEGMENT = 2.0  # s
# Starts (seeds of the sign draws), chosen by running both formulations from eight (default
# options): single shooting failed from seeds 1 and 7 (a wrong basin, derivatives 13 and 34
# times off; 6 of 8 converged, two after 430-480 solver steps), multiple shooting converged
# from both in 50-72 steps.
STARTS = (1, 7)
START_SINGLE_FAILS = 1


def inputs(t, elevator0):
    """3-2-1-1 elevator (0.02 rad, 0.5 s unit, from 1 s), aileron and rudder doublets."""
    de = three_two_one_one(t, start=1.0, unit=0.5, amplitude=0.02)
    da = doublet(t, start=6.0, half=0.7, amplitude=0.04)
    dr = doublet(t, start=9.0, half=1.0, amplitude=0.04)
    return elevator0 + de, da, dr


@pytest.fixture(scope="module")
def flight():
    """The true model and its noise-free log."""
    model = ja.SixDofSequential(glider(TRUTH))
    _, _, elevator0 = glide_trim(TRUTH, airspeed=AIRSPEED, altitude=ALTITUDE)
    ts = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    de, da, dr = inputs(ts, elevator0)
    schedule = Schedule(ts, ja.SixDofInputs(de, da, dr, 0.0 * ts))
    y0 = model.initial_state(position_n=(0.0, 0.0, -ALTITUDE), airspeed=AIRSPEED, alpha=0.0)
    traj = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
    return model, FlightLog.from_trajectory(traj)


def rough(model, seed):
    """The truth with every fitted derivative 30 % off, the signs drawn with ``seed``."""
    signs = np.random.default_rng(100 + seed).choice([-1.0, 1.0], len(PARAMS))
    return eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in PARAMS],
        model,
        [jnp.asarray(TRUTH[n] * (1 + 0.3 * s)) for n, s in zip(PARAMS, signs, strict=True)],
    )


def fit(model, log, segment_duration):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = identify(
            model,
            log,
            PARAMS,
            signals=SIGNALS,
            segment_duration=segment_duration,
            noise_rounds=2,
        )
    return res, [w for w in caught if issubclass(w.category, IdentificationWarning)]


def near_truth(res) -> list[str]:
    """The derivatives further from the truth than 2 standard errors, or 2 % where those
    are smaller (a noise-free log: bounds of the integration error, far under 2 %)."""
    return [
        n
        for n in PARAMS
        if not abs(res.values[n] - TRUTH[n]) <= max(2 * res.stderr[n], 0.02 * abs(TRUTH[n]))
    ]


#: While a list: the (thread name, function name) of each program JAX traces for ``jit``.
_TRACES = {"log": None}


def _record_trace(event, seconds, **kwargs):
    if _TRACES["log"] is not None and event == "/jax/core/compile/jaxpr_trace_duration":
        _TRACES["log"].append((threading.current_thread().name, kwargs.get("fun_name", "")))


jax.monitoring.register_event_duration_secs_listener(_record_trace)


@pytest.fixture(scope="module")
def fits(flight):
    """Multiple shooting from each of ``STARTS``, single shooting from one; and the
    programs traced (thread, function) during the multiple-shooting fits."""
    model, log = flight
    _TRACES["log"] = traces = []
    try:
        multiple = {s: fit(rough(model, s), log, SEGMENT) for s in STARTS}
    finally:
        _TRACES["log"] = None
    single = fit(rough(model, START_SINGLE_FAILS), log, None)
    return multiple, single, traces


@pytest.mark.slow  # four fits of the glider (the fits fixture)
def test_multiple_shooting_converges_where_single_shooting_does_not(fits):
    multiple, (single, single_warnings), _ = fits
    for seed, (res, caught) in multiple.items():
        assert res.success, (seed, res.report())
        assert not near_truth(res), (seed, near_truth(res))
        assert not caught, (seed, [str(w.message) for w in caught])
        assert "multiple shooting" in res.method
        # The polish is single shooting: its bounds are finite, and of the parameters only.
        assert set(res.values) == set(PARAMS)
        assert all(0 < res.stderr[n] < 1e-2 * abs(TRUTH[n]) for n in PARAMS)
    # From the same start single shooting lands elsewhere, and says so.
    assert not (single.success and not near_truth(single))
    assert not single.success
    assert single.report().splitlines()[0].endswith(("NOT converged", "FAILED, no result:"))
    assert single_warnings


@pytest.mark.slow  # the fits fixture
def test_polish_is_compiled_beside_the_shooting_solve(fits):
    """The polish's solve is traced (and compiled) in ``identify``'s background thread,
    started once the multiple-shooting solve is traced, once for both starts: the main
    thread traces the shooting solve only (``_residuals.compile_in_background``). With
    the polish compiled in the main thread after the shooting stage this fails (the main
    thread traces two solves)."""
    traces = [(thread, name) for thread, name in fits[2] if name == "solve_least_squares"]
    background = [t for t in traces if t[0] == "jaxaero-identify-compile"]
    assert len(background) == 1, traces
    assert len(traces) == 2, traces


@pytest.mark.runtime_errors  # the reason named is the model's check_state's (eqx.error_if)
def test_invalid_segment_start_is_named(flight):
    """A sample mid-log from which the model cannot start (β = 1.5 rad, past the 6-DoF
    model's max_sideslip of 80°) at a segment's start: refused before anything is
    compiled, naming the log, the segment and its time span, and what to try."""
    model, log = flight
    signals = {k: v.copy() for k, v in log.signals.items()}
    signals["beta"][int(round(4.0 * RATE))] = 1.5  # the start of segment 2 (2 s segments)
    bad = FlightLog(log.time, signals, name="spike")
    match = r"log 0 \('spike'\), shooting segment 2 \(t = 4 to 6 s\): its first sample is no state"
    with pytest.raises(ValueError, match=match + ".*max_sideslip.*mask that sample"):
        identify(model, bad, PARAMS, signals=SIGNALS, segment_duration=SEGMENT)


def test_segment_duration_refused():
    model = ja.SixDofSequential(glider(TRUTH))
    ts = np.arange(0.0, 2.0 + 1e-9, 1.0 / RATE)
    log = FlightLog(
        ts,
        dict(
            elevator=0 * ts,
            aileron=0 * ts,
            rudder=0 * ts,
            airspeed=40 + 0 * ts,
            alpha=0 * ts,
            beta=0 * ts,
            p=0 * ts,
            q=0 * ts,
            r=0 * ts,
            roll=0 * ts,
            pitch=0 * ts,
            yaw=0 * ts,
            altitude=1000 + 0 * ts,
        ),
    )
    for bad in (0.0, -1.0, float("nan"), "2"):
        with pytest.raises(ValueError, match=r"segment_duration=\.\.\.\) must be a positive"):
            identify(model, log, ["Cm_q"], segment_duration=bad)
    with pytest.raises(ValueError, match="needs method='output_error'"):
        identify(model, log, ["Cm_q"], method="equation_error", segment_duration=1.0)
    with pytest.raises(ValueError, match="segments of 3 samples; a segment needs at least 5"):
        identify(model, log, ["Cm_q"], segment_duration=0.08)


class _Captured(Exception):
    """Raised by the spy below once ``identify`` has built the multiple-shooting setup."""


@pytest.mark.slow  # two Jacobian programs of the 6-DoF glider compiled (1-3 min)
def test_segment_jacobian_equals_dense(flight, monkeypatch):
    """The block-sparse Jacobian formed segment by segment (``_shooting.
    segment_value_and_jacobian``) against ``jax.jacfwd`` over every unknown at once
    (``_residuals._value_and_jacobian``), which knows nothing of the block structure: the
    same tangent integrations (the step sizes follow the primal), so equal to round-off
    (1e-9 of the largest entry). The case has what makes a segment's rows depend on
    more than its own offsets: two logs of different lengths (two groups; the short one
    a single segment, the unvmapped path), fitted initial states of each log's first
    segment, and an α bias, which also corrects every segment's logged start. Evaluated
    away from the start values (all unknowns moved), so that no block is zero by accident.
    Measured: the sample rows equal bit for bit, the defect rows to 2e-16 of each column.
    """
    model, log = flight
    logs = [log.slice(0.0, 2.0), log.slice(4.0, 4.6)]
    captured, segment_setup = {}, _shooting.segment_setup

    def spy(*args, **kwargs):
        captured["setup"] = segment_setup(*args, **kwargs)[0]
        raise _Captured

    monkeypatch.setattr(_shooting, "segment_setup", spy)
    with pytest.raises(_Captured):
        identify(
            rough(model, 1),
            logs,
            ["Cm_alpha", "Cm_q", "Cl_p", "Cn_beta"],
            signals=SIGNALS,
            segment_duration=0.4,
            estimate_initial_state=True,
            sensor_errors={"alpha": ("bias",)},
        )
    ms = captured["setup"]
    assert [len(c) for c in ms.segment_columns] == [5, 1]  # 5 segments of 0.4 s; 1
    n = ms.theta_start.shape[0]
    x = jnp.asarray(0.2 * np.random.default_rng(0).standard_normal(n))
    sigma = jnp.full(len(SIGNALS), 0.01)
    dense = eqx.filter_jit(_residuals._value_and_jacobian)
    r_dense, j_dense, (e_dense, ok_dense) = dense(x, ms, sigma)
    r, j, (e, ok) = eqx.filter_jit(_shooting.segment_value_and_jacobian)(x, ms, sigma)
    assert bool(ok_dense) and bool(ok)
    assert j.shape == j_dense.shape == (r_dense.size, n)
    np.testing.assert_allclose(r, r_dense, rtol=0, atol=1e-9 * float(jnp.max(jnp.abs(r_dense))))
    # Column by column (one unknown each), the sample residuals and the defects apart, so
    # that no block hides under larger ones: to 1e-9 of the column's norm there.
    n_samples = sum(int(np.prod(d.measured.shape)) for d in ms.groups)
    j, j_dense = np.asarray(j), np.asarray(j_dense)
    for part in (slice(0, n_samples), slice(n_samples, None)):
        a, b = j[part], j_dense[part]
        norm = np.linalg.norm(b, axis=0)
        error = np.linalg.norm(a - b, axis=0)
        assert np.all(error <= 1e-9 * norm + 1e-12 * np.max(norm)), np.max(error / norm)
    for a, b in zip(e, e_dense, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # The sparsity is real: most of the segment columns are zero in most rows.
    segment_part = np.asarray(j_dense)[:, n - 4 * len(ms.defect_plan) :]
    assert np.mean(segment_part == 0.0) > 0.5
