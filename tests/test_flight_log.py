"""`jaxaero.io.FlightLog`: validation, masks, resampling, splitting, manoeuvre detection, readers.

References are independent of the code under test: exact unit definitions (1 ft = 0.3048 m,
1 kt = 1852/3600 m/s), linear signals (which linear interpolation must reproduce to
rounding), synthetic logs whose manoeuvre times are known by construction, JSBSim's own
property API for its CSV output, and ULog files written here by a minimal writer that
follows the format's published specification.
"""

import math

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
