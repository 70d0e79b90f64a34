"""The point-mass flight the ``bench_point_mass_*`` scripts share: 60 s of
``PointMassQuaternion(aerobatic())`` (Half-Cuban Eight, then level flight) through random
wind fields, the batched solve, its vector field alone, and the SciPy baseline.

See README.md ("Point mass") for the flight, the wind families and the figures.
"""

import argparse
import math
import os
import time
from typing import NamedTuple

import _harness as h
import diffrax
import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree
from scipy.integrate import solve_ivp

import jaxaero as ja

T1 = 60.0  # s of flight
ENTRY_ALTITUDE = 1000.0  # m
ENTRY_SPEED = 90.0  # m/s
EVALS_PER_STEP = 6  # Tsit5: 7 stages, first same as last
TURB_LENGTH = 300.0  # m
TURB_KAPPA = (0.05, 20.0)  # k L: wavelengths 2 pi L / kappa = 6 km ... 94 m
FAMILIES = ("shear+gust", "+turbulence")
DTYPES = {"float64": jnp.float64, "float32": jnp.float32}
SOLVERS = {"unrolled": ja.UnrolledTsit5, "tsit5": diffrax.Tsit5}
TS = (0.0, T1)  # save only what is needed: the start and the end


def add_flight_args(p: argparse.ArgumentParser) -> None:
    """The options every point-mass script takes; unset ones are filled by ``defaults``."""
    p.add_argument("--sizes", type=int, nargs="+", help="batch sizes N")
    p.add_argument("--modes", type=int, help="Fourier modes of the turbulence (32; quick 8)")
    p.add_argument("--scipy-n", type=int, help="K, flights flown with scipy (20; quick 2)")
    p.add_argument("--solver", choices=tuple(SOLVERS), default="unrolled")
    p.add_argument("--rtol", type=float, default=1e-6)
    p.add_argument("--atol", type=float, default=1e-6)
    p.add_argument("--devices", type=int, default=None, help="XLA host devices (default: cores)")
    p.add_argument("--budget", type=float, help="seconds of repeats per solve (12; quick 1)")
    p.add_argument("--async-dispatch", action="store_true", help="keep async CPU dispatch")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH", default=None)


def defaults(a: argparse.Namespace, sizes: list) -> tuple:
    """The settings, options left unset filled as the original benchmark (``--quick``: smoke)."""
    a = h.defaults(a, sizes=([32], sizes), modes=(8, 32), scipy_n=(2, 20), budget=(1.0, 12.0),
                   pairs=(0, 4))  # fmt: skip
    return h.settings(a)


def configure(s) -> None:
    """JAX for the point-mass scripts: x64 on, synchronous CPU dispatch unless asked."""
    h.configure_jax(s.devices, async_dispatch=s.async_dispatch)


class Flight(NamedTuple):
    model: ja.PointMassQuaternion
    controls: ja.controls.Schedule
    y0: ja.PointMassState


def flight() -> Flight:
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    y0 = model.initial_state(position_n=(0.0, 0.0, -ENTRY_ALTITUDE), airspeed=ENTRY_SPEED)
    return Flight(model, ja.controls.half_cuban_eight(), y0)


def wind_parameters(n: int, seed: int) -> dict:
    """Random parameters of n wind fields (float64 NumPy arrays; raw PRNG key data)."""
    rng = np.random.default_rng(seed)
    heading, speed = rng.uniform(0.0, 2 * np.pi, n), rng.uniform(0.0, 15.0, n)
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
    """One field: shear + travelling gust (+ von Karman turbulence for ``+turbulence``)."""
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
            advection_n=p["wind_at_reference"],
            num_modes=modes,
            kappa_range=TURB_KAPPA,
        )
    return wind


def build_winds(n: int, seed: int, family: str, modes: int):
    """A batch of n fields, built in float64 (both dtypes fly the same realisations)."""
    p = {k: jnp.asarray(v) for k, v in wind_parameters(n, seed).items()}
    return jax.jit(jax.vmap(lambda q: build_wind(q, family, modes)))(p)


def make_fly(f: Flight, solver_name: str, *, rtol, atol, shard_map=True, chunk=0, **simulate_kw):
    """``jit(vmap(simulate))`` over wind fields; ``shard_map``: one solver loop per device
    (``_harness.per_device``), else one loop for the whole batch, partitioned by XLA;
    ``simulate_kw`` override the defaults (``solver=`` an instance)."""
    kw = dict(ts=np.array(TS), max_steps=16384, solver=SOLVERS[solver_name]())
    kw.update(simulate_kw)

    def one(wind):
        tr = ja.simulate(
            f.model,
            f.y0,
            t1=T1,
            wind=wind,
            controls=f.controls,
            rtol=rtol,
            atol=atol,
            throw=False,
            **kw,
        )
        return dict(
            final_position=tr.position_n[-1], num_steps=tr.stats["num_steps"], success=tr.success
        )

    if shard_map and len(jax.devices()) > 1:
        return h.per_device(one, chunk=chunk)
    return jax.jit(jax.vmap(one))


class Row(NamedTuple):
    stats: dict  # the figures of the row
    final_position: np.ndarray  # (N, 3), m
    compiled: object  # the compiled solve, and its input: for re-runs and the profiler
    winds: object


def run_config(
    f: Flight,
    s,
    family,
    dtype_name,
    winds64,
    *,
    sharded=True,
    label=None,
    shard_map=True,
    chunk=0,
    **fly_kw,
) -> Row:
    """Compile and time one batched solve (best of repeats within ``s.budget``)."""
    dtype = DTYPES[dtype_name]
    n = jax.tree.leaves(winds64)[0].shape[0]
    f = Flight(*h.cast_floats(tuple(f), dtype))
    winds, devices = h.shard_batch(h.cast_floats(winds64, dtype), sharded)
    kw = dict(rtol=s.rtol, atol=s.atol) | fly_kw
    fly = make_fly(f, s.solver, shard_map=shard_map and devices > 1, chunk=chunk, **kw)
    compiled, t_compile = h.compile_timed(fly, winds)
    best = h.best_of(compiled, winds, min_runs=2, max_runs=7, budget=s.budget)
    steps, ok = np.asarray(best.out["num_steps"]), np.asarray(best.out["success"])
    stats = dict(
        label=label,
        family=family,
        dtype=dtype_name,
        n=n,
        devices=devices,
        output_dtype=str(best.out["final_position"].dtype),
        succeeded=int(ok.sum()),
        compile_s=t_compile,
        run_s=best.seconds,
        runs=best.runs,
        traj_per_s=n / best.seconds,
        steps_mean=float(steps.mean()),
        steps_max=int(steps.max()),
        evals_per_s=n * steps.mean() * EVALS_PER_STEP / best.seconds,
        load=os.getloadavg()[0],
    )
    return Row(stats, np.asarray(best.out["final_position"]), compiled, winds)


def sample_states(f: Flight, n: int, seed: int):
    """n representative times and states (along the maneuver's envelope), float64."""
    rng = np.random.default_rng(seed + 1)
    t = rng.uniform(0.0, T1, n)
    pos = np.stack(
        [rng.uniform(-4000, 400, n), rng.uniform(-300, 300, n), -rng.uniform(800, 1400, n)], -1
    )
    speed = rng.uniform(45.0, 100.0, n)
    course, incl = rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.4, 1.4, n)
    bank = rng.uniform(-np.pi, np.pi, n)
    states = jax.vmap(
        lambda r, v, c, g, m: f.model.initial_state(
            position_n=r, airspeed=v, course=c, inclination=g, bank=m
        )
    )(pos, speed, course, incl, bank)
    return jnp.asarray(t), states


def ceiling(f: Flight, dtype_name, winds64, states64, *, sharded=True, solve=None, pairs=0):
    """The batched vector field's evaluations/s alone: one call (``ceiling``) and called
    repeatedly inside one program (``ceiling_loop``). With ``solve`` (a Row), ``pairs`` more
    rounds of one solve then a burst of vector-field calls, interleaved (``_harness``)."""
    dtype = DTYPES[dtype_name]
    n = jax.tree.leaves(winds64)[0].shape[0]
    model, controls = h.cast_floats((f.model, f.controls), dtype)
    t, y = h.cast_floats(h.take(states64, slice(0, n)), dtype)
    # The fields as simulate integrates them (wind.prepared(): turbulence wave vectors formed
    # once per flight), so that the ceiling is the vector field the solver really evaluates.
    w = jax.jit(jax.vmap(lambda q: q.prepared()))(h.cast_floats(winds64, dtype))
    (t, y, w), _ = h.shard_batch((t, y, w), sharded)
    vf = jax.vmap(lambda t, y, w: model.vector_field(t, y, w, controls))
    vf_jit = jax.jit(vf)
    dy = jax.block_until_ready(vf_jit(t, y, w))
    assert dy.position.dtype == dtype, dy.position.dtype
    t_call = h.burst(vf_jit, t, y, w)
    t_solve = math.inf
    if solve is not None and pairs:
        rounds = h.interleaved(
            {
                "solve": lambda: solve.compiled(solve.winds),
                "vf": lambda: h.burst(vf_jit, t, y, w),
            },
            pairs,
        )
        t_solve = min(r.seconds for r in rounds["solve"])
        t_call = min([t_call] + [r.value for r in rounds["vf"]])
    reps = int(np.clip(0.05 / t_call, 8, 256))

    def loop(t, y, w):  # reps dependent evaluations: no dispatch per evaluation
        body = lambda i, y: jax.tree.map(lambda a, b: a + 1e-9 * b, y, vf(t, y, w))
        return jax.lax.fori_loop(0, reps, body, y)

    t_loop = h.burst(jax.jit(loop), t, y, w, budget=0.5, max_runs=20)
    return dict(
        ceiling_evals_per_s=n / t_call,
        ceiling_loop_evals_per_s=n * reps / t_loop,
        vf_ns_per_eval=t_call / n * 1e9,
        paired_run_s=t_solve if math.isfinite(t_solve) else None,
    )


def best_with_pairs(row: dict, c: dict) -> dict:
    """The row at the best solve of all its runs (the main ones and the paired rounds)."""
    row = row | c
    if c["paired_run_s"] is not None and c["paired_run_s"] < row["run_s"]:
        scale = row["run_s"] / c["paired_run_s"]
        row.update(
            run_s=c["paired_run_s"],
            traj_per_s=row["traj_per_s"] * scale,
            evals_per_s=row["evals_per_s"] * scale,
        )
    return row


def scipy_flights(f: Flight, winds_k, rtol, atol, method="RK45", passes=2) -> dict:
    """The baseline: fly the fields one by one with ``solve_ivp`` on jaxaero's own vector field
    (jitted per sample, NumPy in and out), float64; the fastest of ``passes`` passes."""
    k = jax.tree.leaves(winds_k)[0].shape[0]
    y_flat0, unravel_y = ravel_pytree(f.y0)
    _, unravel_w = ravel_pytree(h.take(winds_k, 0))
    w_flats = [np.asarray(ravel_pytree(h.take(winds_k, i))[0]) for i in range(k)]  # not timed

    @jax.jit
    def vf(t, y_flat, w_flat):
        dy = f.model.vector_field(t, unravel_y(y_flat), unravel_w(w_flat), f.controls)
        return ravel_pytree(dy)[0]

    rhs = lambda t, y, w: np.asarray(vf(t, y, w))
    y0 = np.asarray(y_flat0)
    # Warm up with the argument types solve_ivp passes (t a NumPy float64: a Python float is
    # weakly typed and would compile a second version inside the timed loop).
    rhs(np.float64(0.0), y0, w_flats[0])
    solve_ivp(rhs, (0.0, T1), y0, method=method, rtol=rtol, atol=atol, args=(w_flats[0],))
    unravel_y(jnp.asarray(y0))
    t_call = h.burst(rhs, np.float64(1.0), y0, w_flats[0], budget=0.3)
    elapsed = math.inf
    for _ in range(passes):  # the same best-of treatment as the batched solve
        finals, nfev, ok = [], 0, 0
        t0 = time.perf_counter()
        for w in w_flats:
            sol = solve_ivp(rhs, (0.0, T1), y0, method=method, rtol=rtol, atol=atol, args=(w,))
            finals.append(np.asarray(unravel_y(jnp.asarray(sol.y[:, -1])).position))
            nfev, ok = nfev + sol.nfev, ok + int(sol.success)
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


def reference(f: Flight, solver: str, winds_k) -> dict:
    """Final positions at rtol = atol = 1e-10 (float64, the same solver): the yardstick."""
    fly = make_fly(f, solver, rtol=1e-10, atol=1e-10, max_steps=200000, shard_map=False)
    out = jax.block_until_ready(fly(winds_k))
    return dict(
        final_position=np.asarray(out["final_position"]),
        steps_mean=float(np.asarray(out["num_steps"]).mean()),
    )


def errors(pos, ref_pos) -> dict:
    err = np.linalg.norm(np.asarray(pos, np.float64)[: len(ref_pos)] - ref_pos, axis=-1)
    return dict(max_m=float(err.max()), median_m=float(np.median(err)))


def header(s, what: str) -> None:
    print(
        f"jaxaero point mass, {what}: PointMassQuaternion(aerobatic()), Half-Cuban Eight then "
        f"level flight, {T1:.0f} s; {s.solver} Tsit5 rtol={s.rtol:g} atol={s.atol:g}; "
        f"turbulence {s.modes} modes",
        flush=True,
    )
    print(f"  {h.machine()}", flush=True)
