#!/usr/bin/env python
"""What the F-16 batch's set-up choices are worth: the default configuration (vmapped chunks
of 500 per device, the chosen tolerance) against one vmap per device at the largest N, and
against a tighter tolerance, one XLA device and twice the turbulence modes at N = 1000; each
baseline measured in this run.

    python benchmarks/bench_six_dof_variants.py [--sizes 1000 10000]
"""

import argparse

import _harness as h
import _six_dof as sd
import jax


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sd.add_flight_args(p)
    return sd.defaults(p.parse_args(argv))


def measure(s) -> dict:
    f = sd.header(s, "variants of the batched solve")
    n_big, n_small = max(s.sizes), min(s.sizes)
    big = sd.wind_batch(n_big, s.seed, s.modes)
    runs = []

    def run(winds, tol=s.tol, repeats=1, **kw):
        runs.append(sd.throughput(f, s, winds, tol, repeats, **kw))
        print(sd.fmt_run(runs[-1]), flush=True)

    w = h.take(big, slice(0, n_small))
    run(w, repeats=2, chunk=s.chunk, note="default")
    if s.tol != 1e-6:
        run(w, 1e-6, note="tolerance 1e-6")
    run(w, repeats=2, one_device=True, note="jit(vmap) on one XLA device")
    run(sd.wind_batch(n_small, s.seed, 2 * s.modes), chunk=s.chunk, note=f"{2 * s.modes} modes")
    if s.chunk and n_big // len(jax.devices()) > s.chunk:
        if n_big != n_small:
            run(big, repeats=2, chunk=s.chunk, note="default")
        run(big, note="one vmap per device, no chunks")
    return dict(throughput=[sd.public(r) for r in runs])


def report(s, res: dict) -> None:
    runs = res["throughput"]
    print("\n== Each variant against the default at the same N ==")
    base = {r["n"]: r for r in runs if r["note"] == "default"}
    for r in runs:
        if r["note"] != "default":
            b = base[r["n"]]
            print(
                f"  N={r['n']:6d} {r['note']:<34} {r['flights_per_s']:8.1f} flights/s vs "
                f"{b['flights_per_s']:8.1f} default = "
                f"{r['flights_per_s'] / b['flights_per_s']:.2f}x; "
                f"steps {r['steps_mean']:.0f} vs {b['steps_mean']:.0f}"
            )


if __name__ == "__main__":
    h.main(parse_args, measure, report)
