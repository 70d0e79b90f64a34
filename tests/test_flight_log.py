"""`jaxaero.io.FlightLog`: validation, masks, resampling, splitting, manoeuvre detection, readers.

References are independent of the code under test: exact unit definitions (1 ft = 0.3048 m,
1 kt = 1852/3600 m/s), linear signals (which linear interpolation must reproduce to
rounding), synthetic logs whose manoeuvre times are known by construction, JSBSim's own
property API for its CSV output, and ULog files written here by a minimal writer that
follows the format's published specification.
"""

import math
import struct

import numpy as np
import pytest

from jaxaero.io import INPUTS, MEASUREMENTS, FlightLog, si_factor

# Rounding: values are float64 built from a few operations, so agreement to a few ulp of
# the largest magnitude involved is expected; 1e-12 relative leaves a margin of ~100 ulp.
RTOL = 1e-12


def _log(n=101, dt=0.1, **signals):
    t = np.arange(n) * dt
    return FlightLog(t, {k: v(t) if callable(v) else v for k, v in signals.items()})


# --- construction and validation ------------------------------------------------------------


def test_basic_access():
    t = np.linspace(0.0, 2.0, 201)
    log = FlightLog(
        t,
        {"q": 0.1 * t, "elevator": 0.02 + 0 * t, "airspeed": 30 + t, "throttle": 0.5 + 0 * t},
        name="demo",
        metadata={"source": "synthetic"},
    )
    assert len(log) == 201
    assert log.duration == 2.0
    assert log.sample_rate == pytest.approx(100.0, rel=1e-9)
    assert log.inputs == ("elevator", "throttle")  # canonical order, not insertion order
    assert log.measurements == ("airspeed", "q")
    assert log.has("q") and not log.has("alpha")
    np.testing.assert_array_equal(log["q"], 0.1 * t)
    assert log.mask["q"].dtype == bool and log.mask["q"].all()
    assert log["q"].dtype == np.float64 and not log["q"].flags.writeable
    assert log.metadata["source"] == "synthetic"
    assert "demo" in repr(log) and "201 samples" in repr(log)
    assert set(INPUTS) | set(MEASUREMENTS) >= set(log.signals)
    with pytest.raises(KeyError, match="not in this log"):
        log["alpha"]


def test_unknown_signal_name():
    with pytest.raises(ValueError, match="Unknown signal name 'alfa'.*alpha"):
        FlightLog([0.0, 1.0], {"alfa": [0.0, 0.0]})
    log = _log(alpha=np.zeros(101))
    with pytest.raises(ValueError, match="Unknown signal name 'alhpa'"):
        log.has("alhpa")


def test_duplicate_and_non_monotonic_time():
    with pytest.raises(ValueError, match=r"time\[2\] = 0.1 s duplicates time\[1\] = 0.1 s"):
        FlightLog([0.0, 0.1, 0.1, 0.3], {"p": np.zeros(4)})
    with pytest.raises(ValueError, match=r"time\[3\] = 0.15 s is earlier than time\[2\] = 0.2"):
        FlightLog([0.0, 0.1, 0.2, 0.15, 0.3], {"p": np.zeros(5)})
    with pytest.raises(ValueError, match="len\\(time\\) = 3"):
        FlightLog([0.0, 0.1, 0.2], {"p": np.zeros(4)})


def test_nan_gap_policies():
    t = np.arange(10) * 0.5
    alpha = 0.1 * t
    alpha[3:5] = np.nan
    alpha[8] = np.inf
    with pytest.raises(ValueError, match=r"'alpha'.*from t = 1.5 s to t = 2.0 s"):
        FlightLog(t, {"alpha": alpha}, nan_policy="reject")
    log = FlightLog(t, {"alpha": alpha})  # default: mask
    expected = np.ones(10, bool)
    expected[[3, 4, 8]] = False
    np.testing.assert_array_equal(log.mask["alpha"], expected)
    assert np.all(log["alpha"][~expected] == 0.0)  # masked values are 0, never filled in
    np.testing.assert_array_equal(log["alpha"][expected], (0.1 * t)[expected])
    assert "alpha: 3" in repr(log)
    df = log.to_dataframe()
    assert df["alpha"].isna().sum() == 3 and list(df.columns) == ["time", "alpha"]


# --- slicing, resampling, splitting ---------------------------------------------------------


def test_slice():
    log = _log(n=101, dt=0.1, p=lambda t: t)
    part = log.slice(2.0, 3.0)
    assert part.time[0] == pytest.approx(2.0) and part.time[-1] == pytest.approx(3.0)
    assert len(part) == 11
    np.testing.assert_array_equal(part["p"], part.time)
    with pytest.raises(ValueError, match="holds 0 sample"):
        log.slice(20.0, 30.0)


def test_resample_linear_signal_is_exact():
    # Uneven original stamps; a linear signal must come back to rounding (RTOL), and an
    # original time must come back bit for bit.
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.005, 0.02, 400))
    log = FlightLog(t, {"airspeed": 30.0 + 2.5 * t, "alpha": -0.1 + 0.03 * t})
    new = np.union1d(np.linspace(t[0], t[-1], 777), t[50:51])
    k = int(np.searchsorted(new, t[50]))
    out = log.resample(times=new)
    np.testing.assert_allclose(out["airspeed"], 30.0 + 2.5 * new, rtol=RTOL)
    np.testing.assert_allclose(out["alpha"], -0.1 + 0.03 * new, rtol=0, atol=RTOL)
    assert out["airspeed"][k] == log["airspeed"][50]
    assert all(m.all() for m in out.mask.values())
    by_rate = log.resample(rate=50.0)
    np.testing.assert_allclose(np.diff(by_rate.time), 0.02, rtol=1e-9)
    assert by_rate.time[-1] <= t[-1] < by_rate.time[-1] + 0.02
    with pytest.raises(ValueError, match="outside the log"):
        log.resample(times=[t[0] - 1e-3, t[1]])


def test_resample_does_not_bridge_a_gap():
    t = np.arange(11) * 1.0
    x = 2.0 * t
    x[5] = np.nan
    log = FlightLog(t, {"q": x})
    new = np.arange(0.0, 10.01, 0.25)
    out = log.resample(times=new)
    # Every new sample whose bracketing interval touches sample 5 is masked (4 < t < 6):
    # they would otherwise be interpolated from the 0 that stands in for the NaN.
    gap = (new > 4.0) & (new < 6.0)
    np.testing.assert_array_equal(out.mask["q"], ~gap)
    np.testing.assert_allclose(out["q"][~gap], 2.0 * new[~gap], rtol=RTOL)
    assert np.all(out["q"][gap] == 0.0)
    # Missing rows (a long interval between valid samples) are bridged unless max_gap is set.
    log2 = FlightLog(np.r_[0.0, 1.0, 5.0, 6.0], {"q": [0.0, 1.0, 5.0, 6.0]})
    assert log2.resample(times=[0.5, 3.0, 5.5]).mask["q"].all()
    np.testing.assert_array_equal(
        log2.resample(times=[0.5, 3.0, 5.5], max_gap=2.0).mask["q"], [True, False, True]
    )


def test_resample_angles_and_quaternion():
    # yaw crossing ±π interpolates along the short arc; the quaternion stays unit.
    t = np.array([0.0, 1.0])
    yaw = np.array([math.pi - 0.1, -math.pi + 0.1])
    half = 0.5 * yaw
    log = FlightLog(
        t,
        {
            "yaw": yaw,
            "quat_w": np.cos(half),
            "quat_x": [0.0, 0.0],
            "quat_y": [0.0, 0.0],
            "quat_z": np.sin(half),
        },
    )
    out = log.resample(times=[0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(
        np.abs(out["yaw"]), [math.pi - 0.1, math.pi - 0.05, math.pi, math.pi - 0.1], atol=1e-12
    )
    q = np.stack([out[k] for k in ("quat_w", "quat_x", "quat_y", "quat_z")], -1)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, rtol=RTOL)
    # nlerp of a rotation about z: yaw from the quaternion at the midpoint is exactly π.
    np.testing.assert_allclose(abs(out.euler.yaw[2]), math.pi, atol=1e-12)


def test_split():
    log = _log(n=101, dt=0.1, p=lambda t: t)
    a, b, c = log.split([3.0, 7.0])
    assert len(a) + len(b) + len(c) == len(log)  # each sample in exactly one piece
    assert a.time[-1] < 3.0 <= b.time[0] and b.time[-1] < 7.0 <= c.time[0]
    np.testing.assert_array_equal(np.concatenate([a.time, b.time, c.time]), log.time)
    with pytest.raises(ValueError, match="inside the log"):
        log.split([5.0, 3.0])


def _doublet(t, start, width, amplitude):
    """Elevator doublet: +amplitude for `width` s, then −amplitude for `width` s."""
    return amplitude * (
        ((t >= start) & (t < start + width)).astype(float)
        - ((t >= start + width) & (t < start + 2 * width)).astype(float)
    )


def test_maneuvers_two_doublets():
    t = np.arange(0.0, 40.0, 0.02)
    trim = math.radians(-2.0)
    rng = np.random.default_rng(1)
    noise = math.radians(0.1) * rng.standard_normal(t.size)  # well below the 1° threshold
    elevator = trim + noise + _doublet(t, 5.0, 1.0, math.radians(4.0))
    elevator += _doublet(t, 25.0, 0.5, math.radians(-3.0))
    log = FlightLog(t, {"elevator": elevator, "throttle": 0.6 + 0 * t, "q": 0 * t}, name="f")
    found = log.maneuvers(margin=2.0)
    assert len(found) == 2
    # Known by construction: active 5–7 s and 25–26 s, widened by 2 s each side
    # (to the sample grid, 0.02 s).
    np.testing.assert_allclose([found[0].time[0], found[0].time[-1]], [3.0, 9.0], atol=0.021)
    np.testing.assert_allclose([found[1].time[0], found[1].time[-1]], [23.0, 28.0], atol=0.021)
    assert found[0].name == "f[m0]" and found[0].has("q")
    # Wide margins make the two overlap: one manoeuvre.
    assert len(log.maneuvers(margin=10.0)) == 1
    # A threshold above the doublet amplitudes finds nothing.
    assert log.maneuvers(threshold=math.radians(5.0)) == []


# --- units and table readers ----------------------------------------------------------------


def test_unit_conversion_known_values():
    # Definitions: 1 ft = 0.3048 m and 1 kt = 1852 m / 3600 s exactly; g = 9.80665 m/s².
    assert si_factor("airspeed", "kts") == pytest.approx(0.514444, abs=5e-7)
    assert si_factor("airspeed", "knots") == si_factor("airspeed", "kt") == 1852.0 / 3600.0
    assert si_factor("altitude", "ft") == 0.3048
    assert si_factor("v_north", "ft/s") == 0.3048
    assert si_factor("airspeed", "km/h") == pytest.approx(1.0 / 3.6, rel=1e-15)
    assert si_factor("alpha", "deg") == pytest.approx(math.pi / 180.0, rel=1e-15)
    assert si_factor("q", "deg/s") == pytest.approx(math.pi / 180.0, rel=1e-15)
    assert si_factor("az", "g") == 9.80665
    assert si_factor("ax", "ft/s^2") == 0.3048
    assert si_factor("throttle", "%") == si_factor("throttle", "percent") == 0.01
    assert si_factor("time", "ms") == 1e-3 and si_factor("time", "us") == 1e-6
    assert si_factor("alpha", None) == si_factor("alpha", "rad") == 1.0
    with pytest.raises(ValueError, match=r"'ft' for signal 'alpha'.*angle.*'rad', 'deg'"):
        si_factor("alpha", "ft")
    with pytest.raises(ValueError, match=r"'furlongs'.*unknown unit.*'m', 'ft'"):
        si_factor("altitude", "furlongs")


def _table():
    """A synthetic log in non-SI units, with the SI values it must come back as."""
    t_ms = np.arange(0, 2000, 10.0)
    t = t_ms * 1e-3
    si = {
        "airspeed": 40.0 + 0.5 * np.sin(t),
        "alpha": 0.05 + 0.01 * t,
        "q": 0.02 * np.cos(3 * t),
        "altitude": 1000.0 + 3.0 * t,
        "az": -9.80665 * (1.0 + 0.1 * t),
        "throttle": 0.6 + 0 * t,
        "elevator": -0.03 + 0 * t,
    }
    stored = {
        "t_ms": t_ms,
        "TAS_kt": si["airspeed"] / (1852.0 / 3600.0),
        "AoA_deg": np.degrees(si["alpha"]),
        "pitch_rate_dps": np.degrees(si["q"]),
        "alt_ft": si["altitude"] / 0.3048,
        "acc_z_g": si["az"] / 9.80665,
        "thr_pct": 100 * si["throttle"],
        "elevator": si["elevator"],  # SI, identity column name
    }
    columns = {
        "time": "t_ms",
        "airspeed": "TAS_kt",
        "alpha": "AoA_deg",
        "q": "pitch_rate_dps",
        "altitude": "alt_ft",
        "az": "acc_z_g",
        "throttle": "thr_pct",
        "elevator": "elevator",
    }
    units = {
        "time": "ms",
        "airspeed": "kts",
        "alpha": "deg",
        "q": "deg/s",
        "altitude": "ft",
        "az": "g",
        "throttle": "%",
    }
    return t, si, stored, columns, units


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_csv_parquet_round_trip(tmp_path, fmt):
    import pandas as pd

    t, si, stored, columns, units = _table()
    stored["TAS_kt"][17] = np.nan  # an empty cell
    df = pd.DataFrame(stored)
    path = tmp_path / f"flight.{fmt}"
    if fmt == "csv":
        df.to_csv(path, index=False, float_format="%.17g")
        log = FlightLog.from_csv(path, columns=columns, units=units)
    else:
        pytest.importorskip("pyarrow")
        df.to_parquet(path, index=False)
        log = FlightLog.from_parquet(path, columns=columns, units=units)
    assert log.name == "flight" and log.metadata["units"]["airspeed"] == "kts"
    # %.17g (and Parquet's binary doubles) round-trip exactly; one multiply and one divide
    # by the factor cost at most a few ulp.
    np.testing.assert_allclose(log.time, t, rtol=RTOL, atol=1e-15)
    for k, v in si.items():
        valid = log.mask[k]
        np.testing.assert_allclose(log[k][valid], v[valid], rtol=RTOL, err_msg=k)
    assert np.flatnonzero(~log.mask["airspeed"]).tolist() == [17]
    # SI log -> DataFrame -> CSV with identity columns -> the same log.
    back_path = tmp_path / f"si.{fmt}"
    if fmt == "csv":
        log.to_dataframe().to_csv(back_path, index=False, float_format="%.17g")
        back = FlightLog.from_csv(back_path)
    else:
        log.to_dataframe().to_parquet(back_path, index=False)
        back = FlightLog.from_parquet(back_path)
    assert back.signals.keys() == log.signals.keys()
    for k in log.signals:
        np.testing.assert_array_equal(back[k], log[k])
        np.testing.assert_array_equal(back.mask[k], log.mask[k])


def test_reader_errors(tmp_path):
    import pandas as pd

    t, si, stored, columns, units = _table()
    path = tmp_path / "f.csv"
    pd.DataFrame(stored).to_csv(path, index=False)
    with pytest.raises(ValueError, match=r"'AoA' for signal 'alpha' is not in.*AoA_deg"):
        FlightLog.from_csv(path, columns={**columns, "alpha": "AoA"}, units=units)
    with pytest.raises(ValueError, match=r"'ft' for signal 'alpha'.*'rad', 'deg'"):
        FlightLog.from_csv(path, columns=columns, units={**units, "alpha": "ft"})
    with pytest.raises(ValueError, match=r"unknown signal name 'AoA'"):
        FlightLog.from_csv(path, columns={"time": "t_ms", "AoA": "AoA_deg"})
    with pytest.raises(ValueError, match=r"Column 'time' for signal 'time'"):
        FlightLog.from_csv(path)  # no column called time
    # Stamps in a file are checked like any others.
    bad = dict(stored)
    bad["t_ms"] = bad["t_ms"].copy()
    bad["t_ms"][5] = bad["t_ms"][4]
    pd.DataFrame(bad).to_csv(path, index=False)
    with pytest.raises(ValueError, match=r"time\[5\] = 0.04 s duplicates time\[4\]"):
        FlightLog.from_csv(path, columns=columns, units=units)


# --- JSBSim CSV output ----------------------------------------------------------------------

JSBSIM_OUTPUT = """<?xml version="1.0"?>
<output name="{path}" type="CSV" rate="20">
  <rates> ON </rates>
  <velocities> ON </velocities>
  <aerosurfaces> ON </aerosurfaces>
  <position> ON </position>
  <property> aero/alpha-rad </property>
  <property caption="elevator (rad)"> fcs/elevator-pos-rad </property>
  <property> fcs/throttle-pos-norm </property>
</output>
"""

# JSBSim's properties, read after each frame, and what the log must hold at that time (SI).
JSBSIM_PROPERTIES = {
    "airspeed": ("velocities/vt-fps", 0.3048),
    "alpha": ("aero/alpha-rad", 1.0),
    "beta": ("aero/beta-rad", 1.0),
    "p": ("velocities/p-rad_sec", 1.0),
    "q": ("velocities/q-rad_sec", 1.0),
    "r": ("velocities/r-rad_sec", 1.0),
    "roll": ("attitude/phi-rad", 1.0),
    "pitch": ("attitude/theta-rad", 1.0),
    "v_north": ("velocities/v-north-fps", 0.3048),
    "v_down": ("velocities/v-down-fps", 0.3048),
    "altitude": ("position/h-sl-ft", 0.3048),
    "elevator": ("fcs/elevator-pos-rad", 1.0),
    "rudder": ("fcs/rudder-pos-rad", 1.0),
    "throttle": ("fcs/throttle-pos-norm", 1.0),
}


@pytest.fixture(scope="module")
def jsbsim_flight(tmp_path_factory):
    """3 s of the c172x at 100 kt, trimmed, with an elevator doublet and an aileron pulse."""
    jsbsim = pytest.importorskip("jsbsim")
    folder = tmp_path_factory.mktemp("jsbsim")
    csv, directive = folder / "c172x.csv", folder / "output.xml"
    directive.write_text(JSBSIM_OUTPUT.format(path=csv))
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.load_model("c172x")
    assert fdm.set_output_directive(str(directive))
    fdm["ic/h-sl-ft"] = 3000.0
    fdm["ic/vc-kts"] = 100.0
    fdm["ic/psi-true-deg"] = 40.0
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["simulation/do_simple_trim"] = 1
    names = [p for p, _ in JSBSIM_PROPERTIES.values()] + [
        "fcs/left-aileron-pos-rad",
        "fcs/right-aileron-pos-rad",
        "attitude/psi-rad",
        "forces/fbx-total-lbs",
        "forces/fbz-total-lbs",
        "inertia/mass-slugs",
    ]
    rows = []
    while fdm.get_sim_time() < 3.0:
        t = fdm.get_sim_time()
        fdm["fcs/elevator-cmd-norm"] = 0.3 if 0.5 <= t < 1.0 else (-0.3 if 1.0 <= t < 1.5 else 0)
        fdm["fcs/aileron-cmd-norm"] = 0.3 if 1.5 <= t < 2.0 else 0.0
        fdm.run()
        rows.append([fdm.get_sim_time()] + [fdm[p] for p in names])
    del fdm  # closes the output file
    table = np.array(rows)
    props = {"time": table[:, 0]} | {p: table[:, j + 1] for j, p in enumerate(names)}
    return FlightLog.from_jsbsim_csv(
        csv, columns={"elevator": "elevator (rad)"}, units={"elevator": "rad"}
    ), props


def test_jsbsim_csv_against_property_api(jsbsim_flight):
    log, props = jsbsim_flight
    assert log.inputs == ("elevator", "aileron", "rudder", "throttle")
    assert log.metadata["columns"]["alpha"] == "aero/alpha-rad"  # the named property wins
    assert log.metadata["columns"]["beta"] == "Beta (deg)"  # group column, deg -> rad
    assert log.sample_rate == pytest.approx(20.0, rel=1e-9)
    # The row at t = 0 is written by run_ic, before the trim: compare the rows after it,
    # each with the frame JSBSim reported at the same simulation time.
    rows = log.time > 0
    frame = np.array([np.argmin(np.abs(props["time"] - t)) for t in log.time[rows]])
    np.testing.assert_allclose(props["time"][frame], log.time[rows], rtol=0, atol=1e-9)

    # JSBSim prints about 12 significant digits (measured: 3e-12 relative on airspeed), and
    # some angles in degrees; 1e-9 relative (plus 1e-12 absolute for values near zero)
    # leaves a wide margin over printing and is far below any unit error.
    def check(name, expected):
        np.testing.assert_allclose(log[name][rows], expected, rtol=1e-9, atol=1e-12, err_msg=name)

    for signal, (prop, factor) in JSBSIM_PROPERTIES.items():
        check(signal, props[prop][frame] * factor)
    check(
        "aileron",
        0.5 * (props["fcs/right-aileron-pos-rad"] - props["fcs/left-aileron-pos-rad"])[frame],
    )
    check("yaw", np.angle(np.exp(1j * props["attitude/psi-rad"][frame])))  # JSBSim: 0..2π
    # BodyAccel is the specific force: JSBSim's total non-gravitational force over mass.
    mass = props["inertia/mass-slugs"][frame]
    check("ax", props["forces/fbx-total-lbs"][frame] / mass * 0.3048)
    check("az", props["forces/fbz-total-lbs"][frame] / mass * 0.3048)
    # The controls moved: a test with constant inputs could not tell the columns apart.
    assert np.ptp(log["elevator"]) > 0.05 and np.ptp(log["aileron"]) > 0.05


def test_jsbsim_quaternion_is_q_ob(jsbsim_flight):
    # Q(1..4)_{LOCAL} read as q_OB must give JSBSim's own Euler angles through
    # jaxaero._frames.euler_from_quat (the convention check of log.euler).
    log, _ = jsbsim_flight
    quat_only = FlightLog(log.time, {k: log[k] for k in ("quat_w", "quat_x", "quat_y", "quat_z")})
    e = quat_only.euler
    assert e.mask.all()
    # JSBSim prints the quaternion and the angles to full precision (measured: 3e-16 rad
    # apart); 1e-12 rad leaves room for printing, while a wrong convention (conjugate,
    # scalar last) is off by the angles themselves, 0.05 rad or more here.
    for angle in ("roll", "pitch", "yaw"):
        np.testing.assert_allclose(getattr(e, angle), log[angle], rtol=0, atol=1e-12, err_msg=angle)
    assert np.ptp(log["roll"]) > 0.05  # the aileron pulse rolled it


# --- PX4 ULog -------------------------------------------------------------------------------
# A minimal ULog writer after the format's specification (docs.px4.io, "ULog File Format"):
# a 16-byte header (magic "ULog" 01 12 35, version 1, start timestamp µs), then messages of
# a 3-byte header (uint16 payload size, uint8 type) and a payload: 'F' format definitions
# "name:type field;...", 'I' information "type key" + value, 'A' subscriptions (uint8
# multi_id, uint16 msg_id, name), 'D' data (uint16 msg_id, the packed fields, without the
# padding fields at the end of the format, which the specification says are not logged).

_ULOG_TYPES = {"uint64_t": "Q", "float": "f", "double": "d", "uint8_t": "B", "int32_t": "i"}


def _ulog_message(kind, payload):
    return struct.pack("<HB", len(payload), ord(kind)) + payload


def write_ulog(path, topics, start_us=0, info=None):
    """Write `topics`: {name: (fields [(type, name, count)], rows [tuple of values])}."""
    out = bytearray(b"ULog\x01\x12\x35" + struct.pack("<BQ", 1, start_us))
    for key, value in (info or {}).items():
        raw = value.encode()
        head = f"char[{len(raw)}] {key}".encode()
        out += _ulog_message("I", struct.pack("<B", len(head)) + head + raw)
    for name, (fields, _) in topics.items():
        spec = "".join(f"{t}[{n}] {f};" if n > 1 else f"{t} {f};" for t, f, n in fields)
        out += _ulog_message("F", f"{name}:{spec}".encode())
    packers = {}
    for msg_id, (name, (fields, _)) in enumerate(topics.items()):
        out += _ulog_message("A", struct.pack("<BH", 0, msg_id) + name.encode())
        while fields[-1][1].startswith("_padding"):
            fields = fields[:-1]
        packers[msg_id] = struct.Struct("<" + "".join(f"{n}{_ULOG_TYPES[t]}" for t, _, n in fields))
    # Data messages of all topics interleaved in time order, as a logger writes them.
    messages = [
        (row[0], msg_id, row) for msg_id, (_, rows) in enumerate(topics.values()) for row in rows
    ]
    for _, msg_id, row in sorted(messages, key=lambda m: (m[0], m[1])):
        out += _ulog_message("D", struct.pack("<H", msg_id) + packers[msg_id].pack(*row))
    path.write_bytes(bytes(out))


def _stamps(t0, dt, n):
    return [t0 + k * dt for k in range(n)]  # µs


def test_ulog_round_trip(tmp_path):
    pytest.importorskip("pyulog")
    f4 = lambda x: float(np.float32(x))  # what a float field stores
    att_us = _stamps(1_000_000, 10_000, 201)  # 100 Hz, 1 s .. 3 s since boot
    rate_us = _stamps(1_002_500, 5_000, 400)  # 200 Hz, offset 2.5 ms
    pos_us = _stamps(995_000, 20_000, 102)  # 50 Hz, starts before the attitude
    air_us = _stamps(1_200_000, 50_000, 30)  # 20 Hz, starts at 1.2 s, ends at 2.65 s
    yaw = lambda us: 0.3 + 0.2 * (us * 1e-6 - 1.0)  # rad, rotation about z only
    p_lin = lambda t: 0.1 + 0.05 * t
    tas = lambda t: 25.0 + 2.0 * t
    air_rows = [(u, f4(tas(u * 1e-6)), 0.0, 0) for u in air_us]
    air_rows[10] = (air_us[10], float("nan"), 0.0, 0)  # a dropout at 1.7 s
    topics = {
        "vehicle_attitude": (
            [("uint64_t", "timestamp", 1), ("float", "q", 4), ("uint8_t", "_padding0", 4)],
            [(u, f4(math.cos(yaw(u) / 2)), 0.0, 0.0, f4(math.sin(yaw(u) / 2))) for u in att_us],
        ),
        "vehicle_angular_velocity": (
            [("uint64_t", "timestamp", 1), ("float", "xyz", 3)],
            [(u, f4(p_lin(u * 1e-6)), f4(-0.02), f4(0.2)) for u in rate_us],
        ),
        "vehicle_local_position": (
            [
                ("uint64_t", "timestamp", 1),
                ("float", "x", 1),
                ("float", "y", 1),
                ("float", "z", 1),
                ("float", "vx", 1),
                ("float", "vy", 1),
                ("float", "vz", 1),
                ("float", "ref_alt", 1),
            ],
            [
                (u, f4(20 * u * 1e-6), 5.0, f4(-100 - u * 1e-6), 20.0, 0.0, -1.0, 400.0)
                for u in pos_us
            ],
        ),
        "airspeed_validated": (
            [
                ("uint64_t", "timestamp", 1),
                ("float", "true_airspeed_m_s", 1),
                ("float", "indicated_airspeed_m_s", 1),
                ("int32_t", "selected", 1),
            ],
            air_rows,
        ),
        "actuator_controls_0": (
            [("uint64_t", "timestamp", 1), ("float", "control", 8)],
            [(u, 0.1, 0.5, -0.25, 0.7, 0, 0, 0, 0) for u in pos_us],
        ),
    }
    path = tmp_path / "flight.ulg"
    write_ulog(path, topics, start_us=990_000, info={"sys_name": "jaxaero"})

    limits = {"elevator": 0.4, "aileron": 0.3, "rudder": 0.5}
    log = FlightLog.from_ulog(path, surface_limits=limits)
    # Time base: the attitude's µs stamps, in s since boot.
    np.testing.assert_array_equal(log.time, np.array(att_us) * 1e-6)
    assert log.metadata["ulog_info"]["sys_name"] == "jaxaero"
    assert log.metadata["topics"]["p"] == ("vehicle_angular_velocity", "xyz[0]")
    # The base topic is not interpolated: its float32 values exactly.
    np.testing.assert_array_equal(log["quat_z"], [f4(math.sin(yaw(u) / 2)) for u in att_us])
    np.testing.assert_allclose(log.euler.yaw, yaw(np.array(att_us)), rtol=0, atol=1e-6)
    # Linear signals interpolated from other topics: exact up to the float32 storage of
    # their samples (relative 6e-8); 1e-6 relative allows for that.
    t = log.time
    inside_rate = (t >= rate_us[0] * 1e-6) & (t <= rate_us[-1] * 1e-6)
    assert not log.mask["p"][~inside_rate].any()  # outside its samples: masked
    assert log.mask["p"][inside_rate].all()
    np.testing.assert_allclose(log["p"][inside_rate], p_lin(t[inside_rate]), rtol=1e-6)
    np.testing.assert_allclose(log["north"], 20 * t, rtol=1e-6)
    np.testing.assert_allclose(log["altitude"], 400 - (-100 - t), rtol=1e-6)
    # Airspeed: masked outside its span and within one of its intervals of the dropout.
    air_t = np.array(air_us) * 1e-6
    expected = (t >= air_t[0]) & (t <= air_t[-1]) & ~((t > air_t[9]) & (t < air_t[11]))
    np.testing.assert_array_equal(log.mask["airspeed"], expected)
    np.testing.assert_allclose(log["airspeed"][expected], tas(t[expected]), rtol=1e-6)
    # Controls: throttle as logged; surfaces = −limit × command (PX4 signs, see read_ulog).
    np.testing.assert_allclose(log["throttle"], f4(0.7), rtol=0)
    np.testing.assert_allclose(log["elevator"], -0.4 * f4(0.5), rtol=1e-7)
    np.testing.assert_allclose(log["aileron"], -0.3 * f4(0.1), rtol=1e-7)
    np.testing.assert_allclose(log["rudder"], 0.5 * f4(0.25), rtol=1e-7)
    # A uniform time base at 40 Hz over the span of all topics.
    uniform = FlightLog.from_ulog(path, rate=40.0)
    assert uniform.time[0] == pos_us[0] * 1e-6
    np.testing.assert_allclose(np.diff(uniform.time), 0.025, rtol=1e-9)
    assert not uniform.has("elevator")  # surfaces need their limits
    with pytest.raises(ValueError, match="surface_limits keys"):
        FlightLog.from_ulog(path, surface_limits={"flaps": 0.5})
