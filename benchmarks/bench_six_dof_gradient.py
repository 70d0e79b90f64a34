#!/usr/bin/env python
"""F-16 gradient cost: ``vmap`` over N wind fields of ``jax.grad`` (default adjoint) of a
pitch-deviation loss with respect to all the aerodynamic tables, against the same loss
evaluated forward, timed alternately in this run (target: gradient <= 5x forward).

    python benchmarks/bench_six_dof_gradient.py [--flights-per-device 100] [--quick]
"""

import argparse

import _harness as h
import _six_dof as sd
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec


def parse_args(argv=None) -> tuple:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sd.add_flight_args(p)
    p.add_argument("--flights-per-device", type=int, help="100; quick 10")
    p.add_argument("--rounds", type=int, default=5, help="interleaved forward/gradient rounds")
    return sd.defaults(p.parse_args(argv), flights_per_device=(10, 100))


def measure(s) -> dict:
    f = sd.header(s, "gradient against forward")
    n = s.flights_per_device * len(jax.devices())
    print(f"\n== Gradient of a pitch-deviation loss w.r.t. all aero tables, N = {n} ==")
    winds = sd.wind_batch(n, s.seed, s.modes)
    tables = jax.tree.map(jnp.asarray, f.model.aircraft.aero.tables)
    ts = jnp.linspace(0.0, sd.T_FINAL, 61)

    def loss(tabs, wind):
        m = eqx.tree_at(lambda m: m.aircraft.aero.tables, f.model, tabs)
        tr = sd.fly(f._replace(model=m), s, wind, s.tol, ts=ts)
        return jnp.sum((tr.euler[:, 1] - f.controls.theta_ref) ** 2)

    # Reverse mode through diffrax's checkpointed while loop does not trace inside
    # jax.shard_map, so the SPMD partitioner splits the batch: jit(vmap) with the winds
    # placed along the device mesh, for the forward pass and the gradient alike.
    winds = jax.device_put(winds, NamedSharding(h.batch_mesh(), PartitionSpec("batch")))
    batched = lambda fn: jax.jit(jax.vmap(fn, in_axes=(None, 0)))
    fwd, fwd_compile = h.compile_timed(batched(loss), tables, winds)
    grd, grd_compile = h.compile_timed(batched(jax.grad(loss)), tables, winds)
    jax.block_until_ready((fwd(tables, winds), grd(tables, winds)))
    timed = h.interleaved(
        {"fwd": lambda: fwd(tables, winds), "grad": lambda: grd(tables, winds)}, s.rounds
    )
    fwd_s, grd_s = (min(x.seconds for x in timed[k]) for k in ("fwd", "grad"))
    leaves = {k: np.asarray(v) for k, v in timed["grad"][-1].value._asdict().items()}
    return dict(
        n=n,
        tol=s.tol,
        leaves=len(leaves),
        parameters=int(sum(v[0].size for v in leaves.values())),
        forward_compile_s=fwd_compile,
        grad_compile_s=grd_compile,
        forward_s=fwd_s,
        grad_s=grd_s,
        forward_ms_per_traj=fwd_s / n * 1e3,
        grad_ms_per_traj=grd_s / n * 1e3,
        ratio=grd_s / fwd_s,
        finite=bool(all(np.isfinite(v).all() for v in leaves.values())),
        zero_leaves=[k for k, v in leaves.items() if not np.any(v)],
        loss_mean=float(np.mean(timed["fwd"][-1].value)),
    )


def report(s, g: dict) -> None:
    print(
        f"  {g['leaves']} table leaves, {g['parameters']} numbers; forward "
        f"{g['forward_ms_per_traj']:.2f} ms/flight, grad {g['grad_ms_per_traj']:.2f} ms/flight "
        f"(all cores, best of {s.rounds} interleaved) -> ratio {g['ratio']:.2f}; compile "
        f"forward {g['forward_compile_s']:.1f} s, grad {g['grad_compile_s']:.1f} s; finite "
        f"{g['finite']}"
    )
    print(f"  leaves whose gradient is identically zero: {g['zero_leaves']}")
    ok = g["ratio"] <= 5.0
    print(
        f"  [{'PASS' if ok else 'FAIL'}] reverse-mode gradient / forward = {g['ratio']:.2f} "
        "(target <= 5)"
    )


if __name__ == "__main__":
    h.main(parse_args, measure, report)
