"""The F-16 flight the ``bench_six_dof_*`` scripts share: ``SixDofSequential(f16(xcg=0.35))``
trimmed level at 152.4 m/s and 3 000 m, 60 s of elevator and aileron doublets through a
stability augmentation, in shear + von Karman turbulence; and its batched solve.

See README.md ("Six-DoF F-16") for the flight, the step-size control and the figures.
"""

import argparse
import functools
import math
import time
from typing import NamedTuple

import _harness as h
import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxaero as ja

FT = 0.3048
DEG = math.pi / 180.0
T_FINAL = 60.0
AIRSPEED = 500.0 * FT  # 152.4 m/s
ALTITUDE = 3000.0  # m
LENGTH_SCALE = 1750.0 * FT  # MIL-HDBK-1797 L_u, m
KAPPA_RANGE = (0.05, 20.0)
# Doublets: breakpoints (s) and unit shapes for elevator and aileron.
DOUBLET_TIMES = [0.0, 1.0, 1.5, 2.5, 3.0, 10.0, 10.5, 11.5, 12.0, T_FINAL]
ELEVATOR_SHAPE = [0, 0, 1, -1, 0, 0, 0, 0, 0, 0]
AILERON_SHAPE = [0, 0, 0, 0, 0, 0, 1, -1, 0, 0]
DOUBLET_DEG = 2.0  # jaxaero surface deflection amplitude
# Stability augmentation gains: elevator per pitch rate (s) and pitch angle, aileron per
# roll rate (s) and roll angle, rudder per yaw rate (s); rad per rad(/s).
SAS_GAINS = (0.5, 1.0, 0.2, 0.5, 0.5)
CONTROLLERS = {"pi": (0.2, 0.4), "i": (0.0, 1.0)}  # (pcoeff, icoeff)
SOLVERS = {"unrolled": ja.UnrolledTsit5, "tsit5": diffrax.Tsit5}
TOL64, TOL32 = 2e-3, 3e-4  # what bench_six_dof_accuracy.py chooses for 1 m (see README.md)


def add_flight_args(p: argparse.ArgumentParser, *, tol=True) -> None:
    """The options every six-DoF script takes; unset ones are filled by ``defaults``."""
    p.add_argument("--sizes", type=int, nargs="+", help="batch sizes N (1000 10000; quick 200)")
    p.add_argument("--modes", type=int, default=32, help="turbulence modes per field")
    p.add_argument("--chunk", type=int, help="flights per vmapped chunk (500; quick 0: none)")
    p.add_argument("--solver", choices=tuple(SOLVERS), default="unrolled")
    p.add_argument("--safety", type=float, default=0.8, help="step-size controller safety")
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default="pi")
    if tol:
        p.add_argument("--tol", type=float, default=TOL64, help="float64 rtol = atol")
        p.add_argument("--tol32", type=float, default=TOL32, help="float32 rtol = atol")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH", default=None)
    p.add_argument("--quick", action="store_true", help="smoke version (N = 200, no chunks)")


def defaults(a: argparse.Namespace, **values) -> tuple:
    """The settings, options left unset filled as the original benchmark (``--quick``: smoke);
    ``values``: the script's own, ``name=(quick, full)``."""
    return h.settings(h.defaults(a, sizes=([200], [1000, 10000]), chunk=(0, 500), **values))


class Flight(NamedTuple):
    model: ja.SixDofSequential
    y0: ja.SixDofState
    controls: ja.controls.StabilityAugmentation
    trim: ja.TrimResult
    trim_s: float


def flight() -> Flight:
    """The trimmed F-16 and its doublets through the stability augmentation (float64)."""
    model = ja.SixDofSequential(
        ja.aircraft.f16(xcg=0.35), earth=ja.FlatEarth(), atmosphere=ja.US76()
    )
    t = time.perf_counter()
    trim = ja.trim(model, airspeed=AIRSPEED, altitude=ALTITUDE)
    trim_s = time.perf_counter() - t
    u = trim.inputs
    schedule = ja.controls.Schedule(
        DOUBLET_TIMES,
        ja.SixDofInputs(
            elevator=float(u.elevator) + DOUBLET_DEG * DEG * np.array(ELEVATOR_SHAPE, float),
            aileron=float(u.aileron) + DOUBLET_DEG * DEG * np.array(AILERON_SHAPE, float),
            rudder=float(u.rudder),
            throttle=float(u.throttle),
        ),
    )
    # Level trim: pitch angle = alpha.
    sas = ja.controls.StabilityAugmentation(
        schedule, jnp.asarray(trim.alpha), jnp.asarray(SAS_GAINS)
    )
    return Flight(model, trim.state, sas, trim, trim_s)


def cast(f: Flight, dtype) -> Flight:
    return f._replace(
        **dict(zip(("model", "y0", "controls"), h.cast_floats(f[:3], dtype), strict=True))
    )


@functools.cache
def sigma() -> float:
    """MIL-F-8785C "moderate" turbulence intensity at the flight's altitude, m/s."""
    return float(ja.wind.mil_spec_turbulence("moderate", ALTITUDE)[0])


def wind_field(key, modes: int):
    """Linear shear about 3 000 m (random mean and gradient) + von Karman turbulence."""
    k_grad, k_turb, k_mean = jax.random.split(key, 3)
    gradient = jax.random.uniform(k_grad, (3,), minval=-1.0, maxval=1.0) * jnp.array(
        [0.01, 0.01, 0.001]
    )
    mean = jnp.concatenate(
        [jax.random.uniform(k_mean, (2,), minval=-10.0, maxval=10.0), jnp.zeros(1)]
    )
    shear = ja.wind.LinearShear(
        wind_at_reference=mean, gradient=gradient, reference_altitude=ALTITUDE
    )
    turbulence = ja.wind.FrozenTurbulence(
        k_turb,
        sigma=sigma(),
        length_scale=LENGTH_SCALE,
        advection_n=mean,
        num_modes=modes,
        kappa_range=KAPPA_RANGE,
    )
    return shear + turbulence


def wind_batch(n: int, seed: int, modes: int):
    keys = jax.random.split(jax.random.key(seed), n)
    return eqx.filter_vmap(lambda k: wind_field(k, modes))(keys)


def fly(f: Flight, s, wind, tol, ts=None, max_steps=16384) -> ja.Trajectory:
    """The 60 s flight: ``simulate`` with the settings' solver and PID controller, the
    schedule's breakpoints as step times."""
    pcoeff, icoeff = CONTROLLERS[s.controller]
    dtype = jax.tree.leaves(f.y0)[0].dtype
    controller = diffrax.PIDController(
        rtol=tol,
        atol=tol,
        pcoeff=pcoeff,
        icoeff=icoeff,
        safety=s.safety,
        step_ts=jnp.asarray(f.controls.breakpoints, dtype),
    )
    return ja.simulate(
        f.model,
        f.y0,
        t1=T_FINAL,
        ts=ts,
        wind=wind,
        controls=f.controls,
        throw=False,
        max_steps=max_steps,
        stepsize_controller=controller,
        solver=SOLVERS[s.solver](),
    )


def final_outputs(f: Flight, s, wind, tol, max_steps=16384) -> dict:
    tr = fly(f, s, wind, tol, max_steps=max_steps)
    return dict(
        position=tr.position_n[-1],
        success=tr.success,
        num_steps=tr.stats["num_steps"],
        rejected=tr.stats["num_rejected_steps"],
    )


def batched_solve(f: Flight, s, tol, n: int, *, chunk=0, one_device=False):
    """The jitted batch: sharded over the devices, each device's share in vmapped chunks of
    ``chunk`` (when that divides it); ``one_device``: plain jit(vmap) on device 0."""
    fn = lambda w: final_outputs(f, s, w, tol)
    if one_device:  # XLA then uses its own intra-op threads
        return jax.jit(jax.vmap(fn)), n
    per_dev = n // len(jax.devices())
    chunk = chunk if chunk and per_dev > chunk and per_dev % chunk == 0 else per_dev
    return h.per_device(fn, chunk=chunk if chunk < per_dev else 0), chunk


def throughput(f: Flight, s, winds, tol, repeats, *, one_device=False, chunk=0, note=None) -> dict:
    """One batched solve: compile, best of ``repeats`` runs, step statistics."""
    n = jax.tree.leaves(winds)[0].shape[0]
    solve, chunk = batched_solve(f, s, tol, n, chunk=chunk, one_device=one_device)
    compiled, compile_s = h.compile_timed(solve, winds)
    best = h.best_of(compiled, winds, min_runs=repeats, max_runs=repeats, warmup=repeats > 1)
    steps = np.asarray(best.out["num_steps"])
    ndev = 1 if one_device else len(jax.devices())
    # Every lane of a vmapped while loop steps until the slowest lane of its chunk is done.
    lockstep = steps.reshape(-1, chunk).max(axis=1)
    pos = np.asarray(best.out["position"], np.float64)
    return dict(
        n=n,
        tol=tol,
        dtype=str(jax.tree.leaves(f.y0)[0].dtype),
        note=note,
        compile_s=compile_s,
        run_s=best.seconds,
        flights_per_s=n / best.seconds,
        steps_mean=float(steps.mean()),
        steps_max=int(steps.max()),
        shard_max_steps=[int(x) for x in steps.reshape(ndev, -1).max(axis=1)],
        chunk=chunk,
        devices=ndev,
        lockstep_steps_mean=float(lockstep.mean()),
        rejected_mean=float(np.mean(best.out["rejected"])),
        success=int(np.sum(best.out["success"])),
        final_position_std_m=[float(x) for x in pos.std(axis=0)],  # spread over the fields
        repeats=repeats,
        compiled=compiled,
    )


def fmt_run(r: dict) -> str:
    chunks = f"  chunks of {r['chunk']}/device" if r["chunk"] < r["n"] // r["devices"] else ""
    note = f"  [{r['note']}]" if r.get("note") else ""
    return (
        f"  {r['dtype']:7s} tol {r['tol']:.0e}  N={r['n']:6d}  compile {r['compile_s']:5.1f} s  "
        f"run {r['run_s']:7.2f} s  {r['flights_per_s']:7.1f} flights/s  steps mean "
        f"{r['steps_mean']:.0f} (rejected {r['rejected_mean']:.0f}), max per device "
        f"{r['shard_max_steps']}  success {r['success']}/{r['n']}{chunks}{note}"
    )


def public(r: dict) -> dict:
    """A result row without its compiled program (for JSON)."""
    return {k: v for k, v in r.items() if k != "compiled"}


def header(s, what: str) -> Flight:
    """Print the set-up; build and return the trimmed flight."""
    f = flight()
    pcoeff, icoeff = CONTROLLERS[s.controller]
    print(
        f"jaxaero F-16, {what}: SixDofSequential, flat Earth, US76, {AIRSPEED:.1f} m/s at "
        f"{ALTITUDE:.0f} m, {T_FINAL:.0f} s; doublets ±{DOUBLET_DEG}° + SAS; wind shear + von "
        f"Kármán turbulence, sigma {sigma():.2f} m/s, L {LENGTH_SCALE:.1f} m, {s.modes} modes"
    )
    print(
        f"  PIDController(pcoeff={pcoeff}, icoeff={icoeff}, safety={s.safety}); solver "
        f"{s.solver}; "
        + (f"{s.chunk} flights per vmapped chunk per device" if s.chunk else "one vmap per device")
    )
    print(
        f"  trim {f.trim_s:.1f} s, alpha {float(f.trim.alpha) / DEG:.3f}°, elevator "
        f"{float(f.trim.inputs.elevator) / DEG:.3f}°, throttle {float(f.trim.inputs.throttle):.4f}"
    )
    print(f"  {h.machine()}", flush=True)
    return f
