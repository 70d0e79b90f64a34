"""``ja.controls.from_daveml``: NASA's F-16 control law (``F16_control.dml``) as controls.

The law's outputs at the case-11 trim against the DAVE-ML file evaluated with inputs fed by
hand; short closed-loop flights with the stability augmentation and with the autopilot; a
clear error for a command the file does not have. The F-16 files stay in
``../shared/nesc``; without them these tests are skipped.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

FT, DEG, KT = 0.3048, math.pi / 180.0, 1852.0 / 3600.0
# The coordinated case-11 trim of the DAVE-ML F-16 (c.g. 25 % MAC) at 335.1594 KTAS,
# 10 013 ft, course 45° over KFFA, solved by ja.trim (as tests/test_nesc_daveml.py; its
# steady-flight residual at these values is below 3e-14): α, bank (rad), elevator,
# aileron, rudder (rad), throttle.
TRIM = dict(alpha=0.04605829470259966, bank=-0.0017586943137872743)
TRIM_INPUTS = (-0.05642233901378423, 4.223390061049035e-08, 1.6593340559243462e-06,
               0.13873826931426606)  # fmt: skip
ALTITUDE_FT, AIRSPEED = 10013.0, 335.1594 * KT


@pytest.fixture(scope="module")
def f16(shared_dir):
    path = None if shared_dir is None else shared_dir / "nesc/models/F16_package/F16_S119_source"
    if path is None or not path.is_dir():
        pytest.skip("../shared/nesc not present (fresh clone)")
    aircraft = ja.aircraft.from_daveml(aero=path / "F16_aero.dml", propulsion=path / "F16_prop.dml",
                                       inertia=path / "F16_inertia.dml",
                                       inertia_inputs={"CG_PCT_MAC": 25.0})  # fmt: skip
    earth = ja.WGS84(origin_latitude=36.01916667 * DEG, origin_longitude=-75.67444444 * DEG)
    model = ja.SixDofSequential(aircraft, earth=earth)
    state = model.initial_state(altitude=ALTITUDE_FT * FT, airspeed=AIRSPEED, course=45.0 * DEG,
                                body_rates=(0.0, 0.0, 0.0), rates="ned", **TRIM)  # fmt: skip
    return path / "F16_control.dml", model, state


def trim_commands(**modes):
    """Commands that give the trim inputs with SAS and autopilot off (the law's mixer:
    el = -25 longStkTrim, ail = -21.5 latStk, rdr = -30 pedal + 0.008 ail, deg;
    PWR = 100 throttleTrim %)."""
    el, ail, rdr = (x / DEG for x in TRIM_INPUTS[:3])
    base = dict(throttle=0.0, longStk=0.0, latStk=-ail / 21.5, pedal=(0.008 * ail - rdr) / 30.0,
                sasOn=0.0, apOn=0.0, keasCmd=287.98154, altCmd=ALTITUDE_FT, latOffset=0.0,
                baseChiCmd=45.0, throttleTrim=TRIM_INPUTS[3], longStkTrim=-el / 25.0)  # fmt: skip
    return {**base, **modes}


def rotation(axis, angle):
    """The active rotation matrix about body axis 0, 1 or 2 (x, y, z)."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m if axis != 1 else m.T


def test_law_at_trim_matches_the_file_fed_by_hand(f16):
    """SAS off, SAS on and autopilot on: ``from_daveml``'s outputs equal the DAVE-ML file
    evaluated with inputs written out here, to 1e-12; with SAS off they are the trim."""
    path, model, state = f16
    # By hand: the attitude the state was built with (still air, β = 0, level: body =
    # course χ, then bank μ about the velocity, then α, M_OB = R_z(χ) R_x(μ) R_y(α)), the
    # equivalent airspeed from the US 1976 density ratio; the altitude (geodetic height) and
    # ω^IB_B are read from the state.
    m_ob = rotation(2, 45.0 * DEG) @ rotation(0, TRIM["bank"]) @ rotation(1, TRIM["alpha"])
    yaw, pitch = math.atan2(m_ob[1, 0], m_ob[0, 0]), -math.asin(m_ob[2, 0])
    roll = math.atan2(m_ob[2, 1], m_ob[2, 2])
    h = float(model.earth.geodetic(state.position)[2])
    rho, rho0 = (float(ja.US76()(z).density) for z in (h, 0.0))
    p, q, r = (float(x) for x in state.body_rates)
    fed = dict(altMsl=h / FT, Vequiv=AIRSPEED * math.sqrt(rho / rho0) / KT,
               alpha=TRIM["alpha"] / DEG, beta=0.0, phi=roll / DEG, theta=pitch / DEG,
               psi=yaw / DEG, pb=p, qb=q, rb=r)  # fmt: skip
    assert abs(h / FT - ALTITUDE_FT) < 1e-6 and abs(fed["psi"] - 45.0) < 0.01
    # The three modes at once (SAS off, SAS on, autopilot on with +100 ft): DAVE-ML models
    # work element-wise on arrays of one shape, so each command is an array over the modes.
    modes = (dict(), dict(sasOn=1.0), dict(apOn=1.0, altCmd=ALTITUDE_FT + 100.0))
    rows = [trim_commands(**m) for m in modes]
    commands = {k: np.array([row[k] for row in rows]) for k in rows[0]}
    u = ja.controls.from_daveml(path, model, commands=commands)(0.0, state)
    out = ja.daveml.load(path)({**commands, **fed}, outputs=("el", "ail", "rdr", "PWR"))
    got = np.stack([u.elevator / DEG, u.aileron / DEG, u.rudder / DEG, u.throttle * 100.0])
    want = np.stack([out["el"], out["ail"], out["rdr"], out["PWR"]])
    assert got.shape == (4, 3)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    # SAS off: the mixer returns the trim inputs themselves; SAS on: it departs from them.
    trim = np.array(TRIM_INPUTS) / np.array([DEG, DEG, DEG, 0.01])
    np.testing.assert_allclose(got[:, 0], trim, rtol=1e-12, atol=1e-13)
    assert np.abs(got[0, 1:] - trim[0]).min() > 0.1  # elevator, deg


@pytest.mark.slow
def test_sas_holds_trim_and_autopilot_climbs(f16):
    """6 s with SAS on from the trim stays near it; 6 s with the autopilot and the altitude
    command 100 ft above climbs towards it.

    The SAS regulates to its design point (287.81 KEAS, α = θ = 2.6538°), 0.17 kt and
    0.015° from this trim, so it starts with a 1.5° elevator kick. Measured over 8 s (SAS):
    altitude +0.68 ft (+0.48 at 6 s), airspeed 0.20 kt, pitch 0.015°, heading 0.045° from
    trim (roll stays at the trim's 0.10° bank); bounds: 2 ft, 0.5 kt, 0.1°, 0.2°. Autopilot:
    +68.8 ft at 6 s, +106 ft at 8 s, at most +108.5 ft (the stick saturates at first: el =
    -25°); bounds: more than 50 ft at 6 s, never below -2 ft nor above 130 ft.
    """
    path, model, state = f16
    ts = jnp.linspace(0.0, 6.0, 13)
    sas = ja.controls.from_daveml(path, model, commands=trim_commands(sasOn=1.0))
    tr = ja.simulate(model, state, t1=6.0, controls=sas, ts=ts, rtol=1e-7, atol=1e-7)
    alt_ft = np.asarray(tr.altitude) / FT - ALTITUDE_FT
    euler = np.asarray(tr.euler) / DEG
    assert np.abs(alt_ft).max() < 2.0, alt_ft
    assert np.abs(np.asarray(tr.airspeed) / KT - 335.1594).max() < 0.5
    assert np.abs(euler[:, 1] - TRIM["alpha"] / DEG).max() < 0.1, euler[:, 1]
    assert np.abs(euler[:, 2] - TRIM["bank"] / DEG).max() < 0.2, euler[:, 2]
    assert np.abs(euler[:, 0] - 45.0).max() < 0.2, euler[:, 0]
    # Same command keys, other values: the compiled flight is reused.
    climb = ja.controls.from_daveml(
        path, model, commands=trim_commands(apOn=1.0, altCmd=ALTITUDE_FT + 100.0)
    )
    tr = ja.simulate(model, state, t1=6.0, controls=climb, ts=ts, rtol=1e-7, atol=1e-7)
    rise = np.asarray(tr.altitude) / FT - ALTITUDE_FT
    assert rise[-1] > 50.0 and rise.min() > -2.0 and rise.max() < 130.0, rise


def test_unknown_command_is_a_clear_error(f16):
    path, model, _ = f16
    with pytest.raises(ValueError, match=r"F16_control\.dml.*'flapCmd'"):
        ja.controls.from_daveml(path, model, commands=trim_commands(flapCmd=1.0))
    with pytest.raises(ValueError, match=r"F16_control\.dml.*'keasCmd'"):
        ja.controls.from_daveml(path, model, commands={"sasOn": 0.0})
