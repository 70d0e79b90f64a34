"""A small sweep shared by the sweep tests, in-process and in subprocesses.

    python tests/sweep_case.py OUT [--devices K] [--kill-after CHUNK] [--resume]
                                   [--coordinator HOST:PORT --num-processes P --process-id I]

runs the sweep ``CASE`` (12 samples, chunks of 4) and writes OUT. ``--kill-after C`` makes the
process SIGKILL itself right after chunk C is written (an interrupted sweep). ``--devices K``
must be set before JAX starts, so it is read from the command line first.
"""

import argparse
import math
import os
import signal
import sys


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


def main():
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("--devices", type=int, default=1)
    p.add_argument("--kill-after", type=int)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--coordinator")
    p.add_argument("--num-processes", type=int)
    p.add_argument("--process-id", type=int)
    args = p.parse_args()
    os.environ["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={args.devices}"
    import jax

    jax.config.update("jax_enable_x64", True)
    if args.coordinator:
        jax.distributed.initialize(args.coordinator, args.num_processes, args.process_id)
    import jaxaero as ja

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
