"""Table readers: CSV, Parquet, pandas DataFrames, and the CSV that JSBSim writes.

Each converts the stored units to SI with `jaxaero.io._units.si_factor` and builds a
`FlightLog`; the column map and the units used are kept in ``log.metadata``.
"""

from __future__ import annotations

import codecs
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._signals import SIGNALS
from ._units import si_factor


def _column_values(df, signal: str, column: str) -> np.ndarray:
    if column not in df.columns:
        raise ValueError(
            f"Column {column!r} for signal {signal!r} is not in the table; available "
            f"columns: {', '.join(map(str, df.columns))}. Pass columns={{{signal!r}: "
            "'<column name>'} to map it."
        )
    try:
        return df[column].to_numpy(dtype=np.float64, na_value=np.nan)
    except (TypeError, ValueError) as e:
        raise ValueError(
            f"Column {column!r} (signal {signal!r}) is not numeric: {e}. Empty cells are "
            "read as NaN; other text is not."
        ) from None


def from_dataframe(
    cls,
    df,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    **kwargs: Any,
) -> Any:
    """A `FlightLog` from a `pandas.DataFrame`; see `FlightLog.from_csv` for the arguments."""
    if columns is None:
        columns = {c: c for c in df.columns if c in SIGNALS}
    else:
        columns = dict(columns)
    columns.setdefault("time", "time")
    for signal in columns:
        if signal != "time" and signal not in SIGNALS:
            raise ValueError(
                f"columns maps unknown signal name {signal!r}; allowed signal names (and "
                f"'time'): {', '.join(SIGNALS)}."
            )
    units = dict(units or {})
    for signal in units:
        if signal not in columns:
            raise ValueError(
                f"units gives a unit for {signal!r}, which is not read (columns reads "
                f"{', '.join(columns)})."
            )
    factors = {s: si_factor(s, units.get(s)) for s in columns}  # validates units first
    time = _column_values(df, "time", columns["time"]) * factors["time"]
    signals = {s: _column_values(df, s, c) * factors[s] for s, c in columns.items() if s != "time"}
    metadata = dict(kwargs.pop("metadata", None) or {})
    metadata.setdefault("columns", columns)
    metadata.setdefault("units", {s: units.get(s, "SI") for s in columns})
    return cls(time, signals, metadata=metadata, **kwargs)


def _read_table(cls, path, reader, columns, units, kwargs):
    kwargs = dict(kwargs)
    metadata = dict(kwargs.pop("metadata", None) or {})
    metadata.setdefault("source", os.fspath(path))
    kwargs.setdefault("name", Path(path).stem)
    df = reader(path)
    if len(df) < 2:
        raise ValueError(
            f"{os.fspath(path)!r} has {len(df)} row{'' if len(df) == 1 else 's'} of samples "
            "under its header; a log needs at least two samples (one row per sample)."
        )
    return from_dataframe(cls, df, columns, units, metadata=metadata, **kwargs)


#: Endings pandas reads as compressed files (not checked as text here).
_COMPRESSED = (".gz", ".bz2", ".zip", ".xz", ".zst", ".tar")
#: Byte-order marks of text that is not UTF-8.
_OTHER_BOMS = {codecs.BOM_UTF16_LE: "UTF-16", codecs.BOM_UTF16_BE: "UTF-16"}


def check_text(path, what: str = "CSV file", other: str = "") -> None:
    """A one-line ``ValueError`` naming ``path`` if it is empty (or blank) or not UTF-8
    text, with the fix (``other``: how to read it in another encoding, e.g. ``"pass
    read_csv_kwargs={'encoding': 'latin-1'}"``). Read in chunks: bounded memory."""
    where = os.fspath(path)
    alternative = f", or {other}" if other else ""
    decoder = codecs.getincrementaldecoder("utf-8")()
    offset, lines, blank = 0, 1, True
    with open(path, "rb") as f:
        head = f.read(2)
        if head in _OTHER_BOMS:
            raise ValueError(
                f"{where!r} is {_OTHER_BOMS[head]} text, not UTF-8; save it as UTF-8"
                + alternative.replace("'latin-1'", "'utf-16'")
                + "."
            )
        f.seek(0)
        while chunk := f.read(1 << 20):
            pending = decoder.getstate()[0]
            try:
                decoder.decode(chunk)
            except UnicodeDecodeError as e:
                before = (pending + chunk)[: e.start]
                line = lines + before.count(b"\n")
                column = len(before) - (before.rfind(b"\n") + 1) + 1
                raise ValueError(
                    f"{where!r} is not UTF-8 text: byte 0x{(pending + chunk)[e.start]:02x} at "
                    f"line {line}, column {column} (offset {offset - len(pending) + e.start}) "
                    f"cannot be decoded; save it as UTF-8{alternative}."
                ) from None
            blank = blank and not chunk.strip()
            lines += chunk.count(b"\n")
            offset += len(chunk)
    try:
        decoder.decode(b"", final=True)
    except UnicodeDecodeError:
        raise ValueError(
            f"{where!r} is not UTF-8 text: it ends inside a multi-byte character (cut "
            f"short?); save it as UTF-8{alternative}."
        ) from None
    if blank:
        raise ValueError(
            f"{where!r} is empty{'' if offset == 0 else ' (blank lines only)'}: a {what} needs "
            "a header line (time and the signal names) and a row per sample."
        )


def _read_csv(path, opts: Mapping[str, Any], what: str = "CSV file", other: str = ""):
    """``pandas.read_csv(path, **opts)`` with one-line errors naming the file: empty, not
    UTF-8 (checked first for a local, uncompressed file read with the default encoding),
    not a well-formed table. ``other``: as for ``check_text``."""
    import pandas as pd

    where = os.fspath(path) if isinstance(path, str | os.PathLike) else repr(path)
    local = isinstance(path, str | os.PathLike) and os.path.isfile(path)
    plain = opts.get("compression", "infer") in (None, "infer")
    if local and plain and "encoding" not in opts and not str(path).lower().endswith(_COMPRESSED):
        check_text(path, what, other)
    alternative = f", or {other}" if other else ""
    try:
        return pd.read_csv(path, **opts)
    except pd.errors.EmptyDataError:
        raise ValueError(
            f"{where!r} is empty: a {what} needs a header line (time and the signal names) "
            "and a row per sample."
        ) from None
    except UnicodeDecodeError as e:
        raise ValueError(
            f"{where!r} is not {opts.get('encoding', 'UTF-8')} text ({e.reason} at offset "
            f"{e.start}); save it as UTF-8{alternative}."
        ) from None
    except pd.errors.ParserError as e:
        message = " ".join(str(e).split())
        raise ValueError(
            f"{where!r} is not a well-formed CSV table ({message}); every row needs as many "
            "fields as the header line."
        ) from None


def from_csv(cls, path, columns=None, units=None, *, read_csv_kwargs=None, **kwargs) -> Any:
    """See `FlightLog.from_csv`."""
    opts = {"skipinitialspace": True, **(read_csv_kwargs or {})}
    other = "pass read_csv_kwargs={'encoding': 'latin-1'} if that is its encoding"
    read = lambda p: _read_csv(p, opts, "CSV file", other)  # noqa: E731
    return _read_table(cls, path, read, columns, units, kwargs)


def from_parquet(cls, path, columns=None, units=None, **kwargs) -> Any:
    """See `FlightLog.from_parquet`."""
    import pandas as pd

    def read(p):
        where = os.fspath(p)
        if os.path.isfile(p) and os.path.getsize(p) == 0:
            raise ValueError(f"{where!r} is empty (0 bytes): not a Parquet file.")
        try:
            return pd.read_parquet(p, engine="pyarrow")
        except ValueError as e:  # pyarrow's ArrowInvalid: not Parquet, or cut short
            message = " ".join(str(e).split())
            raise ValueError(f"{where!r} is not a readable Parquet file ({message}).") from None

    return _read_table(cls, path, read, columns, units, kwargs)


# --- JSBSim -----------------------------------------------------------------------------------

_JSBSIM_PREFIX = "/fdm/jsbsim/"

# signal -> candidate (column, unit), best first. Column names of JSBSim's built-in output
# groups (FGOutputTextFile: <rates>, <velocities>, <aerosurfaces>, <position>) and of named
# properties (written as "/fdm/jsbsim/<property>" unless given a caption).
JSBSIM_COLUMNS: dict[str, tuple[tuple[str, str], ...]] = {
    "time": (("Time", "s"),),
    "elevator": (
        ("fcs/elevator-pos-rad", "rad"),
        ("fcs/elevator-pos-deg", "deg"),
        ("Elevator Position (deg)", "deg"),
    ),
    "rudder": (
        ("fcs/rudder-pos-rad", "rad"),
        ("fcs/rudder-pos-deg", "deg"),
        ("Rudder Position (deg)", "deg"),
    ),
    "throttle": (("fcs/throttle-pos-norm", "fraction"), ("fcs/throttle-pos-norm[0]", "fraction")),
    "airspeed": (
        ("velocities/vt-fps", "ft/s"),
        ("velocities/vtrue-kts", "kts"),
        ("V_{Total} (ft/s)", "ft/s"),
    ),
    "alpha": (("aero/alpha-rad", "rad"), ("aero/alpha-deg", "deg"), ("Alpha (deg)", "deg")),
    "beta": (("aero/beta-rad", "rad"), ("aero/beta-deg", "deg"), ("Beta (deg)", "deg")),
    "p": (("velocities/p-rad_sec", "rad/s"), ("P (deg/s)", "deg/s")),
    "q": (("velocities/q-rad_sec", "rad/s"), ("Q (deg/s)", "deg/s")),
    "r": (("velocities/r-rad_sec", "rad/s"), ("R (deg/s)", "deg/s")),
    "roll": (("attitude/phi-rad", "rad"), ("attitude/phi-deg", "deg"), ("Phi (deg)", "deg")),
    "pitch": (
        ("attitude/theta-rad", "rad"),
        ("attitude/theta-deg", "deg"),
        ("Theta (deg)", "deg"),
    ),
    "yaw": (("attitude/psi-rad", "rad"), ("attitude/psi-deg", "deg"), ("Psi (deg)", "deg")),
    "ax": (("BodyAccel_X", "ft/s^2"),),
    "ay": (("BodyAccel_Y", "ft/s^2"),),
    "az": (("BodyAccel_Z", "ft/s^2"),),
    "v_north": (("velocities/v-north-fps", "ft/s"), ("V_{North} (ft/s)", "ft/s")),
    "v_east": (("velocities/v-east-fps", "ft/s"), ("V_{East} (ft/s)", "ft/s")),
    "v_down": (("velocities/v-down-fps", "ft/s"), ("V_{Down} (ft/s)", "ft/s")),
    "altitude": (
        ("position/geod-alt-ft", "ft"),
        ("position/h-sl-ft", "ft"),
        ("position/h-sl-meters", "m"),
        ("Altitude ASL (ft)", "ft"),
    ),
    "quat_w": (("Q(1)_{LOCAL}", "1"),),
    "quat_x": (("Q(2)_{LOCAL}", "1"),),
    "quat_y": (("Q(3)_{LOCAL}", "1"),),
    "quat_z": (("Q(4)_{LOCAL}", "1"),),
}

# Aileron: ½(right − left) of JSBSim's surface positions (each positive trailing edge down),
# i.e. jaxaero's convention (positive right aileron trailing edge down).
JSBSIM_AILERON: tuple[tuple[str, str, str], ...] = (
    ("fcs/left-aileron-pos-rad", "fcs/right-aileron-pos-rad", "rad"),
    ("fcs/left-aileron-pos-deg", "fcs/right-aileron-pos-deg", "deg"),
    ("Left Aileron Position (deg)", "Right Aileron Position (deg)", "deg"),
)


def from_jsbsim_csv(cls, path, columns=None, units=None, **kwargs) -> Any:
    """See `FlightLog.from_jsbsim_csv`."""
    import pandas as pd

    df = _read_csv(path, {"skipinitialspace": True}, "JSBSim CSV file")
    df.columns = [
        c.strip()[len(_JSBSIM_PREFIX) :] if c.strip().startswith(_JSBSIM_PREFIX) else c.strip()
        for c in df.columns
    ]
    if "Time" not in df.columns:
        raise ValueError(
            f"{os.fspath(path)!r} has no 'Time' column: not a CSV written by JSBSim's "
            f'<output type="CSV">? Columns: {", ".join(df.columns)}.'
        )
    # JSBSim starts a new header after a reset; keep the first run only.
    time = pd.to_numeric(df["Time"], errors="coerce").to_numpy()
    if np.isnan(time).any():
        df = df.iloc[: int(np.flatnonzero(np.isnan(time))[0])]
    extra = dict(columns or {})
    extra_units = dict(units or {})
    for signal in list(extra) + list(extra_units):
        if signal != "time" and signal not in SIGNALS:
            raise ValueError(
                f"Unknown signal name {signal!r}; allowed signal names (and 'time'): "
                f"{', '.join(SIGNALS)}."
            )
    chosen: dict[str, str] = {}
    chosen_units: dict[str, str] = {}
    data: dict[str, np.ndarray] = {}

    def take(signal: str, column: str, unit: str | None) -> None:
        factor = si_factor(signal, unit)
        data[signal] = _column_values(df, signal, column) * factor
        chosen[signal], chosen_units[signal] = column, unit or "SI"

    for signal, column in extra.items():  # the caller's columns first (e.g. captions)
        take(signal, column, extra_units.get(signal))
    for signal, candidates in JSBSIM_COLUMNS.items():
        for column, unit in candidates:
            if signal not in chosen and column in df.columns:
                take(signal, column, unit)
    for left, right, unit in JSBSIM_AILERON:
        if "aileron" not in chosen and left in df.columns and right in df.columns:
            k = si_factor("aileron", unit)
            data["aileron"] = k * 0.5 * (df[right].to_numpy(float) - df[left].to_numpy(float))
            chosen["aileron"], chosen_units["aileron"] = f"({right} - {left}) / 2", unit
    time_s = data.pop("time")
    metadata = dict(kwargs.pop("metadata", None) or {})
    metadata.setdefault("source", os.fspath(path))
    metadata.setdefault("columns", chosen)
    metadata.setdefault("units", chosen_units)
    kwargs.setdefault("name", Path(path).stem)
    return cls(time_s, data, metadata=metadata, **kwargs)
