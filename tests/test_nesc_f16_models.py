"""NESC cases 11, 13.1 and 13.2, their first 10 s, with the DAVE-ML F-16 flown by NASA's
F16_control law in both 6-DoF models: ``SixDofSequential`` (air-relative states, the
aerodynamic quaternion) and ``SixDofReference`` (the classical rigid body: kinematic
velocity in body axes, ``q_OB``), compared with each other and with NASA's references.

The set-up is ``benchmarks/nesc.py``'s (which flies the full cases with
``SixDofSequential``): c.g. at 25 % MAC, trimmed as NASA's, longitudinally only (bank, β,
aileron, rudder 0), at 335.1594 KTAS, 10 013 ft, course 45° over KFFA on the rotating
WGS-84; the law's mixer inverted so that, SAS and autopilot off, it gives the trim's
inputs. 11: SAS off; 13.1: SAS and autopilot on, altitude command +100 ft at 5 s; 13.2:
equivalent-airspeed command −5 kt at 5 s. The three cases are one compiled flight per
model (the commands are arrays). The data stay in ``../shared/nesc``; without them these
tests are skipped.
"""

import csv
import math

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

pytestmark = pytest.mark.slow  # one module fixture: two models × three 10-s flights

FT, DEG, KT = 0.3048, math.pi / 180.0, 1852.0 / 3600.0
T1, STEP_AT = 10.0, 5.0
FOLDERS = {"11": "Atmos_11_TrimCheckSubsonicF16", "13.1": "Atmos_13p1_SubsonicAltitudeChangeF16",
           "13.2": "Atmos_13p2_SubsonicAirspeedChangeF16"}  # fmt: skip
METRICS = ("position_m", "velocity_m_s", "euler_deg", "rates_deg_s")


class StepCommands(eqx.Module):
    """F16_control's commands: ``start`` (varID → value), plus ``step`` from ``at`` on."""

    start: dict
    step: dict
    at: jnp.ndarray

    def __call__(self, t):
        return {k: v + jnp.where(t >= self.at, self.step[k], 0.0) for k, v in self.start.items()}


def ecef(lat_deg, lon_deg, alt_m):
    earth = ja.WGS84()
    return np.asarray(earth.ecef(jnp.radians(lat_deg), jnp.radians(lon_deg), jnp.asarray(alt_m))).T


def reference(path, ts):
    """A reference CSV on the times ``ts`` (linear; its samples are 0.1 s, as ``ts``)."""
    with open(path) as f:
        rows = list(csv.reader(f))
    col = {}
    for j, k in enumerate(rows[0]):
        col.setdefault(k, j)
    data = np.array([[float(x) if x.strip() else np.nan for x in r] for r in rows[1:] if r])
    t = data[:, col["time"]]

    def get(*keys, unwrap=False):
        x = np.stack([data[:, col[k]] for k in keys], 1)
        x = np.unwrap(x, period=360.0, axis=0) if unwrap else x
        return np.stack([np.interp(ts, t, x[:, j]) for j in range(x.shape[1])], 1)

    lat, lon, alt = get("latitude_deg", "longitude_deg", "altitudeMsl_ft").T
    return dict(
        position=ecef(lat, lon, alt * FT),
        velocity=get(*(f"feVelocity_ft_s_{c}" for c in "XYZ")) * FT,
        euler=get(*(f"eulerAngle_deg_{c}" for c in ("Yaw", "Pitch", "Roll")), unwrap=True),
        rates=get(*(f"bodyAngularRateWrtEi_deg_s_{c}" for c in ("Roll", "Pitch", "Yaw"))),
    )


def ours(tr):
    return dict(
        position=np.asarray(tr.position_ecef),
        velocity=np.asarray(tr.velocity_o),
        euler=np.unwrap(np.degrees(np.asarray(tr.euler)), period=360.0, axis=0),
        rates=np.degrees(np.asarray(tr.body_rates)),
    )


def differences(a, b):
    """Largest over time: position and velocity (norm), Euler angles and rates (largest
    component)."""
    out = {}
    for k, name in zip(("position", "velocity", "euler", "rates"), METRICS, strict=True):
        d = a[k] - b[k]
        d = (d + 180.0) % 360.0 - 180.0 if k == "euler" else d
        out[name] = float((np.linalg.norm(d, axis=1) if k in ("position", "velocity")
                           else np.abs(d).max(1)).max())  # fmt: skip
    return out


@pytest.fixture(scope="module")
def flights(shared_dir):
    nesc = None if shared_dir is None else shared_dir / "nesc"
    if nesc is None or not (nesc / "models").is_dir():
        pytest.skip("../shared/nesc not present (fresh clone)")
    f16 = nesc / "models" / "F16_package" / "F16_S119_source"
    craft = ja.aircraft.from_daveml(aero=f16 / "F16_aero.dml", propulsion=f16 / "F16_prop.dml",
                                    inertia=f16 / "F16_inertia.dml",
                                    inertia_inputs={"CG_PCT_MAC": 25.0})  # fmt: skip
    earth = ja.WGS84(origin_latitude=36.01916667 * DEG, origin_longitude=-75.67444444 * DEG)
    airspeed, altitude = 335.1594 * KT, 10013.0 * FT
    sequential = ja.SixDofSequential(craft, earth=earth)
    r = ja.trim(sequential, airspeed=airspeed, altitude=altitude, course=45.0 * DEG,
                hold={"bank": 0.0, "beta": 0.0, "aileron": 0.0, "rudder": 0.0},
                throw=False)  # fmt: skip
    # Wings level on the rotating Earth leaves a lateral residual (the references' too).
    assert float(jnp.abs(r.residual).max()) < 1e-3, r.residual
    u = r.inputs
    el, ail, rdr = (float(x) / DEG for x in (u.elevator, u.aileron, u.rudder))
    rho, rho0 = (float(sequential.atmosphere(h).density) for h in (altitude, 0.0))
    base = dict(throttle=0.0, longStk=0.0, latStk=-ail / 21.5, pedal=(0.008 * ail - rdr) / 30.0,
                latOffset=0.0, throttleTrim=float(u.throttle), longStkTrim=-el / 25.0,
                baseChiCmd=45.0, altCmd=10013.0, keasCmd=airspeed * math.sqrt(rho / rho0) / KT,
                sasOn=0.0, apOn=0.0)  # fmt: skip
    cases = {"11": {}, "13.1": {"altCmd": 100.0}, "13.2": {"keasCmd": -5.0}}
    initial = dict(altitude=altitude, airspeed=airspeed, course=45.0 * DEG, alpha=r.alpha,
                   beta=r.beta, bank=r.bank, body_rates=r.state.body_rates, rates="inertial",
                   throttle=u.throttle)  # fmt: skip
    ts = jnp.linspace(0.0, T1, int(round(T1 / 0.1)) + 1)
    pid = diffrax.PIDController(rtol=1e-9, atol=1e-9, jump_ts=[STEP_AT])
    out = {}
    for model in (sequential, ja.SixDofReference(craft, earth=earth)):
        y0 = model.initial_state(**initial)
        name = type(model).__name__
        runs = [(c, c, True) for c in cases]
        runs += [("13.2", "13.2 file design point", False)] if name == "SixDofSequential" else []
        for case, key, at_trim in runs:
            on = 0.0 if case == "11" else 1.0
            start = {k: jnp.asarray(v) for k, v in {**base, "sasOn": on, "apOn": on}.items()}
            steps = {k: jnp.asarray(cases[case].get(k, 0.0)) for k in start}
            commands = StepCommands(start, steps, jnp.asarray(STEP_AT))
            law = ja.controls.from_daveml(f16 / "F16_control.dml", model, commands=commands)
            if at_trim:  # the SAS design point at the trim (benchmarks/nesc.py, at_design_point):
                # level, wings level, β = 0, so θ = α
                point = jnp.asarray(float(r.alpha) / DEG)
                c = {**law.law.constants, "trimmedAlpha": point, "trimmedTheta": point}
                law = eqx.tree_at(lambda x: x.law.constants, law, c)
            tr = ja.simulate(model, y0, t1=T1, ts=ts, controls=law, rtol=1e-9, atol=1e-9,
                             stepsize_controller=pid, max_steps=100_000)  # fmt: skip
            assert bool(tr.success), (name, key)
            out[name, key] = ours(tr)
    out["alpha_trim_deg"] = float(r.alpha) / DEG
    refs = {
        case: {p.stem: reference(p, np.asarray(ts)) for p in sorted((nesc / f).glob("*.csv"))}
        for case, f in FOLDERS.items()
    }
    return out, refs


@pytest.mark.parametrize("case", ["11", "13.1", "13.2"])
def test_the_two_six_dof_models_fly_the_same(flights, case):
    """The two models integrate the same equations in different states (rtol = atol = 1e-9),
    so they agree to the integration's accuracy: bounds 1e-4 m, 1e-3 m/s, 1e-4°, 1e-3 °/s
    (measured, worst case 13.1, whose autopilot saturates: 4e-6 m, 2e-5 m/s, 3e-6°, 2e-5
    °/s; 11 and 13.2 below 2e-7 m), a thousandth of the references' closest agreement."""
    out, _ = flights
    d = differences(out["SixDofSequential", case], out["SixDofReference", case])
    bounds = dict(zip(METRICS, (1e-4, 1e-3, 1e-4, 1e-3), strict=True))
    assert all(d[k] < bounds[k] for k in METRICS), d


@pytest.mark.parametrize("case", ["11", "13.1", "13.2"])
def test_both_models_within_the_references_agreement(flights, case):
    """Over the first 10 s, each model's difference from the closest reference, metric by
    metric, is within the agreement of the two closest references with each other (the
    issue's criterion). Measured (ours vs closest | closest pair): 11: 5e-4 m | 0.045,
    2.9e-5 m/s | 4.6e-3, 1.6e-5° | 9.3e-4, 1.2e-5 °/s | 1.5e-3; 13.1 and 13.2: see the
    assertion message when it fails."""
    out, refs = flights
    r = refs[case]
    names = sorted(r)
    pairs = [differences(r[a], r[b]) for i, a in enumerate(names) for b in names[i + 1 :]]
    best_pair = {k: min(p[k] for p in pairs) for k in METRICS}
    for model in ("SixDofSequential", "SixDofReference"):
        ds = [differences(out[model, case], r[n]) for n in names]
        best = {k: min(d[k] for d in ds) for k in METRICS}
        assert all(best[k] <= best_pair[k] for k in METRICS), (model, best, best_pair)


def test_case_13p2_euler_angles_and_the_sas_design_point(flights):
    """Why 13.2's Euler angles were 0.015° off sim_05 where the closest references agree to
    0.0061°: F16_control's SAS regulates α and θ to its design point, 2.6538° in the file,
    0.0149° above the trim (2.6389°); fed that, the SAS kicks the nose up at t = 0 (a 1.2°
    elevator step) and the pitch differs from sim_05, whose pitch stays within 1e-4° until
    the command at 5 s, by about that 0.0149° within 0.2 s. With the design point at the
    trim (as the trimmed stick and throttle already are) the pitch stays at the trim and the
    Euler angles are within the pair's agreement (measured 0.0021° over 20 s in the runner).
    Bounds: the kick 0.7 … 1.2 × the design-point offset (measured 1.02×)."""
    out, refs = flights
    sim_05 = refs["13.2"]["Atmos_13p2_sim_05"]
    offset = 2.653813535191715 - out["alpha_trim_deg"]
    assert 0.014 < offset < 0.016
    file_point = differences(out["SixDofSequential", "13.2 file design point"], sim_05)
    at_trim = differences(out["SixDofSequential", "13.2"], sim_05)
    assert 0.7 * offset < file_point["euler_deg"] < 1.2 * offset, file_point
    assert at_trim["euler_deg"] < 0.25 * offset, at_trim
    assert np.ptp(sim_05["euler"][:50, 1]) < 2e-4  # the reference's SAS at rest until 5 s
