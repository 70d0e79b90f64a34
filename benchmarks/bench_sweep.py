#!/usr/bin/env python
"""Benchmark: ``jaxaero.sweep`` against the raw ``vmap`` of ``simulate``; throughput and memory.

The scenario is the command line's built-in one (``jaxaero.scenario``): the
aerobatic aircraft flying a Half-Cuban Eight (15.95 s) from 1 000 m at 90 m/s
through the default wind distribution (steady wind, shear, a 1−cos gust and
32-mode von Kármán turbulence), flat Earth, Tsit5 at rtol = atol = 1e-6, 201
saved times, outcomes final position / minimum altitude / maximum load factor,
no sensitivities, no saved paths. Models: ``point_mass``
(``PointMassQuaternion``) and ``six_dof`` (``SixDofSequential`` with the
autopilot flying the same maneuver).

For each model and N the script prints:

- **raw**: one ``jax.jit(jax.vmap(fly))`` over all N samples (parameters drawn up
  front, inputs sharded over the devices), where ``fly`` builds the field,
  calls ``simulate`` and reduces to the same outcomes: the baseline, with no
  chunking, no host transfers and no file;
- **sweep**: ``jaxaero.sweep`` with ``chunk_size`` (default 2 000), writing
  the NetCDF result file (chunk files, then the gathered file);
- **raw in chunks**: the same raw function called on chunks of ``chunk_size``
  (inputs prepared beforehand, results left on the devices): it separates the
  sweep's own costs (drawing on the host, transfers, gathering, files) from the
  effect of the batch size on vmapped adaptive solves (a smaller batch wastes
  fewer lockstep steps, so chunks can be faster than one big vmap);
- flights per second of each (compilation excluded: each is compiled on a
  first call at the same shapes, then timed) and the sweep's overhead,
  ``t_sweep / t_raw − 1`` and ``t_sweep / t_raw_chunks − 1`` (target < 10 %).
  Each is timed ``--repeat`` times (default 2), interleaved, and the best run is
  compared (all runs are printed): single runs on this shared machine vary by ±20 %.

The one-shot raw vmap is skipped above N = 20 000: at N = 100 000 on two host
devices it aborts after 40 s in an XLA CPU collective ("Termination timeout for
all reduce RendezvousKey ..."; the while loop's stopping test is an all-reduce
across devices and one device's 50 000-lane step outlasts XLA's rendezvous
timeout) — one more reason to fly in chunks.

``--memory`` runs the sweep in fresh processes for N = 10 000 and 100 000
(same chunk size) and prints each one's peak resident memory
(``ru_maxrss``): bounded by the chunk size, it should not grow with N.

Usage::

    python benchmarks/bench_sweep.py                 # point mass, N = 10 000 and 100 000
    python benchmarks/bench_sweep.py --models point_mass six_dof --n 10000 100000
    python benchmarks/bench_sweep.py --memory        # peak memory, N = 10 000 vs 100 000
    python benchmarks/bench_sweep.py --quick         # smoke test, N = 400

The batch is sharded over ``--devices`` XLA host devices (default 2, one per core).
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["point_mass"])
    p.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000])
    p.add_argument("--chunk-size", type=int, default=2000)
    p.add_argument("--devices", type=int, default=2)
    p.add_argument(
        "--repeat",
        type=int,
        default=2,
        help="timed repetitions of each of raw, raw in chunks and sweep, interleaved; the best "
        "is reported (default 2: on a shared 2-core machine single runs vary by ±20 %%)",
    )
    p.add_argument("--memory", action="store_true", help="peak memory vs N (subprocesses)")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--child", nargs=3, metavar=("MODEL", "N", "OUT"), help=argparse.SUPPRESS)
    return p.parse_args()


ARGS = _args()
os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={ARGS.devices}")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

jax.config.update("jax_enable_x64", True)

import jaxaero as ja  # noqa: E402
from jaxaero import scenario  # noqa: E402


def build(model_type: str, n: int, chunk: int):
    scen = scenario.load(
        None,
        overrides={
            "model": {"type": model_type},
            "sweep": {"n": n, "chunk_size": chunk, "sensitivities": False, "save_paths": False},
        },
    )
    return scen


def raw_runner(scen):
    """The baseline: one jit(vmap) of simulate over all samples, sharded over the devices."""
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    kw = scen.sweep_kwargs()
    ts = jnp.asarray(kw["ts"])
    wind, model, controls = scen.wind, scen.model, scen.controls

    def fly(params, key):
        field = wind.field(params, key)
        tr = ja.simulate(model, scen.initial_state(field), t1=scen.t1, wind=field,
                         controls=controls, ts=ts, throw=False)  # fmt: skip
        return (tr.position_ned[-1], jnp.min(tr.altitude), jnp.max(tr.load_factor),
                tr.result._value)  # fmt: skip

    sharding = NamedSharding(Mesh(np.asarray(jax.devices()), ("s",)), PartitionSpec("s"))
    batched = jax.jit(jax.vmap(fly))

    def inputs(n, start=0):
        key = jax.random.PRNGKey(kw["key"])
        params = wind.sample_parameters(key, n, start)
        keys = wind.sample_keys(key, n, start)
        return jax.device_put((params, keys), sharding)

    return batched, inputs


ONE_SHOT_MAX = 20_000


def timed(fn):
    t = time.perf_counter()
    out = jax.block_until_ready(fn())
    return time.perf_counter() - t, out


def throughput(model_type: str, n: int, chunk: int):
    scen = build(model_type, n, chunk)
    batched, inputs = raw_runner(scen)
    one_shot = n <= ONE_SHOT_MAX
    if one_shot:
        x = inputs(n)
        t_compile_raw, _ = timed(lambda: batched.lower(*x).compile())
    else:
        t_compile_raw = t_raw = raw = ok_raw = None
    # The same raw function over chunks of the sweep's size (no host transfer, no file):
    # isolates the sweep's own overhead from the batch-size effect of vmapped adaptive steps.
    xc = [inputs(chunk, start) for start in range(0, n, chunk)]
    t_compile_chunk, _ = timed(lambda: batched(*xc[0]))

    kw = scen.sweep_kwargs()
    with tempfile.TemporaryDirectory() as tmp:
        # Compile the chunk function first (a sweep of one chunk at the same chunk size).
        t0 = time.perf_counter()
        ja.sweep(scen.model, scen.initial_state, scen.wind, out=Path(tmp) / "warm.nc",
                 progress=False, **{**kw, "n": min(chunk, n)})  # fmt: skip
        t_compile_sweep = time.perf_counter() - t0
        raws, chunkeds, sweeps = [], [], []
        for rep in range(max(1, ARGS.repeat)):
            if one_shot:
                t_raw, raw = timed(lambda: batched(*x))  # noqa: B023 (called at once)
                raws.append(t_raw)
            # One chunk at a time, as the sweep does: several in-flight programs with
            # cross-device collectives can starve each other of XLA:CPU threads.
            t_chunked, chunked = timed(
                lambda: [jax.block_until_ready(batched(*c)) for c in xc]  # noqa: B023
            )
            chunkeds.append(t_chunked)
            out = Path(tmp) / f"r{rep}.nc"
            t = time.perf_counter()
            res = ja.sweep(scen.model, scen.initial_state, scen.wind, out=out,
                           progress=False, **kw)  # fmt: skip
            sweeps.append(time.perf_counter() - t)
            if rep == 0:
                north = np.concatenate([np.asarray(c[0][:, 0]) for c in chunked])
                ok_sweep = int(res.success.sum())
                # The sweep's outcomes are the raw run's (same samples, same arithmetic up
                # to layout).
                diff = np.nanmax(np.abs(res.dataset["final_north"].values - north))
                size = out.stat().st_size
            res.dataset.close()
        if one_shot:
            t_raw = min(raws)
            ok_raw = int(np.sum(np.asarray(raw[3]) == 0))
        t_chunked, t_sweep = min(chunkeds), min(sweeps)
    return dict(
        model=model_type, n=n, chunk=chunk, devices=len(jax.devices()),
        compile_raw_s=t_compile_raw, compile_sweep_s=t_compile_sweep,
        raw_s=t_raw, sweep_s=t_sweep, raw_per_s=n / t_raw if t_raw else None,
        sweep_per_s=n / t_sweep, compile_chunk_s=t_compile_chunk,
        chunked_s=t_chunked, chunked_per_s=n / t_chunked,
        overhead=t_sweep / t_raw - 1.0 if t_raw else None,
        overhead_chunked=t_sweep / t_chunked - 1.0,
        ok_raw=ok_raw, ok_sweep=ok_sweep, repeat=max(1, ARGS.repeat),
        raw_runs_s=raws, chunked_runs_s=chunkeds, sweep_runs_s=sweeps,
        max_final_north_diff_m=float(diff), file_mb=size / 1e6,
    )  # fmt: skip


def child(model_type: str, n: int, out: str):
    scen = build(model_type, n, ARGS.chunk_size)
    t = time.perf_counter()
    res = ja.sweep(scen.model, scen.initial_state, scen.wind, out=out, progress=False,
                   **scen.sweep_kwargs())  # fmt: skip
    elapsed = time.perf_counter() - t
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(dict(n=n, seconds=elapsed, peak_mb=peak_mb, ok=int(res.success.sum()))))


def memory(model_type: str, ns):
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in ns:
            out = Path(tmp) / f"m{n}.nc"
            proc = subprocess.run(
                [sys.executable, __file__, "--child", model_type, str(n), str(out),
                 "--chunk-size", str(ARGS.chunk_size), "--devices", str(ARGS.devices)],
                capture_output=True, text=True, check=True,
            )  # fmt: skip
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return rows


def main():
    if ARGS.child:
        model_type, n, out = ARGS.child
        child(model_type, int(n), out)
        return
    print(f"jax {jax.__version__}, {len(jax.devices())} host devices, {os.cpu_count()} cores, "
          f"chunk size {ARGS.chunk_size}")  # fmt: skip
    ns = [400] if ARGS.quick else ARGS.n
    if ARGS.memory:
        ns = [400, 4000] if ARGS.quick else [10_000, 100_000]
        for model_type in ARGS.models:
            rows = memory(model_type, ns)
            for r in rows:
                print(f"{model_type:>10s} N={r['n']:>7d}: peak RSS {r['peak_mb']:7.0f} MB, "
                      f"{r['seconds']:.1f} s, {r['ok']} succeeded")  # fmt: skip
            growth = rows[-1]["peak_mb"] / rows[0]["peak_mb"]
            print(f"{model_type:>10s} peak memory ×{growth:.2f} for ×{ns[-1] // ns[0]} samples "
                  f"({'PASS' if growth < 1.5 else 'FAIL'}: bounded by the chunk size)")  # fmt: skip
        return
    for model_type in ARGS.models:
        for n in ns:
            r = throughput(model_type, n, min(ARGS.chunk_size, n))
            worst = max(v for v in (r["overhead"], r["overhead_chunked"]) if v is not None)
            verdict = "PASS" if worst < 0.10 else "FAIL"
            if r["raw_s"] is None:
                one_shot = f"raw one-shot vmap skipped (N > {ONE_SHOT_MAX}, see docstring)"
                vs_raw = ""
            else:
                one_shot = (f"raw vmap {r['raw_per_s']:6.0f} flights/s ({r['raw_s']:.1f} s; "
                            f"compile {r['compile_raw_s']:.1f} s)")  # fmt: skip
                vs_raw = f"overhead vs raw {100 * r['overhead']:+.1f} %, "
            print(
                f"{model_type:>10s} N={n:>7d}: {one_shot}; raw vmap in chunks "
                f"of {r['chunk']} {r['chunked_per_s']:6.0f}/s ({r['chunked_s']:.1f} s); sweep "
                f"{r['sweep_per_s']:6.0f}/s ({r['sweep_s']:.1f} s; compile "
                f"{r['compile_sweep_s']:.1f} s, file {r['file_mb']:.1f} MB)\n"
                f"{'':>10s} {vs_raw}vs raw in chunks "
                f"{100 * r['overhead_chunked']:+.1f} % ({verdict}: < 10 %); succeeded "
                f"{r['ok_sweep']}/{n}; |Δ final north| vs raw in chunks ≤ "
                f"{r['max_final_north_diff_m']:.1e} m"
            )
            runs = ", ".join(
                f"{label} " + " ".join(f"{t:.2f}" for t in r[key])
                for label, key in (("raw", "raw_runs_s"), ("chunks", "chunked_runs_s"),
                                   ("sweep", "sweep_runs_s"))
                if r[key]
            )  # fmt: skip
            print(f"{'':>10s} best of {r['repeat']} interleaved runs each (s): {runs}")


if __name__ == "__main__":
    main()
