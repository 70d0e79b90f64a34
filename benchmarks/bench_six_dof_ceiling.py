#!/usr/bin/env python
"""F-16 vector field alone, the ceiling of the solve: batched evaluations/s of the vector
field and of its pieces (wind with its gradient, table lookups, calm air, VJP), and the
solve at the same N measured in this run against it (how much of the solve it explains).

    python benchmarks/bench_six_dof_ceiling.py [--sizes 1000 10000] [--quick]
"""

import argparse

import _harness as h
import _six_dof as sd
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxaero as ja


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sd.add_flight_args(p)
    return sd.defaults(p.parse_args(argv))


def vector_field_breakdown(f: sd.Flight, winds, tables, n, loops=32, repeats=5) -> dict:
    """Batched evaluations/s of the vector field and its pieces (sharded like the solve).

    Each piece is evaluated ``loops`` times inside a ``lax.fori_loop`` whose carry (the
    state) depends on the previous result, as in the solver's while loop: there XLA hoists
    the loop-invariant work on the wind parameters out of the loop, and a single call would
    also count dispatch, so one-shot timings overstate the per-evaluation cost (2-10x here).
    """
    model, y0, controls = f.model, f.y0, f.controls
    dtype = jax.tree.leaves(y0)[0].dtype
    k1, k2 = jax.random.split(jax.random.key(42))
    ys = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), y0)
    offset = jax.random.uniform(k1, (n, 3), dtype, -1.0, 1.0) * jnp.array([500, 500, 50], dtype)
    ys = eqx.tree_at(lambda y: y.position, ys, ys.position + offset)
    ts = jax.random.uniform(k2, (n,), dtype, 0.0, sd.T_FINAL)
    batch = (ys, ts, winds)
    calm = ja.wind.Calm()
    v_a = jnp.asarray([sd.AIRSPEED, 0.0, 0.0], dtype)

    def vf(tabs, t, y, w):
        return model.vector_field(t, y, w, controls)

    def vf_calm(tabs, t, y, w):
        return model.vector_field(t, y, calm, controls)

    def wind_kinematics(tabs, t, y, w):
        k = ja.wind.kinematics(w, y.position, t, v_a, gradient=True)
        return k.derivative_o, k.rotation_o

    def wind_value(tabs, t, y, w):
        return w(y.position, t)

    def aero(tabs, t, y, w):
        a = ja.aircraft.AeroInput(
            y.alpha, y.beta, y.airspeed, 0.45, 0.01, 0.02, 0.0, -0.01, 0.001, 0.0, -y.position[2]
        )
        ac = model.aircraft
        return ac.aero.body_coefficients(a, ac.span, ac.chord)

    def vf_vjp(tabs, t, y, w):
        def f(y, tabs):
            m = eqx.tree_at(lambda m: m.aircraft.aero.tables, model, tabs)
            return m.vector_field(t, y, w, controls)

        out, pullback = jax.vjp(f, y, tabs)
        return pullback(jax.tree.map(jnp.ones_like, out))

    def looped(piece):
        def fn(tabs, b):
            y, t, w = b

            def body(i, y):
                out = piece(tabs, t + 0.01 * i, y, w)
                total = sum(jnp.sum(x) for x in jax.tree.leaves(out))
                return eqx.tree_at(lambda y: y.position, y, y.position + 1e-9 * total)

            return jax.lax.fori_loop(0, loops, body, y)

        return fn

    rows = {}
    for name, piece in (
        ("vector field (turbulence + shear)", vf),
        ("vector field, calm air", vf_calm),
        ("wind + jacfwd gradient (ja.wind.kinematics)", wind_kinematics),
        ("wind value only", wind_value),
        ("F-16 table lookups (body_coefficients)", aero),
        ("VJP of the vector field (state + tables)", vf_vjp),
    ):
        prog = h.per_device(looped(piece), replicated=1)
        compiled, _ = h.compile_timed(prog, tables, batch)
        best = h.best_of(compiled, tables, batch, min_runs=repeats, max_runs=repeats, warmup=True)
        best = best.seconds
        evals = n * loops
        rows[name] = dict(
            seconds=best / loops, evals_per_s=evals / best, ns_per_eval_all_cores=best / evals * 1e9
        )
    return rows


def measure(s) -> dict:
    f = sd.header(s, "vector field alone vs the solve")
    ndev = len(jax.devices())
    # The vector field alone over as many states per device as the solve integrates at once.
    n_vf = 1000 if s.quick else (ndev * s.chunk if s.chunk else 10000)
    big = sd.wind_batch(max(s.sizes + [n_vf]), s.seed, s.modes)
    print(f"\n== Batched vector field alone, N = {n_vf} states, {ndev} devices ==")
    # simulate evaluates wind.prepared() (the turbulence's wave vectors formed once): so here.
    vf_winds = jax.vmap(lambda w: w.prepared())(h.take(big, slice(0, n_vf)))
    vf, runs = {}, []
    for name, dtype in [("float64", np.float64)] + ([] if s.quick else [("float32", np.float32)]):
        with jax.enable_x64(dtype == np.float64):
            fd = sd.cast(f, dtype)
            tables = h.cast_floats(fd.model.aircraft.aero.tables, dtype)
            vf[name] = vector_field_breakdown(fd, h.cast_floats(vf_winds, dtype), tables, n_vf)
            for piece, r in vf[name].items():
                print(
                    f"  {name} {piece:45s} {r['evals_per_s'] / 1e6:6.3f} M evals/s  "
                    f"({r['ns_per_eval_all_cores']:6.0f} ns/eval, all cores)"
                )
            tol = s.tol if dtype == np.float64 else s.tol32
            for n in s.sizes:
                w = h.cast_floats(h.take(big, slice(0, n)), dtype)
                repeats = 2 if dtype == np.float64 or n <= 1000 else 1  # as vs_jsbsim
                runs.append(sd.throughput(fd, s, w, tol, repeats, chunk=s.chunk))
                print(sd.fmt_run(runs[-1]), flush=True)
    return dict(vector_field=vf, throughput=[sd.public(r) for r in runs])


def report(s, res: dict) -> None:
    """Solve vs ceiling: Tsit5 is FSAL, 6 new evaluations per step (plus one at the start and
    one per breakpoint); every lane of a vmapped loop runs until its chunk's slowest is done."""
    print("\n== The solve against the vector field alone ==")
    res["solve_vs_vector_field"] = []
    for r in res["throughput"]:
        rate = res["vector_field"][r["dtype"]]["vector field (turbulence + shear)"]["evals_per_s"]
        extra = 1 + len(sd.DOUBLET_TIMES)
        lockstep = r["n"] * (r["lockstep_steps_mean"] * 6 + extra)
        useful = r["n"] * (r["steps_mean"] * 6 + extra)
        a = dict(
            dtype=r["dtype"],
            n=r["n"],
            vf_seconds=lockstep / rate,
            run_s=r["run_s"],
            vf_fraction=lockstep / rate / r["run_s"],
            lockstep_efficiency=useful / lockstep,
            ceiling_flights_per_s=r["n"] / (useful / rate),
        )
        res["solve_vs_vector_field"].append(a)
        print(
            f"  {r['dtype']} N={r['n']}: vector field alone would take {a['vf_seconds']:.2f} s "
            f"of the {r['run_s']:.2f} s solve ({100 * a['vf_fraction']:.0f} %); lanes do useful "
            f"work {100 * a['lockstep_efficiency']:.0f} % of the steps (mean/max); ceiling "
            f"{a['ceiling_flights_per_s']:.0f} flights/s"
        )
    vf = {k: v["ns_per_eval_all_cores"] for k, v in res["vector_field"]["float64"].items()}
    print(
        f"  per evaluation (float64) {vf['vector field (turbulence + shear)']:.0f} ns, of which "
        f"the "
        f"wind with its jacfwd gradient {vf['wind + jacfwd gradient (ja.wind.kinematics)']:.0f} ns "
        f"({s.modes} modes) vs {vf['vector field, calm air']:.0f} ns for the whole vector field "
        f"in calm air and {vf['F-16 table lookups (body_coefficients)']:.0f} ns for the tables"
    )


if __name__ == "__main__":
    h.main(parse_args, measure, report)
