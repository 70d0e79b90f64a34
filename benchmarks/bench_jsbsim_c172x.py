#!/usr/bin/env python
"""Issue 15's c172x benchmark: N ``ja.jsbsim.load("c172x")`` flights through sampled shear
+ turbulence in one ``jax.vmap`` against JSBSim's own c172x flying the same flights and
winds one per process on all cores, timed alternately in this run (target ≥ 100x JSBSim's
flights/s), with both flights' accuracy against JSBSim at 1 200 Hz; and the cost of a
reverse-mode gradient of a flight outcome with respect to every aerodynamic table value
against the same flight forward (target ≤ 5x). See README.md ("JSBSim c172x").

    python benchmarks/bench_jsbsim_c172x.py [--sizes 1000 10000] [--gains 10000 100] [--quick]
"""

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import _harness as h
import _jsbsim_c172x as jc
import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxaero as ja

# The flight pieces of jsbsim_flights.py and tests/test_jsbsim_flights.py (schedule,
# JSBSim's start as jaxaero's state, the signals and their comparison).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import jsbsim_flight_case as fl  # noqa: E402

ALTITUDE = jc.ALTITUDE_FT * jc.FT  # m, the shear's reference altitude
LENGTH_SCALE = 1750.0 * jc.FT  # MIL-HDBK-1797 L_u, m
KAPPA_RANGE = (0.05, 20.0)  # wavelengths 67 km down to 168 m
AMPLITUDES = (0.1, 0.2, 0.2)  # elevator, aileron, rudder offsets (as jsbsim_flights.py)
SOLVERS = {"tsit5": ja.UnrolledTsit5, "tsit5-loop": diffrax.Tsit5, "kvaerno5": diffrax.Kvaerno5,
           "kvaerno3": diffrax.Kvaerno3}  # fmt: skip
CONTROLLERS = {"i": (0.0, 1.0), "pi": (0.4, 0.3)}  # (pcoeff, icoeff)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", type=int, nargs="+", help="batch sizes N (1000 10000; quick 8)")
    p.add_argument("--high-gain-sizes", type=int, nargs="+",
                   help="batch sizes N for gains >= 1000/s (2; quick 2): an explicit solver's "
                   "step is bounded to about 3/k")  # fmt: skip
    p.add_argument("--duration", type=float, help="s of flight (30; quick 5)")
    p.add_argument("--ramp", type=float, default=0.1, help="s from one input level to the next")
    p.add_argument("--gains", type=float, nargs="+", default=[1e4, 100.0],
                   help="load(tracking_gain=...) values, 1/s, each against JSBSim")  # fmt: skip
    p.add_argument("--solver", choices=tuple(SOLVERS), default="tsit5")
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default="pi",
                   help="step-size controller: pi (pcoeff 0.4, icoeff 0.3: 20 %% fewer "
                   "steps here, a quarter of the rejections) or i (simulate's default, "
                   "integral)")  # fmt: skip
    p.add_argument("--vector-field-sizes", type=int, nargs="*",
                   help="N for the vector-field timing against the F-16 of "
                   "bench_six_dof_vs_jsbsim.py (1000; quick 8; none to skip)")  # fmt: skip
    p.add_argument("--tol", type=float, default=1e-6, help="rtol = atol")
    p.add_argument("--modes", type=int, default=32, help="turbulence modes per field")
    p.add_argument("--intensity", default="moderate", help="MIL-F-8785C turbulence intensity")
    p.add_argument("--jsbsim-flights", type=int, help="JSBSim flights per pass (20; quick 4)")
    p.add_argument("--pairs", type=int, help="alternating JSBSim/jaxaero rounds (2; quick 1)")
    p.add_argument("--compare", type=int, help="flights compared with JSBSim (3; quick 2)")
    p.add_argument("--sample", type=float, default=1.0, help="s between compared samples")
    p.add_argument("--grad-sizes", type=int, nargs="*", help="gradient batches (1 100; quick 1)")
    p.add_argument(
        "--grad-gain",
        type=float,
        default=100.0,
        help="tracking gain of the differentiated flight (one of --gains)",
    )
    p.add_argument("--grad-solver", choices=tuple(SOLVERS), default="tsit5-loop",
                   help="the gradient's solver (tsit5-loop: diffrax.Tsit5)")  # fmt: skip
    p.add_argument("--grad-checkpoints", type=int,
                   help="RecursiveCheckpointAdjoint checkpoints (150 per s + 64)")  # fmt: skip
    p.add_argument("--gradient-only", action="store_true",
                   help="only the gradient (no JSBSim, accuracy, throughput)")  # fmt: skip
    p.add_argument("--xla-defaults", action="store_true",
                   help=f"keep XLA's default CPU code generation (not {FAST_COMPILE})")  # fmt: skip
    p.add_argument("--rounds", type=int, default=2, help="interleaved forward/gradient rounds")
    p.add_argument("--spmd", action="store_true",
                   help="throughput as one jit(vmap) loop partitioned over the devices "
                   "(default: one solver loop per device, shard_map)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", metavar="PATH")
    p.add_argument("--quick", action="store_true", help="smoke run: N = 8, 5 s flights")
    a = h.defaults(
        p.parse_args(argv),
        sizes=([8], [1000, 10000]),
        high_gain_sizes=([2], [2]),
        duration=(5.0, 30.0),
        jsbsim_flights=(4, 20),
        pairs=(1, 2),
        compare=(2, 3),
        grad_sizes=([1], [1, 100]),
        vector_field_sizes=([8], [1000]),
    )
    return h.settings(a)


# -- the flight ---------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Flight:
    model: object
    y0: object
    controls: object
    gain: float
    max_steps: int
    kinematic: dict  # the start as position, ground velocity, attitude, inertial rates

    def start(self, wind):
        """``y0`` with the air-relative velocity in ``wind`` at t = 0 (FCS, engines as in
        calm air: JSBSim's after its calm trim)."""
        y = self.model.initial_state(**self.kinematic, wind=wind)
        return dataclasses.replace(y, position=self.y0.position, engine=self.y0.engine)


def flight(s, gain, start, fdm, origin) -> Flight:
    """The c172x at ``gain`` on WGS-84 (navigation frame at the start), from JSBSim's
    1 200 Hz trimmed start, through the stick schedule (offsets from the trim)."""
    earth = ja.WGS84(origin_latitude=origin[0], origin_longitude=origin[1])
    model = ja.jsbsim.load(
        "c172x", earth=earth, tracking_gain=gain, exclude_systems=jc.C172X_AUTOPILOT
    )
    trim = {}
    for k in model.input_names:
        try:
            trim[k] = fdm[k]
        except KeyError:  # an input JSBSim does not have (an excluded system's)
            trim[k] = dict(model.input_defaults)[k]
    # The FCS states from JSBSim's component values at the start (as fly_jsbsim records
    # them; after JSBSim's trim they are at rest for the trimmed commands).
    start = {**fl.fcs_values(model, fdm), **start}
    y0 = fl.start_state(model, start, trim)
    # JSBSim keeps its (kinematic) velocity when the wind comes on after the calm trim;
    # jaxaero's state is air-relative: its start in each wind has JSBSim's ground velocity.
    a, b, v = (float(y0.alpha), float(y0.beta), float(y0.airspeed))
    v_b = v * np.array([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])
    kinematic = dict(
        latitude=start["position/lat-geod-rad"], longitude=start["position/long-gc-rad"],
        altitude=start["position/geod-alt-ft"] * jc.FT,
        velocity_o=jnp.asarray(np.asarray(y0.dcm_o_b) @ v_b),
        euler=jnp.asarray([start[f"attitude/{x}-rad"] for x in ("psi", "theta", "phi")]),
        body_rates=y0.body_rates, rates="inertial",
    )  # fmt: skip
    times, offsets = fl.schedule(s.duration, AMPLITUDES, s.ramp)
    values = {k: jnp.asarray(v) for k, v in trim.items()}
    values.update({k: jnp.asarray(trim[k] + d) for k, d in offsets.items()})
    controls = ja.controls.Schedule(times, values)
    explicit = s.solver.startswith("tsit5") or s.grad_solver.startswith("tsit5")
    # An explicit solver's step is bounded to about 3/k by the tracking gain k.
    max_steps = int(s.duration * gain) + 16384 if explicit else 16384
    return Flight(model, y0, controls, gain, max_steps, kinematic)


def simulate(f: Flight, s, wind, ts=None, adjoint=None, solver=None):
    kw = dict(adjoint=adjoint) if adjoint is not None else {}
    if s.controller != "i":  # simulate's default is the integral controller
        pcoeff, icoeff = CONTROLLERS[s.controller]
        dtype = jax.tree.leaves(f.y0)[0].dtype
        kw["stepsize_controller"] = diffrax.PIDController(
            rtol=s.tol, atol=s.tol, pcoeff=pcoeff, icoeff=icoeff,
            step_ts=jnp.asarray(f.controls.breakpoints, dtype))  # fmt: skip
    solver = SOLVERS[s.solver]() if solver is None else solver
    return ja.simulate(f.model, f.start(wind), t1=s.duration, ts=ts, wind=wind, controls=f.controls,
                       rtol=s.tol, atol=s.tol, solver=solver, throw=False,
                       max_steps=f.max_steps, **kw)  # fmt: skip


def final(f: Flight, s, wind) -> dict:
    tr = simulate(f, s, wind)
    return dict(
        altitude=tr.altitude[-1],
        position=tr.position_n[-1],
        success=tr.success,
        steps=tr.stats["num_steps"],
        rejected=tr.stats["num_rejected_steps"],
    )


def rows(f: Flight, s, wind):
    """The samples every ``s.sample`` s, as ``_jsbsim_c172x.ROW`` orders them."""
    ts = np.arange(1, int(round(s.duration / s.sample)) + 1) * s.sample
    tr = simulate(f, s, wind, ts=ts)
    yaw, pitch, roll = (tr.euler[:, i] for i in range(3))
    rates = tr.body_rates
    return jnp.stack([tr.latitude, tr.longitude, tr.altitude, tr.airspeed, tr.alpha, tr.beta,
                      roll, pitch, yaw, rates[:, 0], rates[:, 1], rates[:, 2]], axis=1)  # fmt: skip


def wind_batch(s, n):
    """``LinearShear`` about 914 m (mean ±10 m/s north and east, gradient ±0.01 /s
    horizontal, ±0.001 /s down) + von Kármán ``FrozenTurbulence`` (MIL-F-8785C σ at 914 m,
    L = 533.4 m, advected with the mean wind), one field per flight."""
    sigma = float(ja.wind.mil_spec_turbulence(s.intensity, ALTITUDE)[0])

    def field(key):
        k_grad, k_turb, k_mean = jax.random.split(key, 3)
        u = jax.random.uniform(k_grad, (3,), minval=-1.0, maxval=1.0)
        mean = jnp.concatenate([jax.random.uniform(k_mean, (2,), minval=-10.0, maxval=10.0),
                                jnp.zeros(1)])  # fmt: skip
        shear = ja.wind.LinearShear(wind_at_reference=mean, gradient=u * jnp.array(
            [0.01, 0.01, 0.001]), reference_altitude=ALTITUDE)  # fmt: skip
        turbulence = ja.wind.FrozenTurbulence(k_turb, sigma=sigma, length_scale=LENGTH_SCALE,
                                              advection_n=mean, num_modes=s.modes,
                                              kappa_range=KAPPA_RANGE)  # fmt: skip
        return shear + turbulence

    keys = jax.random.split(jax.random.key(s.seed), n)
    return eqx.filter_vmap(field)(keys), sigma


def jsbsim_tasks(s, winds, indices, rate, sample, origin):
    times, offsets = fl.schedule(s.duration, AMPLITUDES, s.ramp)
    shear, turbulence = winds.fields
    return [
        dict(
            rate=rate,
            duration=s.duration,
            times=times,
            offsets=offsets,
            sample=sample,
            origin=origin,
            wind=jc.wind_numpy(shear, turbulence, i),
        )  # fmt: skip
        for i in indices
    ]


# -- the parts ----------------------------------------------------------------------------


def accuracy(s, flights, winds, pool, ncores, origin) -> dict:
    """jaxaero (each gain) and JSBSim at 120 Hz against JSBSim at 1 200 Hz on the first
    ``s.compare`` flights: per signal, the largest error over flights and samples."""
    idx = list(range(s.compare))
    jsb = {}
    for rate in (1200, 120):
        r = jc.run_pass(pool, jsbsim_tasks(s, winds, idx, rate, s.sample, origin), ncores)
        # run_pass deals the tasks out round-robin: back in order
        order = [i for c in range(ncores) for i in idx[c::ncores]]
        by_index = dict(zip(order, r["results"], strict=True))
        jsb[rate] = [by_index[i]["rows"] for i in idx]
    out = dict(baseline=None, gains={})
    lat0, lon0 = origin
    m = lambda r: fl.metric(r, lat0, lon0)
    diff = lambda a, b: np.abs(fl._wrapped(m(a) - m(b))).max(axis=0)
    out["baseline"] = np.max([diff(c, f) for c, f in zip(jsb[120], jsb[1200], strict=True)], 0)
    for gain, f in flights.items():
        fn = jax.jit(lambda w, f=f: rows(f, s, w))
        errs = []
        for i in idx:
            errs.append(diff(np.asarray(fn(h.take(winds, i))), jsb[1200][i]))
        out["gains"][gain] = np.max(errs, axis=0)
    return out


def throughput(s, f: Flight, winds) -> dict:
    n = jax.tree.leaves(winds)[0].shape[0]
    fn = lambda w: final(f, s, w)
    # One solver loop per device (shard_map, h.per_device), each over its share of the
    # batch; --spmd: one jit(vmap) loop over all winds placed along the device mesh,
    # partitioned by XLA (every iteration then waits for the slowest flight anywhere).
    solve = jax.jit(jax.vmap(fn)) if s.spmd else h.per_device(fn)
    placed = h.shard_batch(winds)[0]
    compiled, compile_s = h.compile_timed(solve, placed)
    best = h.best_of(compiled, placed, min_runs=1, max_runs=1)
    steps = np.asarray(best.out["steps"])
    return dict(n=n, gain=f.gain, compile_s=compile_s, run_s=best.seconds,
                flights_per_s=n / best.seconds, steps_mean=float(steps.mean()),
                steps_max=int(steps.max()), rejected_mean=float(np.mean(best.out["rejected"])),
                success=int(np.sum(best.out["success"])), compiled=compiled,
                placed=placed)  # fmt: skip


def paired(s, run, pool, tasks, ncores) -> list:
    """A JSBSim pass, then the compiled jaxaero batch, ``s.pairs`` times; ratio per round."""
    timed = h.interleaved(
        {"jsbsim": lambda: jc.run_pass(pool, tasks, ncores),
         "jax": lambda: run["compiled"](run["placed"])}, s.pairs)  # fmt: skip
    out = []
    for j, x in zip(timed["jsbsim"], timed["jax"], strict=True):
        rate = run["n"] / x.seconds
        out.append(dict(jsbsim=j.value["flights_per_s"], jsbsim_ok=j.value["ok"],
                        jsbsim_flights=j.value["flights"], jaxaero=rate,
                        ratio=rate / j.value["flights_per_s"],
                        jsbsim_fly_ms=j.value["fly_ms_mean"],
                        jsbsim_trim_ms=j.value["trim_ms_mean"]))  # fmt: skip
    return out


def table_filter(aero):
    """True at every aerodynamic table's values (the ``data`` arrays; not breakpoints, not
    scalar constants)."""

    def is_table(path, x):
        last = path[-1] if path else None
        name = getattr(last, "name", None)
        return bool(name == "data" and eqx.is_inexact_array(x) and np.ndim(x) >= 1)

    return jax.tree_util.tree_map_with_path(is_table, aero)


def gradient(s, f: Flight, winds) -> dict:
    """``jax.grad`` of the mean squared pitch deviation from the start over samples every
    second w.r.t. every aero table value, vmapped over winds, against the same loss
    forward (both with ``--grad-solver`` and ``RecursiveCheckpointAdjoint(checkpoints=
    --grad-checkpoints)``); compile and run timed apart; the first flight's gradient
    against a central difference along one random direction of all the values.

    The solver is diffrax's ``Tsit5`` (its stage loop), not the unrolled one of the
    throughput runs: the reverse pass holds every stage's vector field and its
    derivative, so seven unrolled stages make a program that did not compile in 17 min
    (nor in 10 min for a 1-s flight), where one loop body compiles in 2-4 min."""
    aero = f.model.aircraft.aero
    params, static = eqx.partition(aero, table_filter(aero))
    count = int(sum(np.size(x) for x in jax.tree.leaves(params)))
    leaves_n = len(jax.tree.leaves(params))
    ts = jnp.arange(1, int(round(s.duration)) + 1, dtype=float)
    theta0 = float(f.kinematic["euler"][1])  # JSBSim's pitch at the start
    solver = SOLVERS[s.grad_solver]()
    checkpoints = s.grad_checkpoints or int(s.duration * 150) + 64  # ~100 steps/s at k = 100
    adjoint = diffrax.RecursiveCheckpointAdjoint(checkpoints=checkpoints)

    def loss(p, wind):
        m = eqx.tree_at(lambda m: m.aircraft.aero, f.model, eqx.combine(p, static))
        tr = simulate(dataclasses.replace(f, model=m), s, wind, ts=ts, adjoint=adjoint,
                      solver=solver)  # fmt: skip
        return jnp.mean((tr.euler[:, 1] - theta0) ** 2), tr.stats["num_steps"]

    value = lambda p, w: loss(p, w)[0]

    def fd_value(p, wind):  # the loss at rtol = atol = FD_SOLVE_TOL, adjoint unused
        m = eqx.tree_at(lambda m: m.aircraft.aero, f.model, eqx.combine(p, static))
        tight = dataclasses.replace(f, model=m, max_steps=4 * f.max_steps)  # ~6x the steps
        tr = simulate(tight, s._replace(tol=FD_SOLVE_TOL), wind, ts=ts, solver=solver)
        return jnp.mean((tr.euler[:, 1] - theta0) ** 2)

    out = dict(parameters=count, leaves=leaves_n, runs=[], solver=s.grad_solver,
               checkpoints=checkpoints)  # fmt: skip
    print(f"  {count} values in {leaves_n} arrays; {s.grad_solver}, RecursiveCheckpoint"
          f"Adjoint(checkpoints={checkpoints}); {h.uptime()}", flush=True)  # fmt: skip
    for n in s.grad_sizes:
        w = h.take(winds, slice(0, n))
        w = h.shard_batch(w)[0]
        batched = lambda fn: jax.jit(jax.vmap(fn, in_axes=(None, 0)))
        fwd, fwd_c = h.compile_timed(batched(loss), params, w)
        print(f"  N = {n}: forward compiled in {fwd_c:.0f} s; {h.uptime()}", flush=True)
        grd, grd_c = h.compile_timed(batched(jax.grad(value)), params, w)
        print(f"  N = {n}: gradient compiled in {grd_c:.0f} s; {h.uptime()}", flush=True)
        steps = np.asarray(jax.block_until_ready(fwd(params, w))[1])
        jax.block_until_ready(grd(params, w))
        thunks = {"fwd": lambda f=fwd, w=w: f(params, w), "grad": lambda g=grd, w=w: g(params, w)}
        timed = h.interleaved(thunks, s.rounds)
        fwd_s, grd_s = (min(x.seconds for x in timed[k]) for k in ("fwd", "grad"))
        g = timed["grad"][-1].value
        finite = bool(all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(g)))
        out["runs"].append(dict(n=n, forward_s=fwd_s, grad_s=grd_s, ratio=grd_s / fwd_s,
                                forward_compile_s=fwd_c, grad_compile_s=grd_c,
                                steps_max=int(steps.max()), finite=finite))  # fmt: skip
        print(f"  N = {n}: forward {fwd_s:.3f} s, gradient {grd_s:.3f} s -> {grd_s / fwd_s:.2f}x"
              f" (compile {fwd_c:.0f} s / {grd_c:.0f} s); steps {steps.max()} max (of "
              f"{checkpoints} checkpoints); finite {finite}; {h.uptime()}", flush=True)  # fmt: skip
        if steps.max() > checkpoints:
            print(f"  (more steps than checkpoints: --grad-checkpoints {steps.max()} would "
                  "recompute less)", flush=True)  # fmt: skip
        if n == s.grad_sizes[0]:
            g1 = jax.tree.map(lambda x: np.asarray(x[0]), g)
            out["nonzero"] = int(sum(np.count_nonzero(x) for x in jax.tree.leaves(g1)))
            out["fd"] = finite_difference(fd_value, params, h.take(winds, 0), g1, s.seed)
            fd = out["fd"]
            print(f"  finite difference along a random direction: grad·d {fd['ad']:.6e}, "
                  f"central difference {fd['fd']:.6e} (step {fd['eps']:g}, flights at "
                  f"rtol = atol = {FD_SOLVE_TOL:g}), relative "
                  f"difference {fd['rel']:.2e} (tolerance {FD_TOLERANCE:g}); "
                  f"{h.uptime()}", flush=True)  # fmt: skip
    return out


#: The directional finite difference's tolerance on |grad·d − FD| / |FD|. The difference
#: is taken of flights solved at rtol = atol = FD_SOLVE_TOL: at the gradient's 1e-6 the
#: adaptive steps' noise in the loss (~1e-6 of the pitch deviation) swamps a central
#: difference of a random direction's small slope (3-s flight: 13 % at ε = 1e-3, 60 % at
#: 1e-4); what remains is the O(ε²) term and the gradient's own discretisation error
#: (1e-6 solve).
FD_TOLERANCE = 1e-2
FD_SOLVE_TOL = 1e-10


def finite_difference(value, params, wind, g, seed, eps=1e-3) -> dict:
    """``grad · d`` against ``(L(p + ε d) − L(p − ε d)) / 2ε`` along one random direction
    ``d`` of all the values, each component a standard normal times the value's magnitude
    (at least 1e-3): every value moves by about ``ε`` of itself. ``value``: the loss,
    solved more tightly than the gradient's (``FD_SOLVE_TOL``)."""
    flat, unravel = jax.flatten_util.ravel_pytree(params)
    gflat = jax.flatten_util.ravel_pytree(g)[0]
    d = jax.random.normal(jax.random.key(seed + 1), flat.shape, flat.dtype)
    d = d * jnp.maximum(jnp.abs(flat), 1e-3)
    f = jax.jit(lambda e: value(unravel(flat + e * d), wind))
    fd = (float(f(eps)) - float(f(-eps))) / (2 * eps)
    ad = float(gflat @ d)
    rel = abs(ad - fd) / max(abs(fd), 1e-300)
    return dict(eps=eps, ad=ad, fd=fd, rel=rel, ok=rel <= FD_TOLERANCE)


def vector_field_cost(s, f: Flight, winds) -> list:
    """One evaluation of the c172x's vector field (the whole JSBSim graph: tables, FCS,
    piston engine, propeller, α̇ fixed point) for N flights in one ``jit(vmap)`` on one
    device, against the hand-written F-16 (``SixDofSequential``, ``_six_dof.flight``,
    through its turbulence) at the same N in the same run: µs per flight, best of 20."""
    import _six_dof as sd

    f16 = sd.flight()
    out = []
    for n in s.vector_field_sizes:
        w_c172x = h.take(winds, slice(0, n))
        w_f16 = sd.wind_batch(n, s.seed, s.modes)
        # The states built beforehand: only the vector field is timed.
        y_c172x = jax.jit(jax.vmap(f.start))(w_c172x)
        y_f16 = jax.tree.map(lambda x, n=n: jnp.broadcast_to(x, (n, *jnp.shape(x))), f16.y0)

        def c172x(y, w):
            return f.model.vector_field(0.5, y, w, f.controls)

        def f16_vf(y, w):
            return f16.model.vector_field(0.5, y, w, f16.controls)

        row = dict(n=n)
        cases = (("c172x", c172x, y_c172x, w_c172x), ("f16", f16_vf, y_f16, w_f16))
        for name, fn, y, w in cases:
            compiled, _ = h.compile_timed(jax.jit(jax.vmap(fn)), y, w)
            best = h.best_of(compiled, y, w, min_runs=20, max_runs=20, warmup=True)
            row[name] = best.seconds / n * 1e6
        row["ratio"] = row["c172x"] / row["f16"]
        out.append(row)
        print(f"  vector field, N = {n}: c172x {row['c172x']:.2f} µs per flight, F-16 "
              f"{row['f16']:.2f} µs -> {row['ratio']:.1f}x; {h.uptime()}", flush=True)  # fmt: skip
    return out


# -- the script ---------------------------------------------------------------------------


def measure(s) -> dict:
    ncores = os.cpu_count() or 1
    print(f"c172x against JSBSim, {s.duration:g} s flights, {s.solver} rtol = atol = {s.tol:g}, "
          f"controller {s.controller}, "
          f"{len(jax.devices())} XLA devices; {h.uptime()}", flush=True)  # fmt: skip
    start, fdm = jc.start_state(1200)
    origin = (start["position/lat-geod-rad"], start["position/long-gc-rad"])
    gains = [s.grad_gain] if s.gradient_only else s.gains
    flights = {g: flight(s, g, start, fdm, origin) for g in gains}
    n_max = max(s.sizes + s.high_gain_sizes + s.grad_sizes + s.vector_field_sizes
                + [s.jsbsim_flights, s.compare])  # fmt: skip
    winds, sigma = wind_batch(s, n_max)
    print(f"wind: shear + von Kármán turbulence σ = {sigma:.2f} m/s, {s.modes} modes", flush=True)
    res = dict(sigma=sigma, throughput=[], paired={})
    if s.vector_field_sizes and not s.gradient_only:
        print(f"\n== Vector field, k = {gains[-1]:g}/s ==", flush=True)
        res["vector_field"] = vector_field_cost(s, flights[gains[-1]], winds)
    if s.gradient_only:
        print(f"\n== Gradient w.r.t. every aero table value, k = {s.grad_gain:g}/s ==", flush=True)
        res["gradient"] = gradient(s, flights[s.grad_gain], winds)
        return res
    with jc.pool(ncores, rates=(120, 1200)) as pool:
        jc.run_pass(pool, jsbsim_tasks(s, winds, range(ncores), 120, 0, origin), ncores)  # warm
        if s.compare:  # --compare 0: no accuracy flights
            t = time.perf_counter()
            res["accuracy"] = accuracy(s, flights, winds, pool, ncores, origin)
            print(f"accuracy flights done in {time.perf_counter() - t:.0f} s; {h.uptime()}",
                  flush=True)  # fmt: skip
            report_accuracy(s, res["accuracy"])
        runs = []
        for g in s.gains:
            for n in s.high_gain_sizes if g >= 1000 else s.sizes:
                r = throughput(s, flights[g], h.take(winds, slice(0, n)))
                runs.append(r)
                print(f"  jaxaero k = {g:g}/s, N = {n}: {r['flights_per_s']:.2f} flights/s "
                      f"(run {r['run_s']:.2f} s, compile {r['compile_s']:.0f} s), steps "
                      f"{r['steps_mean']:.0f} mean / {r['steps_max']} max, rejected "
                      f"{r['rejected_mean']:.0f}, {r['success']}/{n} succeeded; {h.uptime()}",
                      flush=True)  # fmt: skip
        tasks = jsbsim_tasks(s, winds, range(s.jsbsim_flights), 120, 0, origin)
        res["paired"] = {}
        for g in s.gains:
            run = [r for r in runs if r["gain"] == g][-1]
            res["paired"][g] = paired(s, run, pool, tasks, ncores)
            for i, p in enumerate(res["paired"][g]):
                print(f"  round {i}, k = {g:g}/s, N = {run['n']}: JSBSim {p['jsbsim']:.2f} "
                      f"flights/s ({p['jsbsim_ok']}/{p['jsbsim_flights']} ok, fly "
                      f"{p['jsbsim_fly_ms']:.0f} ms + trim {p['jsbsim_trim_ms']:.0f} ms per "
                      f"flight per core), jaxaero {p['jaxaero']:.2f} flights/s -> "
                      f"{p['ratio']:.2f}x", flush=True)  # fmt: skip
    res["throughput"] = [{k: v for k, v in r.items() if k not in ("compiled", "placed")}
                         for r in runs]  # fmt: skip
    if s.grad_sizes:
        g = s.grad_gain
        print(f"\n== Gradient w.r.t. every aero table value, k = {g:g}/s ==", flush=True)
        res["gradient"] = gradient(s, flights[g], winds)
    return res


def report_accuracy(s, a) -> None:
    print(f"\n== Accuracy against JSBSim at 1 200 Hz, {s.compare} windy flights (max over "
          f"flights and samples every {s.sample:g} s) ==")  # fmt: skip
    gains = list(a["gains"])
    print(f"{'signal':9s} {'unit':6s} {'JSB 120':>10s} " + " ".join(
        f"{f'k={g:g}':>10s} {'ratio':>6s}" for g in gains))  # fmt: skip
    for i, name in enumerate(fl.SIGNALS):
        b = a["baseline"][i]
        cells = " ".join(f"{a['gains'][g][i]:10.3e} {a['gains'][g][i] / max(b, 1e-300):6.2f}"
                         for g in gains)  # fmt: skip
        print(f"{name:9s} {fl.UNITS[i]:6s} {b:10.3e} {cells}")
    print("  ratio: jaxaero's error / JSBSim's own |120 - 1 200 Hz| difference", flush=True)


def report(s, res) -> None:
    print("\n== Summary ==")
    for r in res["throughput"]:
        print(f"  jaxaero k = {r['gain']:g}/s N = {r['n']}: {r['flights_per_s']:.2f} flights/s, "
              f"{r['steps_mean']:.0f} steps/flight")  # fmt: skip
    for g, rounds in res["paired"].items():
        ratios = [p["ratio"] for p in rounds]
        median = float(np.median(ratios))
        ok = median >= 100 and all(p["jsbsim_ok"] == p["jsbsim_flights"] for p in rounds)
        print(f"  [{'PASS' if ok else 'FAIL'}] k = {g:g}/s: jaxaero / JSBSim (120 Hz, all "
              f"cores, alternately) median {median:.2f}x over {len(ratios)} rounds "
              f"({', '.join(f'{x:.2f}' for x in ratios)}; target >= 100x)")  # fmt: skip
    for r in res.get("vector_field", []):
        print(f"  vector field N = {r['n']}: c172x {r['c172x']:.2f} µs per flight, "
              f"{r['ratio']:.1f}x the hand-written F-16's {r['f16']:.2f} µs")  # fmt: skip
    gr = res.get("gradient")
    if gr:
        print(f"  gradient: {gr['parameters']} table values in {gr['leaves']} arrays, "
              f"{gr['nonzero']} with a nonzero derivative; {gr['solver']}, "
              f"RecursiveCheckpointAdjoint(checkpoints={gr['checkpoints']})")  # fmt: skip
        for r in gr["runs"]:
            ok = r["ratio"] <= 5
            print(f"  [{'PASS' if ok else 'FAIL'}] N = {r['n']}: gradient / forward = "
                  f"{r['ratio']:.2f} (target <= 5): run {r['grad_s']:.3f} s / "
                  f"{r['forward_s']:.3f} s, compile {r['grad_compile_s']:.0f} s / "
                  f"{r['forward_compile_s']:.0f} s")  # fmt: skip
        fd = gr["fd"]
        print(f"  [{'PASS' if fd['ok'] else 'FAIL'}] finite difference along a random "
              f"direction (step {fd['eps']:g}): grad·d {fd['ad']:.6e}, central difference "
              f"{fd['fd']:.6e}, relative difference {fd['rel']:.2e} (tolerance "
              f"{FD_TOLERANCE:g})")  # fmt: skip


#: XLA's CPU compiler with its classic (non-"fusion emitter") code generation, as
#: tests/conftest.py sets it: the gradient's program (3-s flight, diffrax.Tsit5) compiles
#: in 50 s with it against 79 s without, and runs in 0.38 s against 0.50 s (2 shared
#: cores, load 3-5; tracing, 55-60 s, is the same).
FAST_COMPILE = "--xla_cpu_use_fusion_emitters=false"


def configure(s) -> None:
    flags = os.environ.get("XLA_FLAGS", "")
    if not s.xla_defaults and FAST_COMPILE.split("=")[0] not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {FAST_COMPILE}".strip()  # before the backend starts
    h.configure_jax()


if __name__ == "__main__":
    h.main(parse_args, measure, report, configure)
