"""6-DoF models: sequential vs reference, F-16 check case and trim, NESC 4–6, substitutes."""

import csv

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from winds import rough_air

import jaxaero as ja
from jaxaero._frames import euler_from_quat, quat_from_euler

FT = 0.3048
DEG = np.pi / 180.0
TIGHT = dict(rtol=1e-10, atol=1e-10)
AEROBATIC = ja.aircraft.aerobatic()

# An open-loop rolling, pitching manoeuvre (the same inputs for both models).
MANOEUVRE = ja.controls.Schedule(
    [0.0, 1.0, 2.0, 4.0, 5.0, 8.0, 10.0],
    ja.SixDofInputs(
        elevator=[-0.02, -0.08, -0.08, 0.0, -0.03, -0.03, -0.02],
        aileron=[0.0, 0.0, -0.05, 0.05, 0.0, 0.02, 0.0],
        rudder=[0.0, 0.0, 0.01, -0.01, 0.0, 0.0, 0.0],
        throttle=0.8,
    ),
)


# Compilation, not flying, is most of this file's time: flights that differ only in array
# values (a pytree's leaves) share one compiled program; a Python float field, a pytree
# structure or an array shape is part of the program. The helpers below give flights of
# different tests the same structure and shapes where the physics allows it.


def with_array_constants(earth):
    """``earth`` with its float constants (origin, radius, rotation, gravitation) as
    float64 arrays: leaves of the compiled flight instead of constants in it, so that
    earths of one class share a program. The same numbers, so the same flight."""
    return jax.tree.map(lambda x: jnp.asarray(x, float) if isinstance(x, float) else x, earth)


def on_knots(schedule, times):
    """The piecewise-linear ``schedule`` with knots at ``times`` (a superset of its own
    knots: the same function), every input an array over them."""
    times = jnp.asarray(times, float)
    values = jax.tree.map(lambda v: jnp.broadcast_to(v, times.shape), schedule(times))
    return ja.controls.Schedule(times, values)


#: The open-loop manoeuvre on the knots of the Half-Cuban Eight replay schedule (201 knots,
#: every 0.05 s over its 10 s), so that the rough-air comparisons below share programs.
MANOEUVRE_201 = on_knots(MANOEUVRE, np.linspace(0.0, 10.0, 201))

#: Knots per point-mass manoeuvre (the Half-Cuban Eight's 11) and save times per autopilot
#: flight: the loop, the Half-Cuban Eight and the vertical roll share one compiled flight.
MANOEUVRE_KNOTS = 11
AUTOPILOT_SAMPLES = 401


def padded(schedule, n=MANOEUVRE_KNOTS):
    """``schedule`` with knots appended 1 s apart after its end, at its last values: the
    same inputs (a Schedule holds its last values), ``n`` knots. Fly it to the original
    end, ``schedule.times[-1]``."""
    extra = n - schedule.times.shape[0]
    times = jnp.concatenate([schedule.times, schedule.times[-1] + 1.0 + jnp.arange(extra)])

    def pad(v):
        return v if v.ndim == 0 else jnp.concatenate([v, jnp.full(extra, v[-1])])

    return ja.controls.Schedule(times, jax.tree.map(pad, schedule.values))


#: The flat Earth of the rough-air comparisons.
FLAT = with_array_constants(ja.FlatEarth())


def constant_inputs(**values):
    """``ConstantInputs`` of float64 arrays, as ``trim`` returns its inputs (a weakly typed
    Python scalar would make another program): the trim flights below and the flights of
    the saturation test share programs."""
    inputs = jax.tree.map(lambda x: jnp.asarray(x, float), ja.SixDofInputs(**values))
    return ja.controls.ConstantInputs(inputs)


#: Save times of the flights that share those programs: the aerobatic's 17 over the tail
#: slide's 8 s, the F-16's 31 over its pull's 3 s. (``throw=False`` in all of them: each
#: then asserts success itself.)
AEROBATIC_SAMPLES = 17
F16_SAMPLES = 31


#: The earths of the two rough-air comparisons (this test's, the replay's below) by class:
#: the flights on one earth class are flown together (``rough_air_flights``).
ROUGH_AIR_EARTHS = {
    "FlatEarth()": (FLAT, FLAT),
    "WGS84": (
        with_array_constants(ja.WGS84(origin_latitude=0.7)),
        with_array_constants(ja.WGS84(origin_latitude=-0.4)),
    ),
}


@pytest.mark.slow
def test_sequential_equals_reference_in_varying_wind(rough_air_flights):
    """Same aircraft and inputs through shear, downburst, travelling gust and turbulence.

    The reference model uses no wind time derivative, so agreement to integration
    tolerance proves the sequential model's wind terms, including the air's rotation in
    the damping (DESIGN §8 rung 6). Measured at rtol = atol = 1e-10: 4e-10 m on the flat
    Earth; on WGS-84 up to 4e-7 m/s in velocity, where the C¹-only gust's kinks meet
    different step sequences in the two models; the bounds allow for that. (Flown in
    ``rough_air_flights`` with the replay's below: the manoeuvre on 201 knots, the same
    inputs, 41 save times; flat Earth, and WGS-84 at 0.7 rad latitude.)
    """
    a, b = rough_air_flights["varying_wind"]
    assert np.ptp(np.asarray(a.bank)) > 0.3 and np.ptp(np.asarray(a.wind_o), axis=0).max() > 5
    np.testing.assert_allclose(a.position_n, b.position_n, atol=2e-6)
    np.testing.assert_allclose(a.velocity_o, b.velocity_o, atol=2e-6)
    np.testing.assert_allclose(a.alpha, b.alpha, atol=1e-8)
    np.testing.assert_allclose(a.beta, b.beta, atol=1e-8)
    np.testing.assert_allclose(a.body_rates, b.body_rates, atol=1e-7)
    np.testing.assert_allclose(jnp.cos(a.euler - b.euler), 1.0, atol=1e-12)


@pytest.fixture(scope="module")
def autopilot_flights():
    """The autopilot's flights in still air, flown together: the loop (SixDofSequential and
    SixDofReference), the Half-Cuban Eight and the vertical roll (SixDofSequential). The
    manoeuvres padded to the same knots and saved at the same number of times, so the
    three sequential flights are one compiled program. name -> (trajectory, manoeuvre)."""
    seq = ja.SixDofSequential(AEROBATIC)
    ref = ja.SixDofReference(AEROBATIC)
    kw = dict(position_n=(0.0, 0.0, -1000.0), airspeed=90.0, alpha=0.04, throttle=1.0)
    flights = {
        "loop": (seq, ja.controls.loop()),
        "loop_reference": (ref, ja.controls.loop()),
        "half_cuban_eight": (seq, ja.controls.half_cuban_eight()),
        "vertical_roll": (seq, ja.controls.vertical_climb_with_roll()),
    }
    out = {}
    for name, (m, man) in flights.items():
        t1 = float(man.times[-1])  # the manoeuvre's own end, not the padding's
        ts = jnp.linspace(0.0, t1, AUTOPILOT_SAMPLES)
        ap = ja.controls.Autopilot(padded(man), m)
        tr = ja.simulate(m, m.initial_state(**kw), t1=t1, ts=ts, controls=ap, **TIGHT)
        out[name] = (tr, man)
    return out


@pytest.fixture(scope="module")
def autopilot_loops(autopilot_flights):
    return autopilot_flights["loop"][0], autopilot_flights["loop_reference"][0]


@pytest.mark.slow
def test_sequential_flies_the_loop_and_agrees_with_reference(autopilot_loops):
    """The point-mass loop flown by the autopilot: through γ = ±90° without singularity.

    Still air, so the reference's kinematic α, β are the aerodynamic ones and both see the
    same autopilot commands; agreement to 1e-5 m over a 300 m loop is integration error.
    """
    a, b = autopilot_loops
    assert a.success and b.success
    assert np.degrees(np.max(a.inclination)) > 89.5
    v = np.asarray(a.velocity_o)
    path = np.degrees(np.unwrap(np.arctan2(-v[:, 2], v[:, 0])))
    assert path[-1] > 330.0  # the loop closes (the autopilot lags the point mass slightly)
    np.testing.assert_allclose(a.position_n, b.position_n, atol=1e-5)
    np.testing.assert_allclose(a.airspeed, b.airspeed, atol=1e-7)
    # Still air: aerodynamic = kinematic.
    np.testing.assert_allclose(a.airspeed, np.linalg.norm(v, axis=1), rtol=1e-12)


@pytest.mark.slow
def test_galilean_shift_six_dof():
    """Steady horizontal wind on a flat Earth: the still-air flight shifted by V_W t.

    Still air as a Constant wind of zero: the same compiled flight as the windy one.
    """
    seq = ja.SixDofSequential(AEROBATIC)
    w = jnp.array([6.0, -9.0, 0.0])
    wind = ja.wind.Constant(velocity_n=w)
    calm = ja.wind.Constant(velocity_n=jnp.zeros(3))
    ts = jnp.linspace(0.0, 10.0, 11)
    kw = dict(position_n=(0.0, 0.0, -800.0), airspeed=80.0, alpha=0.05)
    still = ja.simulate(
        seq, seq.initial_state(**kw), t1=10.0, ts=ts, wind=calm, controls=MANOEUVRE, **TIGHT
    )
    windy = ja.simulate(
        seq,
        seq.initial_state(wind=wind, **kw),
        t1=10.0,
        ts=ts,
        wind=wind,
        controls=MANOEUVRE,
        **TIGHT,
    )
    np.testing.assert_allclose(windy.position_n, still.position_n + ts[:, None] * w, atol=1e-6)
    np.testing.assert_allclose(windy.alpha, still.alpha, atol=1e-10)


# --- F-16 ---------------------------------------------------------------------------------

TABLE_3_5_2 = np.array(
    [
        -75.23724,
        -0.8813491,
        -0.4759990,
        2.505734,
        0.3250820,
        2.145926,
        12.62679,
        0.9649671,
        0.5809759,
        342.4439,
        -266.7707,
        248.1241,
        -58.68999,
    ]
)


def f16_book_model(model_cls, xcg):
    aircraft = ja.aircraft.f16(xcg=xcg, listing_mass=True)
    return model_cls(
        aircraft,
        earth=ja.FlatEarth(gravity=32.17 * FT),
        atmosphere=ja.atmosphere.StevensLewisAtmosphere(),
    )


def test_f16_state_derivative_check_case():
    """Stevens & Lewis Table 3.5-2 with the library's SixDofReference and F-16 aircraft.

    Book setting: flat Earth, g = 32.17 ft/s², the book's atmosphere, the program's
    rounded mass (1/m = 1.57e-3 /slug). Translational and kinematic entries and the
    engine match to the printed digits (1e-6 relative). The moment equations agree to
    3e-4 only: the book program used inertia coefficients c1…c9 rounded to four digits
    where the library inverts the exact inertia tensor (the helper-level replica in
    test_f16.py, with the rounded c's, reproduces all 13 entries to 7 digits).
    """
    model = f16_book_model(ja.SixDofReference, 0.4)
    vt, a, b = 500.0 * FT, 0.5, -0.2
    v_b = vt * jnp.array([np.cos(a) * np.cos(b), np.sin(b), np.sin(a) * np.cos(b)])
    q = quat_from_euler(-1.0, 1.0, -1.0)
    y = ja.SixDofReferenceState(
        position=jnp.array([1000.0, 900.0, -10000.0]) * FT,
        velocity_b=v_b,
        q_o_b=q,
        body_rates=jnp.array([0.7, -0.8, 0.9]),
        engine=jnp.asarray(90.0),
    )
    u = ja.SixDofInputs(elevator=20 * DEG, aileron=-15 * DEG, rudder=-20 * DEG, throttle=0.9)
    dy = model.vector_field(0.0, y, ja.wind.Calm(), ja.controls.ConstantInputs(u))

    def air_angles(vb):
        speed = jnp.linalg.norm(vb)
        return jnp.stack([speed / FT, jnp.arctan2(vb[2], vb[0]), jnp.arcsin(vb[1] / speed)])

    _, d_air = jax.jvp(air_angles, (v_b,), (dy.velocity_b,))
    _, d_euler = jax.jvp(euler_from_quat, (q,), (dy.q_o_b,))
    got = np.concatenate(
        [
            d_air,
            d_euler[::-1],
            dy.body_rates,
            dy.position[:2] / FT,
            [-dy.position[2] / FT],
            [dy.engine],
        ]
    )
    rel = np.abs(got - TABLE_3_5_2) / np.abs(TABLE_3_5_2)
    rotational = [6, 7, 8]
    others = [i for i in range(13) if i not in rotational]
    assert np.all(rel[others] < 1e-6), rel
    assert np.all(rel[rotational] < 3e-4), rel


@pytest.mark.slow
def test_f16_trim_502_fps_and_it_stays_put():
    """Trim at VT = 502 ft/s, h = 0, xcg = 0.35: α = 0.03691 rad, throttle 0.1385,
    elevator −0.7588° (book, printed precision); then 30 s of flight stay in trim."""
    model = f16_book_model(ja.SixDofReference, 0.35)
    r = ja.trim(model, airspeed=502.0 * FT, altitude=0.0)
    assert bool(r.success)
    np.testing.assert_allclose(r.alpha, 0.03691, atol=5e-6)
    np.testing.assert_allclose(r.inputs.throttle, 0.1385, atol=5e-5)
    np.testing.assert_allclose(np.degrees(r.inputs.elevator), -0.7588, atol=5e-5)
    tr = ja.simulate(
        model, r.state, t1=30.0, ts=jnp.linspace(0.0, 30.0, 7), controls=r.inputs, **TIGHT
    )
    np.testing.assert_allclose(tr.altitude, 0.0, atol=1e-3)
    np.testing.assert_allclose(tr.airspeed, 502.0 * FT, atol=1e-5)
    np.testing.assert_allclose(tr.alpha, r.alpha, atol=1e-7)


@pytest.mark.slow
@pytest.mark.parametrize(
    "aircraft, speeds",
    [(AEROBATIC, (45.0, 70.0, 88.0)), (ja.aircraft.f16(), (150.0, 250.0))],
    ids=["aerobatic", "f16"],
)
def test_trims_hold_for_30_seconds(aircraft, speeds):
    """Level trims at several speeds (US76, flat Earth) hold: 30 s drift below 1e-3 m."""
    model = ja.SixDofSequential(aircraft)
    n = AEROBATIC_SAMPLES if aircraft is AEROBATIC else F16_SAMPLES
    for v in speeds:
        r = ja.trim(model, airspeed=v, altitude=1000.0)
        tr = ja.simulate(
            model,
            r.state,
            t1=30.0,
            ts=jnp.linspace(0.0, 30.0, n),
            controls=r.inputs,
            throw=False,
            **TIGHT,
        )
        assert tr.success
        np.testing.assert_allclose(tr.altitude, 1000.0, atol=1e-3)
        np.testing.assert_allclose(tr.airspeed, v, atol=1e-5)


@pytest.mark.slow
def test_turning_and_climbing_trims():
    """A level turn is an exact equilibrium: 10 s at 0.1 rad/s turn the course by 1 rad with
    constant bank. A steady climb is one only to first order (density falls with altitude),
    so there the trim residual must vanish and the initial climb rate equal V sin γ."""
    model = ja.SixDofSequential(AEROBATIC)
    r = ja.trim(model, airspeed=70.0, altitude=1000.0, turn_rate=0.1)
    ts = jnp.linspace(0.0, 10.0, AEROBATIC_SAMPLES)
    tr = ja.simulate(model, r.state, t1=10.0, ts=ts, controls=r.inputs, throw=False, **TIGHT)
    assert tr.success
    np.testing.assert_allclose(tr.course[-1], 1.0, atol=1e-6)
    np.testing.assert_allclose(tr.bank, r.bank, atol=1e-7)
    np.testing.assert_allclose(r.bank, np.arctan(70.0 * 0.1 / 9.80665), rtol=0.02)
    climb = ja.trim(model, airspeed=70.0, altitude=1000.0, inclination=0.03)
    np.testing.assert_allclose(climb.residual, 0.0, atol=1e-9)
    d = model.vector_field(
        0.0, climb.state, ja.wind.Calm(), ja.controls.ConstantInputs(climb.inputs)
    )
    np.testing.assert_allclose(-d.position[2], 70.0 * np.sin(0.03), rtol=1e-9)
    # A turn beyond the available thrust has no trim, and says so.
    with pytest.raises(ValueError, match="no steady flight"):
        ja.trim(model, airspeed=80.0, altitude=1000.0, inclination=0.05, turn_rate=0.2)


@pytest.mark.slow
def test_saturation_table_range_flag_and_sideslip_singularity():
    """Commands beyond the limits are saturated; α beyond the F-16 tables is flagged;
    the sequential model stops with an event (not NaN) as β approaches 90°. (Next to the
    trim flights, whose programs its F-16 pull and tail slide share.)"""
    f16 = ja.aircraft.f16()
    seq = ja.SixDofSequential(f16)
    y0 = seq.initial_state(position_n=(0.0, 0.0, -3000.0), airspeed=150.0, alpha=0.05, throttle=0.5)
    hard = constant_inputs(elevator=-1.0, throttle=0.5)  # −57° commanded
    ts = jnp.linspace(0.0, 3.0, F16_SAMPLES)
    tr = ja.simulate(seq, y0, t1=3.0, ts=ts, controls=hard, throw=False)
    np.testing.assert_allclose(tr.inputs.elevator, -25.0 * DEG)
    beyond = np.asarray(tr.alpha) > 45.0 * DEG
    assert beyond.any(), "the pull should take α past the 45° table edge"
    in_range = np.asarray(tr.aero_in_range)
    assert not in_range[beyond].any() and in_range[:5].all()
    # A tail slide: straight up at 40 m/s with the engine idle, V_A -> 0. The sequential
    # model stops with an event (not NaN) where the reference model flies on.
    aero_seq = ja.SixDofSequential(AEROBATIC)
    up = dict(position_n=(0.0, 0.0, -1000.0), airspeed=40.0, inclination=np.pi / 2)
    idle = constant_inputs()
    ts = jnp.linspace(0.0, 8.0, AEROBATIC_SAMPLES)
    tr2 = ja.simulate(
        aero_seq, aero_seq.initial_state(**up), t1=8.0, ts=ts, controls=idle, throw=False
    )
    assert tr2.result == diffrax.RESULTS.event_occurred
    assert not bool(tr2.success)
    assert np.isfinite(np.asarray(tr2.airspeed[:4])).all()
    with pytest.raises(Exception, match="singularity"):
        ja.simulate(aero_seq, aero_seq.initial_state(**up), t1=8.0, controls=idle)
    ref = ja.SixDofReference(AEROBATIC)
    tr3 = ja.simulate(ref, ref.initial_state(**up), t1=8.0, ts=ts, controls=idle)
    assert tr3.success and float(tr3.airspeed.min()) < 5.0
    # Sideslip past max_sideslip: also an event.
    narrow = ja.SixDofSequential(AEROBATIC, max_sideslip=0.3)
    kick = ja.controls.ConstantInputs(ja.SixDofInputs(rudder=-0.5, throttle=0.5))
    y_kick = narrow.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=60.0, beta=0.2)
    tr4 = ja.simulate(
        narrow, y_kick, t1=5.0, ts=jnp.linspace(0.0, 5.0, 11), controls=kick, throw=False
    )
    assert tr4.result == diffrax.RESULTS.event_occurred


def test_trim_below_stall_speed_fails_clearly():
    with pytest.raises(ValueError, match="stall speed"):
        ja.trim(ja.SixDofSequential(AEROBATIC), airspeed=25.0, altitude=1000.0)
    r = ja.trim(ja.SixDofSequential(AEROBATIC), airspeed=25.0, altitude=1000.0, throw=False)
    assert not bool(r.success)


def test_point_mass_trim_matches_six_dof_lift_balance():
    """Point-mass trim: lift + thrust balance weight; its α is close to the 6-DoF trim α
    (which also balances pitching moment, so the elevator's lift makes them differ a little)."""
    pm = ja.trim(ja.PointMassQuaternion(AEROBATIC), airspeed=70.0, altitude=1000.0)
    six = ja.trim(ja.SixDofSequential(AEROBATIC), airspeed=70.0, altitude=1000.0)
    np.testing.assert_allclose(pm.alpha, six.alpha, rtol=0.05)
    np.testing.assert_allclose(pm.residual, 0.0, atol=1e-9)


# --- NESC 4–6 -----------------------------------------------------------------------------

NESC = {
    4: (
        "Atmos_04_DroppedSphereRoundNonRotation",
        lambda: ja.spherical_earth(20902255.199 * FT, 1.407644311e16 * FT**3),
    ),
    5: (
        "Atmos_05_DroppedSphereRoundRotation",
        lambda: ja.spherical_earth(
            20902255.199 * FT, 1.407644311e16 * FT**3, rotation_rate=7.292115e-5
        ),
    ),
    6: ("Atmos_06_DroppedSphereEllipsoidalNoWind", lambda: ja.WGS84()),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", [4, 5, 6])
def test_nesc_dropped_sphere_from_rest(shared_dir, case):
    """The NESC sphere dropped from rest (V_A = 0) with SixDofReference, matching earths.

    Bounds as for cases 7/8 (0.05 ft, 0.005 ft/s) against the closest reference simulation.
    """
    if shared_dir is None or not (shared_dir / "nesc").is_dir():
        pytest.skip("../shared/nesc not present (fresh clone); cases 7/8 check published values")
    sphere = ja.aircraft.Sphere(
        mass=14.5939029,
        reference_area=0.1963495 * FT**2,
        drag_coefficient=0.1,
        inertia=3.6 * 1.35581795 * np.eye(3),
    )
    sphere = ja.aircraft.Aircraft(
        mass=sphere.mass,
        reference_area=sphere.reference_area,
        aero=sphere.aero,
        inertia=sphere.inertia,
        span=0.5 * FT,
        chord=0.5 * FT,
    )
    folder, make_earth = NESC[case]
    # The earths' constants as arrays: one compiled flight for the three cases.
    model = ja.SixDofReference(sphere, earth=with_array_constants(make_earth()))
    y0 = model.initial_state(
        latitude=0.0, longitude=0.0, altitude=30000.0 * FT, velocity_o=jnp.zeros(3)
    )
    tr = ja.simulate(model, y0, t1=30.0, ts=jnp.linspace(0.0, 30.0, 301), rtol=1e-12, atol=1e-12)
    alt = np.asarray(tr.altitude) / FT
    vel = np.asarray(tr.velocity_o) / FT
    best = None
    for path in sorted((shared_dir / "nesc" / folder).glob("*.csv")):
        with open(path) as f:
            rows = list(csv.DictReader(f))
        ref_alt = np.array([float(r["altitudeMsl_ft"]) for r in rows])
        ref_vel = np.array([[float(r[f"feVelocity_ft_s_{c}"]) for c in "XYZ"] for r in rows])
        n = min(len(rows), len(alt))
        err = (np.abs(alt[:n] - ref_alt[:n]).max(), np.abs(vel[:n] - ref_vel[:n]).max())
        best = err if best is None or err[0] < best[0] else best
    assert best[0] <= 0.05 and best[1] <= 0.005, best


# --- substitute attitude dynamics ------------------------------------------------------------


@pytest.mark.slow
def test_substitute_attitude_tends_to_point_mass():
    """First-order α, β, roll-rate lags: the trajectory converges to the point mass's as
    τ → 0, at first order in τ (the error ratio for τ = 0.1 vs 0.025 s is about 4)."""
    controls = ja.controls.Schedule(
        [0.0, 1.0, 3.0, 4.0, 6.0],
        ja.PointMassInputs(
            alpha=[0.05, 0.12, 0.12, 0.06, 0.06], roll_rate=[0.0, 0.5, 0.0, -0.5, 0.0], throttle=0.8
        ),
    )
    kw = dict(position_n=(0.0, 0.0, -800.0), airspeed=80.0)
    ts = jnp.linspace(0.0, 6.0, 7)
    pm = ja.PointMassQuaternion(AEROBATIC)
    ref = ja.simulate(pm, pm.initial_state(**kw), t1=6.0, ts=ts, controls=controls, **TIGHT)
    errors = []
    for tau in (0.1, 0.025):
        sub = ja.PointMassSubstitute(AEROBATIC, time_constants=(tau, tau, tau))
        tr = ja.simulate(
            sub,
            sub.initial_state(alpha=0.05, **kw),
            t1=6.0,
            ts=ts,
            controls=controls,
            rtol=1e-9,
            atol=1e-9,
        )
        errors.append(float(jnp.abs(tr.position_n - ref.position_n).max()))
    assert errors[1] < errors[0]
    np.testing.assert_allclose(errors[0] / errors[1], 4.0, rtol=0.3)
    sub2 = ja.PointMassSubstitute(AEROBATIC, order=2, natural_frequencies=40.0, damping_ratios=0.8)
    tr2 = ja.simulate(
        sub2,
        sub2.initial_state(alpha=0.05, **kw),
        t1=6.0,
        ts=ts,
        controls=controls,
        rtol=1e-9,
        atol=1e-9,
    )
    assert float(jnp.abs(tr2.position_n - ref.position_n).max()) < errors[0]


# --- transformations and bad input -------------------------------------------------------------


@pytest.mark.slow
def test_vmap_over_aircraft_and_winds_and_grad_wrt_coefficients():
    """vmap over aircraft parameters and over winds; grad w.r.t. aerodynamic coefficients.

    Fixed steps (dt = 0.01 s) so AD and differences see the same discrete map; central
    differences with steps of 1e-5 agree to ~1e-6 relative.
    """
    seq = ja.SixDofSequential(AEROBATIC)
    y0 = seq.initial_state(position_n=(0.0, 0.0, -800.0), airspeed=80.0, alpha=0.05)
    fixed = dict(stepsize_controller=diffrax.ConstantStepSize(), dt0=0.01, max_steps=600)

    def final_altitude(coeffs, wind_east=0.0):
        aero = AEROBATIC.aero
        aero = jax.tree_util.tree_map(lambda x: x, aero)
        import equinox as eqx

        aero = eqx.tree_at(lambda a: (a.Cm_alpha, a.Cm_q, a.CL_alpha), aero, tuple(coeffs))
        model = ja.SixDofSequential(eqx.tree_at(lambda a: a.aero, AEROBATIC, aero))
        wind = ja.wind.Constant(velocity_n=jnp.stack([0.0, wind_east, 0.0]))
        tr = ja.simulate(model, y0, t1=5.0, wind=wind, controls=MANOEUVRE, **fixed)
        return tr.altitude[-1]

    c0 = jnp.array([-0.5, -12.4, 4.52])
    calm = jnp.asarray(0.0)
    grad = jax.jit(jax.grad(final_altitude))(c0, calm)
    f = jax.jit(final_altitude)  # one compiled flight for every call below
    for j in range(3):
        e = jnp.zeros(3).at[j].set(1e-5)
        fd = (f(c0 + e, calm) - f(c0 - e, calm)) / 2e-5
        np.testing.assert_allclose(grad[j], fd, rtol=1e-5)
    # One vmap over aircraft and winds together: four aircraft in calm air, then the
    # first aircraft in four winds, each lane against its own flight.
    batch = c0 * (1.0 + 0.05 * jnp.arange(4)[:, None])
    coeffs = jnp.concatenate([batch, jnp.tile(c0, (4, 1))])
    winds = jnp.concatenate([jnp.zeros(4), jnp.linspace(-5.0, 5.0, 4)])
    out = jax.jit(jax.vmap(final_altitude))(coeffs, winds)
    np.testing.assert_allclose(
        out, [f(c, w) for c, w in zip(coeffs, winds, strict=True)], rtol=1e-12
    )


def test_inertia_must_be_symmetric_positive_definite():
    kw = dict(mass=1.0, reference_area=1.0, aero=ja.aircraft.LinearAero(), span=1.0, chord=1.0)
    with pytest.raises(ValueError, match="symmetric"):
        ja.aircraft.Aircraft(inertia=[[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], **kw)
    with pytest.raises(ValueError, match="positive definite"):
        ja.aircraft.Aircraft(inertia=np.diag([1.0, -1.0, 1.0]), **kw)
    with pytest.raises(ValueError, match="inertia"):
        ja.SixDofSequential(
            ja.aircraft.aerobatic().__class__(
                mass=1.0, reference_area=1.0, aero=ja.aircraft.LinearAero()
            )
        )


@pytest.fixture(scope="module")
def cuban_inputs(autopilot_flights):
    """The inputs the autopilot applies flying the Half-Cuban Eight in still air."""
    tr, man = autopilot_flights["half_cuban_eight"]
    assert man.times.shape[0] == MANOEUVRE_KNOTS  # not padded
    ts = jnp.linspace(0.0, float(man.times[-1]), AUTOPILOT_SAMPLES)
    # The replay schedule on every other save time: 201 knots, as MANOEUVRE_201.
    inputs = jax.tree.map(lambda v: v[::2], tr.inputs)
    return tr, ja.controls.Schedule(ts[::2], inputs)


@pytest.fixture(scope="module", params=list(ROUGH_AIR_EARTHS))
def rough_air_flights(request, cuban_inputs):
    """The two rough-air comparisons on one earth class, flown together: their four
    flights are two compiled programs (SixDofSequential, SixDofReference; the same
    schedule knots and save times, the earth's constants arrays). name -> (sequential
    trajectory, reference trajectory)."""
    _, schedule = cuban_inputs
    earth_varying, earth_replay = ROUGH_AIR_EARTHS[request.param]
    cases = {
        # test_sequential_equals_reference_in_varying_wind
        "varying_wind": (
            earth_varying,
            rough_air(),
            MANOEUVRE_201,
            dict(
                position_n=(0.0, 0.0, -800.0),
                airspeed=80.0,
                course=0.3,
                alpha=0.05,
                body_rates=(0.1, 0.05, 0.0),
            ),
        ),
        # test_sequential_equals_reference_aerobatic_manoeuvre_in_rough_air
        "replay": (
            earth_replay,
            rough_air(3),
            schedule,
            dict(position_n=(0.0, 0.0, -1000.0), airspeed=90.0, alpha=0.04, throttle=1.0),
        ),
    }
    out = {}
    for name, (earth, wind, controls, kw) in cases.items():
        t1 = float(controls.times[-1])
        ts = jnp.linspace(0.0, t1, 41)
        pair = []
        for cls in (ja.SixDofSequential, ja.SixDofReference):
            m = cls(AEROBATIC, earth=earth)
            y0 = m.initial_state(wind=wind, **kw)
            pair.append(ja.simulate(m, y0, t1=t1, ts=ts, wind=wind, controls=controls, **TIGHT))
        out[name] = tuple(pair)
    return out


@pytest.mark.slow
def test_autopilot_flies_point_mass_manoeuvres(cuban_inputs, autopilot_flights):
    """The point-mass Half-Cuban Eight and vertical roll flown by SixDofSequential + Autopilot.

    The autopilot lags the point mass (attitude dynamics), so the bounds are those of a
    recognisable manoeuvre: course reversed within 10°, upright within 10°, level within
    5°; the vertical roll turns more than 300° with the path within 10° of vertical.
    """
    tr, _ = cuban_inputs
    assert tr.success
    assert abs(np.degrees(np.cos(tr.course[-1])) + np.degrees(1.0)) < np.degrees(1 - np.cos(0.18))
    assert abs(np.degrees(tr.bank[-1])) < 10.0 and abs(np.degrees(tr.inclination[-1])) < 5.0
    vr, man = autopilot_flights["vertical_roll"]
    assert vr.success
    ts = jnp.linspace(0.0, float(man.times[-1]), AUTOPILOT_SAMPLES)
    rolling = (ts > man.times[4]) & (ts < man.times[7])
    bank = np.degrees(np.unwrap(np.asarray(vr.bank)[np.asarray(rolling)]))
    assert np.ptp(bank) > 300.0
    assert np.degrees(np.asarray(vr.inclination)[np.asarray(rolling)]).min() > 80.0


@pytest.mark.slow
def test_sequential_equals_reference_aerobatic_manoeuvre_in_rough_air(rough_air_flights):
    """The Half-Cuban Eight's control inputs replayed open loop through downburst, travelling
    gust and turbulence: both models fly through γ = ±90° and inverted flight and agree to
    integration tolerance (bounds as in the test above, for the gust's kinks). Flown in
    ``rough_air_flights``: flat Earth, and WGS-84 at −0.4 rad latitude."""
    a, b = rough_air_flights["replay"]
    assert np.degrees(np.max(np.abs(np.asarray(a.inclination)))) > 60.0
    assert np.min(np.cos(np.asarray(a.bank))) < -0.9  # inverted on the way
    np.testing.assert_allclose(a.position_n, b.position_n, atol=2e-5)
    np.testing.assert_allclose(a.airspeed, b.airspeed, atol=2e-6)
    np.testing.assert_allclose(a.alpha, b.alpha, atol=1e-7)


def test_cg_offset_transfers_moments_like_the_book():
    """Moving the c.g. through Aircraft.cg equals the F-16 book's own xcg transfer
    (Cm += CZ (xcgr − xcg), Cn −= CY (xcgr − xcg) c̄/b): an independent formula."""
    import equinox as eqx

    book = ja.aircraft.f16(xcg=0.40)
    ref_aero = ja.aircraft.f16(xcg=0.35)
    shifted = eqx.tree_at(lambda a: a.cg, ref_aero, jnp.array([-0.05 * ref_aero.chord, 0.0, 0.0]))
    state = dict(
        position_n=(0.0, 0.0, -3000.0),
        airspeed=180.0,
        alpha=0.2,
        beta=0.1,
        body_rates=(0.3, -0.2, 0.1),
        throttle=0.6,
    )
    u = ja.controls.ConstantInputs(
        ja.SixDofInputs(elevator=-0.05, aileron=0.1, rudder=-0.05, throttle=0.6)
    )
    rates = []
    for aircraft in (book, shifted):
        model = ja.SixDofSequential(aircraft)
        rates.append(model.vector_field(0.0, model.initial_state(**state), ja.wind.Calm(), u))
    np.testing.assert_allclose(rates[0].body_rates, rates[1].body_rates, rtol=1e-12, atol=1e-12)
    assert np.abs(np.asarray(rates[0].body_rates)).max() > 0.1


def test_tabulated_aero_reproduces_sampled_linear_model():
    """TabulatedAero on tables sampled from a LinearAero equals it inside the tables and is
    clamped and flagged outside. (No CL_q/CL_de here: the tabulated drag depends on α only,
    the linear polar on the total C_L.)"""
    lin = ja.aircraft.LinearAero(
        CL_alpha=4.5,
        CD0=0.03,
        CD_k=0.07,
        Cm0=0.02,
        Cm_alpha=-0.6,
        Cm_q=-10.0,
        Cm_de=-1.2,
        Cl_p=-0.45,
        Cn_beta=0.07,
    )
    alpha = jnp.linspace(-0.2, 0.3, 26)
    cl = 4.5 * alpha
    tab = ja.aircraft.TabulatedAero(
        alpha=alpha, CL=cl, CD=0.03 + 0.07 * cl**2, Cm=0.02 - 0.6 * alpha, linear=lin
    )
    for a in (alpha[3], 0.123, -0.05):
        air = ja.aircraft.AeroInput(
            *(jnp.asarray(x) for x in (a, 0.05, 60.0, 0.2, 0.3, 0.2, -0.1, 0.05, 0.02, 0.01, 500.0))
        )
        np.testing.assert_allclose(
            # The C¹ cubic reproduces the linear lift and moment and the quadratic drag
            # (measured exact to round-off), so the tolerance is round-off.
            tab.body_coefficients(air, 8.0, 1.3),
            lin.body_coefficients(air, 8.0, 1.3),
            atol=1e-12,
        )
        assert bool(tab.in_range(air))
    out = air._replace(alpha=jnp.asarray(0.5))
    assert not bool(tab.in_range(out))
    np.testing.assert_allclose(tab.wind_axis_coefficients(0.5, 0.0, 0.2)[2], cl[-1])
    with pytest.raises(ValueError, match="one value per alpha"):
        ja.aircraft.TabulatedAero(alpha=alpha, CL=cl[:5], CD=cl, Cm=cl)


def test_f16_engine_thrust_tables_are_differentiable_leaves():
    """The F-16's thrust tables are pytree leaves of its engine: gradients reach them."""
    import equinox as eqx

    f16 = ja.aircraft.f16()

    def thrust(scale):
        tables = f16.propulsion.tables
        engine = eqx.tree_at(
            lambda e: e.tables.thrust_mil, f16.propulsion, scale * jnp.asarray(tables.thrust_mil)
        )
        return engine.thrust(0.5, 150.0, 1.0, mach=0.45, altitude=3000.0, state=40.0)

    g = jax.grad(thrust)(1.0)
    # At 40 % power thrust is idle + (mil − idle)·0.8, so d thrust/d scale = 0.8·T_mil > 0.
    assert float(g) > 1000.0


@pytest.mark.slow
def test_custom_adaptive_controller_with_jump_times_needs_no_dt0():
    seq = ja.SixDofSequential(AEROBATIC)
    y0 = seq.initial_state(position_n=(0.0, 0.0, -800.0), airspeed=80.0, alpha=0.05)
    controller = diffrax.PIDController(rtol=1e-6, atol=1e-6, jump_ts=MANOEUVRE.times)
    tr = ja.simulate(seq, y0, t1=2.0, controls=MANOEUVRE, stepsize_controller=controller)
    assert tr.success
