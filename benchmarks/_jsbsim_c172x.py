"""JSBSim's own ``c172x`` flying ``bench_jsbsim_c172x.py``'s flight (its baseline): trimmed
by ``do_simple_trim = 1`` (full trim: aileron and rudder too; the longitudinal trim of
``jsbsim_flights.py`` leaves the propeller's torque to roll it into a spiral dive) at
3 000 ft and 100 kt, level, a stick schedule on its FCS commands, and
its own wind field (a linear shear plus frozen turbulence) evaluated in NumPy and set
before every frame; one process per core. Worker processes import this module for NumPy
and jsbsim only (no JAX).

The wind is jaxaero's: ``V_N(r_N, t) = w0 + g (h_N - h_ref) + Σ_n a_n cos(k_n · r_N − ω_n t
+ φ_n)`` (``ja.wind.LinearShear`` + ``ja.wind.FrozenTurbulence``, with ``h_N = −r_N[2]``)
in the navigation frame ``N`` of ``ja.WGS84(origin_latitude, origin_longitude)``: the NED
frame at the start's latitude and longitude at sea level. Before each frame JSBSim's
geodetic position is turned into ``r_N`` (WGS-84 ECEF minus the origin's, rotated into
``N``), the wind evaluated there and rotated into JSBSim's local NED frame, and the
commands set to the schedule's value at the frame's end.
"""

import math
import multiprocessing as mp
import os
import time

import numpy as np

FT = 0.3048
ALTITUDE_FT = 3000.0
AIRSPEED_KT = 100.0
A_WGS84 = 6378137.0
E2_WGS84 = (1.0 / 298.257223563) * (2.0 - 1.0 / 298.257223563)
C172X_AUTOPILOT = ("Navigation", "Fuel content in volume", "GNCUtilities", "Autopilot", "c172ap")
ENGINE = ("propulsion/engine/propeller-rpm", "propulsion/engine/map-pa")
START = (
    "position/geod-alt-ft", "position/lat-geod-rad", "position/long-gc-rad", "velocities/vt-fps",
    "aero/alpha-rad", "aero/beta-rad", "attitude/theta-rad", "attitude/phi-rad",
    "attitude/psi-rad", "velocities/pi-rad_sec", "velocities/qi-rad_sec", "velocities/ri-rad_sec",
) + ENGINE  # fmt: skip
# What a flight returns at each sample (as tests/jsbsim_flight_case._row orders its signals).
ROW = ("position/lat-geod-rad", "position/long-gc-rad", "position/geod-alt-ft",
       "velocities/vt-fps", "aero/alpha-rad", "aero/beta-rad", "attitude/phi-rad",
       "attitude/theta-rad", "attitude/psi-rad", "velocities/pi-rad_sec",
       "velocities/qi-rad_sec", "velocities/ri-rad_sec")  # fmt: skip

_JSB = {}


def ecef(lat, lon, h):
    """WGS-84 ECEF position (m) of a geodetic point (as ``ja.WGS84.ecef``)."""
    n = A_WGS84 / math.sqrt(1.0 - E2_WGS84 * math.sin(lat) ** 2)
    cl = math.cos(lat)
    return np.array(
        [
            (n + h) * cl * math.cos(lon),
            (n + h) * cl * math.sin(lon),
            (n * (1 - E2_WGS84) + h) * math.sin(lat),
        ]
    )


def dcm_e_o(lat, lon):
    """Columns: north, east, down of the local NED frame at (lat, lon), in ECEF."""
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])


def wind_numpy(shear, turbulence, i) -> dict:
    """Field ``i`` of a batch of ``LinearShear + FrozenTurbulence`` as NumPy constants."""
    g = lambda x: np.asarray(x[i], dtype=np.float64)
    kwd = (g(turbulence.kappa) / g(turbulence.length_scale))[:, None] * g(
        turbulence.wave_direction
    ).T
    return dict(
        w0=g(shear.wind_at_reference),
        gradient=g(shear.gradient),
        h_ref=float(g(shear.reference_altitude)),
        kwd=kwd,
        omega=kwd @ g(turbulence.advection_n),
        phase=g(turbulence.phase),
        avd=g(turbulence.sigma)
        * g(turbulence.amplitude)[:, None]
        * g(turbulence.velocity_direction).T,
    )


def _init(rates):
    import jsbsim

    _JSB["fdm"] = {}
    for rate in rates:
        fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
        fdm.set_debug_level(0)
        fdm.set_dt(1.0 / rate)
        if not fdm.load_model("c172x"):
            raise RuntimeError("JSBSim could not load c172x")
        pm = fdm.get_property_manager()
        names = ["position/lat-geod-rad", "position/long-gc-rad", "position/geod-alt-ft"]
        names += [f"atmosphere/wind-{a}-fps" for a in ("north", "east", "down")]
        tanks = []
        while pm.hasNode(f"propulsion/tank[{len(tanks)}]/contents-lbs"):
            tanks.append(f"propulsion/tank[{len(tanks)}]/contents-lbs")
        _JSB["fdm"][rate] = dict(
            fdm=fdm,
            nodes=[pm.get_node(n) for n in names],
            pm=pm,
            tanks=[(n, fdm[n]) for n in tanks],
        )


def _trim(entry, commands):
    """JSBSim's full trim at the flight condition in calm air, then one frame (as
    ``jsbsim_flight_case.fly_jsbsim``); returns the start and the trimmed commands."""
    fdm = entry["fdm"]
    for name, contents in entry["tanks"]:  # fuel_freeze keeps them; refill anyway
        fdm[name] = contents
    for a in ("north", "east", "down"):
        fdm[f"atmosphere/wind-{a}-fps"] = 0.0
    for k in commands:
        fdm[k] = 0.0
    fdm["ic/h-sl-ft"] = ALTITUDE_FT
    fdm["ic/vt-kts"] = AIRSPEED_KT
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/lat-geod-deg"] = 0.0
    fdm["ic/long-gc-deg"] = 0.0
    fdm["propulsion/set-running"] = -1
    fdm["propulsion/fuel_freeze"] = 1
    if not fdm.run_ic():
        raise RuntimeError("JSBSim's run_ic failed")
    fdm["simulation/do_simple_trim"] = 1  # full trim: the longitudinal one leaves a spiral
    fdm.run()
    return {n: fdm[n] for n in START}, {k: fdm[k] for k in commands}


def fly(task):
    """One flight: trim, then ``duration`` s through the schedule and ``wind`` (NumPy
    constants, or None: calm air). ``task``: dict(rate, duration, times, offsets (name ->
    array), wind, sample (s between returned rows; 0: only the last), origin (lat, lon))."""
    entry = _JSB["fdm"][task["rate"]]
    fdm, nodes = entry["fdm"], entry["nodes"]
    times, offsets = task["times"], task["offsets"]
    t0 = time.perf_counter()
    try:
        start, trim = _trim(entry, offsets)
    except Exception as e:  # JSBSim's TrimFailureError
        return dict(ok=False, trim_s=time.perf_counter() - t0, fly_s=0.0, error=str(e))
    t1 = time.perf_counter()
    rate = task["rate"]
    steps = int(round(task["duration"] * rate))
    t_end = np.arange(1, steps + 1) / rate  # commands: their value at the frame's end
    command_nodes = [entry["pm"].get_node(k) for k in offsets]
    commands = np.stack([trim[k] + np.interp(t_end, times, d) for k, d in offsets.items()], 1)
    every = int(round(task["sample"] * rate)) if task["sample"] else steps
    n_lat, n_lon, n_h, n_wn, n_we, n_wd = nodes
    run, rows = fdm.run, []
    wind = task["wind"]
    if wind is not None:
        lat0, lon0 = task["origin"]
        r0 = ecef(lat0, lon0, 0.0)
        m_en = dcm_e_o(lat0, lon0)
        kwd, omega, phase, avd = wind["kwd"], wind["omega"], wind["phase"], wind["avd"]
        w0, grad, h_ref = wind["w0"], wind["gradient"], wind["h_ref"]
    for i in range(steps):
        if wind is not None:
            # The wind at the frame's start (JSBSim reads it once per frame).
            lat, lon = n_lat.get_double_value(), n_lon.get_double_value()
            h = n_h.get_double_value() * FT
            m_eo = dcm_e_o(lat, lon)
            r_n = m_en.T @ (ecef(lat, lon, h) - r0)
            v_n = np.cos(kwd @ r_n - omega * (i / rate) + phase) @ avd
            v_n = v_n + w0 + grad * (-r_n[2] - h_ref)
            v_o = m_eo.T @ (m_en @ v_n)
            n_wn.set_double_value(v_o[0] / FT)
            n_we.set_double_value(v_o[1] / FT)
            n_wd.set_double_value(v_o[2] / FT)
        for node, value in zip(command_nodes, commands[i], strict=True):
            node.set_double_value(value)
        run()
        if (i + 1) % every == 0:
            rows.append([fdm[n] for n in ROW])
    t2 = time.perf_counter()
    out = np.array(rows)
    out[:, 2] *= FT
    out[:, 3] *= FT
    h = out[-1, 2]
    return dict(
        ok=bool(np.isfinite(h) and 0.0 < h < 10000.0),
        trim_s=t1 - t0,
        fly_s=t2 - t1,
        rows=out,
        start=start,
        trim=trim,
    )


def _worker(tasks):
    start = time.perf_counter()
    out = [fly(t) for t in tasks]
    return dict(pid=os.getpid(), start=start, end=time.perf_counter(), flights=out)


def start_state(rate=1200):
    """JSBSim's trimmed start and commands (in this process; for jaxaero's initial state)."""
    _init((rate,))
    names = ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")
    start, trim = _trim(_JSB["fdm"][rate], dict.fromkeys(names))
    fdm = _JSB["fdm"][rate]["fdm"]
    return start, fdm


def pool(ncores, rates=(120,)):
    """A pool of JSBSim workers (spawned; each loads the c172x once per rate)."""
    return mp.get_context("spawn").Pool(ncores, initializer=_init, initargs=(rates,))


def run_pass(p, tasks, ncores):
    """Fly ``tasks`` split over the workers; rate of all cores: each process's flights over
    its own fly time (trim excluded), summed over the processes."""
    chunks = [tasks[i::ncores] for i in range(ncores)]
    t0 = time.perf_counter()
    parts = p.map(_worker, chunks, chunksize=1)
    wall = time.perf_counter() - t0
    flights = [f for q in parts for f in q["flights"]]
    per_proc = [
        sum(f["fly_s"] > 0 for f in q["flights"]) / sum(f["fly_s"] for f in q["flights"])
        for q in parts
        if sum(f["fly_s"] for f in q["flights"]) > 0
    ]
    starts, ends = [q["start"] for q in parts], [q["end"] for q in parts]
    return dict(
        flights=len(flights),
        ok=sum(f["ok"] for f in flights),
        wall_s=wall,
        flights_per_s=float(sum(per_proc)),
        flights_per_s_wall=len(flights) / wall,
        fly_ms_mean=float(np.mean([f["fly_s"] for f in flights]) * 1e3),
        trim_ms_mean=float(np.mean([f["trim_s"] for f in flights]) * 1e3),
        processes=len({q["pid"] for q in parts}),
        overlap_s=float(min(ends) - max(starts)),
        results=flights,
    )
