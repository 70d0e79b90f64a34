"""α̇ and β̇ where the forces read them (``forces_read_rates``), on a shipped aircraft
(pip ``jsbsim``, live): the J3Cub, whose lift reads ``aero/alphadot-rad_sec``, at the
fleet's condition (``benchmarks/jsbsim_fleet.py``: 5 000 ft, the airspeed of C_L = 0.5, no
trim, the engine running at half throttle), from JSBSim's start one frame after ``run_ic``.

α̇ is the fixed point of "the forces at α̇ → the translational equations → α̇"
(``JSBSimModel._fixed_point_rates``); every consumer sees that one value. Before, the
forces were evaluated at α̇ = 0 and again at that first pass's α̇₁, and the moments and
FCS saw α̇₁ while the state derivative's α̇ came from the second pass: 1.3 % apart on the
f22, 3.9 % at this J3Cub state (measured on the old code: -2.154e-3 against -2.074e-3
rad/s), and its flight did not converge to JSBSim's dt → 0 limit (second test).
"""

import dataclasses

import equinox as eqx
import numpy as np
import pytest

import jaxaero as ja

jsbsim = pytest.importorskip("jsbsim")

import jsbsim_flight_case as fl  # noqa: E402

NAME = "J3Cub"
RATE = 4800  # Hz, JSBSim's
DURATION = 0.5  # s
ALTITUDE_FT = 5000.0
COMMANDS = {"propulsion/set-running": -1, "propulsion/fuel_freeze": 1,
            "fcs/throttle-cmd-norm": 0.5}  # fmt: skip


@pytest.fixture(scope="module")
def flight(quiet):
    """The model, jaxaero's state at JSBSim's start, the start's commands, the (empty)
    input schedule and JSBSim's samples every 0.05 s at ``RATE``."""
    model = ja.jsbsim.load(NAME, earth=ja.WGS84(), tracking_gain=1e4)
    fdm = fl._fdm(NAME, 120)
    weight, area = fdm["inertia/weight-lbs"], fdm["metrics/Sw-sqft"]
    vt = float(np.sqrt(2 * weight / (0.0020482 * area * 0.5)) / 1.6878098571)  # C_L = 0.5
    case = fl.Case(NAME, ALTITUDE_FT, vt, (0.0, 0.0, 0.0), powered=False)
    times, offsets = fl.schedule(DURATION, case.amplitudes, 0.1 * DURATION)
    ic = {"ic/h-sl-ft": ALTITUDE_FT, "ic/vt-kts": vt, "ic/gamma-deg": 0.0}
    start, trim, rows = fl.fly_jsbsim(
        case, model, RATE, ic, COMMANDS, times, offsets, DURATION, DURATION / 10
    )
    y0 = fl.start_state(model, start, trim)
    return model, y0, trim, times, offsets, start, rows


def _rates(model, y0, trim, published=True):
    """The state derivative's α̇, β̇ and (``published``) the ``aero/alphadot-rad_sec`` …
    the moments saw, in one compiled program."""
    u = ja.controls.ConstantInputs(trim)

    @eqx.filter_jit
    def both(model, y):
        d = model.vector_field(0.0, y, ja.wind.Calm(), u)
        aero = model.outputs(0.0, y, ja.wind.Calm(), u).inputs.aero if published else None
        return d.alpha, d.beta, aero

    return both(model, y0)


def test_moments_and_state_derivative_see_one_alphadot(quiet, flight):
    """At JSBSim's start the α̇ the moments and FCS saw (``JSBSimInputs.aero``) equals the
    state derivative's α̇ (``vector_field``) to 1e-12 of it, and β̇ to 1e-12 of α̇: the
    fixed point, exact for the J3Cub's lift, which is affine in α̇ (round-off: measured
    1e-14). Not vacuous: the first pass's α̇ (the forces at α̇ = β̇ = 0, what the old
    two-pass evaluation gave the moments; here the state derivative of the same model with
    ``alphadot='zero'``) is more than 1 % off it (measured 3.7 %: ``k α̇``,
    ``k = −q̄ S_w (∂C_L/∂α̇)/(m V)`` ≈ 0.037 here), and the old code fails the 1e-12 by
    3.9e-2 (its moments saw that first pass)."""
    model, y0, trim = flight[:3]
    assert model.alphadot == "model" and model.forces_read_rates == (True, True)
    alpha_dot, beta_dot, aero = _rates(model, y0, trim)
    alpha_dot, beta_dot = float(alpha_dot), float(beta_dot)
    assert abs(alpha_dot) > 1e-3  # an untrimmed start: α moves
    used = {k: float(v) for k, v in aero.items()}
    assert used["aero/alphadot-rad_sec"] == pytest.approx(alpha_dot, rel=1e-12, abs=0)
    assert abs(used["aero/betadot-rad_sec"] - beta_dot) <= 1e-12 * abs(alpha_dot)
    assert used["aero/alphadot-deg_sec"] == pytest.approx(np.rad2deg(alpha_dot), rel=1e-12)
    zero = dataclasses.replace(model, alphadot="zero")
    first = float(_rates(zero, y0, trim, published=False)[0])
    assert abs(first - alpha_dot) > 1e-2 * abs(alpha_dot), (first, alpha_dot)


def test_flies_as_jsbsims_fine_dt_limit(quiet, flight):
    """0.5 s from JSBSim's start with no input, against JSBSim at 4 800 Hz (samples every
    0.05 s, max over them): q within 6e-5 rad/s, θ within 5e-6 rad, α within 3e-6 rad and
    the altitude within 5e-5 m (measured 3.1e-5, 1.6e-6, 1.3e-6, 1.5e-5; the old two-pass
    α̇ gave 2.2e-4, 6.6e-5, 2.7e-5, 2.4e-4, beyond every bound).

    Why those bounds: JSBSim converges at first order in dt (its last-frame α̇, its
    integrators). Flown 1 s the same way at 120, 1 200, 4 800 and 9 600 Hz, jaxaero −
    JSBSim (max over the flight) is, for the J3Cub's q, 1.2e-3, 1.2e-4, 3.1e-5 and
    1.6e-5 rad/s: ∝ dt, so that at 4 800 Hz JSBSim is about 3e-5 rad/s off its dt → 0
    limit and jaxaero is that limit; the bounds are about twice the 4 800 Hz figures
    (θ and the altitude level off near 1.8e-6 rad and 3.5e-5 m over 1 s, a small
    difference elsewhere than α̇). With the old two-pass α̇ the same figures did not
    converge: q 1.3e-3, 2.7e-4, 2.2e-4, 2.2e-4 rad/s, θ 7e-5 rad and the altitude 1.1e-3 m
    at every rate from 1 200 Hz."""
    model, y0, trim, times, offsets, start, rows = flight
    ours = fl.fly_jaxaero(model, y0, trim, times, offsets, DURATION, DURATION / 10, 1e-9,
                          int(DURATION * 1e4) + 16384)  # fmt: skip
    lat0, lon0 = start["position/lat-geod-rad"], start["position/long-gc-rad"]
    error = np.abs(fl.metric(ours, lat0, lon0) - fl.metric(rows, lat0, lon0)).max(axis=0)
    got = dict(zip(fl.SIGNALS, error, strict=True))
    bounds = {"q": 6e-5, "theta": 5e-6, "alpha": 3e-6, "altitude": 5e-5}
    for k, bound in bounds.items():
        assert got[k] <= bound, (k, got[k], bound, got)
