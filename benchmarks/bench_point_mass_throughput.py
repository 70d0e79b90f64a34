#!/usr/bin/env python
"""Point-mass throughput: flights/s of one vmapped, jitted ``simulate`` over N wind fields,
against the batched vector field alone (its ceiling) and against SciPy's ``solve_ivp``
flying the same flights one by one, all measured in this run. See README.md.

    python benchmarks/bench_point_mass_throughput.py [--sizes 1 100 1000 10000] [--quick]
"""

import argparse

import _harness as h
import _point_mass as pm
import numpy as np

TARGET = dict(
    family="shear+gust",
    dtype="float64",
    n=10000,
    traj_per_s=5000.0,
    ceiling_factor=2.0,
    scipy_factor=200.0,
)


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    pm.add_flight_args(p)
    p.add_argument("--dtype", choices=("float64", "float32", "both"), default="both")
    p.add_argument("--family", choices=("shear+gust", "+turbulence", "both"), default="both")
    p.add_argument("--pairs", type=int, help="interleaved solve/ceiling rounds (4; quick 0)")
    p.add_argument("--quick", action="store_true", help="N = 32, 8 modes, 2 scipy flights")
    return pm.defaults(p.parse_args(argv), [1, 100, 1000, 10000])


def measure(s) -> dict:
    pm.header(s, "throughput vs vector-field ceiling and vs SciPy")
    f = pm.flight()
    families = pm.FAMILIES if s.family == "both" else (s.family,)
    dtypes = ("float64", "float32") if s.dtype == "both" else (s.dtype,)
    sizes = sorted(set(s.sizes))
    states = pm.sample_states(f, max(sizes), s.seed)
    rows, scipy, finals = [], {}, {}
    for family in families:
        winds64 = pm.build_winds(max(max(sizes), s.scipy_n), s.seed, family, s.modes)
        for dtype in dtypes:
            for n in sizes:
                w = h.take(winds64, slice(0, n))
                run = pm.run_config(f, s, family, dtype, w)
                c = pm.ceiling(f, dtype, w, states, solve=run, pairs=s.pairs)
                row = pm.best_with_pairs(run.stats, c)
                if dtype == "float32" and row["output_dtype"] != "float32":
                    raise RuntimeError(f"float32 run produced {row['output_dtype']} output")
                finals[(family, dtype, n)] = run.final_position
                rows.append(row)
                print(
                    f"  {family:<12} {dtype} N={n:<6} {row['traj_per_s']:9.1f} traj/s  steps "
                    f"{row['steps_mean']:.1f}/{row['steps_max']}  ok {row['succeeded']}/{n}  "
                    f"compile {row['compile_s']:.1f} s  run {row['run_s']:.4f} s "
                    f"x{row['runs']}  load {row['load']:.2f}",
                    flush=True,
                )
        sp = pm.scipy_flights(f, h.take(winds64, slice(0, s.scipy_n)), s.rtol, s.atol)
        scipy[family] = {k: v for k, v in sp.items() if k != "final_position"}
    for r in rows:
        r["ratio_to_ceiling"] = r["evals_per_s"] / r["ceiling_evals_per_s"]
        r["ratio_to_ceiling_loop"] = r["evals_per_s"] / r["ceiling_loop_evals_per_s"]
        best_ceiling = max(r["ceiling_evals_per_s"], r["ceiling_loop_evals_per_s"])
        r["vf_share"] = r["n"] * r["steps_max"] * pm.EVALS_PER_STEP / best_ceiling / r["run_s"]
        r["speedup_vs_scipy"] = r["traj_per_s"] / scipy[r["family"]]["traj_per_s"]
        f64 = finals.get((r["family"], "float64", r["n"]))
        if r["dtype"] == "float32" and f64 is not None:
            d = finals[(r["family"], "float32", r["n"])].astype(np.float64) - f64
            r["f32_vs_f64_max_m"] = float(np.abs(d).max())
    return dict(rows=rows, scipy=scipy)


def rate(x):
    return f"{x / 1e6:7.2f}" if x >= 1e4 else f"{x / 1e6:7.4f}"


def report(s, res: dict) -> None:
    print(
        f"\nRESULTS  (Mev/s: vector-field evaluations/s in the solve, N*mean steps*"
        f"{pm.EVALS_PER_STEP}/run; ceil: jit(vmap(vector_field)) over N states, one call; "
        "ceil*: called repeatedly in one program; ratio = Mev/s / ceil; vf%: share of the "
        "run the vector field accounts for at N*max steps; x scipy: flights/s over SciPy "
        "RK45's; f32 dx: max |final position f32 - f64|, m)"
    )
    head = (
        f"{'family':<12} {'dtype':<7} {'N':>6} {'dev':>3} {'ok/N':>11} {'compile':>8} "
        f"{'run s':>8} {'traj/s':>9} {'steps':>11} {'Mev/s':>7} {'ceil':>7} {'ratio':>6} "
        f"{'ceil*':>7} {'ratio*':>6} {'vf%':>5} {'x scipy':>8} {'f32 dx m':>9}"
    )
    print(head + "\n" + "-" * len(head))
    for r in res["rows"]:
        dx = r.get("f32_vs_f64_max_m")
        print(
            f"{r['family']:<12} {r['dtype']:<7} {r['n']:>6} {r['devices']:>3} "
            f"{str(r['succeeded']) + '/' + str(r['n']):>11} {r['compile_s']:8.2f} "
            f"{r['run_s']:8.4f} {r['traj_per_s']:9.1f} {r['steps_mean']:6.1f}/"
            f"{r['steps_max']:<4} {rate(r['evals_per_s'])} {rate(r['ceiling_evals_per_s'])} "
            f"{r['ratio_to_ceiling']:6.2f} {rate(r['ceiling_loop_evals_per_s'])} "
            f"{r['ratio_to_ceiling_loop']:6.2f} {100 * r['vf_share']:5.0f} "
            f"{r['speedup_vs_scipy']:8.1f} " + (f"{dx:9.3f}" if dx is not None else "")
        )
    print(
        "\nSciPy baseline (solve_ivp RK45, float64, one flight at a time, jitted jaxaero "
        "vector field):"
    )
    for family, sp in res["scipy"].items():
        print(
            f"  {family:<12} {sp['seconds_per_flight'] * 1e3:7.1f} ms/flight = "
            f"{sp['traj_per_s']:6.1f} flights/s; {sp['nfev_per_flight']:.0f} evaluations/"
            f"flight; {sp['call_us']:.1f} us per call; {sp['succeeded']}/{sp['flown']} "
            "succeeded"
        )
    t = TARGET
    row = next(
        (
            r
            for r in res["rows"]
            if (r["family"], r["dtype"], r["n"]) == (t["family"], t["dtype"], t["n"])
        ),
        None,
    )
    print(f"\nTargets (issue): {t['family']}, {t['dtype']}, N = {t['n']}")
    res["targets"] = []
    if row is None:
        print("  not measured (run with --sizes ... 10000 and float64, shear+gust)")
        return
    sp = res["scipy"][row["family"]]["traj_per_s"]
    checks = [
        (
            f">= {t['traj_per_s']:.0f} flights/s",
            row["traj_per_s"] >= t["traj_per_s"],
            f"{row['traj_per_s']:.0f} flights/s",
        ),
        (
            f"within {t['ceiling_factor']:.0f}x of the vector-field ceiling",
            row["evals_per_s"] * t["ceiling_factor"] >= row["ceiling_evals_per_s"],
            f"{row['ceiling_evals_per_s'] / row['evals_per_s']:.2f}x below",
        ),
        (
            f">= {t['scipy_factor']:.0f}x the scipy loop",
            row["traj_per_s"] / sp >= t["scipy_factor"],
            f"{row['traj_per_s'] / sp:.0f}x ({sp:.1f} flights/s)",
        ),
    ]
    for what, ok, measured in checks:
        print(f"  {'PASS' if ok else 'FAIL'}  {what:<42} measured {measured}")
        res["targets"].append(dict(target=what, passed=bool(ok), measured=measured))


if __name__ == "__main__":
    h.main(parse_args, measure, report, pm.configure)
