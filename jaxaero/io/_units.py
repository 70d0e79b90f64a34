"""Units of flight-log signals as stored in files, and their conversion to SI.

Every signal has a *kind* (angle, rate, speed, ...); a unit is accepted for a signal only
if it is of that signal's kind, so that e.g. ``"ft"`` for ``alpha`` is an error instead of
a silent factor of 0.3048.
"""

import math

FT = 0.3048  # m, exact (international foot)
KT = 1852.0 / 3600.0  # m/s, exact (international knot): 0.514444...
G0 = 9.80665  # m/s², standard gravity
DEG = math.pi / 180.0

# unit name (lower case) -> (kind, factor to SI)
_UNITS: dict[str, tuple[str, float]] = {
    "rad": ("angle", 1.0),
    "deg": ("angle", DEG),
    "rad/s": ("rate", 1.0),
    "deg/s": ("rate", DEG),
    "m/s": ("speed", 1.0),
    "ft/s": ("speed", FT),
    "kts": ("speed", KT),
    "kt": ("speed", KT),
    "knots": ("speed", KT),
    "km/h": ("speed", 1000.0 / 3600.0),
    "m": ("length", 1.0),
    "ft": ("length", FT),
    "m/s^2": ("acceleration", 1.0),
    "ft/s^2": ("acceleration", FT),
    "g": ("acceleration", G0),
    "s": ("time", 1.0),
    "ms": ("time", 1e-3),
    "us": ("time", 1e-6),
    "fraction": ("fraction", 1.0),
    "percent": ("fraction", 0.01),
    "%": ("fraction", 0.01),
    "1": ("dimensionless", 1.0),
}

SIGNAL_KINDS: dict[str, str] = {
    # inputs
    "elevator": "angle",
    "aileron": "angle",
    "rudder": "angle",
    "throttle": "fraction",
    # measurements
    "airspeed": "speed",
    "alpha": "angle",
    "beta": "angle",
    "p": "rate",
    "q": "rate",
    "r": "rate",
    "roll": "angle",
    "pitch": "angle",
    "yaw": "angle",
    "north": "length",
    "east": "length",
    "down": "length",
    "ax": "acceleration",
    "ay": "acceleration",
    "az": "acceleration",
    # further measured states
    "v_north": "speed",
    "v_east": "speed",
    "v_down": "speed",
    "altitude": "length",
    "quat_w": "dimensionless",
    "quat_x": "dimensionless",
    "quat_y": "dimensionless",
    "quat_z": "dimensionless",
}

SI_UNIT = {
    "angle": "rad",
    "rate": "rad/s",
    "speed": "m/s",
    "length": "m",
    "acceleration": "m/s^2",
    "time": "s",
    "fraction": "fraction",
    "dimensionless": "1",
}


def units_of_kind(kind: str) -> tuple[str, ...]:
    """The unit names accepted for a kind, e.g. ``("rad", "deg")`` for ``"angle"``."""
    return tuple(u for u, (k, _) in _UNITS.items() if k == kind)


def si_factor(signal: str, unit: str | None) -> float:
    """Factor that converts ``signal`` stored in ``unit`` to SI (``None``: already SI).

    **Arguments:**

    - `signal`: a signal name (see `jaxaero.io.SIGNALS`) or ``"time"``.
    - `unit`: the unit it is stored in, e.g. ``"deg"``, ``"kts"``, ``"ft/s^2"``; case and
      surrounding blanks are ignored.

    **Returns:** the multiplier to SI (m, m/s, rad, rad/s, m/s², s, fraction).

    Raises `ValueError` for an unknown unit, or a unit of the wrong kind for the signal.
    """
    kind = "time" if signal == "time" else SIGNAL_KINDS[signal]
    if unit is None:
        return 1.0
    key = str(unit).strip().lower()
    allowed = units_of_kind(kind)
    if key not in _UNITS or _UNITS[key][0] != kind:
        what = "unknown unit" if key not in _UNITS else f"a unit of {_UNITS[key][0]}"
        raise ValueError(
            f"Unit {unit!r} for signal {signal!r} is {what}; {signal!r} is a {kind}, "
            f"give one of {', '.join(repr(u) for u in allowed)} (SI: {SI_UNIT[kind]!r})."
        )
    return _UNITS[key][1]
