"""Parameter identification (``jaxaero.identify``) against known truths.

- Synthetic: the aerobatic aircraft's derivatives (as a glider: no engine, no stall
  blend, so that the same compiled fit serves the JSBSim test below) in
  ``SixDofSequential``, from an exact glide trim, with a 3-2-1-1 elevator input and
  aileron and rudder doublets, 12 s at 25 Hz, plus Gaussian sensor noise of realistic
  size. The truth is known, so the estimates must lie within 3 standard errors of it,
  and the Cramér–Rao standard errors must match the scatter of the estimates over
  repeated noise draws.
- JSBSim: a glider whose JSBSim aerodynamics are linear derivatives chosen here
  (``tests/jsbsim_linear/aircraft/linear/linear.xml``), flown by JSBSim with the same
  inputs, logged through a CSV output directive and read with
  ``FlightLog.from_jsbsim_csv``; identified derivatives within 2 % of the XML values:
  an independent check of the whole chain (conventions, measurement model, solver).
- Equation error: a start close enough that output error converges from it.
- Masked samples are left out (not read as the zeros they hold); bad input is refused
  with messages that say what to do.
"""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
import optimistix as optx
import pytest
from glider_case import (
    AEROBATIC,
    AIRSPEED,
    ALTITUDE,
    NOISE,
    doublet,
    glide_trim,
    glider,
    three_two_one_one,
)

import jaxaero as ja
from jaxaero import IdentificationResult, identify
from jaxaero.aircraft import AeroInput
from jaxaero.controls import Schedule
from jaxaero.io import FlightLog

RATE = 25.0  # Hz
DURATION = 12.0  # s
PARAMS = [
    "CL_alpha",
    "CL_de",
    "Cm_alpha",
    "Cm_q",
    "Cm_de",
    "Cl_p",
    "Cl_da",
    "Cn_beta",
    "Cn_r",
    "Cn_dr",
]
# The measured signals fitted, the same for both logs (one compiled fit for both).
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw", "ax", "ay", "az")
DRAWS = 8  # noise realisations for the standard-error check
# The derivatives written into tests/jsbsim_linear/aircraft/linear/linear.xml.
JSBSIM_COEFFICIENTS = dict(
    CL0=0.1,
    CL_alpha=4.8,
    CL_q=4.0,
    CL_de=0.4,
    CD0=0.03,
    CD_k=0.06,
    CY_beta=-0.35,
    CY_p=-0.04,
    CY_r=0.2,
    CY_dr=0.18,
    Cl_beta=-0.06,
    Cl_p=-0.45,
    Cl_r=0.1,
    Cl_da=-0.25,
    Cl_dr=0.015,
    Cm0=0.02,
    Cm_alpha=-0.6,
    Cm_q=-12.0,
    Cm_de=-1.2,
    Cn_beta=0.07,
    Cn_p=-0.03,
    Cn_r=-0.11,
    Cn_da=-0.01,
    Cn_dr=-0.07,
)
JSBSIM_ROOT = Path(__file__).resolve().parent / "jsbsim_linear"
FT = 0.3048


def manoeuvre(t, elevator0):
    """3-2-1-1 elevator (0.02 rad, 0.6 s unit, from 1 s), aileron and rudder doublets."""
    de = three_two_one_one(t, start=1.0, unit=0.6, amplitude=0.02)
    da = doublet(t, start=6.5, half=0.5, amplitude=0.04)
    dr = doublet(t, start=9.0, half=0.5, amplitude=0.04)
    return elevator0 + de, da, dr


def with_coefficients(model, values: dict):
    names = list(values)
    return eqx.tree_at(
        lambda m: [getattr(m.aircraft.aero, n) for n in names],
        model,
        [jnp.asarray(values[n]) for n in names],
    )


# --- synthetic log ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def synthetic(synthetic_flight):
    """The noise-free flight of the true model: model, time and signals (SI)."""
    return synthetic_flight[:3]


@pytest.fixture(scope="module")
def synthetic_flight():
    """The noise-free flight of the true model: model, time, signals, trajectory, schedule."""
    aircraft = glider(AEROBATIC)
    model = ja.SixDofSequential(aircraft)
    alpha, gamma, elevator0 = glide_trim(AEROBATIC)
    ts = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    de, da, dr = manoeuvre(ts, elevator0)
    schedule = Schedule(ts, ja.SixDofInputs(de, da, dr, 0.0 * ts))
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -ALTITUDE), airspeed=AIRSPEED, inclination=gamma, alpha=alpha
    )
    traj = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
    # Accelerometers: the aerodynamic force of the coefficients at the flown states over
    # the mass (calm air, flat Earth: aerodynamic rates = body rates), computed here from
    # LinearAero directly rather than by identify's measurement model.
    rho = jax.vmap(lambda h: ja.US76()(h).density)(traj.altitude)
    air = AeroInput(
        traj.alpha,
        traj.beta,
        traj.airspeed,
        traj.mach,
        *traj.body_rates.T,
        jnp.asarray(de),
        jnp.asarray(da),
        jnp.asarray(dr),
        traj.altitude,
    )
    c = jax.vmap(lambda a: aircraft.aero.body_coefficients(a, 8.0, 1.34))(air)
    qs_m = 0.5 * rho * traj.airspeed**2 * 10.7 / 850.0
    signals = dict(
        elevator=de,
        aileron=da,
        rudder=dr,
        airspeed=traj.airspeed,
        alpha=traj.alpha,
        beta=traj.beta,
        p=traj.body_rates[:, 0],
        q=traj.body_rates[:, 1],
        r=traj.body_rates[:, 2],
        roll=traj.euler[:, 2],
        pitch=traj.euler[:, 1],
        yaw=traj.euler[:, 0],
        ax=qs_m * c.cx,
        ay=qs_m * c.cy,
        az=qs_m * c.cz,
        altitude=traj.altitude,
    )
    return model, ts, {k: np.asarray(v, float) for k, v in signals.items()}, traj, schedule


@pytest.mark.slow
def test_log_from_trajectory(synthetic_flight):
    """``FlightLog.from_trajectory`` reads what the fixture computes independently.

    The fixture's accelerometers come from ``LinearAero.body_coefficients`` and the
    dynamic pressure directly; ``from_trajectory`` reads the trajectory's
    ``specific_force_b``, the model's own forces (``identify``'s measurement model).
    Agreement to 1e-9 m/s² (rounding of the two routes through the same coefficients)
    ties the two together; the other signals are the trajectory's, passed through.
    """
    model, ts, signals, traj, schedule = synthetic_flight
    log = FlightLog.from_trajectory(traj, name="sim")
    assert set(log.signals) == set(signals) | {"throttle"}
    for k, v in signals.items():
        np.testing.assert_allclose(log[k], v, rtol=0, atol=1e-9, err_msg=k)
    np.testing.assert_array_equal(log.time, ts)
    assert log.name == "sim"
    pos = FlightLog.from_trajectory(traj, signals=["north", "v_down", "alpha"])
    np.testing.assert_allclose(pos["north"], traj.position_n[:, 0])


def noisy_log(ts, signals, seed, mask_fraction=0.0):
    rng = np.random.default_rng(seed)
    out = {}
    for k, v in signals.items():
        v = v + NOISE[k] * rng.standard_normal(v.shape) if k in NOISE else v
        if mask_fraction and k in ("airspeed", "alpha", "q", "az"):
            gone = rng.random(v.shape) < mask_fraction
            gone[0] = False  # keep the initial state (and so the log's length) the same
            v = np.where(gone, np.nan, v)
        out[k] = v
    return FlightLog(ts, out, name=f"synthetic-{seed}")


def start_model(model):
    """The true model with every fitted derivative 20 % off."""
    return with_coefficients(model, {n: 0.8 * AEROBATIC[n] for n in PARAMS})


def fit(model, log, **kwargs) -> IdentificationResult:
    return identify(
        start_model(model), log, PARAMS, signals=SIGNALS, estimate_initial_state=True, **kwargs
    )


@pytest.fixture(scope="module")
def draws(synthetic):
    model, ts, signals = synthetic
    return [fit(model, noisy_log(ts, signals, seed)) for seed in range(DRAWS)]


@pytest.mark.slow
def test_output_error_within_three_stderr(draws):
    res = draws[0]
    assert res.success
    assert set(res.values) == set(PARAMS) | {f"initial_{s}" for s in SIGNALS[:9]}
    for name in PARAMS:
        z = (res.values[name] - AEROBATIC[name]) / res.stderr[name]
        assert abs(z) < 3.0, (name, res.values[name], AEROBATIC[name], res.stderr[name])
    # The noise estimates are the ML estimates from 301 samples (relative standard error
    # 1/sqrt(2 * 301) = 4 %): within 15 % of the true sensor noise.
    for s in SIGNALS:
        assert res.noise_std[s] == pytest.approx(NOISE[s], rel=0.15), s
    # The fitted aircraft carries the values (eqx.tree_at), everything else untouched.
    assert float(res.aircraft.aero.Cm_q) == pytest.approx(res.values["Cm_q"], rel=1e-12)
    assert float(res.aircraft.aero.CD0) == AEROBATIC["CD0"]
    assert res.correlation.shape == (len(res.param_names),) * 2
    assert np.allclose(np.diag(res.correlation), 1.0)


def test_stderr_matches_scatter_over_noise_draws(draws):
    """Cramér–Rao bounds vs the actual spread of the estimates over 8 noise draws.

    With k draws the RMS error about the truth has a relative sampling error of about
    1/sqrt(2k) = 25 %: per parameter the ratio RMS error / mean stderr must lie in
    [0.45, 1.75] (about ±3 of those 25 %, the chi distribution being skewed); pooled over
    the 10 parameters (partly correlated, so fewer than 80 degrees of freedom) the RMS
    ratio must lie in [0.7, 1.35]. A standard error wrong by a factor of two fails.
    """
    ratios = []
    for name in PARAMS:
        errors = np.array([d.values[name] - AEROBATIC[name] for d in draws])
        stderr = np.mean([d.stderr[name] for d in draws])
        ratio = np.sqrt(np.mean(errors**2)) / stderr
        assert 0.45 < ratio < 1.75, (name, ratio)
        ratios.append(ratio)
    pooled = np.sqrt(np.mean(np.square(ratios)))
    assert 0.7 < pooled < 1.35, pooled
    # White noise in, white residuals out: the coloured-residual correction (Morelli &
    # Klein) estimates the same bound from the residuals' autocorrelation at all lags, a
    # noisy estimate (measured: 0.64 ... 1.25 times the plain bound over three draws), so
    # per parameter within [0.5, 1.6] and on average within 20 %.
    corrected = [draws[0].stderr_corrected[n] / draws[0].stderr[n] for n in PARAMS]
    assert all(0.5 < c < 1.6 for c in corrected), corrected
    assert 0.8 < np.mean(corrected) < 1.2, corrected


def test_masked_samples_are_left_out(synthetic, draws):
    """10 % of airspeed, alpha, q and az masked (stored as 0): read as data they would
    wreck the fit (an airspeed of 0 among 50 m/s); left out, the estimates stay within
    3 stderr of the truth, and those standard errors are no smaller than with all data."""
    model, ts, signals = synthetic
    log = noisy_log(ts, signals, 0, mask_fraction=0.1)
    assert (~log.mask["airspeed"]).sum() > 15 and log["airspeed"][~log.mask["airspeed"]].max() == 0
    res = fit(model, log)
    assert res.success
    for name in PARAMS:
        assert abs(res.values[name] - AEROBATIC[name]) < 3.0 * res.stderr[name], name
        assert res.stderr[name] > 0.97 * draws[0].stderr[name], name


def test_equation_error_start(synthetic, draws):
    """Equation error on the noisy log lands near the truth, and output error started from
    it converges to the same optimum as from the 20 %-off start (to 0.05 stderr)."""
    model, ts, signals = synthetic
    log = noisy_log(ts, signals, 0)
    ee = identify(start_model(model), log, PARAMS, method="equation_error")
    assert ee.method == "equation_error"
    # Noisy regressors and numerically differentiated rates bias equation error; 25 % is
    # plenty for a start (the output-error fit below is the real check).
    for name in PARAMS:
        assert ee.values[name] == pytest.approx(AEROBATIC[name], rel=0.25), name
    far = with_coefficients(model, {n: 0.5 * AEROBATIC[n] for n in PARAMS})
    res = identify(
        far,
        log,
        PARAMS,
        signals=SIGNALS,
        estimate_initial_state=True,
        initial="equation_error",
    )
    assert res.success
    for name in PARAMS:
        assert res.start[name] == pytest.approx(ee.values[name])
        assert abs(res.values[name] - draws[0].values[name]) < 0.05 * draws[0].stderr[name]


def test_equation_error_noise_free(synthetic):
    """On exact data the force regressions (accelerometers) recover their coefficients to
    rounding; the moment regressions depend on the rates differentiated numerically
    (Savitzky–Golay over 5 samples at 25 Hz), which smears the fast roll mode (0.1 s)
    and the 0.1 s input ramps: measured 0.5–14 % low on the damping and control
    derivatives, so 15 % — enough to catch a wrong sign, axis or normalisation."""
    model, ts, signals = synthetic
    log = FlightLog(ts, signals)
    forces = ["CL0", "CL_alpha", "CL_q", "CL_de", "CD0", "CD_k"]
    moments = ["Cm_alpha", "Cm_q", "Cm_de", "Cl_beta", "Cl_p", "Cl_r", "Cl_da"]
    moments += ["Cn_beta", "Cn_r", "Cn_dr"]
    ee = identify(model, log, forces + moments, method="equation_error")
    for name in forces:
        assert ee.values[name] == pytest.approx(AEROBATIC[name], rel=1e-9, abs=1e-12), name
    for name in moments:
        assert ee.values[name] == pytest.approx(AEROBATIC[name], rel=0.15), name


def test_equation_error_without_accelerometers(synthetic):
    """A log without ``ax``, ``ay``, ``az`` (a small-aircraft flight test): the specific
    force comes from the states' derivatives (``V̇_B + ω × V_B − g_B``, Savitzky–Golay over
    5 samples at 25 Hz, as for the rates). The moment regressions are those of the log with
    accelerometers (c.g. at the reference point: 1e-12); the well-excited force
    derivatives come within 2 % (C_L_α, C_D0, C_D_k; measured 1.6, 0.6, 0.9 %) and 10 %
    (C_L_δe, C_Y_β; 8.7, 6.3 %); every estimate keeps its sign. Weak regressors are left at
    that: C_L_q is 69 % high and C_Y_δr 28 % low, because the lateral specific force is
    the small difference of large terms (its error 0.035 m/s² RMS against a 0.08 m/s²
    signal) — start values for output error, as the moments' are."""
    model, ts, signals = synthetic
    forces = ["CL0", "CL_alpha", "CL_q", "CL_de", "CD0", "CD_k", "CY_beta", "CY_dr"]
    moments = ["Cm_alpha", "Cm_q", "Cm_de", "Cl_beta", "Cl_p", "Cl_da", "Cn_beta", "Cn_r"]
    with_acc = identify(model, FlightLog(ts, signals), forces + moments, method="equation_error")
    bare = FlightLog(ts, {k: v for k, v in signals.items() if k not in ("ax", "ay", "az")})
    ee = identify(model, bare, forces + moments, method="equation_error")
    for name in moments:
        assert ee.values[name] == pytest.approx(with_acc.values[name], rel=1e-12), name
    for name, rel in (("CL_alpha", 0.02), ("CD0", 0.02), ("CD_k", 0.02), ("CL_de", 0.1),
                      ("CY_beta", 0.1)):  # fmt: skip
        assert ee.values[name] == pytest.approx(AEROBATIC[name], rel=rel), name
    for name in forces + moments:
        if AEROBATIC[name] != 0.0:
            assert np.sign(ee.values[name]) == np.sign(AEROBATIC[name]), name


def test_report(draws, tmp_path):
    text = draws[0].report(out_dir=tmp_path)
    for name in PARAMS:
        assert name in text
    assert "converged" in text and "rel. %" in text
    for kind in ("fit", "residuals"):
        png = tmp_path / f"{kind}_log0.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --- JSBSim -----------------------------------------------------------------------------

jsbsim = pytest.importorskip("jsbsim")

OUTPUT_DIRECTIVE = """<?xml version="1.0"?>
<output name="{path}" type="CSV" rate="{rate}">
  <velocities> ON </velocities>
  <property> velocities/vt-fps </property>
  <property> aero/alpha-rad </property>
  <property> aero/beta-rad </property>
  <property> velocities/p-rad_sec </property>
  <property> velocities/q-rad_sec </property>
  <property> velocities/r-rad_sec </property>
  <property> attitude/phi-rad </property>
  <property> attitude/theta-rad </property>
  <property> attitude/psi-rad </property>
  <property> position/h-sl-ft </property>
  <property> fcs/elevator-pos-rad </property>
  <property> fcs/left-aileron-pos-rad </property>
  <property> fcs/right-aileron-pos-rad </property>
  <property> fcs/rudder-pos-rad </property>
  <property> forces/fbx-aero-lbs </property>
  <property> forces/fbz-aero-lbs </property>
  <property> inertia/mass-slugs </property>
</output>
"""


@pytest.fixture(scope="module")
def jsbsim_log(tmp_path_factory):
    """JSBSim flies the linear glider (45° N, 1 000 m, 50 m/s, from the glide trim of its
    derivatives) through the manoeuvre; dt = 1/200 s with Adams–Bashforth 5 (the samples
    change by < 6e-5 rad/s against dt = 1/800 s). Surfaces are set before each step to
    the input at the step's end time (JSBSim evaluates the forces at the end of
    ``run()``), as the piecewise-linear schedule jaxaero flies."""
    folder = tmp_path_factory.mktemp("jsbsim")
    csv = folder / "linear.csv"
    directive = folder / "output.xml"
    directive.write_text(OUTPUT_DIRECTIVE.format(path=csv, rate=int(RATE)))
    fdm = jsbsim.FGFDMExec(root_dir=str(JSBSIM_ROOT))
    fdm.set_debug_level(0)
    assert fdm.load_model("linear")
    dt = 1.0 / 200.0
    fdm.set_dt(dt)  # before the output directive, which converts its rate to frames
    assert fdm.set_output_directive(str(directive))
    for k in ("rate/rotational", "rate/translational", "position/rotational"):
        fdm[f"simulation/integrator/{k}"] = 9  # Adams-Bashforth 5
    fdm["simulation/integrator/position/translational"] = 9
    alpha, gamma, elevator0 = glide_trim(JSBSIM_COEFFICIENTS)
    ts = np.arange(0.0, DURATION + 1e-9, 1.0 / RATE)
    de, da, dr = manoeuvre(ts, elevator0)

    def surfaces(t):
        fdm["fcs/elevator-pos-rad"] = np.interp(t, ts, de)
        fdm["fcs/right-aileron-pos-rad"] = np.interp(t, ts, da)
        fdm["fcs/left-aileron-pos-rad"] = -np.interp(t, ts, da)
        fdm["fcs/rudder-pos-rad"] = np.interp(t, ts, dr)

    fdm["ic/lat-geod-deg"] = 45.0
    fdm["ic/long-gc-deg"] = 10.0
    fdm["ic/h-sl-ft"] = ALTITUDE / FT
    fdm["ic/vt-fps"] = AIRSPEED / FT
    fdm["ic/alpha-rad"] = alpha
    fdm["ic/beta-rad"] = 0.0
    fdm["ic/gamma-rad"] = gamma
    fdm["ic/phi-rad"] = 0.0
    fdm["ic/psi-true-rad"] = 0.0
    surfaces(0.0)
    assert fdm.run_ic()
    steps = int(round(DURATION / dt))
    for i in range(1, steps + 1):
        surfaces(i * dt)
        fdm.run()
    fdm = None  # releases the executive, which closes (flushes) the CSV
    return FlightLog.from_jsbsim_csv(csv)


def test_jsbsim_log_reads_as_flown(jsbsim_log):
    log = jsbsim_log
    assert len(log) == int(DURATION * RATE) + 1
    assert log.time[0] == 0.0 and log.time[-1] == pytest.approx(DURATION)
    for s in ("elevator", "aileron", "rudder", "altitude") + SIGNALS:
        assert log.has(s) and log.mask[s].all(), s
    alpha, gamma, elevator0 = glide_trim(JSBSIM_COEFFICIENTS)
    de, da, dr = manoeuvre(log.time, elevator0)
    np.testing.assert_allclose(log["elevator"], de, atol=1e-12)
    np.testing.assert_allclose(log["aileron"], da, atol=1e-12)


def test_jsbsim_derivatives_recovered(jsbsim_log):
    """The JSBSim glider's derivatives from its own flight, started 20 % off: within 2 %.

    jaxaero flies a flat, non-rotating Earth (g = 9.80665 m/s²) while JSBSim's is WGS-84,
    rotating: over 12 s and 600 m the Coriolis acceleration (2 Ω V ≈ 0.007 m/s²) is
    7e-4 g, the gravity difference at 45° N and 1 km below 5e-4 g, the Earth's rate in the
    gyros 7e-5 rad/s and the turn of the local vertical 1e-4 rad: each under a tenth of a
    percent of the forces and rates these derivatives are fitted to (measured: within
    0.26 %; on WGS84 0.05 %, at twice the cost). Not so for the side force, which these
    PARAMS leave out: see the next test. The log is noise-free, so what is left is that,
    JSBSim's integration (< 6e-5 rad/s) and the model.
    """
    model = ja.SixDofSequential(glider(JSBSIM_COEFFICIENTS))
    start = with_coefficients(model, {n: 0.8 * JSBSIM_COEFFICIENTS[n] for n in PARAMS})
    res = identify(start, jsbsim_log, PARAMS, signals=SIGNALS, estimate_initial_state=True)
    assert res.success
    for name in PARAMS:
        assert res.values[name] == pytest.approx(JSBSIM_COEFFICIENTS[name], rel=0.02), name


def test_rotating_earth_moves_the_sideslip_of_a_jsbsim_flight(jsbsim_log):
    """Why an output-error fit of a JSBSim (or real) log with a flat Earth biases the
    side-force derivatives while the others come out within 0.3 %: the Coriolis
    acceleration of the rotating Earth, ``2 Ω sin φ V`` ≈ 5e-3 m/s² sideways at 45° N and
    50 m/s, is small against gravity but not against the side force of small lateral
    manoeuvres (its RMS here is about 3e-2 m/s², so about 13 % of it), and it drives
    sideslip as a side force would.

    Flown from the log's first sample with the log's inputs (the JSBSim glider's own
    derivatives), jaxaero on ``WGS84`` (JSBSim's Earth) follows JSBSim's sideslip 10 times
    closer than on ``FlatEarth`` (4e-6 against 4e-5 rad; the rest is JSBSim's integration
    and gravity model). The flat-Earth gap is about what a 1 % change of C_Y_β makes of β
    here, and a fit without lateral accelerometers attributes it to C_Y_β and C_Y_δr
    (``python benchmarks/identify_earth.py``: from the truth, 20 s at 47° N, C_Y_β −2.8 %,
    C_Y_δr −1.8 % on a flat Earth, every derivative within 0.03 % on WGS84). Bound: 5
    times closer, and a flat-Earth gap above 1e-5 rad (the effect is there to see)."""
    log = jsbsim_log
    ts = log.time
    inputs = ja.SixDofInputs(log["elevator"], log["aileron"], log["rudder"], 0.0 * ts)
    schedule = Schedule(ts, inputs)
    names = ("altitude", "airspeed", "alpha", "beta", "roll", "pitch", "yaw", "p", "q", "r")
    first = {s: float(log[s][0]) for s in names}
    gaps = {}
    earths = (("flat", ja.FlatEarth()), ("wgs84", ja.WGS84(origin_latitude=np.radians(45.0))))
    for name, earth in earths:
        model = ja.SixDofSequential(glider(JSBSIM_COEFFICIENTS), earth=earth)
        y0 = model.initial_state(
            position_n=(0.0, 0.0, -first["altitude"]),
            airspeed=first["airspeed"],
            alpha=first["alpha"],
            beta=first["beta"],
            euler=(first["yaw"], first["pitch"], first["roll"]),
            body_rates=(first["p"], first["q"], first["r"]),
        )
        tr = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
        gaps[name] = float(np.max(np.abs(np.asarray(tr.beta) - log["beta"])))
    assert gaps["flat"] > 1e-5 and gaps["wgs84"] < 0.2 * gaps["flat"], gaps


# --- bad input --------------------------------------------------------------------------


def test_bad_input_messages(synthetic):
    model, ts, signals = synthetic
    log = FlightLog(ts, signals)
    with pytest.raises(ValueError, match=r"unknown parameter 'Cm_alfa'.*Nearest valid: Cm_alpha"):
        identify(model, log, ["Cm_alfa"])
    no_rudder = FlightLog(ts, {k: v for k, v in signals.items() if k != "rudder"})
    with pytest.raises(
        ValueError, match=r"no 'rudder' input; the model \(SixDofSequential\) needs"
    ):
        identify(model, no_rudder, ["Cm_q"])
    no_rates = FlightLog(ts, {k: v for k, v in signals.items() if k not in ("p", "q", "r")})
    with pytest.raises(ValueError, match=r"needs 'p', 'q', 'r' for the initial state"):
        identify(model, no_rates, ["Cm_q"], signals=["alpha"])
    with pytest.raises(
        ValueError, match=r"method must be one of output_error, equation_error, filter_error"
    ):
        identify(model, log, ["Cm_q"], method="kalman")
    with pytest.raises(ValueError, match=r"adjoint=...\) must be diffrax.ForwardMode\(\)"):
        identify(model, log, ["Cm_q"], adjoint="fwd")
    with pytest.raises(ValueError, match=r"solver=...\) must be an optimistix least-squares"):
        identify(model, log, ["Cm_q"], solver=optx.BFGS(rtol=1e-4, atol=1e-4))
    with pytest.raises(ValueError, match=r"'mass' cannot be estimated by it"):
        identify(model, log, ["Cm_q", "mass"], method="equation_error")
    with pytest.raises(ValueError, match=r"'load_factor' cannot be predicted"):
        identify(model, log, ["Cm_q"], signals=["alpha", "load_factor"])
    with pytest.raises(ValueError, match=r"wind_north/east/down need estimate_wind=True"):
        identify(model, log, ["wind_north"])
    with pytest.raises(ValueError, match=r"logs is empty"):
        identify(model, [], ["Cm_q"])
    gap = dict(signals)
    gap["elevator"] = np.where(ts > 5.0, np.nan, signals["elevator"])
    with pytest.raises(ValueError, match=r"input 'elevator' .* is invalid at .* samples"):
        identify(model, FlightLog(ts, gap), ["Cm_q"])
    # Any model is accepted; a signal its outputs do not give is refused (a point mass has
    # no body rates), and so are the inputs it needs that the log lacks.
    point_mass = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    with pytest.raises(ValueError, match=r"does not predict 'q' \(its outputs have no body_rates"):
        identify(point_mass, log, ["CD0"], signals=["airspeed", "q"])
    with pytest.raises(
        ValueError, match=r"no 'roll_rate', 'throttle' inputs; the model \(PointMass"
    ):
        identify(point_mass, log, ["CD0"], signals=["airspeed"])
    with pytest.raises(ValueError, match=r"model must be a jaxaero model"):
        identify(model.aircraft, log, ["Cm_q"])


def test_deprecated_keywords_refused_with_their_new_ones(synthetic):
    """An old keyword with the one that replaces it is refused in one line (no fit runs);
    ``dt=`` is passed on as ``dt0=`` (a bad step is refused under its new name). That the
    old keywords give the same fit: ``tests/test_identify_params.py``."""
    model, ts, signals = synthetic
    log = FlightLog(ts, signals)
    both = [
        (dict(optimizer="gauss_newton", solver=optx.GaussNewton(rtol=1e-4, atol=1e-4)), "solver"),
        (dict(tol=1e-5, solver=optx.LevenbergMarquardt(rtol=1e-5, atol=1e-5)), "solver"),
        (dict(learning_rate=0.01, solver=optax.adam(0.01)), "solver"),
        (dict(jac="rev", adjoint=diffrax.RecursiveCheckpointAdjoint()), "adjoint"),
        (dict(dt=0.04, dt0=0.04), "dt0"),
    ]
    for keywords, new in both:
        old = next(k for k in keywords if k != new)
        with pytest.raises(ValueError, match=rf"pass {new}= or the deprecated {old}=, not both"):
            identify(model, log, ["Cm_q"], **keywords)
    with pytest.warns(DeprecationWarning, match=r"pass dt0= instead, e.g. dt0=-1.0"):
        with pytest.raises(ValueError, match=r"dt0 \(a fixed integration step, s\) must be"):
            identify(model, log, ["Cm_q"], dt=-1.0)
    with pytest.warns(DeprecationWarning, match=r"pass adjoint= instead"):
        with pytest.raises(ValueError, match=r"jac must be 'fwd' or 'rev'"):
            identify(model, log, ["Cm_q"], jac="central")


# --- command line -----------------------------------------------------------------------


def _write_log_csv(path, ts, signals):
    import pandas as pd

    frame = {"time": ts, "throttle": 0.0 * ts}
    frame.update({k: np.degrees(v) if k in ("alpha", "beta") else v for k, v in signals.items()})
    pd.DataFrame(frame).to_csv(path, index=False)


def test_fit_command(synthetic, tmp_path, capsys):
    """``jaxaero fit CONFIG.toml``: equation error on a CSV log (α, β stored in degrees)."""
    from jaxaero._identify import add_fit_parser, fit_command

    model, ts, signals = synthetic
    _write_log_csv(tmp_path / "flight.csv", ts, signals)
    config = tmp_path / "fit.toml"
    config.write_text(
        textwrap.dedent(
            """
            method = "equation_error"
            params = ["Cm_alpha", "Cm_q", "aircraft.aero.Cm_de", "Cl_p", "Cl_da"]

            [aircraft]
            name = "aerobatic"
            [aircraft.aero]
            Cm_alpha = -0.3

            [[logs]]
            path = "flight.csv"
            format = "csv"
            units = { alpha = "deg", beta = "deg" }
            """
        )
    )
    import argparse

    parser = argparse.ArgumentParser()
    add_fit_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["fit", str(config), "--out", str(tmp_path / "out")])
    assert fit_command(args) == 0
    out = capsys.readouterr().out
    assert "Cm_alpha" in out and "equation_error" in out
    assert (tmp_path / "out" / "fit_log0.png").exists()
    estimates = json.loads((tmp_path / "out" / "estimates.json").read_text())
    assert list(estimates) == ["Cm_alpha", "Cm_q", "aircraft.aero.Cm_de", "Cl_p", "Cl_da"]
    # A second run into the same folder needs --overwrite.
    assert fit_command(args) != 0
    assert "--overwrite" in capsys.readouterr().err
    args = parser.parse_args(["fit", str(config), "--out", str(tmp_path / "out"), "--overwrite"])
    assert fit_command(args) == 0


@pytest.mark.parametrize(
    "body, message",
    [
        ('params = ["Cm_q"]\n[[logs]]\npath = "flight.csv"\n', "[aircraft]"),
        (
            'params = ["Cm_q"]\n[aircraft]\nname = "cessna"\n',
            "aircraft.name: unknown aircraft 'cessna'",
        ),
        ('params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n', "[[logs]]"),
        (
            'params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n'
            '[[logs]]\npath = "flight.csv"\nformat = "xls"\n',
            "logs[0].format: unknown log format 'xls'",
        ),
        (
            'params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n[aircraft.aero]\nCm_alfa = 1.0\n'
            '[[logs]]\npath = "flight.csv"\n',
            "aircraft.aero.Cm_alfa",
        ),
        ('method = "magic"\n[aircraft]\nname = "aerobatic"\n', "method 'magic'"),
        ('params = ["Cm_q"]\noptimizer = "bfgs"\n', "optimizer 'bfgs'"),
        ('params = ["Cm_q"]\njac = "central"\n', "jac 'central'"),
        ('params = []\n[aircraft]\nname = "aerobatic"\n', "params: must be a non-empty list"),
        ("params = [\n", "not valid TOML"),
    ],
)
def test_fit_command_config_errors(tmp_path, capsys, body, message):
    from jaxaero._identify import fit_command

    config = tmp_path / "fit.toml"
    config.write_text(body)
    args = type("Args", (), dict(config=str(config), out=None, overwrite=False))()
    assert fit_command(args) != 0
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_example_runs_help():
    out = subprocess.run(
        [sys.executable, str(Path(__file__).parent.parent / "examples" / "identify.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0 and "identify" in out.stdout


# --- slower paths (each compiles its own fit) -------------------------------------------


@pytest.mark.slow
def test_two_logs_add_information(synthetic, draws):
    """Two logs of the same length (batched under vmap) fitted jointly: twice the data, so
    standard errors 1/sqrt(2) = 0.71 of one log's (the noise estimates vary by a few %:
    0.6 ... 0.82), and within 3 of them of the truth. A third, shorter log (a group of
    its own) is accepted too."""
    model, ts, signals = synthetic
    logs = [noisy_log(ts, signals, 100), noisy_log(ts, signals, 101)]
    res = identify(start_model(model), logs, PARAMS, signals=SIGNALS, estimate_initial_state=True)
    assert res.success and "initial_alpha_log1" in res.values
    for name in PARAMS:
        assert abs(res.values[name] - AEROBATIC[name]) < 3.0 * res.stderr[name], name
        ratio = res.stderr[name] / draws[0].stderr[name]
        assert 0.6 < ratio < 0.82, (name, ratio)
    short = noisy_log(ts, signals, 102).slice(0.0, 11.0)
    # Started from the two-log estimates (the descent from 20 % off is tested above).
    start = {name: res.values[name] for name in PARAMS}
    res3 = identify(start_model(model), logs + [short], PARAMS, signals=SIGNALS, initial=start)
    assert res3.success and len(res3.fits) == 3 and len(res3.fits[2]["time"]) == len(short)
    for name in PARAMS:
        assert abs(res3.values[name] - AEROBATIC[name]) < 3.0 * res3.stderr[name], name


@pytest.mark.slow
def test_steady_wind_estimated(synthetic):
    """A flight in a steady 4 m/s north, −3 m/s east wind, whose log holds only air-relative
    and inertial sensors plus the kinematic velocity: with estimate_wind the wind comes
    out within 3 standard errors (and within 0.3 m/s), the derivatives within 3 stderr."""
    model, ts, signals = synthetic
    wind = ja.wind.Constant([4.0, -3.0, 0.0])
    alpha, gamma, elevator0 = glide_trim(AEROBATIC)
    de, da, dr = manoeuvre(ts, elevator0)
    schedule = Schedule(ts, ja.SixDofInputs(de, da, dr, 0.0 * ts))
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -ALTITUDE),
        airspeed=AIRSPEED,
        inclination=gamma,
        alpha=alpha,
        wind=wind,
    )
    traj = ja.simulate(
        model, y0, t1=ts[-1], ts=ts, wind=wind, controls=schedule, rtol=1e-10, atol=1e-10
    )
    windy = dict(signals)
    windy.update(
        airspeed=np.asarray(traj.airspeed),
        alpha=np.asarray(traj.alpha),
        beta=np.asarray(traj.beta),
        p=np.asarray(traj.body_rates[:, 0]),
        q=np.asarray(traj.body_rates[:, 1]),
        r=np.asarray(traj.body_rates[:, 2]),
        roll=np.asarray(traj.euler[:, 2]),
        pitch=np.asarray(traj.euler[:, 1]),
        yaw=np.asarray(traj.euler[:, 0]),
        altitude=np.asarray(traj.altitude),
    )
    rng = np.random.default_rng(7)
    for k, name in enumerate(("v_north", "v_east", "v_down")):
        windy[name] = np.asarray(traj.velocity_o[:, k]) + 0.1 * rng.standard_normal(ts.size)
    for name in ("ax", "ay", "az"):
        del windy[name]
    log = noisy_log(ts, windy, 8)
    signals_fit = SIGNALS[:9] + ("v_north", "v_east", "v_down")
    res = identify(
        start_model(model),
        log,
        PARAMS,
        signals=signals_fit,
        estimate_wind=True,
        estimate_initial_state=True,
    )
    assert res.success
    for name, true in zip(("wind_north", "wind_east", "wind_down"), (4.0, -3.0, 0.0), strict=True):
        assert abs(res.values[name] - true) < max(3.0 * res.stderr[name], 1e-3), name
        assert abs(res.values[name] - true) < 0.3, name
    for name in PARAMS:
        assert abs(res.values[name] - AEROBATIC[name]) < 3.0 * res.stderr[name], name


def test_first_round_noise_from_second_differences():
    """The first round's weights: white noise of known σ on smooth signals (a yaw angle
    crossing ±π among them), masked samples left out, recovered within sampling error.

    With 2 × 3 000 samples the standard error of a σ estimate from second differences
    is about 1.6 % (the differences are correlated over three samples); 6 % is four of
    those. A signal whose every sample is masked but one falls back to its spread.
    """
    from types import SimpleNamespace

    from jaxaero._identify._output import difference_noise_std

    rng = np.random.default_rng(3)
    t = np.arange(3000) / 50.0
    truth = np.array([0.2, 0.003, 0.05])
    groups = []
    for _ in range(2):
        smooth = np.stack([50 + 2 * np.sin(0.3 * t), 0.1 * np.cos(t), np.pi - 0.02 + 0.01 * t], 1)
        measured = smooth + truth * rng.standard_normal(smooth.shape)
        measured[:, 2] = np.arctan2(np.sin(measured[:, 2]), np.cos(measured[:, 2]))
        weight = np.ones_like(measured)
        weight[100:400, 0] = 0.0
        measured[100:400, 0] = 0.0  # masked samples hold junk; they must not count
        groups.append(SimpleNamespace(measured=measured[None], weight=weight[None]))
    setup = SimpleNamespace(signals=("airspeed", "alpha", "yaw"), groups=groups)
    sigma = difference_noise_std(setup)
    np.testing.assert_allclose(sigma, truth, rtol=0.06)

    single = np.zeros((1, 5, 1))
    single[0, :, 0] = [1.0, 2.0, 3.0, 7.0, 9.0]
    w = np.array([[[1.0], [0.0], [1.0], [0.0], [1.0]]])
    sparse = SimpleNamespace(signals=("q",), groups=[SimpleNamespace(measured=single, weight=w)])
    np.testing.assert_allclose(difference_noise_std(sparse), [np.std([1.0, 3.0, 9.0])])
