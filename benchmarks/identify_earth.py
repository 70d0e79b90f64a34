#!/usr/bin/env python
"""Comparison (not a test): why a flat-Earth fit of a JSBSim log biases the side-force
derivatives (issue 16, item 3), and that the Earth JSBSim flies removes the bias.

**The log.** JSBSim (its WGS-84, rotating Earth) flies the linear-derivative glider of
``tests/jsbsim_linear`` as a small-aircraft flight test would be flown: 47° N, 2 000 m,
42 m/s, an untrimmed start (α 0.03 rad above the glide trim), a 3-2-1-1 elevator input
(0.02 rad, 0.6 s unit, from 1 s), an aileron doublet at 8 s and a rudder doublet at 12 s
(0.04 rad), 20 s, Adams-Bashforth 5 at 200 Hz, logged at 50 Hz: airspeed, α, β, p, q, r,
Euler angles and altitude. No accelerometers; noise-free.

**The fit.** ``jaxaero.identify`` (output error) of 14 derivatives, started from the
truth (the glider's own values), with the initial state from the first sample, once with
``FlatEarth()`` and once with ``WGS84(origin_latitude=47°)``. Printed: each estimate's
error in %, and the side-force and Coriolis accelerations along the flight.

**Measured** (2026-12-17, 2-core VM, other sessions running; float64):

============  =========  ==========
derivative    FlatEarth  WGS84
============  =========  ==========
CY_beta       −2.82 %    −0.02 %
CY_dr         −1.82 %     0.00 %
Cl_r          −1.90 %     0.01 %
CL_de         +2.29 %     0.03 %
others        ≤ 0.83 %   ≤ 0.01 %
============  =========  ==========

The Coriolis acceleration ``2 Ω sin φ V`` = 4.5e-3 m/s² sideways is 13 % of the RMS side
force per unit mass of these small lateral manoeuvres (3.5e-2 m/s²): gravity-sized effects
of the rotating Earth are 1e-4 g, but the side force is small too. Without lateral
accelerometers, the fit explains that sideways push with C_Y (and, through the coupled
motion, C_l_r). Fit a log in the Earth it was flown in (for real flights too).

Run: ``python benchmarks/identify_earth.py`` (about 5 minutes; needs ``jsbsim``).
"""

import sys
import tempfile
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jsbsim  # noqa: E402
import numpy as np  # noqa: E402

import jaxaero as ja  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from glider_case import AREA, MASS, doublet, glide_trim, glider, three_two_one_one  # noqa: E402
from test_identify import (  # noqa: E402
    FT,
    JSBSIM_COEFFICIENTS,
    JSBSIM_ROOT,
    OUTPUT_DIRECTIVE,
)

LATITUDE, ALTITUDE, AIRSPEED, DURATION, RATE = 47.0, 2000.0, 42.0, 20.0, 50.0
PARAMS = ["CL_alpha", "CL_de", "Cm_alpha", "Cm_q", "Cm_de", "CY_beta", "CY_dr", "Cl_beta",
          "Cl_p", "Cl_r", "Cl_da", "Cn_beta", "Cn_r", "Cn_dr"]  # fmt: skip
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw", "altitude")
OMEGA = 7.292115e-5  # rad/s, the Earth's rotation (WGS-84)


def manoeuvre(t, elevator0):
    """3-2-1-1 elevator from 1 s, aileron doublet at 8 s, rudder doublet at 12 s (rad)."""
    de = three_two_one_one(t, start=1.0, unit=0.6, amplitude=0.02)
    da = doublet(t, start=8.0, half=0.5, amplitude=0.04)
    dr = doublet(t, start=12.0, half=0.5, amplitude=0.04)
    return elevator0 + de, da, dr


def jsbsim_log(folder: Path) -> ja.FlightLog:
    """JSBSim's flight of the glider, logged by a CSV output directive (as in the tests)."""
    c = JSBSIM_COEFFICIENTS
    alpha, gamma, elevator0 = glide_trim(c, airspeed=AIRSPEED, altitude=ALTITUDE)
    csv = folder / "log.csv"
    directive = folder / "output.xml"
    directive.write_text(OUTPUT_DIRECTIVE.format(path=csv, rate=int(RATE)))
    fdm = jsbsim.FGFDMExec(root_dir=str(JSBSIM_ROOT))
    fdm.set_debug_level(0)
    fdm.load_model("linear")
    dt = 1.0 / 200.0
    fdm.set_dt(dt)
    fdm.set_output_directive(str(directive))
    for k in ("rate/rotational", "rate/translational", "position/rotational",
              "position/translational"):  # fmt: skip
        fdm[f"simulation/integrator/{k}"] = 9  # Adams-Bashforth 5
    ts = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    de, da, dr = manoeuvre(ts, elevator0)

    def surfaces(t):
        fdm["fcs/elevator-pos-rad"] = np.interp(t, ts, de)
        fdm["fcs/right-aileron-pos-rad"] = np.interp(t, ts, da)
        fdm["fcs/left-aileron-pos-rad"] = -np.interp(t, ts, da)
        fdm["fcs/rudder-pos-rad"] = np.interp(t, ts, dr)

    ic = {"ic/lat-geod-deg": LATITUDE, "ic/long-gc-deg": 10.0, "ic/h-sl-ft": ALTITUDE / FT,
          "ic/vt-fps": AIRSPEED / FT, "ic/alpha-rad": alpha + 0.03, "ic/beta-rad": 0.0,
          "ic/gamma-rad": gamma, "ic/phi-rad": 0.0, "ic/psi-true-rad": 0.0}  # fmt: skip
    for k, v in ic.items():
        fdm[k] = v
    surfaces(0.0)
    fdm.run_ic()
    for i in range(1, int(round(DURATION / dt)) + 1):
        surfaces(i * dt)
        fdm.run()
    fdm = None  # releases the executive, which closes (flushes) the CSV
    return ja.FlightLog.from_jsbsim_csv(csv)


def side_force_accelerations(log) -> tuple[float, float]:
    """RMS side force per unit mass of the true derivatives, and the Coriolis one (m/s²)."""
    c = JSBSIM_COEFFICIENTS
    v, b = log["airspeed"], 8.0
    rho = float(ja.US76()(ALTITUDE).density)
    cy = (
        c["CY_beta"] * log["beta"]
        + (c["CY_p"] * log["p"] + c["CY_r"] * log["r"]) * b / (2 * v)
        + c["CY_dr"] * log["rudder"]
    )
    side = 0.5 * rho * v**2 * AREA * cy / MASS
    coriolis = 2 * OMEGA * np.sin(np.radians(LATITUDE)) * v
    return float(np.sqrt(np.mean(side**2))), float(np.mean(coriolis))


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        log = jsbsim_log(Path(folder))
    side, coriolis = side_force_accelerations(log)
    print(
        f"side force per unit mass: RMS {side:.2e} m/s²; Coriolis 2 Ω sin φ V {coriolis:.2e} "
        f"m/s² ({100 * coriolis / side:.0f} % of it)"
    )
    earths = {
        "FlatEarth": ja.FlatEarth(),
        "WGS84": ja.WGS84(origin_latitude=float(np.radians(LATITUDE))),
    }
    errors = {}
    for name, earth in earths.items():
        model = ja.SixDofSequential(glider(JSBSIM_COEFFICIENTS), earth=earth)
        start = time.perf_counter()
        fit = ja.identify(model, log, PARAMS, signals=SIGNALS)
        took = time.perf_counter() - start
        print(f"{name}: {'converged' if fit.success else 'NOT converged'} in {took:.0f} s")
        errors[name] = {n: 100 * (fit.values[n] / JSBSIM_COEFFICIENTS[n] - 1) for n in PARAMS}
    print(f"{'derivative':12s}" + "".join(f"{n:>12s}" for n in earths))
    for n in PARAMS:
        print(f"{n:12s}" + "".join(f"{errors[e][n]:+11.2f}%" for e in earths))


if __name__ == "__main__":
    main()
