#!/usr/bin/env python
"""``jaxaero.sweep`` against the raw ``vmap`` of ``simulate`` (throughput, overhead) and its
peak memory against N. See README.md.

    python benchmarks/bench_sweep.py                 # point mass, N = 10 000 and 100 000
    python benchmarks/bench_sweep.py --models point_mass six_dof --n 10000 100000
    python benchmarks/bench_sweep.py --memory        # peak memory, N = 10 000 vs 100 000
    python benchmarks/bench_sweep.py --quick         # smoke test, N = 400
"""

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import _harness as h
import jax
import jax.numpy as jnp
import numpy as np

import jaxaero as ja

# The command line's scenario loader: the config layer is private to the package, but the
# benchmark measures exactly what `jaxaero sweep` runs.
from jaxaero._config import _scenario as scenario

# Above this the one-shot raw vmap is skipped: at N = 100 000 on two host devices XLA's CPU
# collective for the while loop's stopping test times out ("Termination timeout for all
# reduce RendezvousKey ...") -- one more reason to fly in chunks.
ONE_SHOT_MAX = 20_000


class Settings(NamedTuple):
    models: list
    n: list
    chunk_size: int
    devices: int
    repeat: int
    memory: bool
    quick: bool
    child: list | None


def parse_args(argv=None) -> Settings:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["point_mass"])
    p.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000])
    p.add_argument("--chunk-size", type=int, default=2000)
    p.add_argument("--devices", type=int, default=2)
    p.add_argument("--repeat", type=int, default=2, help="interleaved timed runs of each")
    p.add_argument("--memory", action="store_true", help="peak memory vs N (subprocesses)")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--child", nargs=3, metavar=("MODEL", "N", "OUT"), help=argparse.SUPPRESS)
    return Settings(**vars(p.parse_args(argv)))


def build(model_type: str, n: int, chunk: int):
    """The command line's built-in scenario for ``model_type``, N samples, no paths saved."""
    sweep = {"n": n, "chunk_size": chunk, "sensitivities": False, "save_paths": False}
    return scenario.load(None, overrides={"model": {"type": model_type}, "sweep": sweep})


def raw_runner(scen):
    """The baseline: one jit(vmap) of simulate over the samples, inputs sharded."""
    kw = scen.sweep_kwargs()
    ts = jnp.asarray(kw["ts"])
    wind, model, controls = scen.wind, scen.model, scen.controls

    def fly(params, key):
        field = wind.field(params, key)
        tr = ja.simulate(
            model,
            scen.initial_state(field),
            t1=scen.t1,
            wind=field,
            controls=controls,
            ts=ts,
            throw=False,
        )
        return (
            tr.position_n[-1],
            jnp.min(tr.altitude),
            jnp.max(tr.load_factor),
            tr.result._value,
        )

    def inputs(n, start=0):
        key = jax.random.PRNGKey(kw["key"])
        return h.shard_batch(
            (wind.sample_parameters(key, n, start), wind.sample_keys(key, n, start))
        )[0]

    return jax.jit(jax.vmap(fly)), inputs


def throughput(s: Settings, model_type: str, n: int, chunk: int) -> dict:
    scen = build(model_type, n, chunk)
    batched, inputs = raw_runner(scen)
    kw = scen.sweep_kwargs()
    one_shot = n <= ONE_SHOT_MAX
    x = inputs(n) if one_shot else None
    t_compile_raw = h.compile_timed(batched, *x)[1] if one_shot else None
    # The same raw function over chunks of the sweep's size (no host transfer, no file):
    # isolates the sweep's own overhead from the batch-size effect of vmapped adaptive steps.
    xc = [inputs(chunk, start) for start in range(0, n, chunk)]
    t_compile_chunk = h.best_of(batched, *xc[0]).seconds
    with tempfile.TemporaryDirectory() as tmp:
        sweep = lambda out, **o: ja.sweep(
            scen.model, scen.initial_state, scen.wind, out=out, progress=False, **(kw | o)
        )
        t0 = time.perf_counter()  # compile the chunk function: a sweep of one chunk
        sweep(Path(tmp) / "warm.nc", n=min(chunk, n))
        t_compile_sweep = time.perf_counter() - t0
        files = iter(Path(tmp) / f"r{i}.nc" for i in range(s.repeat))

        # One chunk at a time, as the sweep does: several in-flight programs with
        # cross-device collectives can starve each other of XLA:CPU threads.
        def sweep_once():
            out = next(files)
            return out, sweep(out)

        thunks = dict(
            chunks=lambda: [jax.block_until_ready(batched(*c)) for c in xc], sweep=sweep_once
        )
        if one_shot:
            thunks = dict(raw=lambda: batched(*x)) | thunks
        runs = h.interleaved(thunks, max(1, s.repeat))
        chunked = runs["chunks"][0].value
        out, res = runs["sweep"][0].value
        north = np.concatenate([np.asarray(c[0][:, 0]) for c in chunked])
        # The sweep's outcomes are the raw run's (same samples, same arithmetic up to layout).
        diff = np.nanmax(np.abs(res.dataset["final_north"].values - north))
        ok_sweep, size = int(res.success.sum()), out.stat().st_size
        for r in runs["sweep"]:
            r.value[1].dataset.close()
    best = {k: min(r.seconds for r in v) for k, v in runs.items()}
    t_raw = best.get("raw")
    ok_raw = int(np.sum(np.asarray(runs["raw"][0].value[3]) == 0)) if one_shot else None
    return dict(
        model=model_type,
        n=n,
        chunk=chunk,
        devices=len(jax.devices()),
        compile_raw_s=t_compile_raw,
        compile_sweep_s=t_compile_sweep,
        raw_s=t_raw,
        sweep_s=best["sweep"],
        raw_per_s=n / t_raw if t_raw else None,
        sweep_per_s=n / best["sweep"],
        compile_chunk_s=t_compile_chunk,
        chunked_s=best["chunks"],
        chunked_per_s=n / best["chunks"],
        overhead=best["sweep"] / t_raw - 1.0 if t_raw else None,
        overhead_chunked=best["sweep"] / best["chunks"] - 1.0,
        ok_raw=ok_raw,
        ok_sweep=ok_sweep,
        repeat=max(1, s.repeat),
        runs_s={k: [r.seconds for r in v] for k, v in runs.items()},
        max_final_north_diff_m=float(diff),
        file_mb=size / 1e6,
    )


def child(s: Settings) -> None:
    """One sweep in this (fresh) process; prints its peak resident memory as JSON."""
    model_type, n, out = s.child
    scen = build(model_type, int(n), s.chunk_size)
    t = time.perf_counter()
    res = ja.sweep(
        scen.model, scen.initial_state, scen.wind, out=out, progress=False, **scen.sweep_kwargs()
    )
    elapsed = time.perf_counter() - t
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(dict(n=int(n), seconds=elapsed, peak_mb=peak_mb, ok=int(res.success.sum()))))


def memory(s: Settings, model_type: str, ns) -> list:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in ns:
            cmd = [
                sys.executable,
                __file__,
                "--child",
                model_type,
                str(n),
                str(Path(tmp) / f"m{n}.nc"),
                "--chunk-size",
                str(s.chunk_size),
                "--devices",
                str(s.devices),
            ]
            proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return rows


def report_throughput(r: dict) -> None:
    worst = max(v for v in (r["overhead"], r["overhead_chunked"]) if v is not None)
    verdict = "PASS" if worst < 0.10 else "FAIL"
    if r["raw_s"] is None:
        one_shot, vs_raw = f"raw one-shot vmap skipped (N > {ONE_SHOT_MAX})", ""
    else:
        one_shot = (
            f"raw vmap {r['raw_per_s']:6.0f} flights/s ({r['raw_s']:.1f} s; "
            f"compile {r['compile_raw_s']:.1f} s)"
        )
        vs_raw = f"overhead vs raw {100 * r['overhead']:+.1f} %, "
    print(
        f"{r['model']:>10s} N={r['n']:>7d}: {one_shot}; raw vmap in chunks "
        f"of {r['chunk']} {r['chunked_per_s']:6.0f}/s ({r['chunked_s']:.1f} s); sweep "
        f"{r['sweep_per_s']:6.0f}/s ({r['sweep_s']:.1f} s; compile "
        f"{r['compile_sweep_s']:.1f} s, file {r['file_mb']:.1f} MB)\n"
        f"{'':>10s} {vs_raw}vs raw in chunks "
        f"{100 * r['overhead_chunked']:+.1f} % ({verdict}: < 10 %); succeeded "
        f"{r['ok_sweep']}/{r['n']}; |Δ final north| vs raw in chunks ≤ "
        f"{r['max_final_north_diff_m']:.1e} m"
    )
    runs = ", ".join(f"{k} " + " ".join(f"{t:.2f}" for t in v) for k, v in r["runs_s"].items())
    print(f"{'':>10s} best of {r['repeat']} interleaved runs each (s): {runs}", flush=True)


def main(argv=None) -> None:
    s = parse_args(argv)
    h.configure_jax(s.devices)
    if s.child:
        return child(s)
    print(
        f"jax {jax.__version__}, {len(jax.devices())} host devices, chunk size "
        f"{s.chunk_size}; {h.uptime()}"
    )
    if s.memory:
        ns = [400, 4000] if s.quick else [10_000, 100_000]
        for model_type in s.models:
            rows = memory(s, model_type, ns)
            for r in rows:
                print(
                    f"{model_type:>10s} N={r['n']:>7d}: peak RSS {r['peak_mb']:7.0f} MB, "
                    f"{r['seconds']:.1f} s, {r['ok']} succeeded"
                )
            growth = rows[-1]["peak_mb"] / rows[0]["peak_mb"]
            print(
                f"{model_type:>10s} peak memory ×{growth:.2f} for ×{ns[-1] // ns[0]} samples "
                f"({'PASS' if growth < 1.5 else 'FAIL'}: bounded by the chunk size)"
            )
    else:
        for model_type in s.models:
            for n in [400] if s.quick else s.n:
                report_throughput(throughput(s, model_type, n, min(s.chunk_size, n)))
    print(h.uptime())


if __name__ == "__main__":
    main()
