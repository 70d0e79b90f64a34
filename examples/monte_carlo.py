"""Monte Carlo wind sensitivity from Python: a Half-Cuban Eight through sampled wind fields.

    python examples/monte_carlo.py [--n 1000] [--seed 0] [--out sweep.nc]

The same job as ``jaxaero sweep`` (the command line), written with the library calls
it uses: a wind distribution (steady wind from a random direction, altitude shear, a
travelling 1−cos gust and frozen von Kármán turbulence with its own realisation per
sample), ``jaxaero.sweep`` (chunked, sharded over the devices, optionally written to a
NetCDF file), its summary, the 95 % dispersion ellipse of the exit point and the
ranking of the wind parameters by their effect (forward-mode sensitivities through
the solver, per sample).
"""

import argparse
import math

import jax
import numpy as np

import jaxaero as ja
from jaxaero import sampling as s

jax.config.update("jax_enable_x64", True)  # this script's choice; the library never sets it


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="number of wind fields (default 1000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", help="NetCDF result file (default: keep in memory)")
    args = parser.parse_args()
    if args.n < 1:
        parser.error("--n must be at least 1")

    wind = s.WindDistribution(
        steady=s.SteadyWind(speed=s.Uniform(0.0, 8.0), direction_rad=s.Uniform(0.0, 2 * math.pi)),
        shear=s.Shear(gradient_north=s.Normal(0.0, 0.005), gradient_east=s.Normal(0.0, 0.005)),
        gust=s.Gust(amplitude=s.Normal(2.0, 1.0), length=s.Uniform(50.0, 150.0),
                    start=s.Uniform(0.5, 2.5)),
        turbulence=s.Turbulence(sigma=s.Uniform(0.5, 2.0), length_scale=300.0),
    )  # fmt: skip
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    controls = ja.controls.half_cuban_eight()

    def start(w):  # the entry is air-relative in each sampled wind
        return model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=90.0, wind=w)

    result = ja.sweep(
        model,
        start,
        wind,
        n=args.n,
        key=args.seed,
        t1=float(controls.times[-1]),
        controls=controls,
        outcomes=["final_north", "final_east", "final_altitude", "min_altitude", "max_load_factor"],
        sensitivities=True,
        chunk_size=250,
        out=args.out,
    )
    print(result.summary())
    center, semi, angle = result.dispersion_ellipse("final_north", "final_east", 0.95)
    print(
        f"95 % dispersion ellipse of the exit point: centre {center.round(1)} m (north, east), "
        f"semi-axes {semi.round(1)} m, major axis at {np.degrees(angle):.0f} deg from north"
    )
    print("sensitivity of the exit point north (m per standard deviation of each parameter):")
    for name, value in result.sensitivity_ranking()["final_north"]:
        print(f"  {name:>24s}: {value:8.2f}")


if __name__ == "__main__":
    main()
