"""A turboprop's torque limit (``ielumaxtorque``) as a model limit: the flight ends with
``Trajectory.termination_name == "model_limit"`` where JSBSim's torque limiter (IELU, not
modelled: ``jaxaero.jsbsim._turboprop``) would take the throttle, against JSBSim itself,
live (pip ``jsbsim``), with the shipped pc7 (PT6A, ``ielumaxtorque`` 1 303.7 ft lbf).

JSBSim's limiter acts on frame ``k`` when the propeller torque of frame ``k - 1`` is above
the limit (and the lever is not below the limiter's throttle), and reports it in
``propulsion/engine/ielu_intervent``. The start: the pc7 at sea level, 150 kt, the
propeller lever at 0 (1 900 RPM: the most torque for the power), the engine running
(``propulsion/set-running``, one frame at throttle 0), 3 s at throttle 0.8 and one frame
with the lever at -1: ``set-running`` spins the engine up at full throttle, where the torque
is above the limit, and the limiter then holds its throttle low, rising by 0.05/s, until
the lever is below it (``tests/test_jsbsim_turboprop.py``); the frame at -1 lets it go
(``ielu_intervent`` 0). From there at full throttle N1 spools up from about 91 % and the
torque crosses the limit at about 1.71 s (rising at about 140 ft lbf/s); at throttle 0.95
it stays below (JSBSim's maximum about 1 180 ft lbf).

One compiled flight serves every check (a pc7 flight takes 30-45 s to trace and lower):
the default ``torque_limit="stop"`` model, vmapped over the throttle and the start (a
third start already beyond the limit, JSBSim's state 85 ms after its limiter first
acted), ``throw=False``. ``throw=True``'s message is checked on those flights' ends, as
``simulate`` forms it (``_raise_on_termination`` with the model's ``limits`` there);
``torque_limit="ignore"`` gives no limits, so its flight is compiled as any model's
without them (no event).
"""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

jsbsim = pytest.importorskip("jsbsim")
import jsbsim_flight_case as fl  # noqa: E402

E = "propulsion/engine/"
LIMIT = 1303.7  # ft lbf, the pc7's PT6A.xml
IC = {"ic/h-sl-ft": 0.0, "ic/vt-kts": 150.0, "ic/alpha-deg": 2.0, "ic/theta-deg": 2.0}
SETTLE, LOW, HIGH = 0.8, 0.95, 1.0
T1 = 2.0  # s
BEYOND = 1.8  # s: the start beyond the limit, JSBSim's frame then at full throttle
RATE = 1200


def _start(rate=RATE):
    """JSBSim at the module's start (always stepped at 1 200 Hz, then at ``rate``)."""
    fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
    fdm.set_debug_level(0)
    fdm.set_dt(1.0 / RATE)
    assert fdm.load_model("pc7")
    for k, v in IC.items():
        fdm[k] = v
    assert fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    fdm["propulsion/fuel_freeze"] = 1
    fdm["fcs/advance-cmd-norm"] = 0.0
    fdm["fcs/throttle-cmd-norm"] = 0.0
    fdm.run()
    fdm["fcs/throttle-cmd-norm"] = SETTLE
    for _ in range(3 * RATE):
        fdm.run()
    fdm["fcs/throttle-cmd-norm"] = -1.0  # below the limiter's throttle: it lets go
    fdm.run()
    fdm["fcs/throttle-cmd-norm"] = SETTLE
    fdm.run()
    assert fdm[E + "ielu_intervent"] == 0
    fdm.set_dt(1.0 / rate)
    return fdm


def _frame(fdm, model):
    """What `jsbsim_flight_case.start_state` builds jaxaero's state from."""
    (engine,) = model.engines
    names = fl._STATE + tuple(engine.function(n) for n in engine.state_names)
    out = {n: fdm[n] for n in names}
    for n in model.fcs_value_properties:
        try:
            out[n] = fdm[n]
        except KeyError:  # an input JSBSim does not have
            out[n] = dict(model.input_defaults)[n]
    return out


def _fly(fdm, throttle, frames, keep=None):
    """``frames`` JSBSim frames at ``throttle``: times, |torque| (ft lbf), the limiter's
    flag, and the frame after ``keep`` frames (`_frame`'s properties) where asked."""
    fdm["fcs/throttle-cmd-norm"] = throttle
    rows, kept = [], None
    for i in range(1, frames + 1):
        fdm.run()
        rows.append((i * fdm.get_delta_t(), abs(fdm[E + "propeller-torque-ftlb"]),
                     fdm[E + "ielu_intervent"]))  # fmt: skip
        if i == keep:
            kept = fdm
            break
    return np.array(rows), kept


def _crossing(rows):
    """The time JSBSim's torque crosses the limit (linear between its frames), s."""
    j = int(np.argmax(rows[:, 1] > LIMIT))
    (t0, q0, _), (t1, q1, _) = rows[j - 1], rows[j]
    return t0 + (LIMIT - q0) / (q1 - q0) * (t1 - t0)


@pytest.fixture(scope="module")
def models():
    return {
        option: ja.jsbsim.load("pc7", earth=ja.WGS84(), torque_limit=option)
        for option in ("stop", "ignore")
    }


@pytest.fixture(scope="module")
def case(quiet, models):
    """JSBSim's start, its flights from there (1 200 Hz at full throttle and at 0.95,
    120 Hz at full throttle), the start beyond the limit, and jaxaero's states there."""
    model = models["stop"]
    fdm = _start()
    start = _frame(fdm, model)
    high, _ = _fly(fdm, HIGH, int(T1 * RATE))
    coarse, _ = _fly(_start(120), HIGH, int(T1 * 120))
    low, _ = _fly(_start(), LOW, int(T1 * RATE))
    _, beyond_fdm = _fly(_start(), HIGH, int(T1 * RATE), keep=int(BEYOND * RATE))
    beyond = _frame(beyond_fdm, model)
    beyond_torque = abs(beyond_fdm[E + "propeller-torque-ftlb"])
    assert beyond_fdm[E + "ielu_intervent"] == 1 and beyond_torque > LIMIT  # JSBSim limits there
    trim = dict(model.input_defaults)
    trim.update({"fcs/throttle-cmd-norm": HIGH, "fcs/advance-cmd-norm": 0.0})
    y0 = fl.start_state(model, start, trim)
    y_beyond = fl.start_state(model, beyond, trim)
    return dict(high=high, coarse=coarse, low=low, trim=trim, y0=y0, y_beyond=y_beyond,
                beyond_torque=beyond_torque)  # fmt: skip


def _controls(trim, throttle):
    values = {k: jnp.asarray(v) for k, v in trim.items()}
    values["fcs/throttle-cmd-norm"] = jnp.asarray(throttle, float)
    return ja.controls.ConstantInputs(values)


def _batch(case, model):
    """jaxaero's three flights, vmapped, ``throw=False``: from the start at LOW and HIGH,
    and from the start beyond the limit at HIGH."""
    y0s = jax.tree.map(lambda *x: jnp.stack(x), case["y0"], case["y0"], case["y_beyond"])
    throttles = jnp.asarray([LOW, HIGH, HIGH])

    def fly(y0, throttle):
        return ja.simulate(model, y0, t1=T1, controls=_controls(case["trim"], throttle),
                           rtol=1e-9, atol=1e-9, max_steps=100_000, throw=False)  # fmt: skip

    return jax.vmap(fly)(y0s, throttles)


@pytest.fixture(scope="module")
def stopped(case, models):
    return _batch(case, models["stop"])


@pytest.mark.slow  # each of the three pc7 flights compiles in about a minute
def test_flight_ends_where_jsbsims_limiter_first_acts(case, stopped):
    """At full throttle jaxaero's flight ends with ``"model_limit"`` where its torque
    reaches ``ielumaxtorque``: within JSBSim's frames, between the two before the first
    one flagged ``ielu_intervent`` (JSBSim's limiter acts on the frame after the one whose
    torque is above the limit, the torque at the end of that frame's steps, jaxaero's at
    its state), with one frame more on either side for JSBSim's first-order integration;
    and at JSBSim's 1 200 Hz torque crossing (linear between frames) within half of
    JSBSim's own 120-vs-1 200 Hz difference in it (2e-4 s; measured 1.4e-5 s)."""
    high = case["high"]
    k = int(np.argmax(high[:, 2] > 0))  # JSBSim's first frame with the limiter acting
    assert k > 0 and np.all(high[k:, 2] == 1)
    dt = 1.0 / RATE
    t_flag = high[k, 0]
    t_end = float(stopped.t_end[1])
    assert stopped.termination_name[1] == "model_limit" and not bool(stopped.success[1])
    assert t_flag - 3 * dt <= t_end <= t_flag, (t_end, t_flag)
    fine, coarse = _crossing(high), _crossing(case["coarse"])
    assert abs(coarse - fine) > 1e-5  # JSBSim's own dt difference is resolved
    assert abs(t_end - fine) <= 0.5 * abs(coarse - fine), (t_end, fine, coarse)
    assert 1.5 < t_end < 1.9  # N1 spooled up from about 91 %


@pytest.mark.slow
def test_below_the_limit_nothing_changes(case, stopped):
    """At throttle 0.95 JSBSim's limiter never acts (its torque stays below the limit),
    and jaxaero's flight reaches t1, a success, its torque below the limit too."""
    low = case["low"]
    assert np.all(low[:, 2] == 0) and low[:, 1].max() < LIMIT - 50.0
    assert stopped.termination_name[0] == "none" and bool(stopped.success[0])
    assert float(stopped.t_end[0]) == T1
    torque = np.abs(np.asarray(stopped.inputs.propulsion[E + "propeller-torque-ftlb"]))
    assert torque[0, -1] < LIMIT - 50.0


@pytest.mark.slow
def test_batch_flags_only_the_flights_at_the_limit(case, stopped):
    """Under ``jax.vmap`` with ``throw=False``: only the high-throttle flight and the
    start beyond the limit (flagged at t0, its samples after t0 ``inf``) carry
    ``"model_limit"`` (code 4; a sweep's 104); the low one succeeds."""
    from jaxaero._sweep import result_code, result_name

    assert list(stopped.termination_name) == ["none", "model_limit", "model_limit"]
    assert list(np.asarray(stopped.termination)) == [0, 4, 4]
    assert list(np.asarray(stopped.success)) == [True, False, False]
    assert float(stopped.t_end[2]) == 0.0
    assert np.isinf(np.asarray(stopped.ts)[2, 1]) and np.isfinite(np.asarray(stopped.ts)[2, 0])
    assert np.all(np.isinf(np.asarray(stopped.airspeed)[1:, 1]))
    assert list(np.asarray(result_code(stopped))) == [0, 104, 104]
    assert result_name(104) == "model_limit" and ja.Trajectory.TERMINATIONS[4] == "model_limit"


@pytest.mark.slow
def test_throw_names_the_engine_the_torque_and_what_to_do(case, models, stopped):
    """``throw=True``'s error at the ends of the flights above: one line naming the
    engine, its torque and limit, the time, and the ways out (a lower throttle,
    ``torque_limit='ignore'``). At the crossing (where the event's root puts the margin at
    0; the state there is not kept: the samples after it are ``inf``) the time is the
    flight's end and the torque the limit; at the start beyond it the torque is the
    model's there, JSBSim's to 1e-3 of it (jaxaero's state has the propeller RPM a frame
    later than JSBSim's torque)."""
    from jaxaero._simulate import _raise_on_termination

    model = models["stop"]
    pattern = (
        r"^simulate: the flight reached a limit of JSBSimModel at t = ([0-9.e+-]+) s: the "
        r"propeller torque of PC-7's engine 0 \(propulsion/engine\) is ([0-9.e+-]+) ft lbf, at "
        r"or above its ielumaxtorque 1303\.7 ft lbf, .*lower the throttle.*"
        r"torque_limit='ignore'.*throw=False"
    )

    def message(i, margins):
        tr = jax.tree.map(lambda x: x[i], stopped)
        with pytest.raises(RuntimeError) as info:
            _raise_on_termination(model, tr, "0 m", np.asarray(margins))
        text = str(info.value)
        assert "\n" not in text
        found = re.match(pattern, text)
        assert found, text
        return float(found[1]), float(found[2])

    t, torque = message(1, np.zeros(1))
    assert abs(t - float(stopped.t_end[1])) < 1e-5 and abs(torque - LIMIT) < 1e-3
    y_beyond = jax.tree.map(lambda x: x[2, 0], stopped.state)
    at_start = model.limits(0.0, y_beyond, ja.wind.Calm(), _controls(case["trim"], HIGH))
    t, torque = message(2, at_start)
    assert t == 0.0
    assert torque > LIMIT and abs(torque - case["beyond_torque"]) < 1e-3 * torque


def test_bad_torque_limit_is_refused_in_one_line():
    for bad in ("clip", None, True):
        with pytest.raises(ValueError, match=r"^load: torque_limit must be 'stop' .* or "
                           r"'ignore' .*; got ") as info:  # fmt: skip
            ja.jsbsim.load("pc7", torque_limit=bad)
        assert "\n" not in str(info.value)


def test_limits_are_only_where_an_engine_has_one(models):
    """The pc7's engine with the default option, none with ``"ignore"``, nor for an
    aircraft without turboprops (its flights compile as before: no event for them)."""
    assert models["stop"].torque_limited == (0,)
    assert models["ignore"].torque_limited == ()
    assert models["ignore"].limits(0.0, None, ja.wind.Calm(), lambda t, y: {}) is None
    c172 = ja.jsbsim.load("c172x", exclude_systems=fl.C172X_AUTOPILOT)
    assert c172.torque_limited == ()
    point = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    assert point.limits(0.0, None, None, None) is None
