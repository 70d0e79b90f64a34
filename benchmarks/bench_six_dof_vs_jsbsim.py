#!/usr/bin/env python
"""F-16 speed against JSBSim: N batched 60 s jaxaero flights (float64 and float32) against
JSBSim's f16 flying the same flight and winds on all cores, and a verdict from rounds that
time the two alternately (the machine's speed drifts). See README.md.

    python benchmarks/bench_six_dof_vs_jsbsim.py [--sizes 1000 10000] [--pairs 3] [--quick]
"""

import argparse
import os

import _harness as h
import _jsbsim as jsb
import _six_dof as sd
import jax
import numpy as np


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sd.add_flight_args(p)
    p.add_argument("--jsbsim-flights", type=int, help="JSBSim flights with wind (40; quick 4)")
    p.add_argument("--pairs", type=int, help="alternating JSBSim/jaxaero rounds (3; quick 1)")
    return sd.defaults(p.parse_args(argv), jsbsim_flights=(4, 40), pairs=(1, 3))


def paired_rounds(compiled, winds, jsb_winds, ncores, rounds) -> list:
    """A JSBSim pass, then the compiled jaxaero batch, ``rounds`` times (``_harness``); the
    ratio is taken per round. The JSBSim workers wait idle while jaxaero runs."""
    n = jax.tree.leaves(winds)[0].shape[0]
    with jsb.jsbsim_pool(ncores) as pool:
        timed = h.interleaved(
            {
                "jsbsim": lambda: jsb.jsbsim_pass(pool, jsb_winds, ncores),
                "jax": lambda: compiled(winds),
            },
            rounds,
        )
    rows = []
    for j, x in zip(timed["jsbsim"], timed["jax"], strict=True):
        rate = n / x.seconds
        rows.append(
            dict(
                jsbsim_flights_per_s=j.value["flights_per_s"],
                jsbsim_ok=j.value["ok"],
                jsbsim_flights=j.value["flights"],
                jaxaero_flights_per_s=rate,
                ratio=rate / j.value["flights_per_s"],
            )
        )
    return rows


def measure(s) -> dict:
    f = sd.header(s, "speed against JSBSim")
    ncores = os.cpu_count() or 1
    big = sd.wind_batch(max(s.sizes), s.seed, s.modes)
    jsb_winds = [jsb.wind_numpy(big, i) for i in range(s.jsbsim_flights)]
    print(f"\n== JSBSim f16, dt = 1/120 s, {ncores} processes ==")
    res = dict(jsbsim=jsb.jsbsim_benchmark(jsb_winds, max(ncores, s.jsbsim_flights // 2), ncores))
    for label in ("wind", "bare"):
        print(jsb.fmt_pass(label, res["jsbsim"][label]))
    print(f"\n== jaxaero: vmap of jit(simulate), sharded over {len(jax.devices())} devices ==")
    runs = []
    for n in s.sizes:
        runs.append(sd.throughput(f, s, h.take(big, slice(0, n)), s.tol, 2, chunk=s.chunk))
        print(sd.fmt_run(runs[-1]), flush=True)
    if s.pairs:
        n = max(s.sizes)
        print(
            f"\n== Paired rounds: JSBSim ({s.jsbsim_flights} flights) and jaxaero float64 "
            f"N = {n} alternately, {s.pairs} rounds =="
        )
        res["paired_rounds"] = paired_rounds(
            runs[-1]["compiled"], h.take(big, slice(0, n)), jsb_winds, ncores, s.pairs
        )
        for i, p in enumerate(res["paired_rounds"]):
            print(
                f"  round {i}: JSBSim {p['jsbsim_flights_per_s']:.1f} flights/s "
                f"({p['jsbsim_ok']}/{p['jsbsim_flights']} ok), jaxaero "
                f"{p['jaxaero_flights_per_s']:.1f} flights/s -> {p['ratio']:.1f}x"
            )
    if not s.quick:
        with jax.enable_x64(False):
            f32 = sd.cast(f, np.float32)
            for n in s.sizes:
                w = h.cast_floats(h.take(big, slice(0, n)), np.float32)
                runs.append(sd.throughput(f32, s, w, s.tol32, 2 if n <= 1000 else 1, chunk=s.chunk))
                print(sd.fmt_run(runs[-1]), flush=True)
    res["throughput"] = [sd.public(r) for r in runs]
    return res


def report(s, res: dict) -> None:
    print("\n== Summary ==")
    runs, verdicts = res["throughput"], {}
    jsb_rate = res["jsbsim"]["wind"]["flights_per_s"]
    bare = res["jsbsim"]["bare"]["flights_per_s"]
    last = {r["dtype"]: r for r in runs}
    if res.get("paired_rounds"):
        pairs = res["paired_rounds"]
        ratios = [p["ratio"] for p in pairs]
        median = float(np.median(ratios))
        # Every JSBSim flight of every round must have flown for its rate to count.
        ok = median >= 100.0 and all(p["jsbsim_ok"] == p["jsbsim_flights"] for p in pairs)
        verdicts["throughput_float64_paired"] = dict(ratios=ratios, median=median, ok=ok)
        print(
            f"  [{'PASS' if ok else 'FAIL'}] throughput float64 (tol {last['float64']['tol']:.0e}, "
            f"N={last['float64']['n']}), JSBSim and jaxaero timed alternately: median "
            f"{median:.1f}x over {len(pairs)} rounds ({', '.join(f'{x:.1f}' for x in ratios)}; "
            "target >= 100x)"
        )
    for r in last.values():
        ratio = r["flights_per_s"] / jsb_rate
        verdicts[f"throughput_{r['dtype']}"] = dict(
            ratio=ratio, ok=ratio >= 100.0, ratio_vs_bare=r["flights_per_s"] / bare
        )
        print(
            f"  [{'PASS' if ratio >= 100 else 'FAIL'}] throughput {r['dtype']} (tol "
            f"{r['tol']:.0e}, N={r['n']}): {r['flights_per_s']:.1f} flights/s vs JSBSim "
            f"{jsb_rate:.1f} flights/s (all cores each; blocks timed minutes apart) = "
            f"{ratio:.1f}x (target >= 100x); vs JSBSim without the Python-side wind "
            f"({bare:.1f}/s): {r['flights_per_s'] / bare:.1f}x"
        )
    ok_all = all(r["success"] == r["n"] for r in runs)
    verdicts["success"] = ok_all
    print(
        f"  [{'PASS' if ok_all else 'FAIL'}] every jaxaero flight succeeded: "
        + ", ".join(f"{r['dtype']} N={r['n']}: {r['success']}/{r['n']}" for r in runs)
    )
    res["verdicts"] = verdicts


if __name__ == "__main__":
    h.main(parse_args, measure, report)
