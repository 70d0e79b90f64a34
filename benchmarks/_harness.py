"""What every benchmark here needs, written once: JAX set-up, dtype casting, the device mesh,
compile and best-of timing, interleaved A-vs-B rounds, and JSON output.

Nothing here creates an array at import, so ``configure_jax`` can still set the number of
XLA host devices after ``import _harness``.
"""

# ruff: noqa: E402
import os

# Before NumPy loads OpenBLAS: SixDofSequential calls jnp.linalg.solve on the 3x3 inertia at
# every evaluation, a LAPACK call into SciPy's OpenBLAS on CPU, whose threads spin against each
# other (and any other load) once a batch exceeds a few hundred flights (10-30x slower).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import collections
import json
import pathlib
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec


def configure_jax(devices: int | None = None, *, x64: bool = True, async_dispatch: bool = True):
    """XLA host devices (default: one per core), x64 and CPU dispatch; call before any array."""
    if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
        jax.config.update("jax_num_cpu_devices", devices or os.cpu_count() or 1)
    jax.config.update("jax_enable_x64", x64)
    jax.config.update("jax_cpu_enable_async_dispatch", async_dispatch)


def cast_floats(tree, dtype):
    """Every floating array leaf (NumPy or JAX) of a pytree as a JAX array of ``dtype``."""

    def cast(x):
        if isinstance(x, np.ndarray | jax.Array) and jnp.issubdtype(x.dtype, jnp.floating):
            return jnp.asarray(x, dtype)
        return x

    return jax.tree.map(cast, tree)


def take(tree, index):
    """``x[index]`` of every leaf (one sample, or a slice of the batch)."""
    return jax.tree.map(lambda x: x[index], tree)


def batch_mesh() -> Mesh:
    """All devices on one axis, ``"batch"``."""
    return Mesh(np.array(jax.devices()), ("batch",))


def shard_batch(tree, enabled: bool = True):
    """Split a batched pytree along its leading axis over the devices (when it divides);
    returns the placed tree and the number of devices it is on."""
    n, ndev = jax.tree.leaves(tree)[0].shape[0], len(jax.devices())
    if not enabled or ndev == 1 or n % ndev:
        return jax.device_put(tree, jax.devices()[0]), 1
    return jax.device_put(tree, NamedSharding(batch_mesh(), PartitionSpec("batch"))), ndev


def per_device(fn: Callable, *, replicated: int = 0, chunk: int = 0):
    """``jit(shard_map(vmap(fn)))``: each device runs its own loop over its share of the batch
    (the last argument; the first ``replicated`` go whole to every device). ``chunk > 0``:
    each device's share as ``lax.map(..., batch_size=chunk)`` over vmapped chunks."""
    if chunk:
        body = lambda *a: jax.lax.map(lambda b: fn(*a[:-1], b), a[-1], batch_size=chunk)
    else:
        body = jax.vmap(fn, in_axes=(None,) * replicated + (0,))
    spec = (PartitionSpec(),) * replicated + (PartitionSpec("batch"),)
    mapped = jax.shard_map(
        body, mesh=batch_mesh(), in_specs=spec, out_specs=PartitionSpec("batch"), check_vma=False
    )
    return jax.jit(mapped)


def compile_timed(jitted, *args):
    """``jitted.lower(*args).compile()``, and the seconds it took (trace + lower + compile)."""
    t0 = time.perf_counter()
    compiled = jitted.lower(*args).compile()
    return compiled, time.perf_counter() - t0


class Best(NamedTuple):
    seconds: float  # the fastest call
    runs: int  # calls timed
    out: Any  # the last call's output


def best_of(fn, *args, min_runs=1, max_runs=1, budget=0.0, warmup=False) -> Best:
    """Fastest of repeated ``block_until_ready(fn(*args))`` calls: at least ``min_runs``, then
    more while under ``budget`` seconds, at most ``max_runs``; ``warmup``: one untimed first."""
    if warmup:
        jax.block_until_ready(fn(*args))
    times, start = [], time.perf_counter()
    while True:
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
        if len(times) >= max_runs or (
            len(times) >= min_runs and time.perf_counter() - start > budget
        ):
            return Best(min(times), len(times), out)


def burst(fn, *args, budget=0.5, max_runs=200) -> float:
    """Best time of a fast call (warmed up; at least 5 calls, ``budget`` seconds)."""
    return best_of(fn, *args, min_runs=5, max_runs=max_runs, budget=budget, warmup=True).seconds


class Timed(NamedTuple):
    seconds: float
    value: Any


def interleaved(thunks: dict[str, Callable[[], Any]], rounds: int) -> dict[str, list[Timed]]:
    """Call each thunk in turn, ``rounds`` times (A, B, A, B, ...), so that drift of the
    machine's load hits every contender alike; each call is timed (blocked until ready)."""
    out = {name: [] for name in thunks}
    for _ in range(rounds):
        for name, thunk in thunks.items():
            t0 = time.perf_counter()
            value = jax.block_until_ready(thunk())
            out[name].append(Timed(time.perf_counter() - t0, value))
    return out


def uptime() -> str:
    """The ``uptime`` line (the load average), to print beside every figure."""
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "load average: {:.2f}, {:.2f}, {:.2f}".format(*os.getloadavg())


def machine() -> dict:
    """Versions, cores, devices and load, for the header and the JSON file."""
    return dict(
        python=platform.python_version(),
        jax=jax.__version__,
        cores=os.cpu_count(),
        devices=f"{len(jax.devices())} x {jax.devices()[0].platform}",
        xla_flags=os.environ.get("XLA_FLAGS", ""),
        uptime=uptime(),
    )


def write_json(path: str | None, results: dict, settings=None) -> None:
    """Write ``results`` (NumPy values as lists), the settings and the machine to ``path``."""
    if not path:
        return
    doc = dict(results, settings=settings._asdict() if settings else None, machine=machine())
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=1, default=lambda x: np.asarray(x).tolist())
    print(f"wrote {path}", flush=True)


def run_all(prefix: str, scripts: tuple, slow: tuple, doc: str) -> int:
    """The command line of ``bench_<prefix>.py``: run each ``bench_<prefix>_<name>.py`` in
    its own process (``--quick``: the smoke versions, without the ``slow`` ones)."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="smoke versions; skips " + ", ".join(slow))
    p.add_argument("--json-dir", type=pathlib.Path, help="one JSON file per script here")
    a = p.parse_args()
    for name in scripts:
        if a.quick and name in slow:
            continue
        script = pathlib.Path(__file__).parent / f"bench_{prefix}_{name}.py"
        cmd = [sys.executable, str(script)] + ["--quick"] * a.quick
        if a.json_dir:
            cmd += ["--json", str(a.json_dir / f"{prefix}_{name}.json")]
        print(f"\n$ python {' '.join(cmd[1:])}", flush=True)
        if subprocess.run(cmd).returncode:
            return 1
    return 0


def settings(ns: argparse.Namespace) -> tuple:
    """The parsed options as an immutable ``Settings`` NamedTuple, passed down explicitly."""
    return collections.namedtuple("Settings", vars(ns))(**vars(ns))


def main(parse_args, measure, report, configure=lambda s: configure_jax()) -> None:
    """A script's body: settings, JAX set-up, measure, report with the load, JSON."""
    s = parse_args()
    configure(s)
    res = measure(s)
    report(s, res)
    print(f"\n{uptime()}", flush=True)
    write_json(getattr(s, "json", None), res, s)


def defaults(a: argparse.Namespace, **values) -> argparse.Namespace:
    """Fill each option left at ``None``: ``name=(with --quick, without)``."""
    for name, (quick, full) in values.items():
        if hasattr(a, name) and getattr(a, name) is None:
            setattr(a, name, quick if getattr(a, "quick", False) else full)
    return a
