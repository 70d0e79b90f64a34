"""A small sweep shared by the sweep tests, in-process and in subprocesses.

    python tests/sweep_case.py OUT [--devices K] [--kill-after CHUNK] [--resume]
                                   [--coordinator HOST:PORT --num-processes P --process-id I]
                                   [--late SECONDS] [--plain-initialize]
    python tests/sweep_case.py --compare A.nc B.nc

runs the sweep ``CASE`` (12 samples, chunks of 4) and writes OUT. ``--kill-after C`` makes the
process SIGKILL itself right after chunk C is written (an interrupted sweep). ``--devices K``
must be set before JAX starts, so it is read from the command line first. The processes
start as ``jaxaero sweep`` starts them (``jaxaero._sweep._distributed.start``);
``--plain-initialize``: with ``jax.distributed.initialize`` alone, as before issue 17.
``--late S``: the last process starts flying S seconds after the others, as when it
compiles the flight program that much longer on a loaded machine. ``--compare A B``
prints how two result files of the same sweep differ (e.g. run on 1 and on 4 devices).
"""

import argparse
import math
import os
import signal
import sys
import time


def case():
    import jax.numpy as jnp

    import jaxaero as ja
    from jaxaero import sampling as s

    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    wind = s.WindDistribution(
        steady=s.SteadyWind(speed=s.Uniform(0.0, 6.0), direction_rad=s.Uniform(0.0, 2 * math.pi)),
        gust=s.Gust(amplitude=s.Normal(2.0, 1.0), length=s.Uniform(50.0, 100.0),
                    start=s.Uniform(1.0, 3.0)),
        turbulence=s.Turbulence(sigma=s.Uniform(0.5, 1.5), length_scale=s.Fixed(300.0),
                                num_modes=4),
    )  # fmt: skip
    controls = ja.PointMassInputs(alpha=0.05, throttle=0.6)
    kwargs = dict(
        n=12,
        t1=4.0,
        key=7,
        controls=controls,
        outcomes=["final_position", "min_altitude", "max_load_factor"],
        ts=jnp.linspace(0.0, 4.0, 21),
        chunk_size=4,
        save_paths=True,
    )

    def y0(w):
        return model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=80.0, wind=w)

    return model, y0, wind, kwargs


def compare(a, b):
    """What is bit-identical between two result files of one sweep, and how far the rest is."""
    import json

    import numpy as np
    import xarray as xr

    ds, ref = xr.load_dataset(a), xr.load_dataset(b)
    params = set(json.loads(ref.attrs["parameters"]))
    same, differ = [], []
    for name in ref.data_vars:
        x, y = ds[name].values, ref[name].values
        if np.array_equal(x, y, equal_nan=np.issubdtype(y.dtype, np.floating)):
            same.append(name)
            continue
        ok = np.isfinite(x) & np.isfinite(y)
        if name == "sensitivity":  # one scale per outcome × parameter (the last two axes)
            x, y, ok = (v.reshape(-1, *v.shape[-2:]) for v in (x, y, ok))
            scale = np.max(np.where(ok, np.abs(y), 0.0), axis=0)
        else:
            scale = np.max(np.abs(y[ok])) if ok.any() else 0.0
        err = np.where(ok, np.abs(x - y), 0.0)
        normwise = np.max(np.max(err, axis=0) / np.where(scale > 0, scale, 1.0))
        big = ok & (np.abs(y) >= 1e-3 * scale)  # elementwise, where y is not ~0 for its kind
        rel = np.max(err[big] / np.abs(y[big])) if big.any() else 0.0
        kind = "parameter" if name in params else "data"
        differ.append(
            f"{name} ({kind}): max |difference| / max |value| {normwise:.1e}; "
            f"max relative difference {rel:.1e} (where |value| ≥ 1e-3 max |value|)"
        )
    print(f"{ref.sizes['sample']} samples; bit-identical: {', '.join(same)}")
    print("\n".join(differ) if differ else "every variable bit-identical")


def main():
    if sys.argv[1:2] == ["--compare"]:
        return compare(*sys.argv[2:4])
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("--devices", type=int, default=1)
    p.add_argument("--kill-after", type=int)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--coordinator")
    p.add_argument("--num-processes", type=int)
    p.add_argument("--process-id", type=int)
    p.add_argument("--late", type=float, default=0.0)
    p.add_argument("--plain-initialize", action="store_true")
    args = p.parse_args()
    # The device count added to the flags this process inherits (the test suite's, from
    # tests/conftest.py: XLA's faster-compiling CPU code generation), any count there replaced.
    inherited = [f for f in os.environ.get("XLA_FLAGS", "").split()
                 if not f.startswith("--xla_force_host_platform_device_count")]  # fmt: skip
    count = f"--xla_force_host_platform_device_count={args.devices}"
    os.environ["XLA_FLAGS"] = " ".join([*inherited, count])
    import jax

    jax.config.update("jax_enable_x64", True)
    if os.environ.get("JAXAERO_TEST_CACHE"):  # the test suite's persistent compilation cache
        jax.config.update("jax_compilation_cache_dir", os.environ["JAXAERO_TEST_CACHE"])
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    if args.coordinator and args.plain_initialize:
        jax.distributed.initialize(args.coordinator, args.num_processes, args.process_id)
    elif args.coordinator:
        from jaxaero._sweep._distributed import start

        start(args.coordinator, args.num_processes, args.process_id)
    import jaxaero as ja

    if args.late and jax.process_index() == jax.process_count() - 1:
        from jaxaero._sweep import _driver

        def late(run_chunk):
            def run(*a, **k):
                time.sleep(args.late)
                _driver.run_chunk = run_chunk
                return run_chunk(*a, **k)

            return run

        _driver.run_chunk = late(_driver.run_chunk)

    def callback(chunk, done, n):
        if args.kill_after is not None and chunk == args.kill_after:
            os.kill(os.getpid(), signal.SIGKILL)

    model, y0, wind, kwargs = case()
    result = ja.sweep(model, y0, wind, out=args.out, resume=args.resume, callback=callback,
                      progress=False, **kwargs)  # fmt: skip
    if jax.process_index() == 0:
        print(result.summary())
        print("devices", len(jax.devices()), "processes", jax.process_count())


if __name__ == "__main__":
    sys.exit(main())
