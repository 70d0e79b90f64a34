"""From flight logs to arrays: measured signals, validity weights, input schedules, initial states.

A log contributes the samples from its first sample at which every signal needed for
the initial state is valid; earlier samples are dropped. Measured samples that are
masked (``log.mask[name]`` false) get weight 0 in the residuals; they are never
interpolated. Inputs must be valid at every sample used: the simulation needs them.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..controls import Schedule

# Where each predictable signal comes from: the model's ``Outputs`` (the fields of
# ``Trajectory``) and the component of a vector field. Names are ``jaxaero.io.FlightLog``'s.
SOURCES = {
    "airspeed": ("airspeed", None),
    "alpha": ("alpha", None),
    "beta": ("beta", None),
    "p": ("body_rates", 0),
    "q": ("body_rates", 1),
    "r": ("body_rates", 2),
    "roll": ("euler", 2),
    "pitch": ("euler", 1),
    "yaw": ("euler", 0),
    "v_north": ("velocity_o", 0),
    "v_east": ("velocity_o", 1),
    "v_down": ("velocity_o", 2),
    "ax": ("specific_force_b", 0),
    "ay": ("specific_force_b", 1),
    "az": ("specific_force_b", 2),
    "north": ("position_n", 0),
    "east": ("position_n", 1),
    "down": ("position_n", 2),
    "altitude": ("altitude", None),
}
PREDICTABLE = tuple(SOURCES)
POSITIONS = ("north", "east", "down", "altitude")
ANGLES = ("roll", "pitch", "yaw")
# What the initial state is built from, in this order (the first nine can be offset).
INITIAL = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw")


def column(trajectory, signal: str):
    """The predicted ``signal`` along a ``Trajectory`` (n,)."""
    field, j = SOURCES[signal]
    values = getattr(trajectory, field)
    return values if j is None else values[:, j]


def provided_signals(model, wind) -> tuple[str, ...]:
    """The predictable signals whose ``Outputs`` fields ``model`` gives (not ``None``).

    Found from the structure of the model's outputs at some flight condition
    (``jax.eval_shape``: nothing is computed), so that no class is looked at.
    """
    keywords = dict(position_n=jnp.asarray([0.0, 0.0, -1000.0]), airspeed=50.0)
    if "throttle" in model.initial_keywords:
        keywords["throttle"] = 0.5
    inputs = model.default_inputs()

    def outputs():
        state = model.initial_state(**keywords)
        return model.outputs(jnp.zeros(()), state, wind.prepared(), lambda t, y: inputs)

    out = jax.eval_shape(outputs)
    return tuple(s for s, (field, _) in SOURCES.items() if getattr(out, field, None) is not None)


def initial_signals(model) -> tuple[str, ...]:
    """The signals of ``INITIAL`` that ``model``'s initial state is built from: airspeed,
    α, β and the attitude always (the attitude of the air-relative velocity follows from
    them), the body rates where the model takes them (``initial_keywords``)."""
    rates = "body_rates" in model.initial_keywords
    return tuple(s for s in INITIAL if rates or s not in ("p", "q", "r"))


class LogData(eqx.Module):
    """One log as arrays (``n`` samples from its first complete initial state, ``s`` signals).

    ``time`` (n,) s; ``measured`` (n, s) SI; ``weight`` (n, s) 1 where valid, 0 where
    masked; ``schedule``: the inputs as a ``Schedule`` of the model's inputs
    (``model.default_inputs()`` with each of ``model.input_names`` from the log);
    ``initial`` (13,): airspeed, α, β, p, q, r, roll, pitch, yaw, north, east, down,
    throttle at the first sample (0 for what the model's initial state does not use).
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


def required_inputs(model) -> tuple[str, ...]:
    """Inputs a log must have for this model: ``model.input_names`` (throttle only if the
    aircraft has propulsion; a glider's is zero)."""
    glider = model.aircraft.propulsion is None
    return tuple(n for n in model.input_names if not (glider and n == "throttle"))


def check_inputs(log, k: int, model) -> None:
    """A ``ValueError`` naming what is missing if ``log`` lacks an input the model needs."""
    needed = required_inputs(model)
    missing = [n for n in needed if n not in log.signals]  # a model's input may be no log name
    if missing:
        raise ValueError(
            f"identify: {_label(log, k)} has no {', '.join(repr(m) for m in missing)} "
            f"input{'s' if len(missing) > 1 else ''}; "
            f"the model ({type(model).__name__}) needs {', '.join(needed)} (SI: rad, rad/s; "
            f"throttle 0-1). The log has {', '.join(log.signals) or 'no signals'}: add the "
            "missing inputs (FlightLog(..., signals={...}) or the reader's columns={...})."
        )


def default_signals(logs, provided) -> tuple[str, ...]:
    """Every signal in ``provided`` (by the model) present in all logs, positions excluded."""
    return tuple(s for s in provided if s not in POSITIONS and all(_has(log, s) for log in logs))


def check_signals(logs, signals, model, provided) -> tuple[str, ...]:
    """``signals`` as a tuple, or a ``ValueError`` if the model does not predict one of
    them (``provided``) or a log lacks one."""
    signals = tuple(signals)
    unknown = [s for s in signals if s not in PREDICTABLE]
    if unknown:
        raise ValueError(
            f"identify(signals=...): {', '.join(repr(u) for u in unknown)} cannot be predicted "
            f"by the model; choose from {', '.join(PREDICTABLE)}."
        )
    absent = [s for s in signals if s not in provided]
    if absent:
        fields = sorted({SOURCES[s][0] for s in absent})
        raise ValueError(
            f"identify(signals=...): the model ({type(model).__name__}) does not predict "
            f"{', '.join(repr(a) for a in absent)} (its outputs have no "
            f"{', '.join(fields)}); fit signals it predicts: {', '.join(provided)}."
        )
    if not signals:
        raise ValueError(
            "identify: no measured signal to fit; the logs need some of "
            f"{', '.join(provided)} (positions only if given in signals=...)."
        )
    for k, log in enumerate(logs):
        missing = [s for s in signals if not _has(log, s)]
        if missing:
            raise ValueError(
                f"identify: {_label(log, k)} has no {', '.join(repr(m) for m in missing)} "
                "signal; leave it out of signals=... or add it to the log."
            )
    return signals


def log_data(log, k: int, model, signals, dtype) -> LogData:
    """The arrays of one log (see ``LogData``); ``ValueError`` if something needed is missing."""
    check_inputs(log, k, model)
    time = np.asarray(log.time, float)
    used = initial_signals(model)
    missing = [n for n in used if not _has(log, n)]
    if missing:
        raise ValueError(
            f"identify: {_label(log, k)} needs {', '.join(repr(m) for m in missing)} for the "
            f"initial state (built from {', '.join(used)}, with roll/pitch/yaw or the "
            "quaternion quat_w..quat_z, and north/east/down or altitude)."
        )
    init = [
        _signal(log, n) if n in used else (np.zeros_like(time), np.ones(time.size, bool))
        for n in INITIAL
    ]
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
            f"identify: {_label(log, k)} has no sample at which all of {', '.join(used)} "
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
    for name in model.input_names:
        if name not in log.signals:  # only a glider's throttle (check_inputs)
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
    throttle = inputs["throttle"][0] if "throttle" in inputs else 0.0
    initial = np.array([v[i0] for v, _ in init] + [v[i0] for v, _ in pos] + [throttle])
    t = jnp.asarray(time[sl], dtype)
    names = tuple(inputs)
    values = eqx.tree_at(
        lambda u: [getattr(u, n) for n in names],
        model.default_inputs(),
        [jnp.asarray(inputs[n], dtype) for n in names],
    )
    schedule = Schedule(t, values)
    return LogData(
        time=t,
        measured=jnp.asarray(np.stack(measured, axis=1), dtype),
        weight=jnp.asarray(np.stack(weight, axis=1), dtype),
        schedule=schedule,
        initial=jnp.asarray(initial, dtype),
    )
