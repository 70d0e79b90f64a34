#!/usr/bin/env python
"""Benchmark (not a test): identify 10 longitudinal + 10 lateral coefficients from 60 s at 50 Hz.

**The log.** ``SixDofSequential(aircraft.aerobatic())`` (flat Earth, US76, calm air),
trimmed level at 60 m/s and 1 000 m (``jaxaero.trim``), flies 60 s of inputs about the
trim: four 3-2-1-1 elevator sequences (0.015 rad, 0.5 s unit), aileron doublets
(0.03 rad) and rudder doublets (0.04 rad), in turn, each ramped over 0.1 s. The
flight is integrated at rtol = atol = 1e-10 and sampled at 50 Hz (3 001 samples), read
by ideal sensors (``ja.FlightLog.from_trajectory``: accelerometers are the aerodynamic plus
thrust force over mass). Gaussian sensor
noise as in ``tests/test_identify.py`` (airspeed 0.2 m/s; α, β, rates, attitude
0.003 rad(/s); accelerometers 0.05/0.05/0.1 m/s²).

**The fit.** ``jaxaero.identify`` output error (Levenberg–Marquardt, noise relaxation),
12 signals, the 20 coefficients ``CL0 CL_alpha CL_q CL_de CD0 CD_k Cm0 Cm_alpha Cm_q
Cm_de`` and ``CY_beta CY_r CY_dr Cl_beta Cl_p Cl_r Cl_da Cn_beta Cn_r Cn_dr`` started
20 % off the truth, plus the nine initial-state offsets (``--no-initial-state`` drops
them), with the Jacobian by forward mode (``adjoint=diffrax.ForwardMode()``,
``jax.jacfwd``) and by reverse mode (``adjoint=diffrax.RecursiveCheckpointAdjoint()``,
``jax.jacrev``). Each is run twice in one process: the first call includes compilation,
the second (new noise, same shapes) does not.

Printed per mode: first-call wall time, compile time (first − second), iterations,
second-call wall time, final cost, and the error against the truth (max |error| / stderr
and max relative error). Target: converged in under 30 s including compilation on a
2-core machine.

Run: ``python benchmarks/bench_identify.py [--modes fwd rev] [--no-initial-state]
[--dt 0.02]`` (``--dt``: a fixed integration step instead of the adaptive default).
"""

import argparse
import time

import _harness as h
import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np

import jaxaero as ja

ADJOINTS = {"fwd": diffrax.ForwardMode(), "rev": diffrax.RecursiveCheckpointAdjoint()}

LONGITUDINAL = [
    "CL0",
    "CL_alpha",
    "CL_q",
    "CL_de",
    "CD0",
    "CD_k",
    "Cm0",
    "Cm_alpha",
    "Cm_q",
    "Cm_de",
]
LATERAL = [
    "CY_beta",
    "CY_r",
    "CY_dr",
    "Cl_beta",
    "Cl_p",
    "Cl_r",
    "Cl_da",
    "Cn_beta",
    "Cn_r",
    "Cn_dr",
]
PARAMS = LONGITUDINAL + LATERAL
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw", "ax", "ay", "az")
NOISE = dict(airspeed=0.2, alpha=0.003, beta=0.003, p=0.003, q=0.003, r=0.003, roll=0.003)
NOISE.update(pitch=0.003, yaw=0.003, ax=0.05, ay=0.05, az=0.1, altitude=1.0)


def _pulse(t, t0, t1, ramp=0.1):
    return np.clip((t - t0) / ramp + 0.5, 0, 1) * np.clip((t1 - t) / ramp + 0.5, 0, 1)


def inputs(t):
    de, da, dr = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    u = 0.5
    for start in (1.0, 16.0, 31.0, 46.0):
        e = start
        de += 0.015 * (
            _pulse(t, e, e + 3 * u)
            - _pulse(t, e + 3 * u, e + 5 * u)
            + _pulse(t, e + 5 * u, e + 6 * u)
            - _pulse(t, e + 6 * u, e + 7 * u)
        )
        da += 0.03 * (_pulse(t, start + 6, start + 6.7) - _pulse(t, start + 6.7, start + 7.4))
        dr += 0.04 * (_pulse(t, start + 10, start + 11) - _pulse(t, start + 11, start + 12))
    return de, da, dr


def make_log(duration=60.0):
    aircraft = ja.aircraft.aerobatic()
    model = ja.SixDofSequential(aircraft)
    trim = ja.trim(model, airspeed=60.0, altitude=1000.0)
    ts = np.arange(0.0, duration + 1e-9, 1.0 / 50.0)
    de, da, dr = inputs(ts)
    u = trim.inputs
    schedule = ja.controls.Schedule(
        ts,
        ja.SixDofInputs(
            float(u.elevator) + de,
            float(u.aileron) + da,
            float(u.rudder) + dr,
            float(u.throttle) + 0 * ts,
        ),
    )
    traj = ja.simulate(
        model, trim.state, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10
    )
    clean = ja.FlightLog.from_trajectory(traj)
    return model, ts, dict(clean.signals)


def noisy(ts, signals, seed):
    rng = np.random.default_rng(seed)
    out = {
        k: v + NOISE[k] * rng.standard_normal(v.shape) if k in NOISE else v
        for k, v in signals.items()
    }
    return ja.FlightLog(ts, out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--modes", nargs="+", default=["fwd", "rev"], choices=["fwd", "rev"])
    parser.add_argument("--no-initial-state", action="store_true")
    parser.add_argument(
        "--duration",
        type=float,
        default=60.0,
        help="log length, s (default 60; the inputs repeat every 15 s)",
    )
    parser.add_argument(
        "--dt", type=float, default=None, help="fixed integration step, s (default adaptive)"
    )
    args = parser.parse_args()
    h.configure_jax(1)
    t0 = time.perf_counter()
    model, ts, signals = make_log(args.duration)
    print(f"log: {ts.size} samples over {ts[-1]:.0f} s, made in {time.perf_counter() - t0:.1f} s")
    truth = {n: float(getattr(model.aircraft.aero, n)) for n in PARAMS}
    start = eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in PARAMS],
        model,
        [jnp.asarray(0.8 * truth[n]) for n in PARAMS],
    )
    print(
        f"{len(PARAMS)} coefficients"
        + ("" if args.no_initial_state else " + 9 initial-state offsets")
    )
    print(
        f"{'jac':<5}{'first s':>9}{'compile s':>11}{'iters':>7}{'warm s':>8}{'cost':>10}"
        f"{'max |err|/se':>14}{'max rel err':>13}{'success':>9}"
    )
    for mode in args.modes:
        times, results = [], []
        for seed in (0, 1):
            log = noisy(ts, signals, seed)
            t1 = time.perf_counter()
            res = ja.identify(
                start,
                log,
                PARAMS,
                signals=SIGNALS,
                estimate_initial_state=not args.no_initial_state,
                adjoint=ADJOINTS[mode],
                dt0=args.dt,
            )
            times.append(time.perf_counter() - t1)
            results.append(res)
        res = results[1]
        z = max(abs(res.values[n] - truth[n]) / res.stderr[n] for n in PARAMS)
        rel = max(abs(res.values[n] - truth[n]) / max(abs(truth[n]), 1e-2) for n in PARAMS)
        print(
            f"{mode:<5}{times[0]:>9.1f}{times[0] - times[1]:>11.1f}"
            f"{results[0].iterations:>4}/{res.iterations:<3}{times[1]:>7.1f}{res.cost:>10.1f}"
            f"{z:>14.2f}{rel:>13.4f}{str(res.success):>9}",
            flush=True,
        )
    print(
        "(iters: first/second call; cost = ½Σr² at the ML noise estimates = N·signals/2;"
        " rel err of zero coefficients relative to 0.01)"
    )
    print(h.uptime())


if __name__ == "__main__":
    main()
