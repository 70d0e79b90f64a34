#!/usr/bin/env python
"""F-16 accuracy: the final-position error of each tolerance against rtol = atol = 1e-10 over
32 wind fields, float64 and float32, and the loosest tolerance within ``--accuracy`` metres
(the one the throughput scripts use); and whether the float32 program stays float32.

    python benchmarks/bench_six_dof_accuracy.py [--accuracy 1.0] [--fields 32] [--quick]
"""

import argparse
import re
from collections import Counter

import _harness as h
import _six_dof as sd
import jax
import jax.numpy as jnp
import numpy as np

TOLERANCES = [3e-3, 2e-3, 1e-3, 3e-4, 1e-4, 1e-5, 1e-6]
# StableHLO ops that only carry or convert values (no float64 arithmetic).
PASS_THROUGH = {
    "constant",
    "convert",
    "while",
    "return",
    "call",
    "func",
    "optimization_barrier",
    "tuple",
    "get_tuple_element",
    "?",
}


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sd.add_flight_args(p, tol=False)
    p.add_argument("--accuracy", type=float, default=1.0, help="final-position error, m")
    p.add_argument("--fields", type=int, help="wind fields (32; quick 2)")
    p.add_argument("--tolerances", type=float, nargs="+", help="rtol = atol to try")
    return sd.defaults(p.parse_args(argv), fields=(2, 32), tolerances=([3e-4, 1e-4], TOLERANCES))


def sweep(f: sd.Flight, s, winds, tolerances, ref=None):
    """Final-position error of each tolerance against ``ref`` (or a new 1e-10 run)."""
    fn = lambda w, tol: sd.final_outputs(f, s, w, tol, max_steps=200_000)
    dtype = jax.tree.leaves(f.y0)[0].dtype
    compiled, _ = h.compile_timed(
        jax.jit(jax.vmap(fn, in_axes=(0, None))), winds, jnp.asarray(1e-4, dtype)
    )
    if ref is None:
        best = h.best_of(compiled, winds, jnp.asarray(1e-10, dtype))
        ref = dict(
            position=np.asarray(best.out["position"], np.float64),
            seconds=best.seconds,
            steps=np.asarray(best.out["num_steps"]),
            success=int(np.sum(best.out["success"])),
        )
    rows = []
    for tol in tolerances:
        out = jax.block_until_ready(compiled(winds, jnp.asarray(tol, dtype)))
        err = np.linalg.norm(np.asarray(out["position"], np.float64) - ref["position"], axis=-1)
        rows.append(
            dict(
                dtype=str(dtype),
                tol=tol,
                err_max_m=float(err.max()),
                err_median_m=float(np.median(err)),
                steps_mean=float(np.mean(out["num_steps"])),
                rejected_mean=float(np.mean(out["rejected"])),
                success=int(np.sum(out["success"])),
            )
        )
    return rows, ref


def float64_ops(lowered_text: str) -> dict:
    """Op names on the lines of a StableHLO module that mention f64 (by count)."""
    ops = Counter()
    for line in lowered_text.splitlines():
        if "f64" in line:
            m = re.search(r"(stablehlo|func|chlo|mhlo)\.([a-z_]+)", line)
            ops[m.group(2) if m else "?"] += 1
    return dict(ops)


def leak_under_x64(f: sd.Flight, wind) -> dict:
    """Vector-field leaves that come out float64 when float32 inputs are traced under x64."""
    f32, w = sd.cast(f, np.float32), h.cast_floats(wind, np.float32)
    d = jax.eval_shape(lambda: f32.model.vector_field(jnp.float32(1.0), f32.y0, w, f32.controls))
    th = jax.eval_shape(
        lambda: f32.model.aircraft.thrust(
            jnp.float32(0.2),
            jnp.float32(150.0),
            jnp.float32(0.9),
            mach=jnp.float32(0.45),
            altitude=jnp.float32(3000.0),
            state=jnp.float32(12.0),
        )
    )
    leaks = [
        jax.tree_util.keystr(p)
        for p, x in jax.tree_util.tree_leaves_with_path(d)
        if x.dtype != jnp.float32
    ]
    return dict(vector_field_f64_leaves=leaks, thrust_dtype=str(th.dtype))


def measure(s) -> dict:
    f = sd.header(s, "accuracy against a 1e-10 reference")
    print(f"\n== Accuracy: final-position error vs rtol = atol = 1e-10, {s.fields} fields ==")
    winds = sd.wind_batch(s.fields, s.seed + 1000, s.modes)
    rows64, ref = sweep(f, s, winds, s.tolerances)
    print(
        f"  reference: {ref['seconds']:.1f} s, steps {ref['steps'].tolist()}, success "
        f"{ref['success']}/{s.fields}"
    )
    rows32, res = [], dict(leak_under_x64=leak_under_x64(f, h.take(winds, 0)))
    if not s.quick:
        with jax.enable_x64(False):
            rows32, _ = sweep(
                sd.cast(f, np.float32), s, h.cast_floats(winds, np.float32), s.tolerances, ref=ref
            )
    choose = lambda rows: max(
        [r["tol"] for r in rows if r["err_max_m"] <= s.accuracy and r["success"] == s.fields]
        or [min(r["tol"] for r in rows)]
    )
    res.update(accuracy=rows64 + rows32, chosen_tol=dict(float64=choose(rows64)))
    if rows32:
        res["chosen_tol"]["float32"] = tol32 = choose(rows32)
        with jax.enable_x64(False):
            ndev, f32 = len(jax.devices()), sd.cast(f, np.float32)
            probe = h.cast_floats(h.take(winds, slice(0, ndev)), np.float32)
            solve, _ = sd.batched_solve(f32, s, tol32, ndev)
            ops = float64_ops(solve.lower(probe).as_text())
        res["float32_program"] = dict(
            f64_lines_by_op=ops,
            f64_arithmetic={k: v for k, v in ops.items() if k not in PASS_THROUGH},
        )
    return res


def report(s, res: dict) -> None:
    for r in res["accuracy"]:
        print(
            f"  {r['dtype']} tol {r['tol']:.0e}: error max {r['err_max_m']:.3g} m, median "
            f"{r['err_median_m']:.3g} m; steps mean {r['steps_mean']:.0f} (rejected "
            f"{r['rejected_mean']:.0f}); success {r['success']}/{s.fields}"
        )
    c = res["chosen_tol"]
    print(
        f"  requirement: final position within {s.accuracy:g} m -> float64 rtol = atol = "
        f"{c['float64']:.0e}"
        + (f", float32 rtol = atol = {c['float32']:.0e}" if "float32" in c else "")
    )
    if "float32_program" in res:
        p = res["float32_program"]
        print(
            f"  float32 check: lowered program lines mentioning f64, by op: "
            f"{p['f64_lines_by_op']}; "
            f"float64 arithmetic: {p['f64_arithmetic'] or 'none'}"
        )
    leak = res["leak_under_x64"]
    print(
        f"  float32 built by casting under x64 instead: vector-field leaves that come out "
        f"float64: {leak['vector_field_f64_leaves']} (F16Engine.thrust returns "
        f"{leak['thrust_dtype']})"
    )


if __name__ == "__main__":
    h.main(parse_args, measure, report)
