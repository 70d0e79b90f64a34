"""JSBSim's own ``f16`` flying the six-DoF benchmark's flight (the baseline of
``bench_six_dof_vs_jsbsim.py``): dt = 1/120 s, trimmed by ``do_trim(1)``, the same doublet
timing on its FCS commands, the same wind fields evaluated in NumPy before every step; one
process per core. Worker processes import this module for NumPy and jsbsim only.
"""

import math
import multiprocessing as mp
import os
import time

import numpy as np
from _six_dof import AILERON_SHAPE, AIRSPEED, ALTITUDE, DOUBLET_TIMES, ELEVATOR_SHAPE, FT, T_FINAL

JSBSIM_DOUBLET = 0.1  # JSBSim normalised command amplitude (FCS g / roll-rate command)
JSBSIM_DT = 1.0 / 120.0

_JSB = {}


def _jsb_init():
    import jsbsim

    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    if not fdm.load_model("f16"):
        raise RuntimeError("JSBSim could not load aircraft f16")
    fdm.set_dt(JSBSIM_DT)
    pm = fdm.get_property_manager()
    names = {
        "lat": "position/lat-geod-rad",
        "lon": "position/long-gc-rad",
        "h": "position/h-sl-ft",
        "wn": "atmosphere/wind-north-fps",
        "we": "atmosphere/wind-east-fps",
        "wd": "atmosphere/wind-down-fps",
        "el": "fcs/elevator-cmd-norm",
        "ail": "fcs/aileron-cmd-norm",
    }
    _JSB["fdm"] = fdm
    _JSB["node"] = {k: pm.get_node(v) for k, v in names.items()}
    # The f16's tanks as loaded: refilled before every flight. ``run_ic`` does not reset
    # them, so a reused FDM flies each flight lighter than the last, and after ~50 flights
    # of 60 s it has burnt all 3 000 lb and no longer trims.
    tanks = []
    while pm.hasNode(f"propulsion/tank[{len(tanks)}]/contents-lbs"):
        tanks.append(f"propulsion/tank[{len(tanks)}]/contents-lbs")
    _JSB["tanks"] = [(name, fdm[name]) for name in tanks]


def _jsb_trim(fdm):
    for name, contents in _JSB["tanks"]:
        fdm[name] = contents
    fdm["ic/h-sl-ft"] = ALTITUDE / FT
    fdm["ic/vt-fps"] = AIRSPEED / FT
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/lat-geod-deg"] = 0.0
    fdm["ic/long-gc-deg"] = 0.0
    fdm["atmosphere/wind-north-fps"] = 0.0
    fdm["atmosphere/wind-east-fps"] = 0.0
    fdm["atmosphere/wind-down-fps"] = 0.0
    fdm["fcs/elevator-cmd-norm"] = 0.0
    fdm["fcs/aileron-cmd-norm"] = 0.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm.do_trim(1)


def _jsb_fly_one(wind):
    """One trimmed 60 s flight; ``wind``: NumPy parameters of one field, or None (no wind)."""
    fdm, node = _JSB["fdm"], _JSB["node"]
    t0 = time.perf_counter()
    try:
        _jsb_trim(fdm)
    except Exception as e:  # JSBSim raises TrimFailureError
        return dict(ok=False, trim_s=time.perf_counter() - t0, fly_s=0.0, error=str(e))
    t1 = time.perf_counter()
    steps = int(round(T_FINAL / JSBSIM_DT))
    times = np.arange(steps) * JSBSIM_DT
    elevator = JSBSIM_DOUBLET * np.interp(times, DOUBLET_TIMES, ELEVATOR_SHAPE)
    aileron = JSBSIM_DOUBLET * np.interp(times, DOUBLET_TIMES, AILERON_SHAPE)
    n_lat, n_lon, n_h = node["lat"], node["lon"], node["h"]
    n_wn, n_we, n_wd, n_el, n_ail = node["wn"], node["we"], node["wd"], node["el"], node["ail"]
    run = fdm.run
    radius = 6378137.0
    lat0, lon0 = n_lat.get_double_value(), n_lon.get_double_value()
    if wind is None:
        for i in range(steps):
            n_el.set_double_value(elevator[i])
            n_ail.set_double_value(aileron[i])
            run()
    else:
        # V = w0 + g (h - h_ref) + sum_n avd_n cos(kwd_n . r - omega_n t + phase_n)
        kwd, omega, phase, avd = wind["kwd"], wind["omega"], wind["phase"], wind["avd"]
        w0, grad, h_ref = wind["w0"], wind["gradient"], float(wind["h_ref"])
        r = np.empty(3)
        cos_lat0 = math.cos(lat0)
        for i in range(steps):
            h = n_h.get_double_value() * FT
            r[0] = (n_lat.get_double_value() - lat0) * radius
            r[1] = (n_lon.get_double_value() - lon0) * radius * cos_lat0
            r[2] = -h
            v = np.cos(kwd @ r - omega * times[i] + phase) @ avd + w0 + grad * (h - h_ref)
            n_wn.set_double_value(v[0] / FT)
            n_we.set_double_value(v[1] / FT)
            n_wd.set_double_value(v[2] / FT)
            n_el.set_double_value(elevator[i])
            n_ail.set_double_value(aileron[i])
            run()
    t2 = time.perf_counter()
    h = fdm["position/h-sl-ft"] * FT
    return dict(
        ok=bool(np.isfinite(h) and 0.0 < h < 20000.0),
        trim_s=t1 - t0,
        fly_s=t2 - t1,
        altitude=h,
        airspeed=fdm["velocities/vt-fps"] * FT,
        sim_time=fdm["simulation/sim-time-sec"],
    )


def _jsb_worker(task):
    """Fly a list of flights in this process; returns per-flight results and the pid."""
    winds = task
    start = time.perf_counter()
    out = [_jsb_fly_one(w) for w in winds]
    return dict(pid=os.getpid(), start=start, end=time.perf_counter(), flights=out)


def _jsb_ping(_):
    return os.getpid()


def jsbsim_benchmark(wind_params, n_bare, ncores):
    """JSBSim f16 flights, one process per core: with the NumPy wind, then without."""
    import jsbsim

    results = {"version": jsbsim.__version__, "processes": ncores}
    with jsbsim_pool(ncores) as pool:
        pids = set(pool.map(_jsb_ping, range(4 * ncores), chunksize=1))
        for label, winds in (("wind", wind_params), ("bare", [None] * n_bare)):
            results[label] = jsbsim_pass(pool, winds, ncores)
        results["pool_pids"] = len(pids)
    return results


def jsbsim_pool(ncores):
    """A pool of JSBSim workers (spawned; each loads the f16 once), warmed up."""
    pool = mp.get_context("spawn").Pool(ncores, initializer=_jsb_init)
    # Warm-up flight per worker (first trim/flight touches lazily built tables).
    pool.map(_jsb_worker, [[None]] * ncores, chunksize=1)
    return pool


def jsbsim_pass(pool, winds, ncores):
    """Fly ``winds`` (NumPy parameter dicts, or None for no wind) split over the workers."""
    chunks = [winds[i::ncores] for i in range(ncores)]
    t0 = time.perf_counter()
    parts = pool.map(_jsb_worker, chunks, chunksize=1)
    wall = time.perf_counter() - t0
    flights = [f for p in parts for f in p["flights"]]
    ok = [f for f in flights if f["ok"]]
    fly = np.array([f["fly_s"] for f in flights if f["fly_s"] > 0])
    trim = np.array([f["trim_s"] for f in flights])
    # Throughput of all cores: each process's flights over its own busy fly time,
    # summed over the processes (they run at the same time; overlap checked below). A
    # flight whose trim failed did not fly and is not counted (``ok`` says how many did).
    per_proc = [
        sum(f["fly_s"] > 0 for f in p["flights"]) / sum(f["fly_s"] for f in p["flights"])
        for p in parts
        if sum(f["fly_s"] for f in p["flights"]) > 0
    ]
    starts, ends = [p["start"] for p in parts], [p["end"] for p in parts]
    return dict(
        flights=len(flights),
        ok=len(ok),
        wall_s=wall,
        flights_per_s_wall=len(flights) / wall,
        flights_per_s=float(sum(per_proc)),
        fly_ms_mean=float(fly.mean() * 1e3),
        trim_ms_mean=float(trim.mean() * 1e3),
        frames_per_s_per_core=float(T_FINAL / JSBSIM_DT / fly.mean()),
        distinct_pids=len({p["pid"] for p in parts}),
        overlap_s=float(min(ends) - max(starts)),
        final_altitude_m=[float(f.get("altitude", np.nan)) for f in flights[:3]],
        errors=[f["error"] for f in flights if "error" in f][:3],
    )


def wind_numpy(winds, i) -> dict:
    """Parameters of field ``i`` of a batch, precomputed for the NumPy evaluation in JSBSim."""
    shear, turb = winds.fields
    g = lambda x: np.asarray(x[i], dtype=np.float64)
    kwd = (g(turb.kappa) / g(turb.length_scale))[:, None] * g(turb.wave_direction).T
    return dict(
        w0=g(shear.wind_at_reference),
        gradient=g(shear.gradient),
        h_ref=g(shear.reference_altitude),
        kwd=kwd,
        omega=kwd @ g(turb.advection_n),
        phase=g(turb.phase),
        avd=g(turb.sigma) * g(turb.amplitude)[:, None] * g(turb.velocity_direction).T,
    )


def fmt_pass(label: str, r: dict) -> str:
    return (
        f"  {label:4s}: {r['flights']} flights ({r['ok']} ok) in {r['wall_s']:.2f} s wall; "
        f"fly {r['fly_ms_mean']:.1f} ms/flight/core ({r['frames_per_s_per_core']:.0f} "
        f"frames/s), trim {r['trim_ms_mean']:.1f} ms; all cores {r['flights_per_s']:.1f} "
        f"flights/s (wall incl. trim {r['flights_per_s_wall']:.1f}/s); processes "
        f"{r['distinct_pids']}, overlapping {r['overlap_s']:.2f} s"
        + (f"\n        errors: {r['errors']}" if r["errors"] else "")
    )
