#!/usr/bin/env python
"""Point-mass accuracy at equal tolerance: the final positions of jaxaero (float64 and
float32) and of SciPy's RK45 at the same rtol/atol, against a jaxaero rtol = atol = 1e-10
reference (itself checked against SciPy's DOP853 at 1e-10). See README.md.

    python benchmarks/bench_point_mass_accuracy.py [--scipy-n 20] [--quick]
"""

import argparse

import _harness as h
import _point_mass as pm
import jax
import jax.numpy as jnp
import numpy as np


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    # --sizes: only the largest matters, the fields are drawn for max(N, K) as in the
    # throughput script, so that both see the same realisations.
    pm.add_flight_args(p)
    p.add_argument("--family", choices=("shear+gust", "+turbulence", "both"), default="both")
    p.add_argument("--quick", action="store_true", help="K = 2 fields, 8 modes")
    return pm.defaults(p.parse_args(argv), [10000])


def float64_in_float32_program(f: pm.Flight, s, winds64) -> dict:
    """Where float64 appears in the jaxpr of the float32 solve (batch of 4)."""
    f32 = pm.Flight(*h.cast_floats(tuple(f), jnp.float32))
    fly = pm.make_fly(f32, s.solver, rtol=s.rtol, atol=s.atol, shard_map=False)
    w = h.cast_floats(h.take(winds64, slice(0, 4)), jnp.float32)
    count, largest = 0, ()

    def walk(jaxpr):
        nonlocal count, largest
        for eqn in jaxpr.eqns:
            for v in eqn.outvars:
                aval = getattr(v, "aval", None)
                if getattr(aval, "dtype", None) == jnp.float64:
                    count += 1
                    largest = max(largest, tuple(aval.shape), key=lambda x: int(np.prod(x)))
            for param in eqn.params.values():
                for sub in param if isinstance(param, tuple | list) else (param,):
                    sub = getattr(sub, "jaxpr", sub)
                    if hasattr(sub, "eqns"):
                        walk(sub)

    walk(jax.make_jaxpr(fly)(w).jaxpr)
    return dict(
        equations=count,
        largest_shape=list(largest),
        state_math_in_float32=int(np.prod(largest)) <= 4,
    )


def measure(s) -> dict:
    pm.header(s, "accuracy at equal tolerance, vs SciPy RK45")
    f, k = pm.flight(), s.scipy_n
    families = pm.FAMILIES if s.family == "both" else (s.family,)
    out = {}
    for family in families:
        winds64 = pm.build_winds(max(max(s.sizes), k), s.seed, family, s.modes)
        winds_k = h.take(winds64, slice(0, k))
        sp = pm.scipy_flights(f, winds_k, s.rtol, s.atol, passes=1)
        acc = dict(k=k, scipy_rk45_flights_per_s=sp["traj_per_s"])
        jax_pos = {}
        # jaxaero flies the K fields inside the throughput script's largest batch: float32
        # rounding depends on the batch's layout (its final positions move by ~0.1 m).
        n = max(s.sizes) if max(s.sizes) >= k else k
        for dtype in pm.DTYPES:
            fd = pm.Flight(*h.cast_floats(tuple(f), pm.DTYPES[dtype]))
            fly = pm.make_fly(fd, s.solver, rtol=s.rtol, atol=s.atol)
            w, _ = h.shard_batch(h.cast_floats(h.take(winds64, slice(0, n)), pm.DTYPES[dtype]))
            jax_pos[dtype] = np.asarray(fly(w)["final_position"])[:k]
            d = np.abs(sp["final_position"] - jax_pos[dtype]).max()
            acc[f"scipy_vs_jaxaero_{dtype}_max_m"] = float(d)
        if not s.quick:
            ref = pm.reference(f, s.solver, winds_k)
            n_check = min(2, k)  # an independent check of the reference itself
            dop = pm.scipy_flights(
                f, h.take(winds_k, slice(0, n_check)), 1e-10, 1e-10, "DOP853", passes=1
            )
            d = np.abs(dop["final_position"] - ref["final_position"][:n_check]).max()
            acc.update(
                reference_steps_mean=ref["steps_mean"],
                reference_vs_scipy_dop853_1e10_max_m=float(d),
                scipy_rk45_vs_reference=pm.errors(sp["final_position"], ref["final_position"]),
            )
            for dtype, pos in jax_pos.items():
                acc[f"jaxaero_{dtype}_vs_reference"] = pm.errors(pos, ref["final_position"])
        acc["float32_program"] = float64_in_float32_program(f, s, winds64)
        out[family] = acc
    return out


def report(s, res: dict) -> None:
    print(
        f"\nAccuracy of the final position (m) over K = {s.scipy_n} fields; reference: "
        "jaxaero float64 Tsit5 at rtol = atol = 1e-10:"
    )
    for family, acc in res.items():
        parts = [
            f"scipy RK45 vs jaxaero {d} (same tol): {acc[f'scipy_vs_jaxaero_{d}_max_m']:.3f} max"
            for d in pm.DTYPES
        ]
        if "scipy_rk45_vs_reference" in acc:
            e = acc["scipy_rk45_vs_reference"]
            parts.append(
                "reference vs scipy DOP853 1e-10: "
                f"{acc['reference_vs_scipy_dop853_1e10_max_m']:.2e} max"
            )
            parts.append(
                f"vs reference: scipy RK45 max {e['max_m']:.3f} / median {e['median_m']:.3f}"
            )
            for d in pm.DTYPES:
                e = acc[f"jaxaero_{d}_vs_reference"]
                parts.append(
                    f"vs reference: jaxaero {d} max {e['max_m']:.3f} / median {e['median_m']:.3f}"
                )
        else:
            parts.append("no tight-tolerance reference (--quick)")
        print(f"  {family:<12} " + ";\n               ".join(parts))
        c = acc["float32_program"]
        print(
            f"  float32 program ({family}): float64 appears in {c['equations']} jaxpr "
            f"equations, largest float64 value of shape {tuple(c['largest_shape'])} (batch "
            f"of 4) -> state arithmetic in float32: {c['state_math_in_float32']}"
        )


if __name__ == "__main__":
    h.main(parse_args, measure, report, pm.configure)
