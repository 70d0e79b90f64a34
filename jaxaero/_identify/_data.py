"""From flight logs to arrays: measured signals, validity weights, input schedules, initial states.

A log contributes the samples from its first sample at which every signal needed for
the initial state is valid; earlier samples are dropped. Measured samples that are
masked (``log.mask[name]`` false) get weight 0 in the residuals; they are never
interpolated. Inputs must be valid at every sample used: the simulation needs them.
"""

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..controls import Schedule


class IdentificationWarning(UserWarning):
    """A fit that ran but whose data or outcome looks wrong (``identify`` says what, and
    what to do): a first sample that does not continue into the next ones, a model that
    does not follow a log from its first samples, a simulation that failed."""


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


def _initial_sample(log, k: int, model) -> tuple[int, list, list]:
    """The first sample at which the initial state can be built, and its sources: the
    ``INITIAL`` signals (zeros for those the model does not use) and north/east/down,
    each as (values, valid); a ``ValueError`` if something needed is missing."""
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
    return i0, init, pos


#: The fewest samples a log may have from its first complete initial state on: fewer
#: cannot show a response, nor estimate a noise level per signal (a floor, not a
#: guarantee: what a log can identify depends on its excitation).
MIN_SAMPLES = 10


def check_log_lengths(logs, model, signals, n_params: int) -> None:
    """A one-line ``ValueError`` naming the log and the numbers if a log has fewer than
    ``MIN_SAMPLES`` samples from its first complete initial state, or if the logs hold no
    more valid measured values than there are unknowns: ``n_params`` free parameters
    plus one noise level per fitted signal (``signals``; ``None`` for the equation-error
    method, which counts samples and estimates no noise level per signal up front)."""
    total, parts = 0, []
    for k, log in enumerate(logs):
        i0, _, _ = _initial_sample(log, k, model)
        time = np.asarray(log.time, float)
        n = time.size - i0
        if n < MIN_SAMPLES:
            raise ValueError(
                f"identify: {_label(log, k)} has {n} sample{'' if n == 1 else 's'} from its "
                f"first complete initial state (t = {time[i0]:.6g} s) on; a fit needs at "
                f"least {MIN_SAMPLES} per log (MIN_SAMPLES): use a longer log, or leave this "
                "one out."
            )
        if signals:
            valid = sum(int(np.count_nonzero(_signal(log, s)[1][i0:])) for s in signals)
            parts.append(
                f"{_label(log, k)}: {_count(n, 'sample')} x {_count(len(signals), 'signal')}"
                + ("" if valid == n * len(signals) else f", {valid} valid")
            )
        else:
            valid = n
            parts.append(f"{_label(log, k)}: {_count(n, 'sample')}")
        total += valid
    noise = len(signals) if signals else 0
    if total <= n_params + noise:
        levels = f" and {_count(noise, 'noise level')} (one per fitted signal)" if noise else ""
        raise ValueError(
            f"identify: the logs hold {_count(total, 'valid measured value')} "
            f"({'; '.join(parts)}) for {_count(n_params, 'free parameter')}{levels}; a fit "
            "needs more measured values than unknowns: fit fewer params, more signals, or "
            "longer logs."
        )


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def log_data(log, k: int, model, signals, dtype) -> LogData:
    """The arrays of one log (see ``LogData``); ``ValueError`` if something needed is missing."""
    check_inputs(log, k, model)
    time = np.asarray(log.time, float)
    i0, init, pos = _initial_sample(log, k, model)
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


def initial_values(log, k: int, model) -> np.ndarray:
    """What ``LogData.initial`` holds, at every sample from the first complete initial
    state on (n, 13): the start of a multiple-shooting segment at any sample
    (``_shooting``). A value masked at a sample is interpolated linearly between the
    valid ones around it (angles unwrapped first): it only seeds a fitted segment state.
    Row 0 equals ``LogData.initial``."""
    time = np.asarray(log.time, float)
    i0, init, pos = _initial_sample(log, k, model)
    glider = "throttle" not in log.signals
    throttle = (np.zeros_like(time), np.ones(time.size, bool))
    if not glider and "throttle" in model.input_names:
        throttle = (np.asarray(log["throttle"], float), np.asarray(log.mask["throttle"], bool))
    columns = []
    for j, (values, valid) in enumerate([*init, *pos, throttle]):
        values, valid = values[i0:], np.asarray(valid, bool)[i0:]
        angle = j < len(INITIAL) and INITIAL[j] in ANGLES
        if not valid.all():
            good = np.flatnonzero(valid)
            y = np.unwrap(values[good]) if angle else values[good]
            values = np.interp(time[i0:], time[i0:][good], y) if good.size else 0.0 * values
        columns.append(values)
    return np.stack(columns, axis=1)


# --- the first sample ---------------------------------------------------------------------

JUMP_SIGMAS = 10.0  # a jump this many times the signal's scatter is flagged
LEADING_SAMPLES = 5  # how many leading samples are examined
MAD_TO_SIGMA = 1.4826  # median absolute deviation -> standard deviation (Gaussian noise)
# Linear least squares through samples i+1 ... i+4, extrapolated back to i: y[i] is
# predicted as y[i+1] + (y[i+2] − y[i+4])/2 (noise: the difference has 1.58 σ).
_BACK = np.array([1.0, -1.0, -0.5, 0.0, 0.5])


def _back_differences(values, valid, angle: bool) -> tuple[np.ndarray, np.ndarray]:
    """Each sample minus what the next four extrapolate back to (angles unwrapped), and
    where all five are valid."""
    y = np.where(valid, values, 0.0)
    if angle:
        y = np.unwrap(y)
    n = y.size - _BACK.size + 1
    d = sum(c * y[i : i + n] for i, c in enumerate(_BACK))
    ok = np.logical_and.reduce([valid[i : i + n] for i in range(_BACK.size)])
    return d, ok


def first_sample_jumps(log, k: int, model, signals) -> tuple[int, int, list]:
    """Signals whose first samples do not continue into the next ones.

    The initial state is taken from a log's first complete sample (index ``i0``). A row
    logged before a trim (α, pitch, throttle still 0) or before the sensors settled jumps
    against its successors: the straight line through the next four samples extrapolates
    back far from it. Each of the first ``LEADING_SAMPLES`` samples is compared with that
    extrapolation, and the difference judged against the signal's own sample-to-sample
    scatter, the same difference at every later sample: their robust standard deviation
    (from the median absolute deviation; 1.58 σ for white noise of σ), or 3/10 of their
    99th percentile where that is larger (so that the manoeuvres of a noise-free log are
    no false alarm). A sample is flagged where some signal jumps by more than
    ``JUMP_SIGMAS`` times its scatter; at a flagged sample, every signal that jumps by
    more than half that is named. Checked: the initial-state signals, the fitted
    ``signals`` and the model's inputs.

    **Returns:** ``(i0, first_good, jumps)``: the first complete sample, the one after
    the last flagged sample (``i0`` if none), and per named signal a tuple
    ``(name, time, value, extrapolated, ratio)`` of its last jump (``ratio``: the jump
    over the scatter).
    """
    i0, _, _ = _initial_sample(log, k, model)
    time = np.asarray(log.time, float)[i0:]
    names = dict.fromkeys(
        [*initial_signals(model), *signals, *(n for n in model.input_names if n in log.signals)]
    )
    found = {}
    for name in names:
        if not _has(log, name):
            continue
        values, valid = _signal(log, name)
        values, valid = values[i0:], valid[i0:]
        d, ok = _back_differences(values, valid, name in ANGLES)
        reference = np.abs(d[LEADING_SAMPLES:][ok[LEADING_SAMPLES:]])
        if reference.size < 8:
            continue
        scatter = MAD_TO_SIGMA * float(np.median(reference))
        floor = 1e-9 + 1e-7 * float(np.mean(np.abs(values[valid])))
        limit = max(scatter, float(np.percentile(reference, 99)) * 3.0 / JUMP_SIGMAS, floor)
        lead = min(LEADING_SAMPLES, d.size)
        ratio = np.where(ok[:lead], np.abs(d[:lead]) / limit, 0.0)
        found[name] = (ratio, values[:lead], values[:lead] - d[:lead])
    flagged = [
        j for j in range(LEADING_SAMPLES) if any(r[j] > JUMP_SIGMAS for r, _, _ in found.values())
    ]
    if not flagged:
        return i0, i0, []
    # Where one signal jumps, a coincident jump of others is evidence at a lower bar.
    jumps = []
    for name, (ratio, values, back) in found.items():
        at = [j for j in flagged if ratio[j] > JUMP_SIGMAS / 2]
        if at:
            j = at[-1]
            jumps.append((name, float(time[j]), float(values[j]), float(back[j]), float(ratio[j])))
    return i0, i0 + flagged[-1] + 1, jumps


def _bound(first: float, second: float) -> str:
    """The shortest decimal between ``first`` and ``second``, nearest ``first`` among
    those as short (a time for a ``log.slice`` to print)."""
    low, high = min(first, second), max(first, second)
    for digits in range(1, 18):
        for t in (first, second):
            text = f"{t:.{digits}g}"
            if low <= float(text) <= high:
                return text
    return repr(first)


def check_first_samples(logs, model, signals) -> None:
    """An ``IdentificationWarning`` for each log whose first samples jump against the next
    ones (``first_sample_jumps``), naming the signals and the ``log.slice`` that drops them.

    A warning, not an error: the fit goes on (from the first complete sample), and says
    afterwards whether the model could follow the log from it
    (``IdentificationResult.diagnostics``); real data may also start with a step input.
    To make it an error: ``warnings.simplefilter("error", IdentificationWarning)``.
    """
    for k, log in enumerate(logs):
        i0, first_good, jumps = first_sample_jumps(log, k, model, signals)
        if not jumps:
            continue
        time = np.asarray(log.time, float)
        detail = ", ".join(
            f"{name} = {value:.4g} at t = {t:.6g} s where the next samples extrapolate back "
            f"to {back:.4g} ("
            + (f"{ratio:.0f}" if ratio < 1e4 else "over 10000")
            + " times its sample-to-sample scatter)"
            for name, t, value, back, ratio in sorted(jumps, key=lambda j: -j[4])
        )
        count = first_good - i0
        what = "a sample" if count == 1 else f"{count} samples"
        # Any t0 after the last dropped sample and t1 from the last sample on will do.
        dt = time[first_good] - time[first_good - 1]
        t0 = _bound(time[first_good], time[first_good] - 0.5 * dt)
        t1 = _bound(time[-1], time[-1] + 0.5 * (time[-1] - time[-2]))
        warnings.warn(
            f"identify: {_label(log, k)} starts with {what} that do"
            + ("es" if count == 1 else "")
            + f" not continue into the next ones (logged before a trim?): {detail} (SI "
            f"units). The initial state is taken from t = {time[i0]:.6g} s; to start after "
            f"the jump, fit log.slice({t0}, {t1}).",
            IdentificationWarning,
            stacklevel=3,
        )
