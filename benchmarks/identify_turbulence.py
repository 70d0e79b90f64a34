#!/usr/bin/env python
"""Comparison (not a test): output error against filter error on a log flown in turbulence
(issue 16, item 2).

**The log.** The linear-derivative glider of ``tests/glider_case.py`` (``SixDofSequential``)
from its glide trim at 50 m/s, 1 000 m, a 3-2-1-1 elevator input (0.02 rad, 0.6 s unit)
repeated every 10 s, flown by ``jaxaero.simulate`` through frozen Dryden turbulence
(``FrozenTurbulence``, σ = 1.5 m/s, L = 533.4 m, eddies down to 80 m, 64 modes), sampled
at 25 Hz with the sensor noise of ``glider_case.NOISE``; airspeed, α, q, pitch and a_z
fitted. The fits are not told of the turbulence; they start 10 % off.

**Printed:** per derivative the truth, each method's estimate and its error in its own
standard errors (z), and each fit's time (compilation included); from filter error σ_t
and σ_g (the rms of the across-path gust gradient's rotation, ``½ ∂u/∂z``).

**Measured** (2026-12-18, 2-core VM, another session's work beside it; float64; 30 s,
seed 0):

==========  ======  ===================  ===================
derivative  truth   output error (z)     filter error (z)
==========  ======  ===================  ===================
CL_alpha    4.52    4.6474 (14.59)       4.5171 (−0.64)
Cm_alpha    −0.5    −0.51661 (−4.70)     −0.50202 (−0.67)
Cm_q        −12.4   −12.427 (−0.22)      −12.491 (−0.71)
Cm_de       −1.28   −1.3071 (−3.04)      −1.2864 (−0.79)
==========  ======  ===================  ===================

Output error 25.1 s (29 steps), filter error 50.0 s (7 steps, 3 rounds), both converged;
σ_t = 0.543 ± 0.018 m/s, σ_g = 0.0054 ± 0.0008 rad/s. Seeds 1 and 2: filter error within
1.69 and 1.05 standard errors on every derivative (Cm_α, Cm_δe), output error up to 28.8
and 2.0 off (CL_α, Cm_α); 51 s each. Before the filter carried the gust gradient across
the path as a state (``jaxaero/_identify/_filter.py``), its Cm_q was 2.9 % high here
(−12.766, 4.6 standard errors; CL_α −1.46) and seeds 1 and 2 lay up to 6.9 and 3.6
standard errors off (Cm_δe): the field's pitch gust rate is half ``∂w/∂x`` (along the
path, the filter's gust ramp) and half ``∂u/∂z`` (across it), and the unmodelled half
acted through Cm_q; filter error took 46, 51 and 42 s then (44, 27 and 10 steps).

Run: ``python benchmarks/identify_turbulence.py [--duration 30] [--seed 0]``.
"""

import argparse
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from glider_case import AEROBATIC, NOISE, glide_trim, glider, three_two_one_one  # noqa: E402

import jaxaero as ja  # noqa: E402
from jaxaero.controls import Schedule  # noqa: E402
from jaxaero.io import FlightLog  # noqa: E402

PARAMS = ["CL_alpha", "Cm_alpha", "Cm_q", "Cm_de"]
SIGNALS = ("airspeed", "alpha", "q", "pitch", "az")
SIGMA, LENGTH, RATE = 1.5, 533.4, 25.0


def flight(duration: float, seed: int):
    model = ja.SixDofSequential(glider(AEROBATIC))
    alpha, gamma, elevator0 = glide_trim(AEROBATIC)
    ts = np.arange(0.0, duration + 1e-9, 1.0 / RATE)
    de = elevator0 + sum(
        three_two_one_one(ts, start=s, unit=0.6, amplitude=0.02)
        for s in np.arange(1.0, duration - 4, 10.0)
    )
    schedule = Schedule(ts, ja.SixDofInputs(de, 0.0 * ts, 0.0 * ts, 0.0 * ts))
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -1000.0), airspeed=50.0, inclination=gamma, alpha=alpha
    )
    wind = ja.wind.FrozenTurbulence(
        jax.random.key(seed),
        SIGMA,
        LENGTH,
        spectrum="dryden",
        num_modes=64,
        kappa_range=(1e-2, 2 * np.pi * LENGTH / 80.0),
    )
    traj = ja.simulate(
        model, y0, t1=ts[-1], ts=ts, controls=schedule, wind=wind, rtol=1e-8, atol=1e-8
    )
    clean = FlightLog.from_trajectory(traj)
    rng = np.random.default_rng(seed)
    signals = {
        k: np.asarray(clean[k]) + (NOISE[k] * rng.standard_normal(ts.size) if k in NOISE else 0.0)
        for k in clean.signals
    }
    return model, FlightLog(ts, signals)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="log length, s")
    parser.add_argument("--seed", type=int, default=0, help="turbulence and noise seed")
    a = parser.parse_args()
    model, log = flight(a.duration, a.seed)
    start = eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in PARAMS],
        model,
        [jnp.asarray(0.9 * AEROBATIC[n]) for n in PARAMS],
    )
    results, times = {}, {}
    for method in ("output_error", "filter_error"):
        t = time.perf_counter()
        results[method] = ja.identify(start, log, PARAMS, signals=SIGNALS, method=method)
        times[method] = time.perf_counter() - t
    oe, fe = results["output_error"], results["filter_error"]
    print(f"{a.duration:g} s at {RATE:g} Hz, Dryden σ = {SIGMA} m/s, seed {a.seed}")
    head = f"{'output error':>12} {'z':>6} | {'filter error':>12} {'z':>6}"
    print(f"{'parameter':<10} {'truth':>8} | {head}")
    for n in PARAMS:
        z_oe = (oe.values[n] - AEROBATIC[n]) / oe.stderr[n]
        z_fe = (fe.values[n] - AEROBATIC[n]) / fe.stderr[n]
        print(
            f"{n:<10} {AEROBATIC[n]:>8.4g} | {oe.values[n]:>12.5g} {z_oe:>6.2f} | "
            f"{fe.values[n]:>12.5g} {z_fe:>6.2f}"
        )
    print(
        f"time: output error {times['output_error']:.1f} s ({oe.iterations} steps), filter "
        f"error {times['filter_error']:.1f} s ({fe.iterations} steps, {fe.rounds} rounds); "
        f"converged: {oe.success}, {fe.success}"
    )
    print(
        f"filter error σ_t = {fe.turbulence_sigma:.3g} ± {fe.turbulence_stderr:.2g} m/s, "
        f"σ_g = {fe.turbulence_gradient_sigma:.3g} ± {fe.turbulence_gradient_stderr:.2g} rad/s"
    )


if __name__ == "__main__":
    main()
