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

**Rough start** (``--rough-start [--starts 20] [--shooting multiple single]``): the case
of issue 16. The glider of ``tests/jsbsim_linear`` (the aerobatic aircraft's mass,
inertia and geometry, the linear derivatives of ``tests/test_identify.py``'s
``JSBSIM_COEFFICIENTS``, no engine) flies 20 s from an untrimmed start (42 m/s, 2 000 m,
α = 0, level) through a 3-2-1-1 elevator input and aileron and rudder doublets, sampled
noise-free at 50 Hz; airspeed, α, β, p, q, r and the Euler angles are fitted (no
accelerometers). 14 derivatives ``ROUGH_PARAMS`` start 30 % off the truth with random
signs (seeded, one draw per start); each start is fitted with multiple shooting
(``segment_duration=2.0``, then the single-shooting polish) and with single shooting.
Printed per start: converged (``success`` and every derivative within 2 standard errors
or 2 % of the truth), wall time (the first includes compilation), solver steps; then the
count per formulation. Target: 19 of 20 with multiple shooting, each under 60 s. Single
shooting runs second and reuses the single-shooting program compiled for the polish, so
its first time is no compilation figure (run ``--shooting single`` alone for that).
"""

import argparse
import time
import warnings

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


ROUGH_PARAMS = [
    "CL0",
    "CL_alpha",
    "CL_q",
    "CD0",
    "CD_k",
    "Cm0",
    "Cm_alpha",
    "Cm_q",
    "Cm_de",
    "CY_beta",
    "Cl_beta",
    "Cl_p",
    "Cl_r",
    "Cn_beta",
]
# tests/test_identify.py's JSBSIM_COEFFICIENTS (tests/jsbsim_linear/aircraft/linear/linear.xml).
ROUGH_TRUTH = dict(CL0=0.1, CL_alpha=4.8, CL_q=4.0, CL_de=0.4, CD0=0.03, CD_k=0.06)
ROUGH_TRUTH.update(CY_beta=-0.35, CY_p=-0.04, CY_r=0.2, CY_dr=0.18, Cl_beta=-0.06)
ROUGH_TRUTH.update(Cl_p=-0.45, Cl_r=0.1, Cl_da=-0.25, Cl_dr=0.015, Cm0=0.02, Cm_alpha=-0.6)
ROUGH_TRUTH.update(Cm_q=-12.0, Cm_de=-1.2, Cn_beta=0.07, Cn_p=-0.03, Cn_r=-0.11)
ROUGH_TRUTH.update(Cn_da=-0.01, Cn_dr=-0.07)
ROUGH_SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw")


def rough_log(duration=20.0, rate=50.0):
    """The glider's noise-free log from an untrimmed start (see the module doc)."""
    aircraft = ja.aircraft.Aircraft(
        mass=850.0,
        reference_area=10.7,
        span=8.0,
        chord=1.34,
        inertia=np.diag([560.0, 1050.0, 1300.0]),
        aero=ja.aircraft.LinearAero(**ROUGH_TRUTH),
    )
    model = ja.SixDofSequential(aircraft)
    ts = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    u, e = 0.5, 1.0
    de = 0.02 * (
        _pulse(ts, e, e + 3 * u)
        - _pulse(ts, e + 3 * u, e + 5 * u)
        + _pulse(ts, e + 5 * u, e + 6 * u)
        - _pulse(ts, e + 6 * u, e + 7 * u)
    )
    da = 0.04 * (_pulse(ts, 6.0, 6.7) - _pulse(ts, 6.7, 7.4))
    dr = 0.04 * (_pulse(ts, 9.0, 10.0) - _pulse(ts, 10.0, 11.0))
    # The elevator of the steady glide at 42 m/s (L = W cos γ, D = −W sin γ, Cm = 0).
    c, gamma = ROUGH_TRUTH, 0.0
    qs = 0.5 * float(ja.US76()(2000.0).density) * 42.0**2 * 10.7
    for _ in range(50):
        cl = 850.0 * 9.80665 * np.cos(gamma) / qs
        a = np.array([[c["CL_alpha"], c["CL_de"]], [c["Cm_alpha"], c["Cm_de"]]])
        _, elevator = np.linalg.solve(a, [cl - c["CL0"], -c["Cm0"]])
        gamma = -np.arctan((c["CD0"] + c["CD_k"] * cl**2) / cl)
    schedule = ja.controls.Schedule(ts, ja.SixDofInputs(elevator + de, da, dr, 0.0 * ts))
    y0 = model.initial_state(position_n=(0.0, 0.0, -2000.0), airspeed=42.0, alpha=0.0)
    traj = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
    return model, ja.FlightLog.from_trajectory(traj)


def rough_start(starts: int, shooting: list[str]):
    """The rough-start case (module doc)."""
    t0 = time.perf_counter()
    model, log = rough_log()
    print(f"rough start: {log.time.size} samples, made in {time.perf_counter() - t0:.1f} s")
    truth = {n: ROUGH_TRUTH[n] for n in ROUGH_PARAMS}
    counts = {}
    for kind in shooting:
        ok_count, times = 0, []
        for seed in range(starts):
            signs = np.random.default_rng(seed).choice([-1.0, 1.0], len(ROUGH_PARAMS))
            start = eqx.tree_at(
                lambda m: [getattr(m.aircraft.aero, n) for n in ROUGH_PARAMS],
                model,
                [
                    jnp.asarray(truth[n] * (1 + 0.3 * s))
                    for n, s in zip(ROUGH_PARAMS, signs, strict=True)
                ],
            )
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = ja.identify(
                    start,
                    log,
                    ROUGH_PARAMS,
                    signals=ROUGH_SIGNALS,
                    segment_duration=2.0 if kind == "multiple" else None,
                )
            times.append(time.perf_counter() - t1)
            close = all(
                abs(res.values[n] - truth[n]) <= max(2 * res.stderr[n], 0.02 * abs(truth[n]))
                for n in ROUGH_PARAMS
            )
            ok = bool(res.success and close)
            ok_count += ok
            worst = max(abs(res.values[n] / truth[n] - 1) for n in ROUGH_PARAMS)
            print(
                f"  {kind:<9} start {seed:>2}: converged {str(ok):<5} {times[-1]:6.1f} s "
                f"{res.iterations:>4} steps, max rel err {worst:.2g}",
                flush=True,
            )
        counts[kind] = (ok_count, times)
    for kind, (n, times) in counts.items():
        print(
            f"{kind} shooting: {n} of {starts} converged; first fit (with compilation) "
            f"{times[0]:.1f} s, the others median {np.median(times[1:] or times):.1f} s, "
            f"max {max(times):.1f} s"
        )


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
    parser.add_argument("--rough-start", action="store_true", help="the rough-start case")
    parser.add_argument("--starts", type=int, default=20, help="rough-start: how many starts")
    parser.add_argument(
        "--shooting", nargs="+", default=["multiple", "single"], choices=["multiple", "single"]
    )
    args = parser.parse_args()
    h.configure_jax(1)
    if args.rough_start:
        rough_start(args.starts, args.shooting)
        print(h.uptime())
        return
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
