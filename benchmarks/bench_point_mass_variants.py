#!/usr/bin/env python
"""Where the point-mass solve's time goes: the throughput configuration (shear+gust, float64,
largest N) against variants of it (saving, step/jump times, solver, devices, tolerance, fixed
steps, chunks), each with its error against a 1e-10 reference, all measured in this run; and
a split of the run time into vector field and solver. See README.md.

    python benchmarks/bench_point_mass_variants.py [--sizes 10000] [--scipy-n 20]
"""

import argparse

import _harness as h
import _point_mass as pm
import diffrax
import numpy as np

EV = pm.EVALS_PER_STEP


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    pm.add_flight_args(p)  # the variants run at the largest N
    p.add_argument("--pairs", type=int, help="interleaved solve/ceiling rounds (4)")
    p.add_argument("--only", nargs="+", help="run only the variants whose label has one of these")
    return pm.defaults(p.parse_args(argv), [10000])


def variants(s, f: pm.Flight, steps_max: int, per_device: int) -> list:
    """(label, simulate options, placement, chunk); placement: sharded (True), one device
    (False) or ``"spmd"``: jit(vmap) over sharded inputs, one loop partitioned by XLA."""
    other = "tsit5" if s.solver == "unrolled" else "unrolled"
    pid = lambda **kw: diffrax.PIDController(rtol=s.rtol, atol=s.atol, **kw)
    out = [
        ("ts = 61 points (1 Hz) instead of 2", dict(ts=np.linspace(0.0, pm.T1, 61)), True, 0),
        ("no step_ts (schedule breakpoints not given)", dict(stepsize_controller=pid()), True, 0),
        (
            "breakpoints as jump_ts (first stage re-evaluated after each)",
            dict(stepsize_controller=pid(jump_ts=np.asarray(f.controls.times))),
            True,
            0,
        ),
        (f"the other solver: {other}", dict(solver=pm.SOLVERS[other]()), True, 0),
        ("one XLA device (batch not sharded)", {}, False, 0),
        ("jit(vmap) SPMD-partitioned, no shard_map", {}, "spmd", 0),
        ("rtol = atol = 1e-4", dict(rtol=1e-4, atol=1e-4), True, 0),
        ("rtol = atol = 1e-8", dict(rtol=1e-8, atol=1e-8), True, 0),
        (
            f"fixed step dt = 60 s/{steps_max} (cost per step only)",
            dict(stepsize_controller=diffrax.ConstantStepSize(), dt0=pm.T1 / steps_max),
            True,
            0,
        ),
    ]
    for chunk in (1000, 250):
        if chunk < per_device and per_device % chunk == 0:
            out.append((f"lax.map over vmapped chunks of {chunk} per device", {}, True, chunk))
    return out


def measure(s) -> dict:
    pm.header(s, "variants of the batched solve")
    f, n, k = pm.flight(), max(s.sizes), s.scipy_n
    winds64 = pm.build_winds(max(n, k), s.seed, "shear+gust", s.modes)
    w = h.take(winds64, slice(0, n))
    states = pm.sample_states(f, n, s.seed)
    run = pm.run_config(f, s, "shear+gust", "float64", w)
    main = pm.best_with_pairs(
        run.stats, pm.ceiling(f, "float64", w, states, solve=run, pairs=s.pairs)
    )
    main["label"] = "as in the table (step_ts, ts = [0, 60])"
    sp = pm.scipy_flights(f, h.take(winds64, slice(0, k)), s.rtol, s.atol)
    ref = pm.reference(f, s.solver, h.take(winds64, slice(0, k))) if k <= n else None
    rows = [main]
    if ref is not None:
        main["error_vs_reference"] = pm.errors(run.final_position, ref["final_position"])
    per_device = n // (run.stats["devices"])
    for label, kw, placed, chunk in variants(s, f, main["steps_max"], per_device):
        if s.only and not any(x in label for x in s.only):
            continue
        v = pm.run_config(
            f,
            s,
            "shear+gust",
            "float64",
            w,
            sharded=bool(placed),
            label=label,
            shard_map=placed != "spmd",
            chunk=chunk,
            **kw,
        )
        row = v.stats
        if placed:
            row.update({x: main[x] for x in ("ceiling_evals_per_s", "ceiling_loop_evals_per_s")})
        else:
            row.update(pm.ceiling(f, "float64", w, states, sharded=False))
        if ref is not None:
            row["error_vs_reference"] = pm.errors(v.final_position, ref["final_position"])
        rows.append(row)
        print(
            f"  {label:<52} {row['traj_per_s']:8.1f} traj/s  steps {row['steps_mean']:.1f}/"
            f"{row['steps_max']}  run {row['run_s']:.3f} s  dev {row['devices']}  ok "
            f"{row['succeeded']}/{n}  load {row['load']:.2f}",
            flush=True,
        )
    return dict(rows=rows, scipy_traj_per_s=sp["traj_per_s"], time_split=time_split(rows))


def time_split(rows: list) -> dict:
    """The table row's run time as vector field on useful steps, on lanes waiting for the
    slowest (lockstep), and the rest (solver, controller, saving)."""
    main, n = rows[0], rows[0]["n"]
    vf_rate = max(main["ceiling_evals_per_s"], main["ceiling_loop_evals_per_s"])
    useful = n * main["steps_mean"] * EV / vf_rate
    lock = n * main["steps_max"] * EV / vf_rate
    fixed = next((r for r in rows if r["label"].startswith("fixed step")), None)
    if fixed is None:  # --only without the fixed-step variant
        return None
    return dict(
        vf_rate=vf_rate,
        run_s=main["run_s"],
        vf_useful_s=useful,
        vf_lockstep_extra_s=lock - useful,
        solver_overhead_s=main["run_s"] - lock,
        fixed_step_ms_per_step=fixed["run_s"] / fixed["steps_max"] * 1e3,
        vf_ms_per_step_at_ceiling=n * EV / vf_rate * 1e3,
        adaptive_ms_per_step=main["run_s"] / main["steps_max"] * 1e3,
    )


def report(s, res: dict) -> None:
    print(
        f"\nVariants (shear+gust, float64, N = {max(s.sizes)}; error vs the 1e-10 reference "
        f"over K = {s.scipy_n} fields; ratio = Mev/s / ceil):"
    )
    for r in res["rows"]:
        e = r.get("error_vs_reference")
        err = f"{e['median_m']:8.4f} {e['max_m']:8.3f}" if e else ""
        print(
            f"  {r['label']:<52} dev {r['devices']} {r['traj_per_s']:8.1f} traj/s  steps "
            f"{r['steps_mean']:6.1f}/{r['steps_max']:<4} run {r['run_s']:7.3f} s  ratio "
            f"{r['evals_per_s'] / r['ceiling_evals_per_s']:5.2f}  x scipy "
            f"{r['traj_per_s'] / res['scipy_traj_per_s']:6.1f}  err median/max m {err}"
        )
    t = res["time_split"]
    if t is None:
        return
    print(
        f"  where the time goes (vector field at {t['vf_rate'] / 1e6:.2f} M evaluations/s, "
        "the faster of ceil and ceil*):"
    )
    print(
        f"    run {t['run_s']:.3f} s = vector field on useful steps {t['vf_useful_s']:.3f} s + "
        f"on lanes already done (lockstep) {t['vf_lockstep_extra_s']:.3f} s + solver/"
        f"controller/saving {t['solver_overhead_s']:.3f} s"
    )
    print(
        f"    fixed-step Tsit5: {t['fixed_step_ms_per_step']:.2f} ms per step, of which {EV} "
        f"vector-field calls would take {t['vf_ms_per_step_at_ceiling']:.2f} ms at the "
        f"ceiling; adaptive: {t['adaptive_ms_per_step']:.2f} ms per (lockstep) step"
    )


if __name__ == "__main__":
    h.main(parse_args, measure, report, pm.configure)
