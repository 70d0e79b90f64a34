#!/usr/bin/env python
"""Benchmark: the DAVE-ML F-16 (NASA's files via ``ja.aircraft.from_daveml``) against the
hand-written Stevens & Lewis F-16 (``ja.aircraft.f16()``), in the same run.

Issue 14 asks the imported model to fly within 1.5x of the hand-written one's
throughput. Both fly the same flight: ``SixDofSequential`` on a flat Earth, trimmed level
at 150 m/s and 3 000 m, an elevator doublet (±1°, 1–3 s) about the trim, 10 s, through
N steady winds (each lane its own), Tsit5 at rtol = atol = 1e-6, ends only, float64,
one ``jax.vmap`` over all N. Compilation is excluded (a first call at the same shapes);
each model is timed ``--repeat`` times, interleaved, and the best run is compared.
Also printed: one vector-field evaluation (µs, vmapped over N, best of 20) of each.

The two aircraft are not identical (different c.g. handling and engine: the book's has a
power-lag state, the DAVE-ML file is steady-state), so steps per flight are printed too:
the throughput ratio is per flight; the per-step ratio separates model cost from step
count.

Usage (one of the scripts ``bench_six_dof.py`` runs; ``bench_daveml.py`` is its old name)::

    python benchmarks/bench_six_dof_daveml.py --data ../shared/nesc [--n 1000] [--repeat 3]
        [--quick] [--json OUT]
"""

import argparse
from pathlib import Path

import _harness as h
import jax
import jax.numpy as jnp
import numpy as np

import jaxaero as ja

DEG = np.pi / 180.0


def build(kind: str, data: Path):
    if kind == "hand-written":
        aircraft = ja.aircraft.f16()
    else:
        f16 = data / "models" / "F16_package" / "F16_S119_source"
        aircraft = ja.aircraft.from_daveml(
            aero=f16 / "F16_aero.dml",
            propulsion=f16 / "F16_prop.dml",
            inertia=f16 / "F16_inertia.dml",
            deflection_limits=(25.0 * DEG, 21.5 * DEG, 30.0 * DEG),
        )
    model = ja.SixDofSequential(aircraft)
    trim = ja.trim(model, airspeed=150.0, altitude=3000.0)
    u = trim.inputs
    doublet = np.array([0.0, 0.0, 1.0, -1.0, 0.0, 0.0]) * DEG
    controls = ja.controls.Schedule(
        [0.0, 1.0, 1.1, 2.9, 3.0, 10.0],
        ja.SixDofInputs(
            elevator=float(u.elevator) + doublet,
            aileron=float(u.aileron),
            rudder=float(u.rudder),
            throttle=float(u.throttle),
        ),
    )
    return model, trim.state, controls


def flights(model, y0, controls):
    def fly(wind_ne):
        wind = ja.wind.Constant(velocity_n=jnp.concatenate([wind_ne, jnp.zeros(1)]))
        tr = ja.simulate(model, y0, t1=10.0, wind=wind, controls=controls, throw=False)
        return tr.position_n[-1], tr.stats["num_steps"], tr.success

    return jax.jit(jax.vmap(fly))


def vector_field(model, y0, controls):
    def f(wind_ne):
        wind = ja.wind.Constant(velocity_n=jnp.concatenate([wind_ne, jnp.zeros(1)]))
        return model.vector_field(0.5, y0, wind, controls)

    return jax.jit(jax.vmap(f))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=Path(__file__).parents[2] / "shared" / "nesc")
    parser.add_argument("--n", type=int)
    parser.add_argument("--repeat", type=int)
    parser.add_argument("--quick", action="store_true", help="smoke version: N 100, 2 rounds")
    parser.add_argument("--json", help="write the figures here")
    args = h.defaults(parser.parse_args(), n=(100, 1000), repeat=(2, 3))
    if not (args.data / "models").is_dir():
        print(f"no DAVE-ML F-16 under {args.data} (pass --data ../shared/nesc): skipped")
        return
    h.configure_jax(1)
    winds = jax.random.uniform(jax.random.PRNGKey(0), (args.n, 2), minval=-10.0, maxval=10.0)
    runs = {}
    for kind in ("hand-written", "DAVE-ML"):
        model, y0, controls = build(kind, args.data)
        fly, vf = flights(model, y0, controls), vector_field(model, y0, controls)
        _, steps, ok = jax.block_until_ready(fly(winds))  # compile
        jax.block_until_ready(vf(winds))
        runs[kind] = dict(fly=fly, vf=vf, steps=float(np.mean(steps)), ok=bool(np.all(ok)))
    rounds = h.interleaved({k: (lambda r=r: r["fly"](winds)) for k, r in runs.items()}, args.repeat)
    times = {k: [x.seconds for x in v] for k, v in rounds.items()}
    print(f"N = {args.n} flights of 10 s, float64, rtol = atol = 1e-6, best of {args.repeat}")
    print(f"{'model':>14} {'flights/s':>10} {'steps':>7} {'µs/step/flight':>15} {'vf µs':>8} ok")
    rate, rows = {}, {}
    for kind, r in runs.items():
        t = min(times[kind])
        vf_t = h.best_of(r["vf"], winds, min_runs=20, max_runs=20).seconds / args.n * 1e6
        rate[kind] = args.n / t
        per_step = t / args.n / r["steps"] * 1e6
        rows[kind] = dict(flights_per_s=rate[kind], steps=r["steps"], us_per_step=per_step,
                          vector_field_us=vf_t, ok=r["ok"], runs_s=times[kind])  # fmt: skip
        print(
            f"{kind:>14} {rate[kind]:10.1f} {r['steps']:7.1f} {per_step:15.2f} {vf_t:8.3f} "
            f"{r['ok']}   runs: {', '.join(f'{x:.3f}' for x in times[kind])} s"
        )
    ratio = rate["hand-written"] / rate["DAVE-ML"]
    verdict = "PASS" if ratio <= 1.5 else "FAIL"
    print(f"hand-written / DAVE-ML throughput: {ratio:.2f}x (target <= 1.5x): {verdict}")
    print(h.uptime())
    settings = h.settings(argparse.Namespace(**{**vars(args), "data": str(args.data)}))
    h.write_json(args.json, dict(models=rows, ratio=ratio, n=args.n), settings)


if __name__ == "__main__":
    main()
