"""Fly NASA's 6-DoF check cases (NASA/TM-2015-218675) and compare with the references.

    python benchmarks/nesc.py --data ../shared/nesc [--case 11 --case 13.1] [--json OUT]

Every case folder found under ``--data`` (named as NASA's, e.g. ``Atmos_11_TrimCheckSubsonicF16``)
is flown and compared, per reference simulation (``Atmos_11_sim_04`` …), by the largest
difference over the common time span of: position (m, the norm of the ECEF difference, both
from geodetic latitude, longitude, altitude by the WGS-84 formulas), Earth-relative velocity
(m/s, norm of the local-NED difference), Euler angles (deg, largest component, wrapped) and
inertial body rates (deg/s, largest component). Printed next to them: the same figures of
each reference against the others (their spread). ``--json`` writes ``{case folder:
{reference: {position_m, velocity_m_s, euler_deg, rates_deg_s, spread: {...}}}}``.

Set-ups: 1-3, 9, 10: NASA's DAVE-ML sphere and brick (``SixDofReference``, rotating WGS-84);
4-6: the 1-slug sphere dropped from rest on the three Earths (attitude and inertial rates
from the references' first rows); 7, 8: the point-mass sphere in
the steady wind and the shear; 11, 13.1, 13.2: the DAVE-ML F-16 (c.g. 25 % MAC) flown by its
DAVE-ML law ``F16_control.dml`` (``ja.controls.from_daveml``, inertial body rates), trimmed as
NASA's, longitudinally only (bank, β, aileron, rudder 0: on the rotating Earth a lateral
residual of ~1e-4 stays, so the references drift in yaw and roll, and so does this), at
335.1594 KTAS (the references' first rows), 10 013 ft, course 45° over KFFA. 11: SAS off,
180 s; 13.1: SAS and autopilot on, altitude command +100 ft at 5 s; 13.2: KEAS command -5 kt
at 5 s (20 s, the shortest reference). 15, 16 (no reference data here; compared as the
others where a folder ``Atmos_15_*``/``Atmos_16_*`` with references is found, and always
checked by what must hold, ``circle_checks``): the same F-16, trimmed so at the start the
README gives (89.95°N 45°W flying east; 0°N 179.95°W flying north; 10 000 ft, 563.643 ft/s,
wings level, rates relative to the Earth zero), flown 180 s by ``F16_gnc.dml`` with SAS,
autopilot and navigator on (``circlePoleSW`` 1 / 0), KEAS command the trim's, as NASA's
simupy-flight sets them up. rtol = atol = 1e-12; 1e-9 for the F-16.

Measured 2026-12-17 on the CPU (all cases 3.6 min; position m, velocity m/s, Euler deg,
rates deg/s, largest over the flight; "pair": the closest two references):
11 (180 s, 35 s wall): vs sim_05 0.0062, 3.7e-5, 1.7e-5, 1.2e-5; vs sim_04 1.22, 9.1e-3,
2.9e-3, 1.5e-3; vs sim_02 180, 3.6, 1.2, 0.011; pair (04, 05) 1.22, 9.1e-3, 2.9e-3, 1.5e-3.
13.1: vs sim_05 0.033, 0.082, 0.146, 1.22; vs sim_04 0.70, 0.056, 0.070, 0.48; pair 0.69,
0.10, 0.145, 1.7. 13.2: vs sim_05 0.033, 0.0079, 0.0021, 0.072; vs sim_04 0.70, 0.038,
0.0063, 0.032; pair 0.67, 0.037, 0.0061, 0.076. (Feeding the law rates relative to the air
instead of inertial ones changes 13.1/13.2 by under 2 %.) The SAS design point: 13.x set
F16_control's ``trimmedAlpha``/``trimmedTheta`` to the trim's α, θ (``at_design_point``;
``--design-point file`` keeps the file's 2.6538°, 0.0149° above this trim, and the SAS then
kicks the nose up by 0.015° in the first 0.2 s; sim_05's pitch stays within 1e-4° for 5 s,
sim_04's drops 0.005°: 13.2 Euler vs sim_05 0.0152°, vs sim_04 0.021°; 13.1 position vs
sim_05 0.10 m).
15 (180 s, 39 s wall, ``--case 15 --case 16``): the navigator's offset from its 3-nmi circle
largest 155 m, 131.4 … 131.8 m outside after 60 s (no integral action; see
tests/test_nesc_gnc.py), altitude range 6.1 ft, bank −28.08 … −28.03° after 60 s; one
date-line crossing, ECEF steps equal speed × dt to 1.2e-3 m; the twin started at 135°E
(WGS-84 is symmetric about its axis) equal to it, turned 180° about z, to 1.4e-7 m and
5e-8°. 16 (38 s wall): offset largest 180 m, 126.5 … 137.3 m after 60 s, altitude range
5.6 ft, bank −28.5 … −27.8°; two date-line crossings, ECEF steps to 2.3e-5 m.
"""

import argparse
import csv
import itertools
import json
import math
import pathlib
import time

import diffrax
import equinox as eqx
import jax

jax.config.update("jax_enable_x64", True)  # a script, not the library
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxaero as ja  # noqa: E402

FT, DEG, KT, SLUG = 0.3048, math.pi / 180.0, 1852.0 / 3600.0, 14.5939029
FOLDERS = {"1": "Atmos_01", "2": "Atmos_02", "3": "Atmos_03", "4": "Atmos_04", "5": "Atmos_05",
           "6": "Atmos_06", "7": "Atmos_07", "8": "Atmos_08", "9": "Atmos_09", "10": "Atmos_10",
           "11": "Atmos_11", "13.1": "Atmos_13p1", "13.2": "Atmos_13p2", "15": "Atmos_15",
           "16": "Atmos_16"}  # fmt: skip
KFFA_DEG = (36.01916667, -75.67444444)
DESIGN_POINT = "trim"  # 13.x: the SAS design point ("trim" or the "file"'s); --design-point


def ecef(lat_deg, lon_deg, alt_ft):
    """WGS-84 geodetic → ECEF, m."""
    a, f = 6378137.0, 1.0 / 298.257223563
    e2 = f * (2.0 - f)
    lat, lon, h = np.radians(lat_deg), np.radians(lon_deg), np.asarray(alt_ft) * FT
    n = a / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    return np.stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat) * np.sin(lon),
                     (n * (1.0 - e2) + h) * np.sin(lat)], axis=-1)  # fmt: skip


def read(path):
    """A reference CSV as {time, position (m), velocity (m/s), euler (deg), rates (deg/s)}."""
    with open(path) as f:
        rows = list(csv.reader(f))
    col = {}
    for j, k in enumerate(rows[0]):
        col.setdefault(k, j)  # a repeated column (sim_05's feVelocity_ft_s_Z): the first
    data = np.array([[float(x) if x.strip() else np.nan for x in r] for r in rows[1:] if r])

    def get(*ks):
        return np.stack([data[:, col[k]] for k in ks], 1) if all(k in col for k in ks) else None

    out = dict(time=data[:, col["time"]])
    out["position"] = ecef(*get("latitude_deg", "longitude_deg", "altitudeMsl_ft").T)
    out["velocity"] = get(*(f"feVelocity_ft_s_{c}" for c in "XYZ")) * FT
    out["euler"] = get(*(f"eulerAngle_deg_{c}" for c in ("Yaw", "Pitch", "Roll")))
    out["rates"] = get(*(f"bodyAngularRateWrtEi_deg_s_{c}" for c in ("Roll", "Pitch", "Yaw")))
    return out


def ours(tr):
    lat, lon = np.degrees(np.asarray(tr.latitude)), np.degrees(np.asarray(tr.longitude))
    euler = None if tr.euler is None else np.degrees(np.asarray(tr.euler))
    rates = None if tr.body_rates is None else np.degrees(np.asarray(tr.body_rates))
    return dict(time=np.asarray(tr.ts), position=ecef(lat, lon, np.asarray(tr.altitude) / FT),
                velocity=np.asarray(tr.velocity_o), euler=euler, rates=rates)  # fmt: skip


def on(run, times):
    """``run`` at ``times`` (exact samples where they exist, else linear, angles unwrapped)."""
    t = run["time"]
    idx = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    exact = np.all(np.abs(t[idx] - times) < 1e-9)
    out = {}
    for k in ("position", "velocity", "euler", "rates"):
        x = run[k]
        if x is None or exact:
            out[k] = None if x is None else x[idx]
            continue
        x = np.unwrap(x, period=360.0, axis=0) if k == "euler" else x
        out[k] = np.stack([np.interp(times, t, x[:, j]) for j in range(3)], 1)
    return out


def differences(a, b, t1):
    """Largest differences of run ``a`` and run ``b`` over their common times up to t1."""
    times = a["time"][(a["time"] <= min(t1, b["time"][-1]) + 1e-9) & (a["time"] >= b["time"][0])]
    x, y = on(a, times), on(b, times)
    out = {}
    for k, name in (("position", "position_m"), ("velocity", "velocity_m_s"),
                    ("euler", "euler_deg"), ("rates", "rates_deg_s")):  # fmt: skip
        if x[k] is None or y[k] is None:
            out[name] = None
            continue
        d = x[k] - y[k]
        d = (d + 180.0) % 360.0 - 180.0 if k == "euler" else d
        d = np.abs(d).max(1) if k in ("euler", "rates") else np.linalg.norm(d, axis=1)
        out[name] = float(np.nanmax(d)) if np.isfinite(d).any() else None
    return out


def daveml(models, name, **constants):
    craft = ja.aircraft.from_daveml(aero=models / f"{name}_aero.dml",
                                    inertia=models / f"{name}_inertia.dml")  # fmt: skip
    c = {**craft.aero.model.constants, **{k: jnp.asarray(v) for k, v in constants.items()}}
    return eqx.tree_at(lambda a: a.aero.model.constants, craft, c)


def sphere():
    s = ja.aircraft.Sphere(mass=SLUG, reference_area=0.1963495 * FT**2, drag_coefficient=0.1,
                           inertia=3.6 * 1.35581795 * np.eye(3))  # fmt: skip
    return ja.aircraft.Aircraft(mass=s.mass, reference_area=s.reference_area, aero=s.aero,
                                inertia=s.inertia, span=0.5 * FT, chord=0.5 * FT)  # fmt: skip


def shear_east(r, t, p):
    east = (-20.0 + 90.0 * (-r[2] / FT) / 30000.0) * FT
    return jnp.stack([jnp.zeros_like(east), east, jnp.zeros_like(east)])


def simple_case(case, data, refs):
    """(model, y0, wind, controls, t1, rtol, jump_ts) of cases 1-10."""
    models = data / "models"
    drop = dict(latitude=0.0, longitude=0.0, altitude=30000.0 * FT, velocity_o=jnp.zeros(3))
    wind = None
    if case in ("1", "2", "3"):
        damping = ("CLP_DAMPING", "CLR_DAMPING", "CMQ_DAMPING", "CNP_DAMPING", "CNR_DAMPING")
        undamped = {k: 0.0 for k in damping} if case == "2" else {}
        craft = daveml(models, "cannonball" if case == "1" else "brick", CD=0.0, **undamped)
        rates = (0.0, 0.0, 0.0) if case == "1" else tuple(np.array([10.0, 20.0, 30.0]) * DEG)
        model = ja.SixDofReference(craft, earth=ja.WGS84())
        y0 = model.initial_state(**drop, euler=(0.0, 0.0, 0.0), body_rates=rates, rates="inertial")
    elif case in ("4", "5", "6"):
        r, gm = 20902255.199 * FT, 1.407644311e16 * FT**3
        earth = {"4": lambda: ja.spherical_earth(r, gm),
                 "5": lambda: ja.spherical_earth(r, gm, rotation_rate=7.292115e-5),
                 "6": ja.WGS84}[case]()  # fmt: skip
        model = ja.SixDofReference(sphere(), earth=earth)
        # Attitude and inertial rates: the references' first row (4, 5: 10, 20, 30 °/s).
        r0 = next(r for r in refs.values() if r["rates"] is not None)
        euler, rates = (tuple(np.radians(r0[k][0])) for k in ("euler", "rates"))
        y0 = model.initial_state(**drop, euler=euler, body_rates=rates, rates="inertial")
    elif case in ("7", "8"):
        s = ja.aircraft.Sphere(mass=SLUG, reference_area=0.1963495 * FT**2, drag_coefficient=0.1)
        model = ja.PointMassQuaternion(s, earth=ja.WGS84(), atmosphere=ja.US76())
        steady = ja.wind.Constant(velocity_n=(0.0, 20.0 * FT, 0.0))
        wind = steady if case == "7" else ja.wind.Function(shear_east)
        y0 = model.initial_state(**drop, wind=wind)
    else:  # 9, 10: √2000 ft/s at 45° from the vertical, east or north, rates Earth-relative
        v = 1000.0 * FT
        model = ja.SixDofReference(daveml(models, "cannonball"), earth=ja.WGS84())
        east = case == "9"
        y0 = model.initial_state(latitude=0.0, longitude=0.0, altitude=0.0,
                                 velocity_o=(0.0, v, -v) if east else (v, 0.0, -v),
                                 euler=(np.pi / 2 if east else 0.0, 0.0, 0.0),
                                 body_rates=(0.0, 0.0, 0.0))  # fmt: skip
    return model, y0, wind, None, 30.0, 1e-12, None


F16_DIR = ("models", "F16_package", "F16_S119_source")
# Cases 15 and 16 (README): start, altitude (ft), true airspeed (ft/s), course (deg), navigator.
CIRCLES = {"15": (89.95, -45.0, 10000.0, 563.643, 90.0, 1.0),
           "16": (0.0, -179.95, 10000.0, 563.643, 0.0, 0.0)}  # fmt: skip


def f16_trimmed(data, latitude, longitude, altitude_ft, airspeed, course_deg, law="F16_control"):
    """The DAVE-ML F-16 (c.g. 25 % MAC) on WGS-84 (origin at the start), trimmed as NASA's,
    longitudinally only; returns (model, trim result, the law's commands that give the trim's
    inputs with SAS and autopilot off, the trim's KEAS as the law sees it)."""
    f16 = data.joinpath(*F16_DIR)
    craft = ja.aircraft.from_daveml(aero=f16 / "F16_aero.dml", propulsion=f16 / "F16_prop.dml",
                                    inertia=f16 / "F16_inertia.dml",
                                    inertia_inputs={"CG_PCT_MAC": 25.0})  # fmt: skip
    earth = ja.WGS84(origin_latitude=latitude * DEG, origin_longitude=longitude * DEG)
    model = ja.SixDofSequential(craft, earth=earth)
    # Longitudinal trim only, as NASA's (see above): the lateral residual stays, ~1e-4.
    r = ja.trim(model, airspeed=airspeed, altitude=altitude_ft * FT, course=course_deg * DEG,
                hold={"bank": 0.0, "beta": 0.0, "aileron": 0.0, "rudder": 0.0},
                throw=False)  # fmt: skip
    u = r.inputs
    el, ail, rdr = (float(x) / DEG for x in (u.elevator, u.aileron, u.rudder))
    # The law with SAS and autopilot off: el = -25 (longStkTrim + longStk) deg, PWR = 100
    # (throttleTrim + throttle) %, ail = -21.5 latStk, rdr = -30 pedal + 0.008 ail (deg).
    base = dict(throttle=0.0, longStk=0.0, latStk=-ail / 21.5, pedal=(0.008 * ail - rdr) / 30.0,
                throttleTrim=float(u.throttle), longStkTrim=-el / 25.0, altCmd=altitude_ft,
                sasOn=0.0, apOn=0.0)  # fmt: skip
    if law == "F16_control":
        base.update(latOffset=0.0, baseChiCmd=course_deg)
    else:
        base.update(circlePoleSW=1.0)
    probe = ja.controls.from_daveml(f16 / f"{law}.dml", model, commands={**base, "keasCmd": 0})
    keas = float(probe.law_inputs(0.0, r.state)["Vequiv"])
    return model, r, base, keas


def f16_case(case, data, refs):
    """(model, y0, wind, controls, t1, rtol, jump_ts) of cases 11, 13.1, 13.2, 15, 16."""
    f16 = data.joinpath(*F16_DIR)
    if case in CIRCLES:
        return circle_case(case, data)
    model, r, base, keas = f16_trimmed(data, *KFFA_DEG, 10013.0, 335.1594 * KT, 45.0)
    if case == "11":
        commands, t1, jump = {**base, "keasCmd": keas}, 180.0, None
    else:
        key, step = ("altCmd", 100.0) if case == "13.1" else ("keasCmd", -5.0)
        start = {**base, "sasOn": 1.0, "apOn": 1.0, "keasCmd": keas}

        def commands(t, start=start, key=key, step=step):
            c = {k: jnp.asarray(v) for k, v in start.items()}
            c[key] = c[key] + jnp.where(t >= 5.0, step, 0.0)
            return c

        t1, jump = 20.0, [5.0]
    law = ja.controls.from_daveml(f16 / "F16_control.dml", model, commands=commands)
    if case != "11" and DESIGN_POINT == "trim":
        law = at_design_point(law, r.state)
    return model, r.state, None, law, t1, 1e-9, jump


def at_design_point(law, state):
    """The law with its SAS design point (``trimmedAlpha``, ``trimmedTheta``, deg) set to
    the α and θ it reads at ``state`` (the trim), as ``throttleTrim`` and ``longStkTrim``
    are: sim_05's SAS starts at rest (its pitch stays within 1e-4° for 5 s), while the
    file's 2.6538° is 0.0149° above this trim's α = θ (a 1.2° elevator kick at t = 0)."""
    seen = law.law_inputs(0.0, state)
    c = {**law.law.constants, "trimmedAlpha": seen["alpha"], "trimmedTheta": seen["theta"]}
    return eqx.tree_at(lambda x: x.law.constants, law, c)


def circle_case(case, data, longitude=None):
    """Case 15 or 16: trimmed straight and level (wings level, rates relative to the Earth
    zero) at the start, flown 180 s by F16_gnc with SAS, autopilot and its navigator on
    (15: ``circlePoleSW`` 1, round the North Pole; 16: 0, round 0°N 180°). ``longitude``
    (deg) moves the start (for the twin flights: WGS-84 is symmetric about its axis)."""
    lat, lon, alt_ft, tas_ft, course, pole = CIRCLES[case]
    lon = lon if longitude is None else longitude
    model, r, base, keas = f16_trimmed(data, lat, lon, alt_ft, tas_ft * FT, course, "F16_gnc")
    s = r.state
    y0 = model.initial_state(latitude=lat * DEG, longitude=lon * DEG, altitude=alt_ft * FT,
                             airspeed=s.airspeed, alpha=s.alpha, beta=s.beta, bank=0.0,
                             course=course * DEG, body_rates=(0.0, 0.0, 0.0), rates="earth",
                             throttle=float(r.inputs.throttle))  # fmt: skip
    commands = {**base, "sasOn": 1.0, "apOn": 1.0, "keasCmd": keas, "circlePoleSW": pole}
    law = ja.controls.from_daveml(data.joinpath(*F16_DIR, "F16_gnc.dml"), model,
                                  commands=commands)  # fmt: skip
    return model, y0, None, law, 180.0, 1e-9, None


def law_offset_ft(case, lat_deg, lon_deg):
    """The lateral offset from the circle (ft, + outside) as F16_gnc's navigator computes it:
    15: 60 nmi/deg (90° − latitude) − 3 nmi; 16: √(N² + E²) − 3 nmi with N = 60 nmi/deg ·
    latitude, E = 60 nmi/deg · (degrees east of 180°) cos(latitude)."""
    deg_ft, radius = 60.0 * 6076.12, 3.0 * 6076.12
    if case == "15":
        return deg_ft * (90.0 - lat_deg) - radius
    east = np.where(lon_deg > 0.0, lon_deg - 180.0, lon_deg + 180.0)
    return np.hypot(deg_ft * lat_deg, deg_ft * east * np.cos(np.radians(lat_deg))) - radius


def circle_checks(case, tr, model, data, t1):
    """What must hold of cases 15 and 16 (no reference data here): the flight on its circle
    (the navigator's offset), at its altitude and speed, ECEF position and attitude without
    a jump where longitude wraps, and equal to its twin started elsewhere on WGS-84's circle
    of latitude (15: 180° further east; the Earth is symmetric about its axis)."""
    lat, lon = np.degrees(np.asarray(tr.latitude)), np.degrees(np.asarray(tr.longitude))
    t, r = np.asarray(tr.ts), np.asarray(tr.position_ecef)
    offset = law_offset_ft(case, lat, lon) * FT
    late = t >= min(60.0, 0.5 * t[-1])
    euler = np.degrees(np.asarray(tr.euler))
    step = np.linalg.norm(np.diff(r, axis=0), axis=1)
    speed = np.linalg.norm(np.asarray(tr.velocity_o), axis=1)
    chord = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)
    wraps = int(np.sum(np.abs(np.diff(lon)) > 180.0))
    d_euler = np.diff(np.unwrap(euler, period=360.0, axis=0), axis=0)
    print(f"  circle offset (navigator's, m): largest {np.abs(offset).max():.1f}, "
          f"after {t[late][0]:g} s {offset[late].min():.1f} … {offset[late].max():.1f}; "
          f"altitude {np.ptp(np.asarray(tr.altitude) / FT):.2f} ft range; "
          f"bank {euler[late, 2].min():.2f} … {euler[late, 2].max():.2f} deg")  # fmt: skip
    print(f"  longitude wraps crossed: {wraps}; largest |ECEF step - speed dt| "
          f"{np.abs(step - chord).max():.2e} m (steps {chord.min():.2f} m); largest Euler "
          f"step {np.abs(d_euler).max():.3f} deg per {np.diff(t).max():g} s")  # fmt: skip
    if case != "15":
        return
    twin_model, y0, _, law, _, rtol, _ = circle_case(case, data, longitude=135.0)
    twin = ja.simulate(twin_model, y0, t1=t1, controls=law, ts=tr.ts, rtol=rtol, atol=rtol,
                       max_steps=200_000)  # fmt: skip
    rot = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])  # 180° about z
    dr = np.linalg.norm(np.asarray(twin.position_ecef) - r @ rot.T, axis=1).max()
    de = (np.degrees(np.asarray(twin.euler)) - euler + 180.0) % 360.0 - 180.0
    print(f"  twin from 135°E (180° on): position {dr:.2e} m, Euler {np.abs(de).max():.2e} deg")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, type=pathlib.Path)
    p.add_argument("--case", action="append", help="e.g. 11 or 13.1 (repeatable; default all)")
    p.add_argument("--json", type=pathlib.Path)
    p.add_argument("--t1", type=float, help="shorten every flight to this end time, s")
    p.add_argument("--design-point", choices=("trim", "file"), default="trim",
                   help="cases 13.x: the SAS design point α, θ at the trim (default) or the "
                   "file's 2.6538°")  # fmt: skip
    args = p.parse_args()
    global DESIGN_POINT
    DESIGN_POINT = args.design_point
    results = {}
    for case, prefix in FOLDERS.items():
        folder = next(iter(sorted(args.data.glob(prefix + "_*"))), None)
        if args.case and case not in args.case:
            continue
        folder = folder if folder is not None and folder.is_dir() else None
        refs = {} if folder is None else {f.stem: read(f) for f in sorted(folder.glob("*.csv"))}
        if not refs and case not in CIRCLES:  # 15, 16 are flown without references too
            continue
        start = time.perf_counter()
        setup = f16_case if case in ("11", "13.1", "13.2", *CIRCLES) else simple_case
        model, y0, wind, controls, t1, rtol, jump = setup(case, args.data, refs)
        t1 = min(args.t1 or t1, t1)
        if refs:
            ts = [r["time"][r["time"] <= t1 + 1e-9] for r in refs.values()]
            ts = np.unique(np.concatenate(ts))
        else:
            ts = np.linspace(0.0, t1, int(round(t1 / 0.1)) + 1)
        pid = diffrax.PIDController(rtol=rtol, atol=rtol, jump_ts=jump) if jump else None
        tr = ja.simulate(model, y0, t1=float(ts[-1]), wind=wind, controls=controls,
                         ts=jnp.asarray(ts), rtol=rtol, atol=rtol, max_steps=200_000,
                         stepsize_controller=pid)  # fmt: skip
        run = ours(tr)
        seconds = time.perf_counter() - start
        name = folder.name if folder else f"{prefix}, no reference data"
        print(f"\ncase {case} ({name}): {t1:g} s flown in {seconds:.1f} s wall")
        if case in CIRCLES:
            circle_checks(case, tr, model, args.data, t1)
        if not refs:
            continue
        print(f"  {'vs':<16}{'pos m':>11}{'vel m/s':>11}{'euler deg':>11}{'rates deg/s':>12}"
              f"   | spread to the other references (largest)")  # fmt: skip
        results[folder.name] = {}
        for name, ref in refs.items():
            d = differences(ref, run, t1)
            spread = {}
            for other, ref2 in refs.items():
                if other != name:
                    for k, v in differences(ref, ref2, t1).items():
                        spread[k] = v if spread.get(k) is None else max(spread[k], v or 0.0)
            results[folder.name][name] = {**d, "spread": spread}
            fmt = lambda x: f"{x:11.3g}" if x is not None else f"{'-':>11}"  # noqa: E731
            print(f"  {name:<16}" + "".join(fmt(v) for v in d.values())
                  + " |" + "".join(fmt(v) for v in spread.values()))  # fmt: skip
        pairs = list(itertools.combinations(refs, 2))
        if pairs:
            best = {k: min((differences(refs[a], refs[b], t1)[k] or np.inf) for a, b in pairs)
                    for k in d}  # fmt: skip
            print(f"  {'closest pair':<16}" + "".join(fmt(v if np.isfinite(v) else None)
                                                     for v in best.values()))  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
        print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()
