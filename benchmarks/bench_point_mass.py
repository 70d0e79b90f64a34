#!/usr/bin/env python
"""Benchmark: many 60 s point-mass flights through random wind fields, jaxaero vs SciPy.

``PointMassQuaternion(aerobatic())`` flies ``jaxaero.controls.half_cuban_eight()``
entered level at 90 m/s and 1 000 m (flat Earth). The Half-Cuban Eight's
schedule ends at t = 15.95 s; a ``Schedule`` holds its last values, so the
flight goes on in (phugoid-perturbed) level flight at alpha = 0.038 rad, full
throttle, until t = 60 s. For N wind fields the N flights are ONE ``jax.vmap``
of a jitted ``jaxaero.simulate`` (``throw=False``, ``jaxaero.UnrolledTsit5`` -- diffrax's
Tsit5 with its stages written out; ``--solver tsit5`` for ``diffrax.Tsit5`` itself, which
the diagnostics also time --, PID controller with the
schedule's breakpoints as step times (``step_ts``, simulate's default), rtol = atol =
1e-6 by default, saving only t = 0 and t = 60 s).

Wind families (random parameters per field, built by ``jax.vmap`` over a
function of the parameters):

- ``shear+gust``: ``LinearShear`` (wind at 1 000 m of 0-15 m/s from a random
  direction, horizontal gradient ~ N(0, 0.01 /s) per component) plus a
  ``TravellingGust`` (1-cos slab, 60-300 m long, normal horizontal in a random
  direction, amplitude ~ N(0, 3) m/s horizontal and N(0, 4) m/s vertical,
  moving at 0-15 m/s);
- ``+turbulence``: the same plus von Karman ``FrozenTurbulence``
  (sigma 0.5-3 m/s, L = 300 m, kappa_range = (0.05, 20), i.e. wavelengths of
  6 km down to 94 m, advected with the mean wind; ``--modes`` modes).

For each family, dtype and N the script prints compile time
(``jit(...).lower(...).compile()``), run time (best of several runs), flights/s,
steps per flight, vector-field evaluations per second (6 per Tsit5 step, FSAL,
counted from each flight's own ``num_steps`` = accepted + rejected; the ~14
extra evaluations per flight at the start and after the 11 schedule
breakpoints are not counted), the rate of ``jit(vmap(vector_field))`` over N
states evaluated alone (the "ceiling") and the ratio. The baseline is the
same flights one by one with ``scipy.integrate.solve_ivp`` (RK45, same
tolerances) on jaxaero's own vector field, jitted per sample and called with
NumPy conversion (the faster of two passes over the K flights). The batched
solve and its ceiling are also timed ``--pairs`` more times, interleaved (one
solve, then a burst of vector-field calls), and the best of all runs of each is
used, so that both come from the same stretch of machine load.

float64 runs with ``jax_enable_x64`` (enabled here, at start); float32 runs
cast the model, schedule, initial state and wind fields to float32 explicitly
(the library never enables x64 itself) and check that the solve really runs
in float32.

By default the batch is sharded over ``--devices`` XLA host devices (one per
core: ``--xla_force_host_platform_device_count``), which is still one vmap of
one jitted simulate, placed with ``jax.shard_map`` so that each device runs its
own solver loop over its part of the batch (as in the 6-DoF benchmark). Under
plain ``jit(vmap)`` with sharded inputs the SPMD partitioner keeps one loop for
the whole batch: every iteration of diffrax's while loops (steps, saving,
jump-time search) then ends in a cross-device all-reduce of the loop condition,
and the devices wait for each other (and for the slowest lane of the whole
batch) at each one; the diagnostics measure that variant too. ``--devices 1``
gives one XLA device (XLA then uses its own intra-op threads). JAX's CPU
dispatch is made synchronous (``jax_cpu_enable_async_dispatch=False``;
``--async-dispatch`` keeps the default): that speeds up the scipy baseline's
one-small-call-per-evaluation path and changes nothing for the batched solves.

Diagnostics (full run, at the largest N, shear+gust, float64): the cost of
saving 61 points, of not passing the schedule's breakpoints as step times, of passing
them as jump times instead (``jump_ts``: the first stage re-evaluated after each), of
one XLA device, of rtol = 1e-4 and 1e-8 (with the error against a 1e-10
reference), fixed steps (cost per step), ``lax.map`` over cache-sized vmapped
chunks; a split of the run time into vector field and solver; and a
``jax.profiler`` trace summed by source line (which library line each XLA op
comes from).

Usage::

    python benchmarks/bench_point_mass.py              # full set (several minutes)
    python benchmarks/bench_point_mass.py --quick      # smoke version, < 1 min
    python benchmarks/bench_point_mass.py --sizes 1 100 --dtype float32 --modes 16 \\
        --scipy-n 5 --json /tmp/bench.json
"""

import argparse
import glob
import json
import math
import os
import platform
import re
import subprocess
import sys
import time


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="tiny smoke version (< 1 min)")
    p.add_argument(
        "--sizes",
        type=int,
        nargs="+",
        default=None,
        help="batch sizes N (default 1 100 1000 10000; quick: 32)",
    )
    p.add_argument("--dtype", choices=("float64", "float32", "both"), default="both")
    p.add_argument("--family", choices=("shear+gust", "+turbulence", "both"), default="both")
    p.add_argument(
        "--modes",
        type=int,
        default=None,
        help="Fourier modes of the turbulence (default 32; quick: 8)",
    )
    p.add_argument(
        "--scipy-n",
        type=int,
        default=None,
        help="flights flown one by one with scipy (default 20; quick: 2)",
    )
    p.add_argument(
        "--pairs",
        type=int,
        default=None,
        help="extra rounds of one solve then the ceiling's calls, interleaved, per row; the best "
        "of all runs of each is reported (default 4; quick: 0)",
    )
    p.add_argument(
        "--solver",
        choices=("unrolled", "tsit5"),
        default="unrolled",
        help="jaxaero.UnrolledTsit5 (default) or diffrax.Tsit5: the same method, stages written "
        "out or in diffrax's generic stage loop",
    )
    p.add_argument("--rtol", type=float, default=1e-6)
    p.add_argument("--atol", type=float, default=1e-6)
    p.add_argument(
        "--devices",
        type=int,
        default=None,
        help="XLA host devices to shard the batch over (default: one per core)",
    )
    p.add_argument(
        "--budget",
        type=float,
        default=None,
        help="seconds of repeated runs per configuration (default 12; quick: 1)",
    )
    p.add_argument(
        "--diagnostics",
        dest="diagnostics",
        action="store_true",
        default=None,
        help="where-the-time-goes variants at the largest N (default: on, off in quick)",
    )
    p.add_argument("--no-diagnostics", dest="diagnostics", action="store_false")
    p.add_argument(
        "--async-dispatch",
        action="store_true",
        help="keep JAX's asynchronous CPU dispatch (default: synchronous, which makes the "
        "per-call path of the scipy baseline faster; the batched solves are single calls)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH", default=None, help="write the results as JSON")
    a = p.parse_args(argv)
    if a.sizes is None:
        a.sizes = [32] if a.quick else [1, 100, 1000, 10000]
    if a.modes is None:
        a.modes = 8 if a.quick else 32
    if a.scipy_n is None:
        a.scipy_n = 2 if a.quick else 20
    if a.budget is None:
        a.budget = 1.0 if a.quick else 12.0
    if a.diagnostics is None:
        a.diagnostics = not a.quick
    if a.pairs is None:
        a.pairs = 0 if a.quick else 4
    if a.devices is None:
        a.devices = os.cpu_count() or 1
    return a


ARGS = parse_args()
# The host-device count must be set before jax is imported.
if ARGS.devices > 1 and "xla_force_host_platform_device_count" not in os.environ.get(
    "XLA_FLAGS", ""
):
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={ARGS.devices}"
    ).strip()

import diffrax  # noqa: E402
import equinox as eqx  # noqa: E402
import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
if not ARGS.async_dispatch:
    jax.config.update("jax_cpu_enable_async_dispatch", False)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
from jax.flatten_util import ravel_pytree  # noqa: E402
from jax.sharding import Mesh, NamedSharding, PartitionSpec  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import jaxaero as ja  # noqa: E402

T1 = 60.0  # s of flight
ENTRY_ALTITUDE = 1000.0  # m
ENTRY_SPEED = 90.0  # m/s
EVALS_PER_STEP = 6  # Tsit5: 7 stages, first same as last
SOLVERS = {"unrolled": lambda: ja.UnrolledTsit5(), "tsit5": lambda: diffrax.Tsit5()}
TURB_LENGTH = 300.0  # m
TURB_KAPPA = (0.05, 20.0)  # k L: wavelengths 2 pi L / kappa = 38 km ... 94 m
FAMILIES = ("shear+gust", "+turbulence")
DTYPES = {"float64": jnp.float64, "float32": jnp.float32}
TARGET = dict(
    family="shear+gust",
    dtype="float64",
    n=10000,
    traj_per_s=5000.0,
    ceiling_factor=2.0,
    scipy_factor=200.0,
)

MODEL = ja.PointMassQuaternion(ja.aircraft.aerobatic())
CONTROLS = ja.controls.half_cuban_eight()
Y0 = MODEL.initial_state(position_ned=(0.0, 0.0, -ENTRY_ALTITUDE), airspeed=ENTRY_SPEED)
TS = np.array([0.0, T1])  # save only what is needed: the start and the end


def log(*a):
    print(*a, flush=True)


def load_average():
    try:
        return os.getloadavg()
    except OSError:
        return (float("nan"),) * 3


def uptime_line():
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, timeout=5).stdout.strip()
    except Exception:  # noqa: BLE001
        return "load average: {:.2f}, {:.2f}, {:.2f}".format(*load_average())


# --- wind fields --------------------------------------------------------------------------------


def wind_parameters(n: int, seed: int) -> dict:
    """Random parameters of n wind fields (float64 NumPy arrays; raw PRNG key data)."""
    rng = np.random.default_rng(seed)
    heading = rng.uniform(0.0, 2 * np.pi, n)
    speed = rng.uniform(0.0, 15.0, n)
    zeros = np.zeros(n)
    gust_dir = rng.uniform(0.0, 2 * np.pi, n)
    keys = jax.random.key_data(jax.random.split(jax.random.key(seed), n))
    return dict(
        wind_at_reference=np.stack([speed * np.cos(heading), speed * np.sin(heading), zeros], -1),
        gradient=np.concatenate([rng.normal(0.0, 0.01, (n, 2)), np.zeros((n, 1))], -1),
        reference_altitude=np.full(n, ENTRY_ALTITUDE),
        gust_amplitude=np.concatenate(
            [rng.normal(0.0, 3.0, (n, 2)), rng.normal(0.0, 4.0, (n, 1))], -1
        ),
        gust_direction=np.stack([np.cos(gust_dir), np.sin(gust_dir), zeros], -1),
        gust_length=rng.uniform(60.0, 300.0, n),
        gust_speed=rng.uniform(0.0, 15.0, n),
        gust_start=rng.uniform(-3000.0, 500.0, n),
        turbulence_sigma=rng.uniform(0.5, 3.0, n),
        turbulence_length=np.full(n, TURB_LENGTH),
        turbulence_key=np.asarray(keys),
    )


def build_wind(p: dict, family: str, modes: int) -> ja.wind.AbstractWindField:
    """One wind field from one set of parameters (vmapped over to build a batch)."""
    wind = ja.wind.LinearShear(
        wind_at_reference=p["wind_at_reference"],
        gradient=p["gradient"],
        reference_altitude=p["reference_altitude"],
    ) + ja.wind.TravellingGust(
        amplitude=p["gust_amplitude"],
        direction=p["gust_direction"],
        length=p["gust_length"],
        speed=p["gust_speed"],
        start=p["gust_start"],
    )
    if family == "+turbulence":
        wind = wind + ja.wind.FrozenTurbulence(
            jax.random.wrap_key_data(p["turbulence_key"]),
            p["turbulence_sigma"],
            p["turbulence_length"],
            advection_ned=p["wind_at_reference"],
            num_modes=modes,
            kappa_range=TURB_KAPPA,
        )
    return wind


def build_winds(params: dict, family: str, modes: int):
    """The batch of fields, built in float64 (so that both dtypes fly the same realisations)."""
    p = {k: jnp.asarray(v) for k, v in params.items()}
    return jax.jit(jax.vmap(lambda q: build_wind(q, family, modes)))(p)


def cast_floats(tree, dtype):
    """Cast every floating array leaf of a pytree (model, schedule, state, field) to dtype."""

    def cast(x):
        if eqx.is_array(x) and jnp.issubdtype(x.dtype, jnp.floating):
            return x.astype(dtype)
        return x

    return jax.tree.map(cast, tree)


def take(tree, index):
    return jax.tree.map(lambda x: x[index], tree)


# --- sharding -----------------------------------------------------------------------------------

MESH = Mesh(np.array(jax.devices()), ("batch",)) if len(jax.devices()) > 1 else None


def shard(tree, n: int, enabled: bool = True):
    """Put a batched pytree on the host devices, split along the batch axis (when it divides)."""
    if not enabled or MESH is None or n % MESH.size != 0:
        return jax.device_put(tree, jax.devices()[0]), 1
    return jax.device_put(tree, NamedSharding(MESH, PartitionSpec("batch"))), MESH.size


# --- the batched solve and the vector field ---------------------------------------------------


def make_fly(
    model,
    y0,
    controls,
    *,
    rtol,
    atol,
    ts=TS,
    stepsize_controller=None,
    dt0=None,
    max_steps=16384,
    devices=1,
    solver=None,
):
    """``jit(vmap(simulate))`` over wind fields; with ``devices > 1`` inside ``shard_map`` over
    the host devices (one independent solver loop per device, no cross-device traffic)."""

    def one(wind):
        tr = ja.simulate(
            model,
            y0,
            t1=T1,
            wind=wind,
            controls=controls,
            ts=ts,
            rtol=rtol,
            atol=atol,
            throw=False,
            stepsize_controller=stepsize_controller,
            dt0=dt0,
            max_steps=max_steps,
            solver=SOLVERS[ARGS.solver]() if solver is None else solver,
        )
        return dict(
            final_position=tr.position_ned[-1],
            final_airspeed=tr.airspeed[-1],
            num_steps=tr.stats["num_steps"],
            success=tr.success,
        )

    if devices > 1:
        spec = PartitionSpec("batch")
        return jax.jit(
            jax.shard_map(jax.vmap(one), mesh=MESH, in_specs=spec, out_specs=spec, check_vma=False)
        )
    return jax.jit(jax.vmap(one))


def make_fly_chunked(model, y0, controls, *, chunk: int, devices: int, **kw):
    """The same flights as ``lax.map`` over chunks of ``chunk`` (a vmap inside), per device.

    The batch is reshaped to (devices, N/devices): the outer vmap runs over the sharded device
    axis, ``lax.map(..., batch_size=chunk)`` loops over cache-sized vmapped chunks within it.
    """
    inner = make_fly(model, y0, controls, **kw)  # jit(vmap(one)); jit inlines when nested

    def run(winds):
        split = jax.tree.map(lambda x: x.reshape(devices, -1, *x.shape[1:]), winds)
        out = jax.vmap(
            lambda w: jax.lax.map(
                lambda c: inner(c), jax.tree.map(lambda x: x.reshape(-1, chunk, *x.shape[1:]), w)
            )
        )(split)
        return jax.tree.map(lambda x: x.reshape(-1, *x.shape[3:]), out)

    return jax.jit(run)


def make_vf(model, controls):
    return jax.jit(jax.vmap(lambda t, y, w: model.vector_field(t, y, w, controls)))


def make_vf_loop(model, controls, reps: int):
    """``reps`` dependent batched evaluations inside one program: no dispatch per evaluation."""
    vf = jax.vmap(lambda t, y, w: model.vector_field(t, y, w, controls))

    def run(t, y, w):
        def body(i, y):
            dy = vf(t, y, w)
            return jax.tree.map(lambda a, b: a + 1e-9 * b, y, dy)

        return jax.lax.fori_loop(0, reps, body, y)

    return jax.jit(run)


def sample_states(n: int, seed: int):
    """n representative states and times (along the maneuver's envelope), float64."""
    rng = np.random.default_rng(seed + 1)
    t = rng.uniform(0.0, T1, n)
    pos = np.stack(
        [rng.uniform(-4000, 400, n), rng.uniform(-300, 300, n), -rng.uniform(800, 1400, n)], -1
    )
    speed = rng.uniform(45.0, 100.0, n)
    course, incl, bank = (
        rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-1.4, 1.4, n),
        rng.uniform(-np.pi, np.pi, n),
    )
    states = jax.vmap(
        lambda r, v, c, g, m: MODEL.initial_state(
            position_ned=r, airspeed=v, course=c, inclination=g, bank=m
        )
    )(pos, speed, course, incl, bank)
    return jnp.asarray(t), states


def block(x):
    return jax.block_until_ready(x)


def compile_timed(jitted, *args):
    """Trace + lower + compile, timed (the compiled program is then called directly)."""
    t0 = time.perf_counter()
    compiled = jitted.lower(*args).compile()
    return compiled, time.perf_counter() - t0


def best_of(fn, *args, budget: float, min_runs: int = 2, max_runs: int = 7):
    """Best wall time of repeated calls (the first call included), and the last output."""
    times, start = [], time.perf_counter()
    while True:
        t0 = time.perf_counter()
        out = block(fn(*args))
        times.append(time.perf_counter() - t0)
        if len(times) >= max_runs or (
            len(times) >= min_runs and time.perf_counter() - start > budget
        ):
            break
    return min(times), len(times), out


def best_of_fast(fn, *args, budget: float = 0.5, max_runs: int = 200):
    block(fn(*args))
    return best_of(fn, *args, budget=budget, min_runs=5, max_runs=max_runs)[0]


def float64_census(fn, *args, n: int) -> dict:
    """Where float64 appears in a (float32) program's jaxpr: equation count, largest array."""
    count, largest = 0, ()

    def walk(jaxpr):
        nonlocal count, largest
        for eqn in jaxpr.eqns:
            for v in eqn.outvars:
                aval = getattr(v, "aval", None)
                if getattr(aval, "dtype", None) == jnp.float64:
                    count += 1
                    if int(np.prod(aval.shape)) > int(np.prod(largest)):
                        largest = tuple(aval.shape)
            for param in eqn.params.values():
                for sub in param if isinstance(param, (tuple, list)) else (param,):
                    if hasattr(sub, "eqns"):
                        walk(sub)
                    elif hasattr(sub, "jaxpr") and hasattr(sub.jaxpr, "eqns"):
                        walk(sub.jaxpr)

    walk(jax.make_jaxpr(fn)(*args).jaxpr)
    return dict(
        equations=count,
        largest_shape=list(largest),
        state_math_in_float32=int(np.prod(largest)) <= n,
    )


# --- scipy baseline ------------------------------------------------------------------------------


def scipy_flights(winds_k, k: int, rtol: float, atol: float, method: str = "RK45"):
    """Fly k fields one by one with solve_ivp on jaxaero's vector field (float64)."""
    y_flat0, unravel_y = ravel_pytree(Y0)
    _, unravel_w = ravel_pytree(take(winds_k, 0))
    w_flats = [np.asarray(ravel_pytree(take(winds_k, i))[0]) for i in range(k)]  # not timed

    @jax.jit
    def f(t, y_flat, w_flat):
        dy = MODEL.vector_field(t, unravel_y(y_flat), unravel_w(w_flat), CONTROLS)
        return ravel_pytree(dy)[0]

    def rhs(t, y, w):
        return np.asarray(f(t, y, w))

    y0 = np.asarray(y_flat0)
    # Warm up with the argument types solve_ivp passes (t is a NumPy float64: a Python float
    # would be weakly typed and compile a second version inside the timed loop).
    rhs(np.float64(0.0), y0, w_flats[0])
    solve_ivp(rhs, (0.0, T1), y0, method=method, rtol=rtol, atol=atol, args=(w_flats[0],))
    unravel_y(jnp.asarray(y0))
    t_call = best_of_fast(rhs, np.float64(1.0), y0, w_flats[0], budget=0.3)
    # The k flights twice, the faster pass timed: the baseline gets the same best-of
    # treatment as the batched solve (a slow pass would flatter the ratio).
    elapsed = math.inf
    for _ in range(2):
        finals, nfev, ok = [], 0, 0
        t0 = time.perf_counter()
        for i in range(k):
            sol = solve_ivp(
                rhs, (0.0, T1), y0, method=method, rtol=rtol, atol=atol, args=(w_flats[i],)
            )
            finals.append(np.asarray(unravel_y(jnp.asarray(sol.y[:, -1])).position))
            nfev += sol.nfev
            ok += int(sol.success)
        elapsed = min(elapsed, time.perf_counter() - t0)
    return dict(
        seconds_per_flight=elapsed / k,
        traj_per_s=k / elapsed,
        nfev_per_flight=nfev / k,
        succeeded=ok,
        flown=k,
        call_us=t_call * 1e6,
        final_position=np.stack(finals),
    )


# --- one configuration ---------------------------------------------------------------------------


COMPILED = {}  # (family, dtype, N, label) -> (compiled program, its input), for the profile


def run_config(
    family,
    dtype_name,
    n,
    winds64_all,
    *,
    fly_kwargs=None,
    sharded=True,
    label=None,
    chunk=None,
    shard_map=True,
):
    dtype = DTYPES[dtype_name]
    model, controls, y0 = (cast_floats(x, dtype) for x in (MODEL, CONTROLS, Y0))
    winds = cast_floats(take(winds64_all, slice(0, n)), dtype)
    winds, devices = shard(winds, n, sharded)
    kw = dict(rtol=ARGS.rtol, atol=ARGS.atol)
    kw.update(fly_kwargs or {})
    if chunk is None:
        fly = make_fly(model, y0, controls, devices=devices if shard_map else 1, **kw)
    else:
        fly = make_fly_chunked(model, y0, controls, chunk=chunk, devices=devices, **kw)
    compiled, t_compile = compile_timed(fly, winds)
    COMPILED[(family, dtype_name, n, label)] = (compiled, winds)
    t_run, runs, out = best_of(compiled, winds, budget=ARGS.budget)
    pos = np.asarray(out["final_position"])
    steps = np.asarray(out["num_steps"])
    ok = np.asarray(out["success"])
    row = dict(
        label=label,
        family=family,
        dtype=dtype_name,
        n=n,
        devices=devices,
        output_dtype=str(out["final_position"].dtype),
        succeeded=int(ok.sum()),
        compile_s=t_compile,
        run_s=t_run,
        runs=runs,
        traj_per_s=n / t_run,
        steps_mean=float(steps.mean()),
        steps_max=int(steps.max()),
        evals_per_s=n * steps.mean() * EVALS_PER_STEP / t_run,
        load=load_average()[0],
    )
    return row, pos


def ceiling(family, dtype_name, n, winds64_all, states64, sharded=True, solve=None, pairs=0):
    """The batched vector field's rate alone; with ``solve = (compiled, winds)``, ``pairs``
    more rounds of one solve then a burst of vector-field calls, interleaved, so that the
    best solve and the best ceiling come from the same stretch of machine load."""
    dtype = DTYPES[dtype_name]
    model, controls = cast_floats(MODEL, dtype), cast_floats(CONTROLS, dtype)
    t, y = cast_floats(take(states64, slice(0, n)), dtype)
    w = cast_floats(take(winds64_all, slice(0, n)), dtype)
    # The fields as simulate integrates them (wind.prepared(): turbulence wave vectors formed
    # once per flight), so that the ceiling is the vector field the solver really evaluates.
    w = jax.jit(jax.vmap(lambda f: f.prepared()))(w)
    (t, y, w), _ = shard((t, y, w), n, sharded)
    vf = make_vf(model, controls)
    dy = block(vf(t, y, w))
    assert dy.position.dtype == dtype, dy.position.dtype
    t_call = best_of_fast(vf, t, y, w)
    t_solve = math.inf
    for _ in range(pairs if solve is not None else 0):
        start = time.perf_counter()
        block(solve[0](solve[1]))
        t_solve = min(t_solve, time.perf_counter() - start)
        t_call = min(t_call, best_of_fast(vf, t, y, w))
    reps = int(np.clip(0.05 / t_call, 8, 256))
    loop = make_vf_loop(model, controls, reps)
    t_loop = best_of_fast(loop, t, y, w, budget=0.5, max_runs=20)
    return dict(
        ceiling_evals_per_s=n / t_call,
        ceiling_loop_evals_per_s=n * reps / t_loop,
        vf_ns_per_eval=t_call / n * 1e9,
        paired_run_s=t_solve if math.isfinite(t_solve) else None,
    )


# --- profile: where the time goes, by source line -------------------------------------------


def _hlo_sources(hlo_text: str):
    """Instruction name -> stack frame, and the frame tables, from an HLO module's text."""
    section, files, funcs, locs, frames = None, {}, {}, {}, {}
    for raw in hlo_text.splitlines():
        line = raw.strip()
        if line in ("FileNames", "FunctionNames", "FileLocations", "StackFrames"):
            section = line
            continue
        if section in ("FileNames", "FunctionNames"):
            m = re.match(r'(\d+) "(.*)"$', line)
            if m:
                (files if section == "FileNames" else funcs)[int(m[1])] = m[2]
        elif section == "FileLocations":
            m = re.match(r"(\d+) \{file_name_id=(\d+) function_name_id=(\d+) line=(\d+)", line)
            if m:
                locs[int(m[1])] = (files.get(int(m[2]), "?"), funcs.get(int(m[3]), "?"), int(m[4]))
        elif section == "StackFrames":
            m = re.match(r"(\d+) \{file_location_id=(\d+) parent_frame_id=(\d+)", line)
            if m:
                frames[int(m[1])] = (int(m[2]), int(m[3]))
    ops = {
        m[1]: int(m[2]) for m in re.finditer(r"%([\w.\-]+) = [^\n]*?stack_frame_id=(\d+)", hlo_text)
    }
    return ops, frames, locs


def _frame_chain(frame_id, frames, locs):
    """Source locations of a stack frame, innermost first (parent ids are 1-based, 0 = none)."""
    chain, seen = [], set()
    while frame_id in frames and frame_id not in seen:
        seen.add(frame_id)
        loc, parent = frames[frame_id]
        chain.append(locs.get(loc, ("?", "?", 0)))
        frame_id = parent - 1
    return chain


def _short(loc) -> str:
    path, func, line = loc
    if "/jaxaero/" in path:
        path = "jaxaero/" + path.split("/jaxaero/", 1)[1]
    elif "site-packages/" in path:
        path = path.split("site-packages/", 1)[1]
    return f"{path}:{line} ({func.split('.')[-1]})"


def _classify(chain):
    """(category, innermost relevant source line) of an op's stack."""
    short = _short
    mine = [loc for loc in chain if "/jaxaero/" in loc[0]]
    if any("vector_field" in loc[1] for loc in mine):
        return "vector field (jaxaero)", short(mine[0])
    if any(loc[1].endswith("outputs") for loc in mine):
        return "outputs (jaxaero)", short(mine[0])
    for lib in ("diffrax", "equinox", "optimistix", "lineax"):
        inner = [loc for loc in chain if f"/{lib}/" in loc[0]]
        if inner:
            return f"{lib} (solver machinery)", short(inner[0])
    if mine:
        return "other jaxaero", short(mine[0])
    return "no source (XLA-inserted copies)", "-"


def profile_breakdown(compiled, *args, top: int = 14) -> dict:
    """Run once under jax.profiler; sum XLA op times by category and by source line."""
    import collections
    import shutil
    import tempfile

    tmp = tempfile.mkdtemp(prefix="jaxaero_profile_")
    try:
        with jax.profiler.trace(tmp):
            block(compiled(*args))
        (pb,) = glob.glob(os.path.join(tmp, "**", "*.xplane.pb"), recursive=True)[:1]
        data = jax.profiler.ProfileData.from_file(pb)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    op_ns = collections.Counter()
    for plane in data.planes:
        for line in plane.lines:
            if line.name == "python":
                continue
            for ev in line.events:
                name = ev.name
                if (
                    "Thunk" in name
                    or name.startswith(("while", "conditional", "call"))
                    or " " in name
                ):
                    continue  # containers (their bodies are counted op by op) and runtime events
                op_ns[name] += ev.duration_ns
    ops, frames, locs = _hlo_sources(compiled.as_text())
    by_cat, by_src = collections.Counter(), collections.Counter()
    for name, ns in op_ns.items():
        chain = _frame_chain(ops[name], frames, locs) if name in ops else []
        cat, src = _classify(chain)
        if name.startswith(("all-reduce", "all-gather", "Rendezvous", "collective")):
            cat = "cross-device sync (all-reduce, incl. waiting)"
        by_cat[cat] += ns
        by_src[(cat, src, name.rstrip("0123456789.").rstrip("."))] += ns
    total = sum(op_ns.values()) or 1
    return dict(
        total_op_s=total / 1e9,
        categories=[(c, ns / total) for c, ns in by_cat.most_common()],
        top=[(c, s, op, ns / total) for (c, s, op), ns in by_src.most_common(top)],
    )


# --- main ---------------------------------------------------------------------------------


def fmt_rate(x):
    return f"{x / 1e6:7.2f}" if x >= 1e4 else f"{x / 1e6:7.4f}"


def print_table(rows):
    head = (
        f"{'family':<12} {'dtype':<7} {'N':>6} {'dev':>3} {'ok/N':>11} {'compile':>8} "
        f"{'run s':>8} {'traj/s':>9} {'steps':>11} {'Mev/s':>7} {'ceil':>7} {'ratio':>6} "
        f"{'ceil*':>7} {'ratio*':>6} {'vf%':>5} {'x scipy':>8} {'f32 dx m':>9}"
    )
    log(head)
    log("-" * len(head))
    for r in rows:
        dx = (
            f"{r['f32_vs_f64_max_m']:9.3f}" if r.get("f32_vs_f64_max_m") is not None else f"{'':>9}"
        )
        log(
            f"{r['family']:<12} {r['dtype']:<7} {r['n']:>6} {r['devices']:>3} "
            f"{str(r['succeeded']) + '/' + str(r['n']):>11} {r['compile_s']:8.2f} "
            f"{r['run_s']:8.4f} "
            f"{r['traj_per_s']:9.1f} {r['steps_mean']:6.1f}/{r['steps_max']:<4} "
            f"{fmt_rate(r['evals_per_s'])} {fmt_rate(r['ceiling_evals_per_s'])} "
            f"{r['ratio_to_ceiling']:6.2f} {fmt_rate(r['ceiling_loop_evals_per_s'])} "
            f"{r['ratio_to_ceiling_loop']:6.2f} "
            f"{100 * r['vf_share']:5.0f} {r['speedup_vs_scipy']:8.1f} {dx}"
        )


def main():
    args = ARGS
    t_start = time.perf_counter()
    families = FAMILIES if args.family == "both" else (args.family,)
    dtypes = ("float64", "float32") if args.dtype == "both" else (args.dtype,)
    sizes = sorted(set(args.sizes))
    n_all = max(max(sizes), args.scipy_n)
    log(
        f"jaxaero benchmark: PointMassQuaternion(aerobatic()), Half-Cuban Eight then level flight, "
        f"{T1:.0f} s; {type(SOLVERS[args.solver]()).__name__} rtol={args.rtol:g} "
        f"atol={args.atol:g}; saved ts={TS.tolist()}"
    )
    log(
        f"jax {jax.__version__}, diffrax {diffrax.__version__}, scipy {scipy.__version__}, "
        f"python {platform.python_version()}; {os.cpu_count()} cores; devices: "
        f"{len(jax.devices())} x {jax.devices()[0].platform}; "
        f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}"
    )
    log(
        f"turbulence: von Karman, {args.modes} modes, L={TURB_LENGTH:g} m, "
        f"kappa_range={TURB_KAPPA}; "
        f"sizes {sizes}; dtypes {list(dtypes)}; families {list(families)}"
    )
    log(f"load at start: {uptime_line()}")

    params = wind_parameters(n_all, args.seed)
    t_states = sample_states(max(sizes), args.seed)
    results = dict(rows=[], scipy={}, accuracy={}, diagnostics=[], float32_check={}, profile={})
    finals, references = {}, {}
    k = args.scipy_n

    for family in families:
        winds64 = build_winds(params, family, args.modes)
        for dtype_name in dtypes:
            for n in sizes:
                row, pos = run_config(family, dtype_name, n, winds64)
                solve = COMPILED[(family, dtype_name, n, None)]
                row.update(ceiling(family, dtype_name, n, winds64, t_states, solve=solve,
                                   pairs=args.pairs))  # fmt: skip
                if row["paired_run_s"] is not None and row["paired_run_s"] < row["run_s"]:
                    # The best solve of all runs, as for the ceiling (best of all its calls).
                    scale = row["run_s"] / row["paired_run_s"]
                    row["run_s"] = row["paired_run_s"]
                    row["traj_per_s"] *= scale
                    row["evals_per_s"] *= scale
                finals[(family, dtype_name, n)] = pos
                log(
                    f"  {family:<12} {dtype_name} N={n:<6} {row['traj_per_s']:9.1f} traj/s  "
                    f"steps {row['steps_mean']:.1f}/{row['steps_max']}  ok {row['succeeded']}/{n}  "
                    f"compile {row['compile_s']:.1f} s  run {row['run_s']:.4f} s x{row['runs']}  "
                    f"load {row['load']:.2f}"
                )
                if dtype_name == "float32" and row["output_dtype"] != "float32":
                    raise RuntimeError(f"float32 run produced {row['output_dtype']} output")
                results["rows"].append(row)
            if dtype_name == "float32":
                model32, ctl32, y032 = (cast_floats(x, jnp.float32) for x in (MODEL, CONTROLS, Y0))
                w = cast_floats(take(winds64, slice(0, 4)), jnp.float32)
                fly = make_fly(model32, y032, ctl32, rtol=args.rtol, atol=args.atol)
                results["float32_check"][family] = float64_census(fly, w, n=4)

        # SciPy, one flight at a time, float64; and a tight-tolerance reference for accuracy
        # (skipped in --quick, to stay under a minute).
        winds_k = take(winds64, slice(0, k))
        sp = scipy_flights(winds_k, k, args.rtol, args.atol)
        acc = dict(reference=None if args.quick else "jaxaero float64 Tsit5 rtol=atol=1e-10", k=k)
        ref_pos = None
        if not args.quick:
            ref_fly = make_fly(MODEL, Y0, CONTROLS, rtol=1e-10, atol=1e-10, max_steps=200000)
            ref = block(ref_fly(winds_k))
            ref_pos = references[family] = np.asarray(ref["final_position"])
            n_check = min(2, k)  # an independent check of the reference itself
            dop = scipy_flights(take(winds_k, slice(0, n_check)), n_check, 1e-10, 1e-10, "DOP853")
            sp_err = np.linalg.norm(sp["final_position"] - ref_pos, axis=-1)
            acc.update(
                reference_steps_mean=float(np.asarray(ref["num_steps"]).mean()),
                reference_vs_scipy_dop853_1e10_max_m=float(
                    np.abs(dop["final_position"] - ref_pos[:n_check]).max()
                ),
                scipy_rk45_vs_reference_max_m=float(sp_err.max()),
                scipy_rk45_vs_reference_median_m=float(np.median(sp_err)),
            )
        for dtype_name in dtypes:
            big = [n for n in sizes if n >= k]
            if big:
                jpos = finals[(family, dtype_name, max(big))][:k]
            else:  # fly the k fields in one batch
                _, jpos = run_config(family, dtype_name, k, winds64)
            if ref_pos is not None:
                err = np.linalg.norm(jpos.astype(np.float64) - ref_pos, axis=-1)
                acc[f"jaxaero_{dtype_name}_vs_reference_max_m"] = float(err.max())
                acc[f"jaxaero_{dtype_name}_vs_reference_median_m"] = float(np.median(err))
            acc[f"scipy_vs_jaxaero_{dtype_name}_max_m"] = float(
                np.abs(sp["final_position"] - jpos).max()
            )
        results["accuracy"][family] = acc
        sp_out = {kk: v for kk, v in sp.items() if kk != "final_position"}
        results["scipy"][family] = sp_out
        log(
            f"  scipy RK45 {family}: {sp['seconds_per_flight'] * 1e3:.1f} ms/flight "
            f"({sp['traj_per_s']:.1f} flights/s, {sp['nfev_per_flight']:.0f} evaluations, "
            f"{sp['call_us']:.1f} us per jitted call), {sp['succeeded']}/{k} succeeded"
        )

    # Derived columns.
    for r in results["rows"]:
        r["ratio_to_ceiling"] = r["evals_per_s"] / r["ceiling_evals_per_s"]
        r["ratio_to_ceiling_loop"] = r["evals_per_s"] / r["ceiling_loop_evals_per_s"]
        best_ceiling = max(r["ceiling_evals_per_s"], r["ceiling_loop_evals_per_s"])
        r["vf_share"] = (r["n"] * r["steps_max"] * EVALS_PER_STEP / best_ceiling) / r["run_s"]
        r["speedup_vs_scipy"] = r["traj_per_s"] / results["scipy"][r["family"]]["traj_per_s"]
        if r["dtype"] == "float32" and (r["family"], "float64", r["n"]) in finals:
            d = (
                finals[(r["family"], "float32", r["n"])].astype(np.float64)
                - finals[(r["family"], "float64", r["n"])]
            )
            r["f32_vs_f64_max_m"] = float(np.abs(d).max())
    load_main = load_average()

    # Diagnostics: where the time goes, and what the benchmark's own setup choices cost.
    if args.diagnostics and "shear+gust" in families and "float64" in dtypes:
        n = max(sizes)
        winds64 = build_winds(params, "shear+gust", args.modes)
        main = next(
            r
            for r in results["rows"]
            if r["family"] == "shear+gust" and r["dtype"] == "float64" and r["n"] == n
        )
        ref_pos = references.get("shear+gust") if k <= n else None
        pid_nojump = diffrax.PIDController(rtol=args.rtol, atol=args.atol)
        fixed_dt = T1 / main["steps_max"]
        variants = [
            ("ts = 61 points (1 Hz) instead of 2", dict(ts=np.linspace(0.0, T1, 61)), True, None),
            (
                "no step_ts (schedule breakpoints not given)",
                dict(stepsize_controller=pid_nojump),
                True,
                None,
            ),
            (
                "breakpoints as jump_ts (first stage re-evaluated after each)",
                dict(
                    stepsize_controller=diffrax.PIDController(
                        rtol=args.rtol, atol=args.atol, jump_ts=np.asarray(CONTROLS.times)
                    )
                ),
                True,
                None,
            ),
            (
                "the other solver: "
                + ("diffrax.Tsit5 (stage loop)" if ARGS.solver == "unrolled" else "UnrolledTsit5"),
                dict(solver=SOLVERS["tsit5" if ARGS.solver == "unrolled" else "unrolled"]()),
                True,
                None,
            ),
            ("one XLA device (batch not sharded)", {}, False, None),
            ("jit(vmap) SPMD-partitioned, no shard_map", {}, "spmd", None),
            ("rtol = atol = 1e-4", dict(rtol=1e-4, atol=1e-4), True, None),
            ("rtol = atol = 1e-8", dict(rtol=1e-8, atol=1e-8), True, None),
            (
                f"fixed step dt = 60 s/{main['steps_max']} (cost per step only)",
                dict(stepsize_controller=diffrax.ConstantStepSize(), dt0=fixed_dt),
                True,
                None,
            ),
        ]
        per_device = n // (MESH.size if MESH is not None and n % MESH.size == 0 else 1)
        for chunk in (1000, 250):
            if chunk < per_device and per_device % chunk == 0:
                variants.append(
                    (f"lax.map over vmapped chunks of {chunk} per device", {}, True, chunk)
                )
        log(f"\ndiagnostics at shear+gust, float64, N={n}:")
        for label, kw, sharded, chunk in variants:
            row, pos = run_config(
                "shear+gust",
                "float64",
                n,
                winds64,
                fly_kwargs=kw,
                sharded=bool(sharded),
                label=label,
                chunk=chunk,
                shard_map=sharded != "spmd",
            )
            if sharded:
                row.update(
                    {kk: main[kk] for kk in ("ceiling_evals_per_s", "ceiling_loop_evals_per_s")}
                )
            else:
                row.update(ceiling("shear+gust", "float64", n, winds64, t_states, sharded=False))
            if ref_pos is not None:
                err = np.linalg.norm(pos[:k] - ref_pos, axis=-1)
                row["error_vs_reference_max_m"] = float(err.max())
                row["error_vs_reference_median_m"] = float(np.median(err))
            results["diagnostics"].append(row)
            log(
                f"  {label:<52} {row['traj_per_s']:8.1f} traj/s  steps {row['steps_mean']:.1f}/"
                f"{row['steps_max']}  run {row['run_s']:.3f} s  dev {row['devices']}  "
                f"ok {row['succeeded']}/{n}  load {row['load']:.2f}"
            )
        if ref_pos is not None:
            err = np.linalg.norm(finals[("shear+gust", "float64", n)][:k] - ref_pos, axis=-1)
            main["error_vs_reference_max_m"] = float(err.max())
            main["error_vs_reference_median_m"] = float(np.median(err))

    # Profile: XLA op time by source line, for the table's float64 programs.
    if args.diagnostics:
        n_turb = max([n for n in sizes if n <= 1000] or [min(sizes)])
        for key in (
            ("shear+gust", "float64", max(sizes), None),
            ("shear+gust", "float64", max(sizes), "one XLA device (batch not sharded)"),
            ("+turbulence", "float64", n_turb, None),
        ):
            if key not in COMPILED:
                continue
            try:
                prof = profile_breakdown(*COMPILED[key])
            except Exception as err:  # noqa: BLE001 (the profiler is an extra, never fatal)
                log(f"  profile of {key} failed: {type(err).__name__}: {err}")
                continue
            name = f"{key[0]} float64 N={key[2]}" + (f", {key[3]}" if key[3] else "")
            results["profile"][name] = prof

    # ------------------------------------------------------------------ report
    rows = results["rows"]
    log("\n" + "=" * 100)
    log(
        f"RESULTS  ({T1:.0f} s Half-Cuban Eight + level flight; Tsit5 rtol={args.rtol:g} "
        f"atol={args.atol:g}; "
        f"turbulence {args.modes} modes)"
    )
    log(
        "  dev: XLA host devices the batch is sharded over; steps: mean/max per flight "
        "(accepted+rejected);"
    )
    log(
        f"  Mev/s: integrator vector-field evaluations/s = N*mean steps*{EVALS_PER_STEP}/run; "
        "ceil: "
        "jit(vmap(vector_field)) over N states alone, one call;"
    )
    log(
        "  ratio = Mev/s / ceil; ceil*: the same vector field called repeatedly inside one "
        "program (no "
        "dispatch per call), ratio* = Mev/s / ceil*;"
    )
    log(
        "  vf%: share of run time the vector field accounts for, N*max "
        f"steps*{EVALS_PER_STEP}/max(ceil, "
        "ceil*) (under vmap every lane steps until the slowest is done);"
    )
    log(
        "  x scipy: flights/s over scipy RK45 flights/s (one core, same family); f32 dx: max "
        "|final "
        "position f32 - f64| over the N flights."
    )
    print_table(rows)

    log(
        "\nSciPy baseline (solve_ivp RK45, float64, one flight at a time, jitted jaxaero vector "
        "field):"
    )
    for family, sp in results["scipy"].items():
        log(
            f"  {family:<12} {sp['seconds_per_flight'] * 1e3:7.1f} ms/flight = "
            f"{sp['traj_per_s']:6.1f} "
            f"flights/s; {sp['nfev_per_flight']:.0f} evaluations/flight; {sp['call_us']:.1f} us "
            "per "
            f"call; {sp['succeeded']}/{sp['flown']} succeeded (K = {sp['flown']}, extrapolated)"
        )

    log(
        f"\nAccuracy of the final position (m) over the K = {k} scipy fields; reference: jaxaero "
        "float64 "
        "Tsit5 at rtol = atol = 1e-10:"
    )
    for family, acc in results["accuracy"].items():
        parts = []
        for d in dtypes:
            parts.append(
                f"scipy RK45 vs jaxaero {d} (same tol): {acc[f'scipy_vs_jaxaero_{d}_max_m']:.3f} "
                "max"
            )
        if acc["reference"]:
            parts.append(
                "reference vs scipy DOP853 1e-10: "
                f"{acc['reference_vs_scipy_dop853_1e10_max_m']:.2e} max"
            )
            parts.append(
                f"vs reference: scipy RK45 max {acc['scipy_rk45_vs_reference_max_m']:.3f} / median "
                f"{acc['scipy_rk45_vs_reference_median_m']:.3f}"
            )
            for d in dtypes:
                parts.append(
                    f"vs reference: jaxaero {d} max {acc[f'jaxaero_{d}_vs_reference_max_m']:.3f} / "
                    f"median {acc[f'jaxaero_{d}_vs_reference_median_m']:.3f}"
                )
        else:
            parts.append("no tight-tolerance reference (--quick)")
        log(f"  {family:<12} " + ";\n               ".join(parts))
    for family, chk in results["float32_check"].items():
        log(
            f"  float32 program ({family}): output float32; float64 appears in {chk['equations']} "
            "jaxpr "
            f"equations, largest float64 value of shape {tuple(chk['largest_shape'])} (batch of "
            "4) -> "
            f"state arithmetic in float32: {chk['state_math_in_float32']}"
        )

    if results["diagnostics"]:
        log(
            f"\nDiagnostics (shear+gust, float64, N = {max(sizes)}; error vs reference over K = "
            f"{k} fields):"
        )
        main = next(
            r
            for r in rows
            if r["family"] == "shear+gust" and r["dtype"] == "float64" and r["n"] == max(sizes)
        )
        all_rows = [dict(main, label="as in the table (step_ts, ts = [0, 60])")] + results[
            "diagnostics"
        ]
        for r in all_rows:
            err = (
                f"{r['error_vs_reference_median_m']:8.4f} {r['error_vs_reference_max_m']:8.3f}"
                if "error_vs_reference_max_m" in r
                else ""
            )
            sp = results["scipy"]["shear+gust"]["traj_per_s"]
            log(
                f"  {r['label']:<52} dev {r['devices']} {r['traj_per_s']:8.1f} traj/s  steps "
                f"{r['steps_mean']:6.1f}/{r['steps_max']:<4} run {r['run_s']:7.3f} s  "
                f"ratio {r['evals_per_s'] / r['ceiling_evals_per_s']:5.2f}  x scipy "
                f"{r['traj_per_s'] / sp:6.1f}  err median/max m {err}"
            )
        n = main["n"]
        vf_rate = max(main["ceiling_evals_per_s"], main["ceiling_loop_evals_per_s"])
        t_useful = n * main["steps_mean"] * EVALS_PER_STEP / vf_rate
        t_lock = n * main["steps_max"] * EVALS_PER_STEP / vf_rate
        fixed = next(r for r in results["diagnostics"] if r["label"].startswith("fixed step"))
        per_iter = fixed["run_s"] / fixed["steps_max"]
        per_iter_vf = n * EVALS_PER_STEP / vf_rate
        log(
            f"  where the time goes (table row; vector field at {vf_rate / 1e6:.2f} M "
            "evaluations/s, the "
            f"faster of ceil and ceil*):"
        )
        log(
            f"    run {main['run_s']:.3f} s = vector field on useful steps "
            f"{t_useful:.3f} s + on lanes already done/waiting (lockstep to {main['steps_max']} "
            "steps) "
            f"{t_lock - t_useful:.3f} s + solver/controller/saving {main['run_s'] - t_lock:.3f} s"
        )
        log(
            f"    fixed-step Tsit5: {per_iter * 1e3:.2f} ms per step for N = {n}, of which "
            f"{EVALS_PER_STEP} "
            f"vector-field calls would take {per_iter_vf * 1e3:.2f} ms at the ceiling; adaptive: "
            f"{main['run_s'] / main['steps_max'] * 1e3:.2f} ms per (lockstep) step"
        )
        results["time_split"] = dict(
            run_s=main["run_s"],
            vf_useful_s=t_useful,
            vf_lockstep_extra_s=t_lock - t_useful,
            solver_overhead_s=main["run_s"] - t_lock,
            fixed_step_ms_per_step=per_iter * 1e3,
            vf_ms_per_step_at_ceiling=per_iter_vf * 1e3,
        )

    for name, prof in results["profile"].items():
        log(
            f"\nProfile ({name}, one run under jax.profiler): {prof['total_op_s']:.2f} s of XLA op "
            "time (summed over threads), by category:"
        )
        for cat, share in prof["categories"]:
            log(f"  {100 * share:5.1f} %  {cat}")
        log("  top source lines (innermost jaxaero line for the vector field, else the library's):")
        for cat, src, op, share in prof["top"]:
            log(f"  {100 * share:5.1f} %  {cat.split(' (')[0]:<14} {src:<62} {op}")

    # Targets.
    log("\nTargets (issue): shear+gust, float64, N = 10 000")
    tgt = [
        r
        for r in rows
        if r["family"] == TARGET["family"]
        and r["dtype"] == TARGET["dtype"]
        and r["n"] == TARGET["n"]
    ]
    results["targets"] = []
    cand = [("as in the table", tgt[0])] if tgt else []
    cand += [
        (r["label"], r)
        for r in results["diagnostics"]
        if r["label"].startswith("one XLA device") and r["n"] == TARGET["n"]
    ]
    if not cand:
        log(
            "  not measured (run with --sizes ... 10000 --dtype float64|both --family "
            "shear+gust|both)"
        )
    for name, r in cand:
        sp = results["scipy"][r["family"]]["traj_per_s"]
        checks = [
            (
                f">= {TARGET['traj_per_s']:.0f} flights/s",
                r["traj_per_s"] >= TARGET["traj_per_s"],
                f"{r['traj_per_s']:.0f} flights/s",
            ),
            (
                f"within {TARGET['ceiling_factor']:.0f}x of the vector-field ceiling",
                r["evals_per_s"] * TARGET["ceiling_factor"] >= r["ceiling_evals_per_s"],
                f"{r['ceiling_evals_per_s'] / r['evals_per_s']:.2f}x below "
                f"({r['evals_per_s'] / 1e6:.2f} vs "
                f"{r['ceiling_evals_per_s'] / 1e6:.2f} M evaluations/s)",
            ),
            (
                f">= {TARGET['scipy_factor']:.0f}x the scipy loop",
                r["traj_per_s"] / sp >= TARGET["scipy_factor"],
                f"{r['traj_per_s'] / sp:.0f}x ({sp:.1f} flights/s)",
            ),
        ]
        log(f"  [{name}, {r['devices']} device(s)]")
        for what, ok, measured in checks:
            log(f"    {'PASS' if ok else 'FAIL'}  {what:<42} measured {measured}")
            results["targets"].append(
                dict(variant=name, target=what, passed=bool(ok), measured=measured)
            )

    total = time.perf_counter() - t_start
    log(
        f"\nload during the main measurements (1/5/15 min): {load_main[0]:.2f} {load_main[1]:.2f} "
        f"{load_main[2]:.2f}; at end: {uptime_line()}; total {total:.0f} s"
    )
    if args.json:
        results["config"] = dict(
            vars(args),
            t1=T1,
            ts=TS.tolist(),
            turbulence_length=TURB_LENGTH,
            kappa_range=TURB_KAPPA,
            evals_per_step=EVALS_PER_STEP,
            jax=jax.__version__,
            diffrax=diffrax.__version__,
            scipy=scipy.__version__,
            devices=len(jax.devices()),
            xla_flags=os.environ.get("XLA_FLAGS", ""),
        )
        results["load"] = dict(main=list(load_main), end=uptime_line(), total_s=total)
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1, default=float)
        log(f"wrote {args.json}")


if __name__ == "__main__":
    sys.exit(main())
