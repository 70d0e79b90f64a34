"""From flight logs to arrays: measured signals, validity weights, input schedules, initial states.

A log contributes the samples from its first sample at which every signal needed for
the initial state is valid; earlier samples are dropped. Measured samples that are
masked (``log.mask[name]`` false) get weight 0 in the residuals; they are never
interpolated. Inputs must be valid at every sample used: the simulation needs them.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .controls import Schedule
from .models import SixDofInputs

# Signals a 6-DoF model predicts (SI): their names are those of ``jaxaero.io.FlightLog``.
PREDICTABLE = (
    "airspeed",
    "alpha",
    "beta",
    "p",
    "q",
    "r",
    "roll",
    "pitch",
    "yaw",
    "v_north",
    "v_east",
    "v_down",
    "ax",
    "ay",
    "az",
    "north",
    "east",
    "down",
    "altitude",
)
POSITIONS = ("north", "east", "down", "altitude")
ANGLES = ("roll", "pitch", "yaw")
ACCELEROMETER = ("ax", "ay", "az")
SURFACES = ("elevator", "aileron", "rudder")
# What the initial state is built from, in this order (the first nine can be offset).
INITIAL = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw")


class LogData(eqx.Module):
    """One log as arrays (``n`` samples from its first complete initial state, ``s`` signals).

    ``time`` (n,) s; ``measured`` (n, s) SI; ``weight`` (n, s) 1 where valid, 0 where
    masked; ``schedule``: the inputs as a ``Schedule`` of ``SixDofInputs``; ``initial``
    (13,): airspeed, α, β, p, q, r, roll, pitch, yaw, north, east, down, throttle at the
    first sample.
    """

    time: jnp.ndarray
    measured: jnp.ndarray
    weight: jnp.ndarray
    schedule: Schedule
    initial: jnp.ndarray


def _label(log, k: int) -> str:
    name = getattr(log, "name", "")
    return f"log {k}" + (f" ({name!r})" if name else "")


def _signal(log, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Values and validity of a measured signal (Euler angles also from the quaternion)."""
    if name in ANGLES and not log.has(name):
        euler = log.euler
        return np.asarray(getattr(euler, name), float), np.asarray(euler.mask, bool)
    return np.asarray(log[name], float), np.asarray(log.mask[name], bool)


def _has(log, name: str) -> bool:
    if name in ANGLES:
        return all(log.has(a) for a in ANGLES) or all(
            log.has(q) for q in ("quat_w", "quat_x", "quat_y", "quat_z")
        )
    return log.has(name)


def required_inputs(aircraft) -> tuple[str, ...]:
    """Inputs a log must have for this aircraft (throttle only if it has propulsion)."""
    return SURFACES + (("throttle",) if aircraft.propulsion is not None else ())


def check_inputs(log, k: int, aircraft) -> None:
    """A ``ValueError`` naming what is missing if ``log`` lacks an input the model needs."""
    missing = [n for n in required_inputs(aircraft) if not log.has(n)]
    if missing:
        raise ValueError(
            f"identify: {_label(log, k)} has no {', '.join(repr(m) for m in missing)} input; "
            f"the model needs {', '.join(required_inputs(aircraft))} (rad; throttle 0-1). "
            f"The log has {', '.join(log.signals) or 'no signals'}: add the missing inputs "
            "(FlightLog(..., signals={...}) or the reader's columns={...})."
        )


def default_signals(logs) -> tuple[str, ...]:
    """Every predictable signal present in all logs, positions excluded."""
    return tuple(s for s in PREDICTABLE if s not in POSITIONS and all(_has(log, s) for log in logs))


def check_signals(logs, signals) -> tuple[str, ...]:
    signals = tuple(signals)
    unknown = [s for s in signals if s not in PREDICTABLE]
    if unknown:
        raise ValueError(
            f"identify(signals=...): {', '.join(repr(u) for u in unknown)} cannot be predicted "
            f"by the model; choose from {', '.join(PREDICTABLE)}."
        )
    if not signals:
        raise ValueError(
            "identify: no measured signal to fit; the logs need some of "
            f"{', '.join(PREDICTABLE)} (positions only if given in signals=...)."
        )
    for k, log in enumerate(logs):
        missing = [s for s in signals if not _has(log, s)]
        if missing:
            raise ValueError(
                f"identify: {_label(log, k)} has no {', '.join(repr(m) for m in missing)} "
                "signal; leave it out of signals=... or add it to the log."
            )
    return signals


def log_data(log, k: int, aircraft, signals, dtype) -> LogData:
    """The arrays of one log (see ``LogData``); ``ValueError`` if something needed is missing."""
    check_inputs(log, k, aircraft)
    time = np.asarray(log.time, float)
    missing = [n for n in INITIAL if not _has(log, n)]
    if missing:
        raise ValueError(
            f"identify: {_label(log, k)} needs {', '.join(repr(m) for m in missing)} for the "
            f"initial state (built from {', '.join(INITIAL)}, with roll/pitch/yaw or the "
            "quaternion quat_w..quat_z, and north/east/down or altitude)."
        )
    init = [_signal(log, n) for n in INITIAL]
    if all(log.has(n) for n in ("north", "east", "down")):
        pos = [_signal(log, n) for n in ("north", "east", "down")]
    elif log.has("altitude"):
        alt, m = _signal(log, "altitude")
        pos = [(np.zeros_like(alt), m), (np.zeros_like(alt), m), (-alt, m)]
    elif log.has("down"):
        pos = [(np.zeros_like(time), log.mask["down"])] * 2 + [_signal(log, "down")]
    else:
        raise ValueError(
            f"identify: {_label(log, k)} needs a position for the initial state (air density "
            "and wind): north/east/down, down or altitude (m)."
        )
    valid = np.logical_and.reduce([m for _, m in init + pos])
    if not valid.any():
        raise ValueError(
            f"identify: {_label(log, k)} has no sample at which all of {', '.join(INITIAL)} "
            "and the position are valid, so no initial state can be built."
        )
    i0 = int(np.flatnonzero(valid)[0])
    if time.size - i0 < 2:
        raise ValueError(
            f"identify: {_label(log, k)} has fewer than two samples after its first complete "
            "initial state."
        )
    sl = slice(i0, None)
    inputs = {}
    for name in ("elevator", "aileron", "rudder", "throttle"):
        if not log.has(name):
            inputs[name] = np.zeros(time.size - i0)
            continue
        values, mask = np.asarray(log[name], float)[sl], np.asarray(log.mask[name], bool)[sl]
        if not mask.all():
            bad = np.flatnonzero(~mask)
            raise ValueError(
                f"identify: input {name!r} of {_label(log, k)} is invalid at {bad.size} samples "
                f"(first at t = {time[sl][bad[0]]:.6g} s); the simulation needs the inputs at "
                "every sample: fill the gap or cut the log around it (log.slice(t0, t1))."
            )
        inputs[name] = values
    measured, weight = [], []
    for s in signals:
        values, mask = _signal(log, s)
        measured.append(np.where(mask, values, 0.0)[sl])
        weight.append(mask[sl].astype(float))
    initial = np.array([v[i0] for v, _ in init] + [v[i0] for v, _ in pos] + [inputs["throttle"][0]])
    t = jnp.asarray(time[sl], dtype)
    schedule = Schedule(t, SixDofInputs(**{n: jnp.asarray(v, dtype) for n, v in inputs.items()}))
    return LogData(
        time=t,
        measured=jnp.asarray(np.stack(measured, axis=1), dtype),
        weight=jnp.asarray(np.stack(weight, axis=1), dtype),
        schedule=schedule,
        initial=jnp.asarray(initial, dtype),
    )
