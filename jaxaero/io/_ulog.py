"""PX4 ULog reader (through `pyulog`), merging the topics onto one time base."""

from __future__ import annotations

import contextlib
import io
import os
import struct
import sys
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

_PACKAGE = str(Path(__file__).resolve().parents[1])


class FlightLogWarning(UserWarning):
    """A log read only in part: a ULog file cut short (logging stopped, an incomplete
    copy) or with corrupt data that was skipped. The message names the file and how much
    was read."""


def _warn(message: str) -> None:
    """A ``FlightLogWarning`` attributed to the first caller outside jaxaero."""
    level, frame = 1, sys._getframe(1)
    while frame is not None and frame.f_code.co_filename.startswith(_PACKAGE):
        level, frame = level + 1, frame.f_back
    warnings.warn(message, FlightLogWarning, stacklevel=level + 1)


def _complete_up_to(raw: bytes, starts: list[int]) -> int:
    """Where the last complete message of a ULog ends (bytes): messages are a 3-byte
    header (uint16 payload size, uint8 type) and the payload, from byte 16 on; a segment
    of appended data starts at each of ``starts[1:]`` (the FLAG_BITS offsets)."""
    end = 16
    for k, start in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else len(raw)
        pos = start
        while pos + 3 <= len(raw) and pos < stop:
            (size,) = struct.unpack_from("<H", raw, pos)
            if pos + 3 + size > len(raw):
                break
            pos += 3 + size
        end = pos
        if pos < stop and k + 1 < len(starts):
            break  # cut before the appended data
    return min(end, len(raw))


# (topic, {signal: field}), best first: a signal is read from the first topic listed for it
# that the file has (with all its fields). PX4 conventions: vehicle_attitude.q is the
# Hamilton quaternion rotating FRD body components to NED (q_OB, scalar first);
# vehicle_angular_velocity.xyz are body rates (rad/s); vehicle_local_position is NED (m,
# m/s) from the local origin, ref_alt its altitude AMSL; vehicle_acceleration.xyz and
# sensor_combined.accelerometer_m_s2 are body-axis specific force (m/s², including the
# reaction to gravity: what an accelerometer reads).
ULOG_TOPICS: tuple[tuple[str, dict[str, str]], ...] = (
    ("vehicle_attitude", {"quat_w": "q[0]", "quat_x": "q[1]", "quat_y": "q[2]", "quat_z": "q[3]"}),
    ("vehicle_angular_velocity", {"p": "xyz[0]", "q": "xyz[1]", "r": "xyz[2]"}),
    ("vehicle_attitude", {"p": "rollspeed", "q": "pitchspeed", "r": "yawspeed"}),  # PX4 < 1.10
    (
        "vehicle_local_position",
        {"north": "x", "east": "y", "down": "z", "v_north": "vx", "v_east": "vy", "v_down": "vz"},
    ),
    ("airspeed_validated", {"airspeed": "true_airspeed_m_s"}),
    ("airspeed", {"airspeed": "true_airspeed_m_s"}),
    ("vehicle_acceleration", {"ax": "xyz[0]", "ay": "xyz[1]", "az": "xyz[2]"}),
    (
        "sensor_combined",
        {
            "ax": "accelerometer_m_s2[0]",
            "ay": "accelerometer_m_s2[1]",
            "az": "accelerometer_m_s2[2]",
        },
    ),
    ("actuator_controls_0", {"throttle": "control[3]"}),
)

# actuator_controls_0 (normalised −1..1): control[0] roll (+ right wing down), control[1]
# pitch (+ nose up), control[2] yaw (+ nose right). In jaxaero's surface convention (right
# aileron, elevator trailing edge down; rudder trailing edge left positive) each is the
# opposite sign: surface = −limit · control.
_SURFACES = {"aileron": "control[0]", "elevator": "control[1]", "rudder": "control[2]"}
_CONTROLS = "actuator_controls_0"


def _dataset(ulog, topic: str, instance: int):
    for d in ulog.data_list:
        if d.name == topic and d.multi_id == instance:
            return d
    return None


def read_ulog_as(
    cls,
    path: Any,
    *,
    rate: float | None = None,
    base_topic: str | None = None,
    surface_limits: Mapping[str, float] | None = None,
    instance: int = 0,
    max_gap_factor: float = 5.0,
    name: str | None = None,
    metadata: Mapping[str, Any] | None = None,
    nan_policy: str = "mask",
) -> Any:
    """A `cls` (a `FlightLog`) from a PX4 ULog file; see `FlightLog.from_ulog`."""
    try:
        from pyulog import ULog
        from pyulog.core import ULogException
    except ImportError as e:  # pragma: no cover - optional dependency
        raise ImportError(
            "FlightLog.from_ulog needs pyulog: pip install 'jaxaero[ulog]' (or pyulog)."
        ) from e

    surface_limits = dict(surface_limits or {})
    for k in surface_limits:
        if k not in _SURFACES:
            raise ValueError(
                f"surface_limits keys are {', '.join(_SURFACES)} (rad at full command); got {k!r}."
            )
    where = os.fspath(path)
    raw = Path(path).read_bytes()
    printed = io.StringIO()  # pyulog prints what it finds corrupt; it is said below instead
    try:
        with contextlib.redirect_stdout(printed):
            ulog = ULog(io.BytesIO(raw))
    except ULogException as e:
        raise ValueError(
            f"{where!r} is not a readable ULog file ({e}; {len(raw)} bytes): a ULog starts "
            "with the 16-byte header 'ULog' 01 12 35; is it a PX4 .ulg log, and complete?"
        ) from None
    offsets = [int(o) for o in getattr(ulog, "_appended_offsets", []) if 16 < int(o) < len(raw)]
    end = _complete_up_to(raw, [16] + (offsets if ulog.has_data_appended else []))
    cut = (
        f"ends in the middle of a message (the last complete one ends at byte {end} of "
        f"{len(raw)}): it was cut short (logging stopped, or an incomplete copy)"
        if end < len(raw)
        else ""
    )

    # signal -> (topic, field); per topic the raw arrays.
    sources: dict[str, tuple[str, str]] = {}
    topic_data: dict[str, tuple[np.ndarray, dict[str, np.ndarray]]] = {}

    def topic(name: str):
        if name not in topic_data:
            d = _dataset(ulog, name, instance)
            if d is None:
                return None
            stamps = np.asarray(d.data["timestamp"], dtype=np.float64) * 1e-6
            _, first = np.unique(stamps, return_index=True)
            topic_data[name] = (stamps[first], {f: np.asarray(v)[first] for f, v in d.data.items()})
        return topic_data[name]

    values: dict[str, dict[str, np.ndarray]] = {}  # topic -> signal -> values (SI)
    for name, fields in ULOG_TOPICS:
        got = topic(name)
        if got is None or not all(f in got[1] for f in fields.values()):
            continue
        for signal, field in fields.items():
            if signal not in sources:
                sources[signal] = (name, field)
                values.setdefault(name, {})[signal] = got[1][field].astype(np.float64)
        if name == "vehicle_local_position" and "ref_alt" in got[1] and "altitude" not in sources:
            sources["altitude"] = (name, "ref_alt - z")
            values[name]["altitude"] = got[1]["ref_alt"].astype(np.float64) - got[1]["z"]
    if surface_limits:
        got = topic(_CONTROLS)
        if got is None:
            raise ValueError(
                f"surface_limits given, but {os.fspath(path)!r} has no {_CONTROLS} topic "
                f"(instance {instance}) to read the surface commands from."
            )
        for signal, limit in surface_limits.items():
            field = _SURFACES[signal]
            sources[signal] = (_CONTROLS, f"-{limit} * {field}")
            values.setdefault(_CONTROLS, {})[signal] = -float(limit) * got[1][field]
    if not values:
        topics = sorted({d.name for d in ulog.data_list})
        raise ValueError(
            f"{os.fspath(path)!r} has none of the topics read "
            f"({', '.join(sorted(dict(ULOG_TOPICS)))}); it has: {', '.join(topics) or 'no data'}"
            + (f"; the file {cut}." if cut else ".")
        )

    time, signals = on_time_base(
        cls, topic_data, values, rate, base_topic, "vehicle_attitude", "base_topic", "topics",
        max_gap_factor,
    )  # fmt: skip

    if cut or ulog.file_corruption:
        read = (
            f"read {time[-1] - time[0]:.6g} s of data (t = {time[0]:.6g} to {time[-1]:.6g} s "
            f"since boot, {time.size} samples)"
            if time.size
            else "read no samples"
        )
        problem = cut or "has corrupt data, which pyulog skipped"
        _warn(f"{where!r} {problem}; {read}.")
    meta = {
        "source": os.fspath(path),
        "topics": sources,
        "ulog_info": dict(ulog.msg_info_dict),
        "start_timestamp_us": int(ulog.start_timestamp),
        "complete": not cut and not ulog.file_corruption,
    }
    meta.update(metadata or {})
    return cls(
        time,
        signals,
        name=Path(path).stem if name is None else name,
        metadata=meta,
        nan_policy=nan_policy,
    )


def on_time_base(cls, data, values, rate, base, default_base, base_arg, kind, max_gap_factor):
    """``(time, signals)``: the signals of every source (topic, message) resampled onto one
    time base: ``rate`` (Hz, from the earliest to the latest sample), else the times of
    ``base`` (default ``default_base`` where read, else the first source). ``data[name][0]``
    are a source's times, ``values[name]`` its signals; a signal is NaN outside its
    source's time span and across gaps over ``max_gap_factor`` median intervals.
    Shared by the ULog and DataFlash readers."""
    if rate is not None:
        t0 = min(data[n][0][0] for n in values if data[n][0].size)
        t1 = max(data[n][0][-1] for n in values if data[n][0].size)
        n = int(np.floor((t1 - t0) * rate * (1 + 1e-12))) + 1
        time = t0 + np.arange(n) / rate
    else:
        base = base or (default_base if default_base in values else next(iter(values)))
        if base not in values:
            raise ValueError(
                f"{base_arg} {base!r} is not among the {kind} read: {', '.join(values)}."
            )
        time = data[base][0]

    signals: dict[str, np.ndarray] = {}
    for name, sig in values.items():
        t_source = data[name][0]
        if t_source.size < 2:
            for s in sig:
                signals[s] = np.full(time.shape, np.nan)
            continue
        part = cls(t_source, sig, nan_policy="mask")
        inside = (time >= t_source[0]) & (time <= t_source[-1])
        gap = max_gap_factor * float(np.median(np.diff(t_source)))
        if inside.sum() >= 2:
            on_base = part.resample(times=time[inside], max_gap=gap)
        for s in sig:
            x = np.full(time.shape, np.nan)
            if inside.sum() >= 2:
                x[inside] = np.where(on_base.mask[s], on_base[s], np.nan)
            signals[s] = x
    return time, signals
