"""`FlightLog.from_dataflash`: ArduPilot DataFlash ``.bin`` logs, written here by a minimal
writer that follows the format (as pymavlink's DFReader reads it), read back and compared
with the values written.

The format: each message is the two bytes A3 95, a message id and the packed fields (little
endian, no padding). FMT messages (id 128: Type uint8, Length uint8 — the whole message,
header included — Name char[4], Format char[16], Columns char[64]) define the others; the
format characters are struct codes, some scaled: ``c``/``C`` int16/uint16 and ``e``/``E``
int32/uint32 hold value × 100, ``L`` int32 holds degrees × 10⁷. UNIT (id char → unit name),
MULT (id char → multiplier) and FMTU (per message type: a unit id and a multiplier id per
field; ``#`` marks the instance field) declare the units, as ArduPilot writes them.

References: the unit definitions (1° = π/180 rad, 1 cm = 0.01 m, 1 µs = 1e-6 s), linear
signals (which linear interpolation reproduces to the float32 rounding of the samples), and
the published lengths of a degree of latitude and longitude at 45° on WGS84.
"""

import math
import struct
import sys
import warnings

import numpy as np
import pytest

import jaxaero as ja
from jaxaero.io import FlightLog, FlightLogWarning

pytest.importorskip("pymavlink")

DEG = math.pi / 180.0
# A float field stores float32: values are compared with what float32 holds. Interpolated
# linear signals: exact up to that storage (relative 6e-8) plus rounding; 1e-6 relative.
RTOL_INTERP = 1e-6

_STRUCT = {
    "b": "b", "B": "B", "M": "B", "h": "h", "H": "H", "i": "i", "I": "I", "q": "q", "Q": "Q",
    "f": "f", "d": "d", "n": "4s", "N": "16s", "Z": "64s",
    "c": "h", "C": "H", "e": "i", "E": "I", "L": "i",
}  # fmt: skip
_SCALE = {"c": 100, "C": 100, "e": 100, "E": 100, "L": 10_000_000}


def f4(x):
    """What a float (f) field stores."""
    return float(np.float32(x))


def _message(msg_id, fmt, values):
    packed = []
    for c, v in zip(fmt, values, strict=True):
        if c in _SCALE:
            v = round(v * _SCALE[c])
        elif c in "nNZ":
            v = v.encode() if isinstance(v, str) else v
        packed.append(v)
    codes = "<" + "".join(_STRUCT[c] for c in fmt)
    return b"\xa3\x95" + bytes([msg_id]) + struct.pack(codes, *packed)


def _fmt(msg_id, name, fmt, columns):
    length = 3 + struct.calcsize("<" + "".join(_STRUCT[c] for c in fmt))
    return _message(0x80, "BBnNZ", (msg_id, length, name, fmt, columns))


UNITS = {"s": "s", "d": "deg", "h": "degheading", "k": "deg/s", "E": "rad/s", "m": "m",
         "n": "m/s", "o": "m/s/s", "D": "deglatitude", "U": "deglongitude", "-": "",
         "#": "instance"}  # fmt: skip
MULTS = {"F": 1e-6, "0": 1.0, "B": 1e-2, "G": 1e-7, "-": 0.0, "?": 0.0}


def write_dataflash(path, messages, fmtu=None):
    """Write `messages`: {name: (format, columns, rows)}, rows tuples of values in the field's
    unit (scaled fields as their value, e.g. degrees for ``L``), TimeUS first (µs).
    `fmtu`: {name: (unit ids, multiplier ids)} to declare units as ArduPilot does."""
    out = bytearray(_fmt(0x80, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns"))
    ids = {name: 129 + k for k, name in enumerate(messages)}
    for name, (fmt, columns, _) in messages.items():
        out += _fmt(ids[name], name, fmt, columns)
    if fmtu:
        out += _fmt(200, "UNIT", "QbZ", "TimeUS,Id,Label")
        out += _fmt(201, "MULT", "Qbd", "TimeUS,Id,Mult")
        out += _fmt(202, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds")
        for key, label in UNITS.items():
            out += _message(200, "QbZ", (0, ord(key), label))
        for key, mult in MULTS.items():
            out += _message(201, "Qbd", (0, ord(key), mult))
        for name, (unit_ids, mult_ids) in fmtu.items():
            out += _message(202, "QBNN", (0, ids[name], unit_ids, mult_ids))
    # Data messages of all types interleaved in time order, as the logger writes them.
    rows = [(row[0], ids[n], fmt, row) for n, (fmt, _, rs) in messages.items() for row in rs]
    for _, msg_id, fmt, row in sorted(rows, key=lambda r: (r[0], r[1])):
        out += _message(msg_id, fmt, row)
    path.write_bytes(bytes(out))


def _stamps(t0, dt, n):
    return [t0 + k * dt for k in range(n)]  # µs


def _times(stamps):
    return [(u, u * 1e-6) for u in stamps]  # (µs, s)


# Message definitions as ArduPilot 4.5 writes them (format, columns; FMTU unit and multiplier
# ids), from its LogStructure.h files.
ATT = ("QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF", "sddddhh-", "F000000-")
IMU = (
    "QBffffffIIfBBHH",
    "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
    "s#EEEooo--O--zz",
    "F-000000-----00",
)
AOA = ("Qff", "TimeUS,AOA,SSA", "sdd", "F00")
ARSP = (
    "QBffcffBBfB",
    "TimeUS,I,Airspeed,DiffPress,Temp,RawPress,Offset,U,H,Hfp,Pri",
    "s#nPOPP----",
    "F-00B00----",
)
CTUN = (
    "QccccffffBffi",
    "TimeUS,NavRoll,Roll,NavPitch,Pitch,ThO,RdO,ThD,As,AsT,SAs,E2T,GU",
    "sdddd---n-n-n",
    "FBBBB---000-B",
)
XKF1 = (
    "QBccCfffffffccce",
    "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH",
    "s#ddhnnnnmmmkkkm",
    "F-BBB0000000BBBB",
)
POS = ("QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt", "sDUmmm", "FGG000")
GPS = (
    "QBBIHBcLLeffffB",
    "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U",
    "s#-s-S-DUmnhnh-",
    "F--C-0BGGB000--",
)
BARO = (
    "QBffcfIffB",
    "TimeUS,I,Alt,Press,Temp,CRt,SMS,Offset,GndTemp,Health",
    "s#mPOnsmO-",
    "F-00B0C?0-",
)
AETR = ("Qfffffff", "TimeUS,Ail,Elev,Thr,Rudd,Flap,Steer,SS", "s-------", "F-------")
PARM = ("QNff", "TimeUS,Name,Value,Default", "s---", "F---")

# The flight: a yaw that passes through north (350° → 10°), linear signals elsewhere.
ATT_US = _stamps(1_000_000, 20_000, 101)  # 50 Hz, 1 s .. 3 s since boot
IMU_US = _stamps(1_002_500, 5_000, 400)  # 200 Hz, offset 2.5 ms
SLOW_US = _stamps(995_000, 40_000, 52)  # 25 Hz, starts before the attitude
ARSP_US = _stamps(1_200_000, 100_000, 15)  # 10 Hz, 1.2 s .. 2.6 s
roll_deg = lambda t: 10.0 * math.sin(3.0 * t)
pitch_deg = lambda t: 2.0 + 0.5 * t
yaw_deg = lambda t: (350.0 + 10.0 * (t - 1.0)) % 360.0
p_lin = lambda t: 0.1 + 0.05 * t
ax_lin = lambda t: 1.5 - 0.25 * t
alpha_deg = lambda t: 3.0 + t
eas = lambda t: 20.0 + 2.0 * t
e2t = lambda t: 1.01 + 0.02 * t


def _modern_messages():
    """One of each message read (two IMU instances), as ArduPlane logs them."""
    att = [(u, 0, roll_deg(t), 0, pitch_deg(t), 0, yaw_deg(t), 3) for u, t in _times(ATT_US)]
    imu = []
    for u, t in _times(IMU_US):
        imu.append((u, 0, p_lin(t), -0.02, 0.2, ax_lin(t), 0.3, -9.5, 0, 0, 25.0, 1, 1, 1000, 1000))
        imu.append((u, 1, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0, 0, 0, 25.0, 1, 1, 1000, 1000))
    aoa = [(u, alpha_deg(t), -0.5) for u, t in _times(SLOW_US)]
    arsp = [(u, 0, eas(t), 300.0, 20.0, 1e5, 0.0, 1, 1, 0.0, 1) for u, t in _times(ARSP_US)]
    ctun = [(u, 0, 0, 0, 0, 50.0, 0.0, 50.0, 20.0, 1, 20.0, e2t(t), 0) for u, t in _times(SLOW_US)]
    ekf = [(20.0, 1.0, -0.5, -0.5, 20.0 * t, t - 1.0, -100.0 + 0.5 * t) for _, t in _times(SLOW_US)]
    xkf1 = [(u, 0, 0, 0, 0, *e, 0, 0, 0, 0) for u, e in zip(SLOW_US, ekf, strict=True)]
    pos = [(u, 45.0, 7.0, 400.0 + 0.5 * t, 100.0, 100.0) for u, t in _times(SLOW_US)]
    gps = [(u, 0, 3, 0, 0, 12, 0.8, 45.0, 7.0, 999.0, 5.0, 0.0, 0.0, 0.0, 1) for u in SLOW_US]
    baro = [(u, 0, 99.0, 95000.0, 20.0, 0.0, 0, 0.0, 15.0, 1) for u in SLOW_US]
    aetr = [(u, 450.0, -900.0, 70.0, 2250.0, 0.0, 0.0, 1.0) for u in SLOW_US]
    parm = [(0, "ARSPD_USE", 1.0, 0.0), (0, "TRIM_ARSPD_CM", 2200.0, 0.0)]
    rows = dict(ATT=att, IMU=imu, AOA=aoa, ARSP=arsp, CTUN=ctun, XKF1=xkf1, POS=pos, GPS=gps,
                BARO=baro, AETR=aetr, PARM=parm)  # fmt: skip
    return {name: (DEFS[name][0], DEFS[name][1], r) for name, r in rows.items()}


DEFS = dict(ATT=ATT, IMU=IMU, AOA=AOA, ARSP=ARSP, CTUN=CTUN, XKF1=XKF1, POS=POS, GPS=GPS,
            BARO=BARO, AETR=AETR, PARM=PARM)  # fmt: skip
MODERN_FMTU = {name: d[2:] for name, d in DEFS.items()}


@pytest.fixture(scope="module")
def modern_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("dataflash") / "flight.bin"
    write_dataflash(path, _modern_messages(), fmtu=MODERN_FMTU)
    return path


def test_writer_agrees_with_pymavlink(modern_log):
    # The writer is read by pymavlink's own message parser as intended (scaled fields too).
    from pymavlink.DFReader import DFReader_binary

    reader = DFReader_binary(str(modern_log))
    try:
        m = reader.recv_match(type="ATT")
        assert m.TimeUS == ATT_US[0] and m.Roll == pytest.approx(roll_deg(1.0), rel=1e-6)
        assert reader.formats[reader.name_to_id["IMU"]].instance_field == "I"
        reader.rewind()
        m = reader.recv_match(type="GPS")
        assert m.Alt == pytest.approx(999.0, abs=1e-9) and m.Lat == pytest.approx(45.0)
        assert reader.formats[reader.name_to_id["ATT"]].get_unit("Yaw") == "degheading"
    finally:
        reader.close()


def test_dataflash_round_trip(modern_log):
    limits = {"elevator": 0.4, "aileron": 0.3, "rudder": 0.5}
    log = FlightLog.from_dataflash(modern_log, surface_limits=limits)
    assert log.name == "flight"
    # Time base: ATT's TimeUS, µs -> s since boot, exactly.
    np.testing.assert_array_equal(log.time, np.array(ATT_US) * 1e-6)
    t = log.time
    # The base message is not interpolated: its float32 degrees × π/180 (to rounding);
    # yaw 350° .. 10° is wrapped to (−π, π].
    roll = np.array([f4(roll_deg(u * 1e-6)) for u in ATT_US]) * DEG
    np.testing.assert_allclose(log["roll"], roll, rtol=1e-15, atol=0)
    np.testing.assert_allclose(log["pitch"], [f4(pitch_deg(x)) * DEG for x in t], rtol=1e-15)
    yaw = np.array([f4(yaw_deg(u * 1e-6)) for u in ATT_US])
    np.testing.assert_allclose(log["yaw"], np.where(yaw > 180, yaw - 360, yaw) * DEG, atol=1e-12)
    assert log["yaw"][0] == pytest.approx(-10 * DEG, abs=1e-7)
    assert log["yaw"].max() <= math.pi and log["yaw"].min() > -math.pi
    # IMU instance 0 (instance 1 logs 9.0 everywhere): rad/s and m/s² as logged, masked
    # outside IMU's span.
    inside = (t >= IMU_US[0] * 1e-6) & (t <= IMU_US[-1] * 1e-6)
    assert not log.mask["p"][~inside].any() and log.mask["p"][inside].all()
    np.testing.assert_allclose(log["p"][inside], p_lin(t[inside]), rtol=RTOL_INTERP)
    np.testing.assert_allclose(log["q"][inside], f4(-0.02), rtol=RTOL_INTERP)
    np.testing.assert_allclose(log["ax"][inside], ax_lin(t[inside]), rtol=RTOL_INTERP)
    np.testing.assert_allclose(log["az"][inside], f4(-9.5), rtol=RTOL_INTERP)
    # AOA/SSA degrees -> rad.
    np.testing.assert_allclose(log["alpha"], alpha_deg(t) * DEG, rtol=RTOL_INTERP)
    np.testing.assert_allclose(log["beta"], f4(-0.5) * DEG, rtol=RTOL_INTERP)
    # True airspeed = ARSP.Airspeed (EAS) × CTUN.E2T (interpolated onto ARSP's stamps),
    # masked outside ARSP's span; exact (to float32) where ATT's stamps hit ARSP's.
    arsp = (t >= ARSP_US[0] * 1e-6) & (t <= ARSP_US[-1] * 1e-6)
    np.testing.assert_array_equal(log.mask["airspeed"], arsp)
    hit = np.isin(np.array(ATT_US), ARSP_US)
    assert hit.sum() == len(ARSP_US)
    np.testing.assert_allclose(log["airspeed"][hit], eas(t[hit]) * e2t(t[hit]), rtol=RTOL_INTERP)
    # in between: linear interpolation of the (quadratic) product, within 1e-4 m/s
    np.testing.assert_allclose(log["airspeed"][arsp], eas(t[arsp]) * e2t(t[arsp]), atol=1e-4)
    # XKF1 position (m) and velocity (m/s), NED, as logged.
    np.testing.assert_allclose(log["north"], 20.0 * t, rtol=RTOL_INTERP)
    np.testing.assert_allclose(log["east"], t - 1.0, rtol=RTOL_INTERP, atol=1e-6)
    np.testing.assert_allclose(log["down"], -100.0 + 0.5 * t, rtol=RTOL_INTERP)
    np.testing.assert_allclose(log["v_down"], -0.5, rtol=0)
    # Altitude: POS.Alt (AMSL), preferred to GPS (999 m) and BARO (99 m).
    np.testing.assert_allclose(log["altitude"], 400.0 + 0.5 * t, rtol=RTOL_INTERP)
    # Controls: throttle = Thr / 100; surfaces = −limit × command / 4500.
    np.testing.assert_allclose(log["throttle"], 0.7, rtol=0)
    np.testing.assert_allclose(log["aileron"], -0.3 * 450.0 / 4500.0, rtol=1e-15)
    np.testing.assert_allclose(log["elevator"], 0.4 * 900.0 / 4500.0, rtol=1e-15)
    np.testing.assert_allclose(log["rudder"], -0.5 * 0.5, rtol=1e-15)
    meta = log.metadata
    assert meta["messages"]["p"] == ("IMU", "GyrX")
    assert meta["messages"]["airspeed"] == ("ARSP", "Airspeed * CTUN.E2T")
    assert meta["messages"]["altitude"] == ("POS", "Alt")
    assert meta["units"]["yaw"] == "degheading" and meta["units"]["p"] == "rad/s"
    assert meta["params"] == {"ARSPD_USE": 1.0, "TRIM_ARSPD_CM": 2200.0}
    assert meta["complete"] is True and meta["source"] == str(modern_log)
    # The module function is the same reader.
    same = ja.io.read_dataflash(modern_log, surface_limits=limits)
    np.testing.assert_array_equal(same["elevator"], log["elevator"])
    assert "origin" not in meta  # position from XKF1, not POS


def test_dataflash_instance_rate_and_options(modern_log):
    other = FlightLog.from_dataflash(modern_log, instance=1)
    inside = other.mask["p"]
    assert inside.any()
    np.testing.assert_allclose(other["p"][inside], 9.0, rtol=0)
    assert not other.has("elevator")  # surfaces need their limits
    # A uniform time base at 40 Hz over the span of all messages read.
    uniform = FlightLog.from_dataflash(modern_log, rate=40.0)
    assert uniform.time[0] == SLOW_US[0] * 1e-6
    np.testing.assert_allclose(np.diff(uniform.time), 0.025, rtol=1e-9)
    imu_base = FlightLog.from_dataflash(modern_log, base_message="IMU")
    np.testing.assert_array_equal(imu_base.time, np.array(IMU_US) * 1e-6)
    with pytest.raises(ValueError, match="surface_limits keys"):
        FlightLog.from_dataflash(modern_log, surface_limits={"flaps": 0.5})
    with pytest.raises(ValueError, match="base_message 'MAG' is not among"):
        FlightLog.from_dataflash(modern_log, base_message="MAG")


def test_dataflash_older_formats_without_units(tmp_path):
    # An older log: centidegree attitude (format c/C), RATE in deg/s instead of IMU, GPS
    # altitude in cm (format e), no FMTU, no XKF1/POS/ARSP: ground velocity from GPS.
    att = ("QccccCCff", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw")
    rate = ("Qfffffffff", "TimeUS,RDes,R,ROut,PDes,P,POut,YDes,Y,YOut")
    gps = ("QBIHBcLLefffB", "TimeUS,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,U")
    att_us = _stamps(2_000_000, 100_000, 21)
    path = tmp_path / "old.bin"
    write_dataflash(
        path,
        {
            "ATT": (*att, [(u, 0, -12.34, 0, 5.67, 0, 270.0, 0.0, 0.0) for u in att_us]),
            "RATE": (*rate, [(u, 0, 30.0, 0, 0, -6.0, 0, 0, 1.5, 0) for u in att_us]),
            "GPS": (
                *gps,
                [(u, 3, 0, 0, 10, 0.9, 45.0, 7.0, 123.45, 20.0, 30.0, -1.0, 1) for u in att_us],
            ),
        },
    )
    log = FlightLog.from_dataflash(path)
    np.testing.assert_array_equal(log.time, np.array(att_us) * 1e-6)
    # Centidegrees -> deg (pymavlink's scaling) -> rad: −1234 cdeg = −12.34°.
    np.testing.assert_allclose(log["roll"], -12.34 * DEG, rtol=1e-15)
    np.testing.assert_allclose(log["pitch"], 5.67 * DEG, rtol=1e-15)
    np.testing.assert_allclose(log["yaw"], -90.0 * DEG, rtol=1e-15)  # 270° heading
    # RATE deg/s -> rad/s.
    np.testing.assert_allclose(log["p"], 30.0 * DEG, rtol=1e-15)
    np.testing.assert_allclose(log["q"], -6.0 * DEG, rtol=1e-15)
    np.testing.assert_allclose(log["r"], 1.5 * DEG, rtol=1e-15)
    # GPS: altitude 12345 cm -> 123.45 m; velocity from ground speed and course.
    np.testing.assert_allclose(log["altitude"], 123.45, rtol=1e-15)
    np.testing.assert_allclose(log["v_north"], 20.0 * math.cos(30.0 * DEG), rtol=1e-7)
    np.testing.assert_allclose(log["v_east"], 20.0 * math.sin(30.0 * DEG), rtol=1e-7)
    np.testing.assert_allclose(log["v_down"], -1.0, rtol=0)
    assert log.metadata["messages"]["p"] == ("RATE", "R")
    assert log.metadata["messages"]["v_north"] == ("GPS", "Spd * cos(GCrs)")
    for absent in ("north", "airspeed", "ax", "alpha", "throttle"):
        assert not log.has(absent)


def test_dataflash_position_from_pos(tmp_path):
    # POS latitude/longitude (format L, degrees × 1e7) -> north/east on the tangent plane at
    # the first sample. WGS84 at 45°: 1° of latitude is 111 131.78 m, 1° of longitude
    # 78 846.81 m (the published series for the length of a degree, accurate to 1 cm);
    # over 0.01° the curvature changes them by less than 1 mm.
    pos_us = _stamps(1_000_000, 100_000, 3)
    rows = [
        (pos_us[0], 45.0, 7.0, 300.0, 0, 0),
        (pos_us[1], 45.01, 7.0, 310.0, 0, 0),
        (pos_us[2], 45.0, 7.01, 290.0, 0, 0),
    ]
    att = [(u, 0, 0.0, 0, 0.0, 0, 0.0, 0) for u in pos_us]
    path = tmp_path / "pos.bin"
    write_dataflash(
        path,
        {"ATT": (ATT[0], ATT[1], att), "POS": (POS[0], POS[1], rows)},
        fmtu={"ATT": ATT[2:], "POS": POS[2:]},
    )
    log = FlightLog.from_dataflash(path)
    np.testing.assert_allclose(log["north"], [0.0, 1111.3178, 0.0], atol=0.001)
    np.testing.assert_allclose(log["east"], [0.0, 0.0, 788.4681], atol=0.001)
    np.testing.assert_allclose(log["down"], [0.0, -10.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(log["altitude"], [300.0, 310.0, 290.0], rtol=0)
    assert log.metadata["origin"] == {"lat_deg": 45.0, "lng_deg": 7.0, "alt_m": 300.0}


# --- bad input ------------------------------------------------------------------------------


def test_dataflash_missing_and_foreign_files(tmp_path):
    missing = tmp_path / "nope.bin"
    with pytest.raises(FileNotFoundError, match=r"nope\.bin.*does not exist"):
        FlightLog.from_dataflash(missing)
    text = tmp_path / "notes.bin"
    text.write_text("this is not a flight log\n" * 100)
    with pytest.raises(ValueError, match=r"notes\.bin.*is not an ArduPilot DataFlash") as e:
        FlightLog.from_dataflash(text)
    assert "\n" not in str(e.value)
    empty = tmp_path / "empty.bin"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match="starts with the bytes A3 95 80.*nothing"):
        FlightLog.from_dataflash(empty)
    ulog = tmp_path / "px4.bin"
    ulog.write_bytes(b"ULog\x01\x12\x35" + bytes(200))
    with pytest.raises(ValueError, match="not a telemetry .tlog or a PX4 .ulg"):
        FlightLog.from_dataflash(ulog)
    odd = tmp_path / "odd.bin"  # an FMT with a format character DataFlash does not have
    odd.write_bytes(_message(0x80, "BBnNZ", (129, 11, "XX", "Qy", "TimeUS,Y")))
    with pytest.raises(ValueError, match=r"odd\.bin.*could not be read.*format char: 'y'"):
        FlightLog.from_dataflash(odd)
    text_log = tmp_path / "text.bin"
    text_log.write_text("FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n")
    with pytest.raises(ValueError, match="text DataFlash log"):
        FlightLog.from_dataflash(text_log)


def test_dataflash_without_attitude(tmp_path):
    # No ATT: the time base is the first message read (IMU), the attitude is absent.
    imu = [
        (u, 0, 0.1, 0.2, 0.3, 0.0, 0.0, -9.8, 0, 0, 25.0, 1, 1, 1000, 1000)
        for u in _stamps(1_000_000, 10_000, 50)
    ]
    path = tmp_path / "no_att.bin"
    write_dataflash(path, {"IMU": (IMU[0], IMU[1], imu)}, fmtu={"IMU": IMU[2:]})
    log = FlightLog.from_dataflash(path)
    assert log.measurements == ("p", "q", "r", "ax", "ay", "az")
    np.testing.assert_allclose(log["r"], f4(0.3), rtol=0)
    for k in ("roll", "pitch", "yaw"):
        assert not log.has(k)
    with pytest.raises(ValueError, match="log.euler needs roll, pitch and yaw"):
        _ = log.euler


def test_dataflash_with_no_message_read(tmp_path):
    path = tmp_path / "msgs.bin"
    msg = ("QZ", "TimeUS,Message", [(1000, "ArduPlane V4.5.0"), (2000, "armed")])
    write_dataflash(path, {"MSG": msg})
    with pytest.raises(ValueError, match=r"has none of the DataFlash messages read.*it has: MSG"):
        FlightLog.from_dataflash(path)


def test_dataflash_cut_short_corrupt_and_unusable(tmp_path, modern_log, capfd):
    raw = modern_log.read_bytes()
    cut = tmp_path / "cut.bin"
    cut.write_bytes(raw[:-7])  # the last message loses its end
    with pytest.warns(FlightLogWarning, match=r"cut\.bin.*cut short.*read 2 s of data"):
        log = FlightLog.from_dataflash(cut)
    assert log.metadata["complete"] is False
    assert len(log) == len(ATT_US)  # the attitude is all there
    # The padding of a block-based log's last page (up to 249 bytes) is not data: no warning.
    padded = tmp_path / "padded.bin"
    padded.write_bytes(raw + b"\xff" * 249)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert FlightLog.from_dataflash(padded).metadata["complete"] is True
    # Corrupt bytes inside: skipped by pymavlink (which reports each one, on the file
    # descriptors: said in one warning instead), the rest read.
    corrupt = tmp_path / "corrupt.bin"
    corrupt.write_bytes(raw[:20000] + b"\x00\x11" * 700 + raw[20000:])
    with pytest.warns(FlightLogWarning, match=r"corrupt\.bin.*has corrupt data.*101 samples"):
        log = FlightLog.from_dataflash(corrupt)
    assert log.metadata["complete"] is False
    # A message with a single sample: its signals are kept, all masked, with a warning.
    att = [(u, 0, 1.0, 0, 2.0, 0, 3.0, 0) for u in ATT_US]
    one = tmp_path / "one.bin"
    aoa = [(ATT_US[5], 4.0, 1.0)]
    write_dataflash(one, {"ATT": (ATT[0], ATT[1], att), "AOA": (AOA[0], AOA[1], aoa)})
    with pytest.warns(FlightLogWarning, match="no usable samples of alpha, beta"):
        log = FlightLog.from_dataflash(one)
    assert not log.mask["alpha"].any() and log.mask["roll"].all()
    assert "bad header" not in capfd.readouterr().err


def test_dataflash_declared_units(tmp_path):
    att = [(u, 0, 1.0, 0, 2.0, 0, 3.0, 0) for u in ATT_US[:5]]
    # A float field declared ×1e-2 ("cm") is converted: BARO.Alt of 12345 cm is 123.45 m.
    baro = [(u, 0, 12345.0, 1e5, 20.0, 0.0, 0, 0.0, 15.0, 1) for u in ATT_US[:5]]
    path = tmp_path / "cm.bin"
    write_dataflash(
        path,
        {"ATT": (ATT[0], ATT[1], att), "BARO": (BARO[0], BARO[1], baro)},
        fmtu={"ATT": ATT[2:], "BARO": ("s#mPOnsmO-", "F-B0B0C?0-")},
    )
    log = FlightLog.from_dataflash(path)
    np.testing.assert_allclose(log["altitude"], 123.45, rtol=1e-15)
    assert log.metadata["units"]["altitude"] == "cm"
    # A unit of the wrong kind (roll declared in metres) is an error naming the field.
    wrong = tmp_path / "wrong.bin"
    write_dataflash(wrong, {"ATT": (ATT[0], ATT[1], att)}, fmtu={"ATT": ("smmddhh-", ATT[3])})
    with pytest.raises(ValueError, match=r"ATT\.Roll is logged in 'm'.*not a unit of angle"):
        FlightLog.from_dataflash(wrong)
    # Surface limits for a log without AETR.
    with pytest.raises(ValueError, match="has no AETR message"):
        FlightLog.from_dataflash(path, surface_limits={"elevator": 0.3})


def test_dataflash_needs_pymavlink(monkeypatch, modern_log):
    monkeypatch.setitem(sys.modules, "pymavlink.DFReader", None)
    with pytest.raises(ImportError, match=r'pip install "jaxaero\[dataflash\]"'):
        FlightLog.from_dataflash(modern_log)
