"""Table readers: CSV, Parquet, pandas DataFrames, and the CSV that JSBSim writes.

Each converts the stored units to SI with `jaxaero.io._units.si_factor` and builds a
`FlightLog`; the column map and the units used are kept in ``log.metadata``.
"""

from __future__ import annotations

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
    return from_dataframe(cls, reader(path), columns, units, metadata=metadata, **kwargs)


def from_csv(cls, path, columns=None, units=None, *, read_csv_kwargs=None, **kwargs) -> Any:
    """See `FlightLog.from_csv`."""
    import pandas as pd

    opts = {"skipinitialspace": True, **(read_csv_kwargs or {})}
    return _read_table(cls, path, lambda p: pd.read_csv(p, **opts), columns, units, kwargs)


def from_parquet(cls, path, columns=None, units=None, **kwargs) -> Any:
    """See `FlightLog.from_parquet`."""
    import pandas as pd

    return _read_table(
        cls, path, lambda p: pd.read_parquet(p, engine="pyarrow"), columns, units, kwargs
    )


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

    df = pd.read_csv(path, skipinitialspace=True)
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
