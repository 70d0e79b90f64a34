"""The signal names a `FlightLog` may hold, in canonical order."""

INPUTS: tuple[str, ...] = ("elevator", "aileron", "rudder", "throttle")
"""Input (control) signals: elevator, aileron, rudder deflections (rad), throttle (0–1)."""

MEASUREMENTS: tuple[str, ...] = (
    "airspeed",
    "alpha",
    "beta",
    "p",
    "q",
    "r",
    "roll",
    "pitch",
    "yaw",
    "north",
    "east",
    "down",
    "ax",
    "ay",
    "az",
    "v_north",
    "v_east",
    "v_down",
    "altitude",
    "quat_w",
    "quat_x",
    "quat_y",
    "quat_z",
)
"""Measured signals (SI). ``ax, ay, az`` are body-axis specific force (what an accelerometer
reads, m/s²); ``quat_*`` is the body attitude ``q_OB`` (scalar first, NED → body as in
DESIGN.md §2: ``dcm_from_quat(q)`` maps body components to NED components)."""

SIGNALS: tuple[str, ...] = INPUTS + MEASUREMENTS
"""Every allowed signal name, in canonical order."""
