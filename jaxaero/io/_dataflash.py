"""ArduPilot DataFlash (``.bin``) reader (through `pymavlink`), merging the messages onto one
time base as the ULog reader does."""

from __future__ import annotations

import contextlib
import gc
import io
import math
import os
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._ulog import _warn, on_time_base
from ._units import DEG, SIGNAL_KINDS

# DataFlash format characters -> NumPy field (little-endian, packed) and the divisor that
# pymavlink applies (pymavlink/DFReader.py FORMAT_TO_STRUCT): c, C, e, E are stored ×100,
# L (latitude/longitude) ×1e7.
_FORMAT_CHARS: dict[str, tuple[str, float | None]] = {
    "a": ("S64", None),  # int16[32], not read
    "b": ("i1", None),
    "B": ("u1", None),
    "M": ("i1", None),
    "h": ("<i2", None),
    "H": ("<u2", None),
    "i": ("<i4", None),
    "I": ("<u4", None),
    "q": ("<i8", None),
    "Q": ("<u8", None),
    "f": ("<f4", None),
    "d": ("<f8", None),
    "g": ("<f2", None),
    "n": ("S4", None),
    "N": ("S16", None),
    "Z": ("S64", None),
    "c": ("<i2", 100.0),
    "C": ("<u2", 100.0),
    "e": ("<i4", 100.0),
    "E": ("<u4", 100.0),
    "L": ("<i4", 1e7),
}

# Units the file may declare for a field (its FMTU/UNIT/MULT messages, as pymavlink reports
# them after the format's own multiplier) -> (kind, factor to SI). A declared unit of the
# wrong kind for the signal is an error; a field with no declared unit takes the documented
# one (ArduPilot's LogStructure.h, the "Onboard Log Messages" page).
_DF_UNITS: dict[str, tuple[str, float]] = {
    "deg": ("angle", DEG),
    "degheading": ("angle", DEG),
    "cdeg": ("angle", 0.01 * DEG),
    "rad": ("angle", 1.0),
    "deg/s": ("rate", DEG),
    "rad/s": ("rate", 1.0),
    "m": ("length", 1.0),
    "cm": ("length", 0.01),
    "mm": ("length", 1e-3),
    "m/s": ("speed", 1.0),
    "cm/s": ("speed", 0.01),
    "mm/s": ("speed", 1e-3),
    "m/s/s": ("acceleration", 1.0),
    "m/s²": ("acceleration", 1.0),
}

# (message, {signal: (field, documented unit)}), best first: a signal is read from the first
# message listed for it that the file has (with all its fields). ArduPilot conventions: body
# axes FRD, navigation frame NED; ATT is the AHRS's Euler angles (Yaw a heading, 0..360°);
# IMU the raw gyro (rad/s) and accelerometer (specific force, m/s²) of one sensor; RATE the
# AHRS body rates (deg/s); AOA/SSA the AHRS's estimates (from airspeed, wind and ground
# velocity: no vane); XKF1 EKF3's NED velocity and position from its origin; POS the
# canonical position (Alt above mean sea level).
DATAFLASH_MESSAGES: tuple[tuple[str, dict[str, tuple[str, str]]], ...] = (
    ("ATT", {"roll": ("Roll", "deg"), "pitch": ("Pitch", "deg"), "yaw": ("Yaw", "degheading")}),
    ("IMU", {"p": ("GyrX", "rad/s"), "q": ("GyrY", "rad/s"), "r": ("GyrZ", "rad/s")}),
    ("RATE", {"p": ("R", "deg/s"), "q": ("P", "deg/s"), "r": ("Y", "deg/s")}),
    ("AOA", {"alpha": ("AOA", "deg"), "beta": ("SSA", "deg")}),
    ("IMU", {"ax": ("AccX", "m/s/s"), "ay": ("AccY", "m/s/s"), "az": ("AccZ", "m/s/s")}),
    (
        "XKF1",
        {
            "north": ("PN", "m"),
            "east": ("PE", "m"),
            "down": ("PD", "m"),
            "v_north": ("VN", "m/s"),
            "v_east": ("VE", "m/s"),
            "v_down": ("VD", "m/s"),
        },
    ),
    ("POS", {"altitude": ("Alt", "m")}),
    ("GPS", {"altitude": ("Alt", "m")}),
    ("BARO", {"altitude": ("Alt", "m")}),  # above the ground at calibration, not AMSL
    ("AETR", {"throttle": ("Thr", "")}),
)
_AIRSPEED = "ARSP"  # Airspeed (m/s): equivalent airspeed; × CTUN.E2T for true airspeed
_GPS_VELOCITY = ("Spd", "GCrs", "VZ")  # ground speed m/s, course deg, down m/s
_POSITION = ("Lat", "Lng", "Alt")  # POS: deg, deg, m AMSL
# AETR (ArduPlane's pre-mixer outputs): Ail, Elev, Rudd −4500..4500 (full command ±4500),
# Thr −100..100 (%). ArduPilot's positive aileron, elevator and rudder commands are roll
# right, pitch up, yaw right: right aileron, elevator trailing edge up and rudder trailing
# edge right, each negative in jaxaero's convention, so surface = −limit · command / 4500.
_SURFACES = {"aileron": "Ail", "elevator": "Elev", "rudder": "Rudd"}
_CONTROLS = "AETR"
_FULL_COMMAND = 4500.0
_INSTANCE_COLUMNS = ("I", "C", "Instance")  # when the file's FMTU does not mark one
_HEADER = b"\xa3\x95"
_FMT_ID = 0x80

# WGS84 (semi-major axis, m; first eccentricity squared)
_A, _E2 = 6378137.0, 6.69437999014e-3


@contextlib.contextmanager
def _captured(printed: io.StringIO):
    """Collect what is printed, by Python code and by compiled code writing to the file
    descriptors 1 and 2 (pymavlink's fast indexer reports each bad byte there), in
    `printed` instead of the terminal."""
    with tempfile.TemporaryFile() as sink:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        try:
            saved = [os.dup(1), os.dup(2)]
        except OSError:  # no such descriptors (e.g. a GUI process): Python's output only
            saved = []
        try:
            for fd in (1, 2) if saved else ():
                os.dup2(sink.fileno(), fd)
            with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
                yield
        finally:
            for fd, old in zip((1, 2), saved, strict=False):
                os.dup2(old, fd)
                os.close(old)
            sink.seek(0)
            printed.write(sink.read().decode(errors="replace"))


def _wrap(x: np.ndarray) -> np.ndarray:
    """Angles wrapped to (−π, π] (those inside already kept as they are)."""
    return np.where((x > -np.pi) & (x <= np.pi), x, np.pi - np.mod(np.pi - x, 2 * np.pi))


def _rows(reader, offsets: list[int], length: int, dtype: np.dtype) -> np.ndarray:
    """The payloads of the messages at `offsets` (each `length` bytes with its header), as a
    structured array."""
    raw = reader.data_map
    return np.frombuffer(b"".join(raw[o + 3 : o + length] for o in offsets), dtype=dtype)


def _columns(reader, name: str, instance: int):
    """The rows of message `name` (of the given instance, where it has instances) as
    ``(TimeUS array, {column: float64 array scaled as pymavlink scales it})`` and the
    format; ``None`` if the file has no such message (of that instance) with a ``TimeUS``
    column. A last message cut short by the end of the file is left out."""
    mtype = reader.name_to_id.get(name)
    if mtype is None:
        return None
    fmt = reader.formats[mtype]
    if "TimeUS" not in fmt.colhash or any(c not in _FORMAT_CHARS for c in fmt.format):
        return None
    dtype = np.dtype([(f"f{i}", _FORMAT_CHARS[c][0]) for i, c in enumerate(fmt.format)])
    if dtype.itemsize != fmt.len - 3 or len(fmt.columns) != len(fmt.format):
        return None
    offsets = reader.offsets[mtype]
    complete = [o for o in offsets if o + fmt.len <= reader.data_len]
    if not complete:
        return None
    rows = _rows(reader, complete, fmt.len, dtype)
    cols: dict[str, np.ndarray] = {}
    for i, (column, char) in enumerate(zip(fmt.columns, fmt.format, strict=True)):
        x = rows[f"f{i}"]
        if x.dtype.kind == "S":
            continue
        divisor = _FORMAT_CHARS[char][1]
        cols[column] = x.astype(np.float64) / (1.0 if divisor is None else divisor)
    which = fmt.instance_field or next((c for c in _INSTANCE_COLUMNS if c in cols), None)
    if which is not None and which in cols:
        keep = cols[which] == instance
        cols = {c: v[keep] for c, v in cols.items()}
    stamps = cols.pop("TimeUS") * 1e-6
    if not stamps.size:
        return None
    _, first = np.unique(stamps, return_index=True)  # sorted, repeated stamps: the first
    return stamps[first], {c: v[first] for c, v in cols.items()}, fmt


def _factor(path: str, fmt, field: str, signal: str, documented: str) -> tuple[float, str]:
    """Factor to SI of `field` of a message, from the unit the file declares (if any) or the
    documented one; a declared unit of another kind than the signal's is a ValueError."""
    declared = fmt.get_unit(field) if fmt.units is not None else ""
    unit = declared or documented
    if not unit:
        return 1.0, ""
    kind = SIGNAL_KINDS[signal]
    if unit not in _DF_UNITS or _DF_UNITS[unit][0] != kind:
        known = ", ".join(repr(u) for u, (k, _) in _DF_UNITS.items() if k == kind)
        raise ValueError(
            f"{path!r}: {fmt.name}.{field} is logged in {unit!r}, which is not a unit of "
            f"{kind} that the DataFlash reader knows ({known}); convert the log, or read "
            "it with FlightLog.from_dataframe."
        )
    return _DF_UNITS[unit][1], unit


def _params(reader) -> dict[str, float]:
    """The PARM messages (name → value; the last one logged for each name)."""
    mtype = reader.name_to_id.get("PARM")
    if mtype is None:
        return {}
    fmt = reader.formats[mtype]
    if not {"Name", "Value"} <= set(fmt.colhash) or any(c not in _FORMAT_CHARS for c in fmt.format):
        return {}
    dtype = np.dtype([(f"f{i}", _FORMAT_CHARS[c][0]) for i, c in enumerate(fmt.format)])
    offsets = [o for o in reader.offsets[mtype] if o + fmt.len <= reader.data_len]
    if dtype.itemsize != fmt.len - 3 or not offsets:
        return {}
    rows = _rows(reader, offsets, fmt.len, dtype)
    names = rows[f"f{fmt.colhash['Name']}"]
    values = rows[f"f{fmt.colhash['Value']}"].astype(np.float64)
    return {
        n.split(b"\0")[0].decode("ascii", "replace"): float(v)
        for n, v in zip(names, values, strict=True)
    }


def read_dataflash_as(
    cls,
    path: Any,
    *,
    rate: float | None = None,
    base_message: str | None = None,
    surface_limits: Mapping[str, float] | None = None,
    instance: int = 0,
    max_gap_factor: float = 5.0,
    name: str | None = None,
    metadata: Mapping[str, Any] | None = None,
    nan_policy: str = "mask",
) -> Any:
    """A `cls` (a `FlightLog`) from an ArduPilot DataFlash log; see `FlightLog.from_dataflash`."""
    try:
        from pymavlink.DFReader import DFReader_binary
    except ImportError as e:
        raise ImportError(
            'FlightLog.from_dataflash needs pymavlink: pip install "jaxaero[dataflash]" '
            '(or "pymavlink>=2.4").'
        ) from e

    surface_limits = dict(surface_limits or {})
    for k in surface_limits:
        if k not in _SURFACES:
            raise ValueError(
                f"surface_limits keys are {', '.join(_SURFACES)} (rad at full command); got {k!r}."
            )
    where = os.fspath(path)
    if not Path(where).is_file():
        raise FileNotFoundError(
            f"{where!r} does not exist (or is not a file): give the path of an ArduPilot "
            "DataFlash .bin log (downloaded from the autopilot's SD card or over MAVLink)."
        )
    with open(where, "rb") as f:
        head = f.read(3)
    if head != _HEADER + bytes([_FMT_ID]):
        text = head[:3] == b"FMT"
        raise ValueError(
            f"{where!r} is not an ArduPilot DataFlash .bin log: such a log starts with the "
            f"bytes A3 95 80 (an FMT message), this file with {head.hex(' ') or 'nothing'}"
            + (
                "; it looks like a text DataFlash log (.log): read the .bin it was made from."
                if text
                else "; is it a .bin log (not a telemetry .tlog or a PX4 .ulg), and complete?"
            )
        )
    printed = io.StringIO()  # pymavlink prints what it finds corrupt; it is said below instead
    try:
        with _captured(printed):
            reader = DFReader_binary(where)
    except Exception as e:  # pymavlink raises bare Exceptions (e.g. unknown format chars)
        failure = f"{type(e).__name__}: {str(e).strip() or 'no detail'}"
    else:
        failure = None
    if failure is not None:
        gc.collect()  # the half-built reader's open file, held by the exception's frames
        raise ValueError(
            f"{where!r} could not be read as an ArduPilot DataFlash log ({failure}); is it a "
            "complete .bin log?"
        )
    try:
        return _merge(
            cls,
            reader,
            where,
            rate=rate,
            base_message=base_message,
            surface_limits=surface_limits,
            instance=instance,
            max_gap_factor=max_gap_factor,
            name=Path(where).stem if name is None else name,
            metadata=metadata,
            nan_policy=nan_policy,
            skipped=printed.getvalue(),
        )
    finally:
        _close(reader)


def _close(reader) -> None:
    """Close the reader's file and memory map. pymavlink's indexer leaves a view of the map
    alive in a frame that a caught exception (a corrupt log) still references, and the map
    refuses to close while it is (BufferError): collect it, then close; failing that, the
    map closes when it is collected."""
    try:
        reader.close()
    except BufferError:
        gc.collect()
        with contextlib.suppress(BufferError):
            reader.close()


def _merge(
    cls,
    reader,
    where,
    *,
    rate,
    base_message,
    surface_limits,
    instance,
    max_gap_factor,
    name,
    metadata,
    nan_policy,
    skipped,
):
    sources: dict[str, tuple[str, str]] = {}
    units: dict[str, str] = {}
    msg_data: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    fmts: dict[str, Any] = {}

    def message(msg: str):
        if msg not in msg_data:
            got = _columns(reader, msg, instance)
            if got is None:
                return None
            msg_data[msg] = got[:2]
            fmts[msg] = got[2]
        return msg_data[msg]

    values: dict[str, dict[str, np.ndarray]] = {}  # message -> signal -> values (SI)

    def put(msg: str, signal: str, expr: str, x: np.ndarray, unit: str = "") -> None:
        sources[signal] = (msg, expr)
        if unit:
            units[signal] = unit
        values.setdefault(msg, {})[signal] = x

    for msg, fields in DATAFLASH_MESSAGES:
        got = message(msg)
        if got is None or not all(f in got[1] for f, _ in fields.values()):
            continue
        for signal, (field, documented) in fields.items():
            if signal in sources:
                continue
            factor, unit = _factor(where, fmts[msg], field, signal, documented)
            x = got[1][field] * factor
            if signal == "throttle":
                x, expr = x / 100.0, f"{field} / 100"
            else:
                expr = field
            put(msg, signal, expr, _wrap(x) if signal in ("roll", "yaw") else x, unit)
    # Airspeed: ARSP.Airspeed is equivalent airspeed; true airspeed = EAS × CTUN.E2T.
    got = message(_AIRSPEED)
    if got is not None and "Airspeed" in got[1]:
        factor, unit = _factor(where, fmts[_AIRSPEED], "Airspeed", "airspeed", "m/s")
        eas = got[1]["Airspeed"] * factor
        ctun = message("CTUN")
        if ctun is not None and "E2T" in ctun[1] and ctun[0].size >= 2:
            t_arsp, (t_ctun, e2t) = got[0], (ctun[0], ctun[1]["E2T"])
            inside = (t_arsp >= t_ctun[0]) & (t_arsp <= t_ctun[-1])
            ratio = np.where(inside, np.interp(t_arsp, t_ctun, e2t), np.nan)
            put(_AIRSPEED, "airspeed", "Airspeed * CTUN.E2T", eas * ratio, unit)
        else:
            put(_AIRSPEED, "airspeed", "Airspeed (equivalent: no CTUN.E2T)", eas, unit)
    # Ground velocity from GPS where the EKF's is not logged.
    got = message("GPS")
    if "v_north" not in sources and got is not None and all(f in got[1] for f in _GPS_VELOCITY):
        f_spd, _ = _factor(where, fmts["GPS"], "Spd", "v_north", "m/s")
        f_crs, _ = _factor(where, fmts["GPS"], "GCrs", "yaw", "degheading")
        f_vz, _ = _factor(where, fmts["GPS"], "VZ", "v_down", "m/s")
        spd, crs = got[1]["Spd"] * f_spd, got[1]["GCrs"] * f_crs
        put("GPS", "v_north", "Spd * cos(GCrs)", spd * np.cos(crs), "m/s")
        put("GPS", "v_east", "Spd * sin(GCrs)", spd * np.sin(crs), "m/s")
        put("GPS", "v_down", "VZ", got[1]["VZ"] * f_vz, "m/s")
    # Position from POS (latitude, longitude, altitude) where EKF3's is not logged: north,
    # east, down from the first POS sample, on the tangent plane there (WGS84 radii).
    origin = None
    got = message("POS")
    if "north" not in sources and got is not None and all(f in got[1] for f in _POSITION):
        lat, lng, alt = (got[1][f] for f in _POSITION)
        ok = np.flatnonzero(np.isfinite(lat) & np.isfinite(lng) & np.isfinite(alt))
        if ok.size:
            lat0, lng0, alt0 = lat[ok[0]], lng[ok[0]], alt[ok[0]]
            s = math.sin(math.radians(lat0))
            r_n = _A / math.sqrt(1.0 - _E2 * s * s)  # prime vertical radius
            r_m = r_n * (1.0 - _E2) / (1.0 - _E2 * s * s)  # meridian radius
            origin = {"lat_deg": float(lat0), "lng_deg": float(lng0), "alt_m": float(alt0)}
            put("POS", "north", "(Lat - Lat0) * R_M", np.radians(lat - lat0) * r_m, "m")
            put(
                "POS",
                "east",
                "(Lng - Lng0) * R_N cos(Lat0)",
                np.radians(lng - lng0) * r_n * math.cos(math.radians(lat0)),
                "m",
            )
            put("POS", "down", "-(Alt - Alt0)", -(alt - alt0), "m")
    if surface_limits:
        got = message(_CONTROLS)
        if got is None or not all(f in got[1] for f in _SURFACES.values()):
            raise ValueError(
                f"surface_limits given, but {where!r} has no {_CONTROLS} message (ArduPlane's "
                "pre-mixer outputs) to read the surface commands from."
            )
        for signal, limit in surface_limits.items():
            field = _SURFACES[signal]
            x = -float(limit) * got[1][field] / _FULL_COMMAND
            put(_CONTROLS, signal, f"-{limit} * {field} / {_FULL_COMMAND:g}", x)

    if not values:
        present = sorted(n for n in reader.name_to_id if n != "FMT")
        read = sorted({m for m, _ in DATAFLASH_MESSAGES} | {_AIRSPEED})
        raise ValueError(
            f"{where!r} has none of the DataFlash messages read ({', '.join(read)}; each with "
            f"a TimeUS column, instance {instance}); it has: {', '.join(present) or 'no messages'}."
        )

    time, signals = on_time_base(
        cls, msg_data, values, rate, base_message, "ATT", "base_message", "messages",
        max_gap_factor,
    )  # fmt: skip

    empty = sorted(s for s, x in signals.items() if not np.isfinite(x).any())
    if empty and time.size >= 2:
        _warn(
            f"{where!r}: no usable samples of {', '.join(empty)} on the time base "
            f"(t = {time[0]:.6g} to {time[-1]:.6g} s since boot): their messages hold fewer "
            "than two samples, only invalid ones, or none inside the time base's span."
        )
    cut_short = any(
        offsets and offsets[-1] + reader.formats[mtype].len > reader.data_len
        for mtype, offsets in enumerate(reader.offsets)
        if mtype in reader.formats
    )
    cut = cut_short or "bad header" in skipped or "Skipped" in skipped
    if cut:
        problem = (
            "ends in the middle of a message: it was cut short (logging stopped, or an "
            "incomplete copy)"
            if cut_short
            else "has corrupt data, which pymavlink skipped"
        )
        read = (
            f"read {time[-1] - time[0]:.6g} s of data (t = {time[0]:.6g} to {time[-1]:.6g} s "
            f"since boot, {time.size} samples)"
            if time.size
            else "read no samples"
        )
        _warn(f"{where!r} {problem}; {read}.")
    meta = {
        "source": where,
        "messages": sources,
        "units": units,
        "instance": instance,
        "params": _params(reader),
        "complete": not cut,
    }
    if origin is not None:
        meta["origin"] = origin
    meta.update(metadata or {})
    return cls(time, signals, name=name, metadata=meta, nan_policy=nan_policy)
