"""Point-mass models against invariants and independent formulations (DESIGN.md §8 rungs 3–5, 7)."""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from winds import rough_air

import jaxaero as ja

TIGHT = dict(rtol=1e-10, atol=1e-10)
AEROBATIC = ja.aircraft.aerobatic()
FLAT = ja.PointMassQuaternion(AEROBATIC)
ANGLES = ja.PointMassAngles(AEROBATIC)
CUBAN = ja.controls.half_cuban_eight()
LOOP = ja.controls.loop()
T_CUBAN = float(CUBAN.times[-1])
T_LOOP = float(LOOP.times[-1])


def entry(model, **kw):
    kw.setdefault("airspeed", 90.0)
    return model.initial_state(position_n=(0.0, 0.0, -1000.0), **kw)


# A banked, climbing, rolling manoeuvre that stays well away from γ = ±90° (for the angle model).
TURN = ja.controls.Schedule(
    [0.0, 1.0, 2.0, 6.0, 7.0, 9.0, 10.0, 14.0],
    ja.PointMassInputs(
        alpha=[0.06, 0.1, 0.12, 0.12, 0.1, 0.1, 0.08, 0.06],
        beta=[0.0, 0.0, 0.02, 0.02, 0.0, -0.01, 0.0, 0.0],
        roll_rate=[0.0, 0.8, 0.0, 0.0, -0.8, -0.3, 0.0, 0.0],
        throttle=0.9,
    ),
)


def strong_wind(key=0):
    """Shear in all three components + a downburst + a travelling gust + frozen turbulence."""
    return rough_air(key, num_modes=64, advection_n=(3.0, -4.0, 0.0))


@pytest.fixture(scope="module")
def still_cuban():
    ts = jnp.linspace(0.0, T_CUBAN, 201)
    return ja.simulate(FLAT, entry(FLAT), t1=T_CUBAN, ts=ts, controls=CUBAN, **TIGHT)


@pytest.mark.slow
def test_maneuvers_fly_as_documented(still_cuban):
    """The Half-Cuban Eight reverses course and ends upright and level; the loop closes."""
    tr = still_cuban
    assert tr.success
    np.testing.assert_allclose(np.degrees(tr.inclination[-1]), 0.0, atol=1.0)
    np.testing.assert_allclose(np.cos(tr.course[-1]), -1.0, atol=1e-3)  # course reversed
    np.testing.assert_allclose(np.cos(tr.bank[-1]), 1.0, atol=1e-3)  # upright
    assert np.degrees(tr.inclination.min()) < -40.0  # the 45° down line
    ts = jnp.linspace(0.0, T_LOOP, 401)
    loop = ja.simulate(FLAT, entry(FLAT), t1=T_LOOP, ts=ts, controls=LOOP, **TIGHT)
    v = np.asarray(loop.velocity_o)
    path_angle = np.unwrap(np.arctan2(-v[:, 2], v[:, 0]))
    np.testing.assert_allclose(np.degrees(path_angle[-1]), 360.0, atol=2.0)


def test_no_wind_aerodynamic_equals_kinematic(still_cuban):
    tr = still_cuban
    v = np.asarray(tr.velocity_o)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), tr.airspeed, rtol=1e-12)
    np.testing.assert_allclose(
        np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1])), tr.inclination, atol=1e-9
    )
    np.testing.assert_allclose(tr.wind_o, 0.0)


def test_galilean_invariance_in_steady_wind(still_cuban):
    """Steady horizontal wind on a flat Earth: the flight is the still-air one shifted by V_W t.

    (A vertical wind would move the aircraft through the atmosphere's density gradient, so
    only horizontal components leave the air-relative motion unchanged.) Both runs use
    rtol = atol = 1e-10; 1e-6 m over a 1.7 km manoeuvre is integration error.
    """
    w = jnp.array([7.0, -11.0, 0.0])
    wind = ja.wind.Constant(velocity_n=w)
    ts = still_cuban.ts
    tr = ja.simulate(
        FLAT, entry(FLAT, wind=wind), t1=T_CUBAN, ts=ts, wind=wind, controls=CUBAN, **TIGHT
    )
    np.testing.assert_allclose(tr.position_n, still_cuban.position_n + ts[:, None] * w, atol=1e-6)
    np.testing.assert_allclose(tr.airspeed, still_cuban.airspeed, atol=1e-8)
    np.testing.assert_allclose(tr.velocity_o, still_cuban.velocity_o + w, atol=1e-8)


@pytest.mark.slow
@pytest.mark.parametrize("earth", [ja.FlatEarth(), ja.WGS84(origin_latitude=0.8)], ids=str)
def test_quaternion_model_equals_angle_model_in_varying_wind(earth):
    """PointMassQuaternion vs PointMassAngles through shear, downburst, gust and turbulence.

    Away from γ = ±90° the two are the same equations in different coordinates; at
    rtol = atol = 1e-10 they agree to 1e-5 m over ~1.3 km of flight (angles: measured
    2.5e-8 rad, the step sequences differ at the C¹ gust's edges).
    """
    wind = strong_wind()
    ts = jnp.linspace(0.0, 14.0, 57)
    q_model = ja.PointMassQuaternion(AEROBATIC, earth=earth)
    a_model = ja.PointMassAngles(AEROBATIC, earth=earth)
    kw = dict(position_n=(0.0, 0.0, -800.0), airspeed=75.0, course=0.3, inclination=0.05, bank=0.1)
    tq = ja.simulate(
        q_model, q_model.initial_state(**kw), t1=14.0, ts=ts, wind=wind, controls=TURN, **TIGHT
    )
    ta = ja.simulate(
        a_model, a_model.initial_state(**kw), t1=14.0, ts=ts, wind=wind, controls=TURN, **TIGHT
    )
    assert np.ptp(np.asarray(tq.bank)) > 0.8  # the manoeuvre does roll
    np.testing.assert_allclose(tq.position_n, ta.position_n, atol=1e-5)
    np.testing.assert_allclose(tq.airspeed, ta.airspeed, atol=1e-7)
    np.testing.assert_allclose(tq.inclination, ta.inclination, atol=1e-7)
    np.testing.assert_allclose(jnp.cos(tq.course - ta.course), 1.0, atol=1e-12)
    np.testing.assert_allclose(jnp.cos(tq.bank - ta.bank), 1.0, atol=1e-12)


@pytest.mark.slow
def test_loop_through_the_vertical_conserves_energy_balance():
    """The quaternion model flies a loop: |q| stays 1 and ΔE equals the work of thrust and drag.

    d/dt (½ m V² + m g h) = (T cos α cos β − D) V in still air on a flat Earth (lift and side
    force do no work). The power is integrated with Simpson's rule on 4001 samples, whose
    error (~1e-3 J/kg here) sets the tolerance, far below the 1e3 J/kg energy swings.
    """
    ts = jnp.linspace(0.0, T_LOOP, 4001)
    tr = ja.simulate(FLAT, entry(FLAT), t1=T_LOOP, ts=ts, controls=LOOP, **TIGHT)
    assert np.degrees(np.max(tr.inclination)) > 89.9
    np.testing.assert_allclose(tr.quaternion_norm, 1.0, atol=1e-9)
    g = FLAT.earth.gravity
    specific_energy = 0.5 * tr.airspeed**2 + g * tr.altitude
    air = jax.vmap(FLAT.atmosphere)(tr.altitude)
    cd, _, _ = AEROBATIC.aero.wind_axis_coefficients(tr.alpha, tr.beta, tr.mach)
    drag = 0.5 * air.density * tr.airspeed**2 * AEROBATIC.reference_area * cd
    thrust = AEROBATIC.thrust(tr.throttle, tr.airspeed, air.density)
    power = (thrust * jnp.cos(tr.alpha) * jnp.cos(tr.beta) - drag) * tr.airspeed / AEROBATIC.mass
    from scipy.integrate import cumulative_simpson

    work = cumulative_simpson(np.asarray(power), x=np.asarray(ts), initial=0.0)
    np.testing.assert_allclose(specific_energy - specific_energy[0], work, atol=5e-3)
    assert np.ptp(np.asarray(specific_energy)) > 300.0  # the energy does change a lot


@pytest.mark.slow
def test_angle_model_is_singular_at_the_vertical():
    """A vertical line with sideslip: the quaternion model flies it, the angle model struggles.

    With β ≠ 0, a_y ≠ 0 and χ̇ = a_y/(V cos γ) is unbounded at γ = 90°: the angle model's
    rates explode and the adaptive solver has to take several times more steps to follow
    χ and μ spinning about the vertical (measured: 201 vs 27 steps); the quaternion
    model's rates stay bounded. (A perfectly planar loop has a_y = 0 exactly, which is
    why the angle model survives that in floating point.)
    """
    controls = ja.controls.ConstantInputs(ja.PointMassInputs(alpha=0.02, beta=0.05, throttle=1.0))
    kw = dict(airspeed=90.0, inclination=np.pi / 2, course=0.4)
    ts = jnp.linspace(0.0, 3.0, 31)
    tq = ja.simulate(FLAT, entry(FLAT, **kw), t1=3.0, ts=ts, controls=controls, **TIGHT)
    ta = ja.simulate(ANGLES, entry(ANGLES, **kw), t1=3.0, ts=ts, controls=controls, **TIGHT)
    np.testing.assert_allclose(tq.quaternion_norm, 1.0, atol=1e-9)
    rates_a = ANGLES.vector_field(0.0, entry(ANGLES, **kw), ja.wind.Calm(), controls)
    rates_q = FLAT.vector_field(0.0, entry(FLAT, **kw), ja.wind.Calm(), controls)
    assert abs(rates_a.course) > 1e10
    assert np.max(np.abs(rates_q.q_o_abar)) < 1.0
    assert ta.stats["num_steps"] > 4 * tq.stats["num_steps"]


def kinematic_reference(earth, sphere, wind, y_pos, v_k, t1, ts):
    """Independent formulation: position and Earth-relative velocity as states, V_A = V_K − V_W.

    No wind derivative appears anywhere here; agreement with the aerodynamic-state model
    proves its (dV_W/dt) terms (DESIGN §8). Earth quantities (gravity, rates) are shared.
    """
    atmosphere = ja.US76()
    cd = sphere.aero.drag_coefficient

    def vf(t, y, args):
        pos, v = y
        r_n = earth.position_n(pos)
        v_w = earth.dcm_o_n(pos) @ wind(r_n, t)
        v_a = v - v_w
        rho = atmosphere(earth.geodetic(pos)[2]).density
        drag = -0.5 * rho * jnp.linalg.norm(v_a) * v_a * sphere.reference_area * cd / sphere.mass
        accel = drag + earth.gravity_o(pos)
        accel = accel - jnp.cross(2.0 * earth.earth_rate_o(pos) + earth.transport_rate_o(pos, v), v)
        return earth.position_derivative(pos, v), accel

    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vf),
        diffrax.Tsit5(),
        0.0,
        t1,
        None,
        (y_pos, v_k),
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=1e-11, atol=1e-11),
        max_steps=100000,
    )
    return sol.ys


@pytest.mark.slow
@pytest.mark.parametrize("earth", [ja.FlatEarth(), ja.WGS84(origin_latitude=0.6)], ids=str)
def test_drag_body_in_strong_wind_matches_kinematic_formulation(earth):
    """A sphere through shear + downburst + travelling gust + turbulence, both earths.

    Tolerance: both integrations at ~1e-11; differences below 1e-5 m and 1e-6 m/s are
    integration error (the wind terms themselves are O(10 m/s²) here).
    """
    sphere = ja.aircraft.Sphere(mass=5.0, reference_area=0.05, drag_coefficient=0.5)
    model = ja.PointMassQuaternion(sphere, earth=earth)
    wind = strong_wind(1)
    v_k0 = jnp.array([40.0, 10.0, -15.0])
    y0 = model.initial_state(position_n=(0.0, 0.0, -600.0), velocity_o=v_k0, wind=wind)
    ts = jnp.linspace(0.0, 20.0, 41)
    # The downburst takes it below sea level after 15 s: no ground here (ground_altitude=None),
    # this compares the equations, not the flight domain.
    tr = ja.simulate(
        model, y0, t1=20.0, ts=ts, wind=wind, rtol=1e-11, atol=1e-11, max_steps=100000,
        ground_altitude=None,
    )  # fmt: skip
    pos, vel = kinematic_reference(earth, sphere, wind, y0.position, v_k0, 20.0, ts)
    positions_n = jax.vmap(earth.position_n)(pos)
    assert np.ptp(np.asarray(tr.wind_o), axis=0).max() > 10.0  # the wind does vary
    np.testing.assert_allclose(tr.position_n, positions_n, atol=1e-5)
    np.testing.assert_allclose(tr.velocity_o, vel, atol=1e-6)


@pytest.mark.slow
def test_round_earth_latitude_longitude_outputs():
    earth = ja.WGS84(origin_latitude=0.3, origin_longitude=-0.2)
    model = ja.PointMassQuaternion(AEROBATIC, earth=earth)
    y0 = model.initial_state(
        latitude=0.3, longitude=-0.2, altitude=1000.0, airspeed=80.0, course=np.pi / 2
    )
    tr = ja.simulate(
        model,
        y0,
        t1=10.0,
        ts=jnp.linspace(0, 10, 3),
        controls=ja.controls.ConstantInputs(ja.PointMassInputs(alpha=0.04, throttle=0.6)),
    )
    np.testing.assert_allclose(tr.latitude[0], 0.3)
    np.testing.assert_allclose(tr.longitude[0], -0.2)
    # Flying east for ~800 m: longitude grows by about distance / ((N + h) cos φ).
    _, n = earth.radii(0.3)
    np.testing.assert_allclose(
        tr.longitude[-1] + 0.2, tr.position_n[-1, 1] / ((n + 1000.0) * np.cos(0.3)), rtol=1e-3
    )
