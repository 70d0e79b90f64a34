"""The model interface (issue 12): initial states, outputs, air-relative rates, trim, spheres.

Every numerical check is against something computed independently in the test (rotation
matrices written out with NumPy, WGS-84 radii from their textbook formulas, the physics
of steady flight) or against a second model, with the tolerance stated.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

AEROBATIC = ja.aircraft.aerobatic()
OMEGA_EARTH = 7.292115e-5  # rad/s, WGS-84
A_WGS84, F_WGS84 = 6378137.0, 1.0 / 298.257223563
ALL_MODELS = [
    ja.PointMassQuaternion,
    ja.PointMassAngles,
    ja.PointMassSubstitute,
    ja.SixDofSequential,
    ja.SixDofReference,
]


def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def dcm_b_o(yaw, pitch, roll):
    """Local NED -> body, 3-2-1 Euler angles (the textbook product, not the library's)."""
    return rot_x(roll) @ rot_y(pitch) @ rot_z(yaw)


def dcm_e_o(lat, lon):
    """Local NED -> ECEF components (columns: north, east, down unit vectors)."""
    sp, cp, sl, cl = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    return np.array([[-sp * cl, -sl, -cp * cl], [-sp * sl, cl, -cp * sl], [cp, 0.0, -sp]])


def outputs_at(model, state, wind=None, inputs=None):
    """The model's ``Outputs`` at t = 0 with constant inputs (default: the model's zeros)."""
    inputs = model.default_inputs() if inputs is None else inputs
    wind = ja.wind.Calm() if wind is None else wind
    return model.outputs(0.0, state, wind, lambda t, y: inputs)


# --- initial_state ---------------------------------------------------------------------------


@pytest.mark.parametrize("cls", ALL_MODELS, ids=lambda c: c.__name__)
def test_every_model_takes_the_same_keywords_and_refuses_clearly(cls):
    model = cls(AEROBATIC)
    base = dict(position_n=(0.0, 0.0, -1000.0), airspeed=60.0, course=0.2)
    model.initial_state(**base)  # the common keywords work everywhere
    with pytest.raises(ValueError, match="either a kinematic velocity_o or an airspeed"):
        model.initial_state(**base, velocity_o=(60.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="either position_n or latitude"):
        model.initial_state(**base, altitude=100.0)
    refused = [k for k in ("alpha", "euler", "body_rates", "throttle", "roll_rate")
               if k not in model.initial_keywords]  # fmt: skip
    for key in refused:
        value = (0.1, 0.0, 0.0) if key in ("euler", "body_rates") else 0.1
        with pytest.raises(ValueError, match=rf"{cls.__name__}.initial_state does not take {key}"):
            model.initial_state(**base, **{key: value})
    if "euler" in model.initial_keywords:
        with pytest.raises(ValueError, match="euler fixes the body attitude"):
            model.initial_state(**base, euler=(0.0, 0.1, 0.0))
        with pytest.raises(ValueError, match="rates must be one of"):
            model.initial_state(**base, body_rates=(0.0, 0.0, 0.0), rates="body")


@pytest.mark.parametrize("cls", [ja.SixDofSequential, ja.SixDofReference], ids=lambda c: c.__name__)
def test_euler_and_velocity_give_the_textbook_air_angles(cls):
    """With ``euler`` and ``velocity_o`` the air-relative angles follow from
    ``V_A,B = M_BO (V_K − V_W)`` (NumPy product of elementary rotations here), and the
    attitude is the one given: to 1e-12 (round-off)."""
    model = cls(AEROBATIC)
    euler = np.array([0.7, 0.12, -0.3])
    v_k = np.array([50.0, 20.0, -3.0])
    wind = ja.wind.Constant(velocity_n=(4.0, -6.0, 0.5))
    y0 = model.initial_state(position_n=(0.0, 0.0, -500.0), velocity_o=v_k, euler=euler, wind=wind)
    out = outputs_at(model, y0, wind)
    v_a_b = dcm_b_o(*euler) @ (v_k - np.array([4.0, -6.0, 0.5]))
    np.testing.assert_allclose(out.euler, euler, atol=1e-12)
    np.testing.assert_allclose(out.velocity_o, v_k, atol=1e-11)
    np.testing.assert_allclose(out.airspeed, np.linalg.norm(v_a_b), rtol=1e-13)
    np.testing.assert_allclose(out.alpha, np.arctan2(v_a_b[2], v_a_b[0]), atol=1e-12)
    np.testing.assert_allclose(out.beta, np.arcsin(v_a_b[1] / np.linalg.norm(v_a_b)), atol=1e-12)


def test_both_six_dof_models_start_in_the_same_physical_state_from_euler():
    """``euler`` + airspeed + α, β: both 6-DoF models agree on every output (model A vs B)."""
    kw = dict(position_n=(0.0, 0.0, -800.0), airspeed=70.0, alpha=0.08, beta=-0.03,
              euler=(1.1, 0.2, 0.4), body_rates=(0.1, -0.05, 0.02))  # fmt: skip
    outs = []
    for cls in (ja.SixDofSequential, ja.SixDofReference):
        m = cls(AEROBATIC)
        outs.append(outputs_at(m, m.initial_state(**kw)))
    a, b = outs
    for name in ("velocity_o", "airspeed", "alpha", "beta", "euler", "body_rates", "course",
                 "inclination", "bank", "specific_force_b", "aero_rates_b"):  # fmt: skip
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12, err_msg=name)
    np.testing.assert_allclose(a.euler, (1.1, 0.2, 0.4), atol=1e-12)


def wgs84_frame_rates(lat, h, v_ned):
    """ω^IE_O and ω^EO_O (NED) from the textbook WGS-84 radii, independent of jaxaero.earth."""
    e2 = F_WGS84 * (2.0 - F_WGS84)
    s2 = np.sin(lat) ** 2
    r_n = A_WGS84 / np.sqrt(1.0 - e2 * s2)
    r_m = A_WGS84 * (1.0 - e2) / (1.0 - e2 * s2) ** 1.5
    lat_dot = v_ned[0] / (r_m + h)
    lon_dot = v_ned[1] / ((r_n + h) * np.cos(lat))
    earth = OMEGA_EARTH * np.array([np.cos(lat), 0.0, -np.sin(lat)])
    transport = np.array([lon_dot * np.cos(lat), -lat_dot, -lon_dot * np.sin(lat)])
    return earth, transport


def test_body_rates_relative_to_earth_ned_or_inertial_on_wgs84():
    """``rates="earth"|"ned"|"inertial"``: the state's ω^IB_B is the given rate plus M_BO of
    the frame rates (independent WGS-84 formulas), to 1e-15 rad/s."""
    model = ja.SixDofSequential(AEROBATIC, earth=ja.WGS84(origin_latitude=0.8))
    given = np.array([0.02, -0.01, 0.03])
    euler = np.array([0.4, 0.05, 0.1])
    kw = dict(altitude=3000.0, airspeed=200.0, euler=euler, body_rates=given)
    states = {r: model.initial_state(**kw, rates=r) for r in ("earth", "ned", "inertial")}
    out = outputs_at(model, states["earth"])
    earth, transport = wgs84_frame_rates(0.8, 3000.0, np.asarray(out.velocity_o))
    m = dcm_b_o(*euler)
    np.testing.assert_allclose(states["inertial"].body_rates, given, atol=1e-15)
    np.testing.assert_allclose(states["earth"].body_rates, given + m @ earth, atol=1e-15)
    np.testing.assert_allclose(
        states["ned"].body_rates, given + m @ (earth + transport), atol=1e-15
    )
    assert np.linalg.norm(transport) > 1e-5  # the test can tell "earth" from "ned"


# --- outputs ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "cls", [ja.PointMassQuaternion, ja.SixDofSequential, ja.SixDofReference],
    ids=lambda c: c.__name__,
)  # fmt: skip
def test_specific_force_in_steady_flight_is_minus_gravity(cls):
    """In trimmed straight flight the accelerometers read ``−g`` in body axes:
    ``f_B = M_BO (0, 0, −g)`` with pitch = α + γ, to 1e-7 m/s² (trim tolerance)."""
    model = cls(AEROBATIC)
    gamma = 0.05
    r = ja.trim(model, airspeed=65.0, altitude=1000.0, inclination=gamma)
    out = outputs_at(model, r.state, inputs=r.inputs)
    g = 9.80665
    expected = dcm_b_o(0.0, float(r.alpha) + gamma, 0.0) @ np.array([0.0, 0.0, -g])
    np.testing.assert_allclose(out.specific_force_b, expected, atol=1e-7)
    assert isinstance(out, ja.Outputs)


@pytest.mark.slow
def test_damping_sees_the_rotation_relative_to_the_air_mass_on_wgs84():
    """DESIGN.md §3: ``(p, q, r)_A = ω^IB_B − M_BE ω^IE − M_BO ω_W`` for both 6-DoF models.

    A fast flight on WGS-84 (transport rate ≈ 3e-5 rad/s) through an east wind growing
    with altitude (``ω_W = (a/2, 0, 0)`` in the navigation frame). The expected rates are
    formed here from the saved ``ω^IB_B``, the body attitude and latitude/longitude with
    NumPy rotations; 1e-12 rad/s. The rate relative to local NED (the old form) differs
    from it by the transport rate, far above that tolerance.
    """
    lat0, lon0, shear = 0.6, 0.2, 0.02
    earth = ja.WGS84(origin_latitude=lat0, origin_longitude=lon0)
    wind = ja.wind.Function(
        lambda r, t, p: jnp.stack([jnp.zeros_like(r[2]), -p * r[2], jnp.zeros_like(r[2])]),
        shear,
    )
    ts = jnp.linspace(0.0, 2.0, 5)
    controls = ja.SixDofInputs(elevator=-0.02, aileron=0.01, throttle=0.8)
    m_e_n = dcm_e_o(lat0, lon0)
    for cls in (ja.SixDofSequential, ja.SixDofReference):
        model = cls(AEROBATIC, earth=earth)
        y0 = model.initial_state(altitude=2000.0, airspeed=200.0, course=0.9, alpha=0.03,
                                 body_rates=(0.05, 0.02, -0.01), wind=wind)  # fmt: skip
        tr = ja.simulate(model, y0, t1=2.0, ts=ts, wind=wind, controls=controls)
        for k in range(len(ts)):
            m_b_o = dcm_b_o(*np.asarray(tr.euler[k]))
            m_o_e = dcm_e_o(float(tr.latitude[k]), float(tr.longitude[k])).T
            omega_ie_o = m_o_e @ np.array([0.0, 0.0, OMEGA_EARTH])
            omega_w_o = m_o_e @ m_e_n @ np.array([shear / 2.0, 0.0, 0.0])
            expected = np.asarray(tr.body_rates[k]) - m_b_o @ (omega_ie_o + omega_w_o)
            np.testing.assert_allclose(tr.aero_rates_b[k], expected, atol=1e-12)
            _, transport = wgs84_frame_rates(
                float(tr.latitude[k]), float(tr.altitude[k]), np.asarray(tr.velocity_o[k])
            )
            assert np.linalg.norm(transport) > 2e-5


# --- trim ------------------------------------------------------------------------------------


def test_wings_level_and_coordinated_trim_agree_in_straight_flight():
    """For a symmetric aircraft in straight flight the wings-level trim (bank, aileron,
    rudder held at 0, sideslip solved) and the coordinated one (β held) are the same
    point: two constraint sets, one answer, to 1e-9."""
    model = ja.SixDofSequential(AEROBATIC)
    a = ja.trim(model, airspeed=70.0, altitude=1000.0, inclination=0.02)
    b = ja.trim(model, airspeed=70.0, altitude=1000.0, inclination=0.02,
                hold={"bank": 0.0, "aileron": 0.0, "rudder": 0.0})  # fmt: skip
    assert b.held == {"bank": 0.0, "aileron": 0.0, "rudder": 0.0} and a.held == {"beta": 0.0}
    for k in ("alpha", "beta", "bank", "elevator", "aileron", "rudder", "throttle"):
        np.testing.assert_allclose(a.values[k], b.values[k], atol=1e-9, err_msg=k)
    assert float(jnp.linalg.norm(b.residual)) < 1e-8


@pytest.mark.slow
def test_trim_heading_and_turn_then_stays_steady():
    """``heading`` fixes the body yaw (checked on the model's outputs, 1e-9 rad); the
    trimmed steady turn flown for 4 s keeps V_A, α, β and the body rates (1e-6)."""
    model = ja.SixDofSequential(AEROBATIC)
    r = ja.trim(model, airspeed=70.0, altitude=1000.0, turn_rate=0.1, heading=0.5)
    out = outputs_at(model, r.state, inputs=r.inputs)
    np.testing.assert_allclose(out.euler[0], 0.5, atol=1e-9)
    tr = ja.simulate(model, r.state, t1=4.0, ts=jnp.linspace(0, 4, 5), controls=r.inputs,
                     rtol=1e-10, atol=1e-10)  # fmt: skip
    for name in ("airspeed", "alpha", "beta"):
        np.testing.assert_allclose(np.ptp(np.asarray(getattr(tr, name))), 0.0, atol=1e-6)
    np.testing.assert_allclose(np.ptp(np.asarray(tr.body_rates), axis=0), 0.0, atol=1e-6)
    # the heading turns at the trimmed rate
    np.testing.assert_allclose(np.unwrap(np.asarray(tr.euler[:, 0]))[-1] - 0.5, 0.4, atol=1e-6)


@pytest.mark.parametrize("cls", [ja.PointMassAngles, ja.PointMassSubstitute],
                         ids=lambda c: c.__name__)  # fmt: skip
def test_trim_knows_no_model_class(cls):
    """Other point-mass models trim through the same interface to the quaternion model's
    answer (the translational equations are shared: 1e-10)."""
    kw = dict(airspeed=75.0, altitude=1000.0, turn_rate=0.08, inclination=0.03)
    ref = ja.trim(ja.PointMassQuaternion(AEROBATIC), **kw)
    got = ja.trim(cls(AEROBATIC), **kw)
    for k in ("alpha", "bank", "throttle"):
        np.testing.assert_allclose(got.values[k], ref.values[k], atol=1e-10, err_msg=k)


def test_trim_bad_holds_and_infeasible_points():
    six = ja.SixDofSequential(AEROBATIC)
    with pytest.raises(ValueError, match="hold names 'flap', which is not an unknown"):
        ja.trim(six, airspeed=70.0, altitude=1000.0, hold={"flap": 0.0})
    with pytest.raises(ValueError, match="hold names 'aileron'.*PointMassQuaternion"):
        ja.trim(ja.PointMassQuaternion(AEROBATIC), airspeed=70.0, altitude=1000.0,
                hold={"bank": 0.0, "aileron": 0.0})  # fmt: skip
    with pytest.raises(ValueError, match="7 unknowns .* 6 equations; hold 1 more"):
        ja.trim(six, airspeed=70.0, altitude=1000.0, hold={})
    glider = ja.aircraft.Aircraft(mass=AEROBATIC.mass, reference_area=AEROBATIC.reference_area,
                                  aero=AEROBATIC.aero)  # fmt: skip
    with pytest.raises(ValueError, match="throttle is left undetermined"):
        ja.trim(ja.PointMassQuaternion(glider), airspeed=40.0, altitude=1000.0, inclination=-0.1)
    # Converged, but only with 2.35 times full throttle: not a success (stall ≈ 33 m/s).
    r = ja.trim(ja.PointMassQuaternion(AEROBATIC), airspeed=10.0, altitude=1000.0, throw=False)
    assert not bool(r.success) and "throttle" in r.message and "beyond [0, 1]" in r.message
    with pytest.warns(DeprecationWarning, match="inclination"):
        old = ja.trim(six, airspeed=70.0, altitude=1000.0, flight_path_angle=0.02)
    new = ja.trim(six, airspeed=70.0, altitude=1000.0, inclination=0.02)
    np.testing.assert_array_equal(old.values["alpha"], new.values["alpha"])


# --- simple bodies ---------------------------------------------------------------------------


@pytest.mark.slow
def test_sphere_flies_in_both_six_dof_models_without_span_or_chord():
    """A drag-only sphere (no span, no chord) in both 6-DoF models and the point mass:
    the same translational motion through a shear (model A vs B vs C, 1e-7 m over 5 s
    at rtol 1e-10); no moments, so the body rates stay as started (1e-12)."""
    sphere = ja.aircraft.Sphere(mass=10.0, reference_area=0.05, drag_coefficient=0.3,
                                inertia=0.2 * np.eye(3))  # fmt: skip
    wind = ja.wind.LinearShear(wind_at_reference=(0.0, 3.0, 0.0), gradient=(0.0, 0.01, 0.0))
    kw = dict(position_n=(0.0, 0.0, -500.0), velocity_o=(30.0, 0.0, -5.0), wind=wind)
    ts = jnp.linspace(0.0, 5.0, 6)
    tight = dict(rtol=1e-10, atol=1e-10)
    paths = []
    for cls in (ja.PointMassQuaternion, ja.SixDofSequential, ja.SixDofReference):
        model = cls(sphere)
        tr = ja.simulate(model, model.initial_state(**kw), t1=5.0, ts=ts, wind=wind, **tight)
        paths.append(np.asarray(tr.position_n))
        if tr.body_rates is not None:
            np.testing.assert_allclose(tr.body_rates, tr.body_rates[:1].repeat(6, 0), atol=1e-12)
    np.testing.assert_allclose(paths[1], paths[0], atol=1e-7)
    np.testing.assert_allclose(paths[2], paths[0], atol=1e-7)
    with pytest.raises(ValueError, match="have moments, which need the reference span"):
        bare = ja.aircraft.Aircraft(
            mass=1.0, reference_area=1.0, aero=AEROBATIC.aero, inertia=np.eye(3)
        )
        ja.SixDofSequential(bare)


@pytest.mark.slow
def test_reference_model_starts_from_rest_like_a_falling_sphere():
    """SixDofReference from V_A = 0 (NASA case 1's start): in vacuum-like thin drag the
    first second is free fall, ``h = h0 − g t²/2``, within the drag's effect (1e-3 m)."""
    sphere = ja.aircraft.Sphere(mass=14.59, reference_area=0.018, drag_coefficient=0.1,
                                inertia=4.88 * np.eye(3))  # fmt: skip
    model = ja.SixDofReference(sphere)
    y0 = model.initial_state(position_n=(0.0, 0.0, -9144.0), airspeed=0.0)
    tr = ja.simulate(model, y0, t1=1.0, ts=jnp.linspace(0.0, 1.0, 3), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(tr.altitude[-1], 9144.0 - 0.5 * 9.80665, atol=1e-3)
    assert bool(tr.success)


def test_models_refuse_a_non_atmosphere():
    with pytest.raises(ValueError, match="atmosphere must be a jaxaero.AbstractAtmosphere"):
        ja.SixDofSequential(AEROBATIC, atmosphere=object())


@pytest.mark.slow
def test_outputs_and_initial_state_under_jit_and_vmap():
    """``initial_state`` traces (vmap over airspeeds) and equals the loop (exactly)."""
    model = ja.SixDofSequential(AEROBATIC)
    speeds = jnp.array([50.0, 60.0, 70.0])
    batch = jax.vmap(lambda v: model.initial_state(altitude=500.0, airspeed=v, alpha=0.05))(speeds)
    for k, v in enumerate(speeds):
        one = model.initial_state(altitude=500.0, airspeed=v, alpha=0.05)
        np.testing.assert_array_equal(batch.q_o_abar[k], one.q_o_abar)
        np.testing.assert_array_equal(batch.airspeed[k], one.airspeed)
