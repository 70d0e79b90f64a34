"""What is refused or warned about, and how: one line naming the argument and the fix.

A reader can scan this file as the list; each check is cheap (no flight is compiled).
"""

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja


def test_state_of_another_model_is_refused_by_name():
    """A point-mass state handed to a 6-DoF model (and back) is a one-line ValueError
    naming both, not an AttributeError from deep inside the model."""
    six = ja.SixDofSequential(ja.aircraft.aerobatic())
    point = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    y_point = point.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=60.0)
    with pytest.raises(ValueError, match=r"y0 is a PointMassState, which SixDofSequential cannot"):
        ja.simulate(six, y_point, t1=1.0)
    y_six = six.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=60.0)
    ref = ja.SixDofReference(ja.aircraft.aerobatic())
    with pytest.raises(ValueError, match=r"y0 is a SixDofState, which SixDofReference cannot"):
        ja.simulate(ref, y_six, t1=1.0)


def test_start_below_sea_level_warns_with_the_sign_convention():
    """``position_n=(0, 0, 1000)`` (down = +1000 m, the usual slip) warns, naming the sign
    convention; 1 000 m up and sea level (NASA's check cases start there) do not."""
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
    with pytest.warns(
        UserWarning, match=r"1000 m below sea level.*position_n=\(0, 0, -1000\)"
    ) as w:
        model.initial_state(position_n=(0.0, 0.0, 1000.0), airspeed=60.0)
    assert w[0].filename == __file__  # attributed to the caller's line
    wgs = ja.SixDofSequential(ja.aircraft.aerobatic(), earth=ja.WGS84(origin_latitude=0.5))
    with pytest.warns(UserWarning, match=r"below sea level"):
        wgs.initial_state(altitude=-5.0, airspeed=60.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=60.0)
        model.initial_state(position_n=jnp.zeros(3), airspeed=60.0)


# --------------------------------------------------------------------------------------
# simulate: the state, the save times, the tolerances (refused before anything compiles)

AIRCRAFT = ja.aircraft.aerobatic()
POINT = ja.PointMassQuaternion(AIRCRAFT)
Y0 = POINT.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=60.0)


@pytest.mark.runtime_errors
def test_nan_in_the_state_is_refused_by_name():
    """A NaN quaternion (``|NaN − 1| > tol`` is False) or position used to fly until
    "increase max_steps"; now a one-line ValueError names the field."""
    bad_q = eqx.tree_at(lambda s: s.q_o_abar, Y0, jnp.full(4, jnp.nan))
    with pytest.raises(ValueError, match=r"y0\.q_o_abar holds NaN or inf.*initial_state"):
        ja.simulate(POINT, bad_q, t1=1.0)
    bad_r = eqx.tree_at(lambda s: s.position, Y0, jnp.array([0.0, jnp.nan, -1000.0]))
    with pytest.raises(ValueError, match=r"y0\.position holds NaN or inf"):
        ja.simulate(POINT, bad_r, t1=1.0)
    # The models' own runtime check fails on NaN too (it compared |q| − 1 > tol).
    with pytest.raises(Exception, match="unit quaternion"):
        eqx.filter_jit(POINT.check_state)(bad_q)


@pytest.mark.parametrize(
    "ts, match",
    [
        ([0.0, jnp.nan, 1.0], r"ts must be finite"),  # gave success=True, inf at t1
        ([0.0, 2.0], r"ts must lie within \[t0, t1\] = \[0, 1\] s"),
        ([-1.0, 1.0], r"ts must lie within \[t0, t1\]"),
        ([0.0, 0.8, 0.5, 1.0], r"ts must be sorted.*np\.sort"),
    ],
)
def test_bad_save_times_are_refused_at_trace_time(ts, match):
    """Not after compilation in diffrax's words: one line naming ts and the fix."""
    with pytest.raises(ValueError, match=match):
        ja.simulate(POINT, Y0, t1=1.0, ts=jnp.asarray(ts))


def test_bad_tolerances_and_times_are_refused():
    with pytest.raises(ValueError, match=r"rtol must be finite with rtol >= 0"):
        ja.simulate(POINT, Y0, t1=1.0, rtol=-1.0)
    with pytest.raises(ValueError, match=r"atol must be finite with atol > 0"):
        ja.simulate(POINT, Y0, t1=1.0, atol=0.0)
    with pytest.raises(ValueError, match=r"t1 must be a finite time"):
        ja.simulate(POINT, Y0, t1=jnp.inf)


# --------------------------------------------------------------------------------------
# The flight domain: the start is refused outside it


def test_start_outside_the_flight_domain_is_refused():
    """150 km (US76 is defined to 86 km; above, the density is NaN) and underground used
    to fly with success=True; the refusal names ground_altitude / altitude_range."""
    with pytest.raises(ValueError, match=r"outside US76\.altitude_range \(-5000 to 86000 m\)"):
        ja.simulate(POINT, POINT.initial_state(altitude=150e3, airspeed=60.0), t1=1.0)
    with pytest.warns(UserWarning, match="below sea level"):
        low = POINT.initial_state(altitude=-100.0, airspeed=60.0)
    with pytest.raises(ValueError, match=r"below ground_altitude \(0 m\).*lower ground_altitude"):
        ja.simulate(POINT, low, t1=1.0)
    # An airfield below sea level: pass its altitude. (Refused still: the start is below it.)
    with pytest.raises(ValueError, match=r"below ground_altitude \(-50 m\)"):
        ja.simulate(POINT, low, t1=1.0, ground_altitude=-50.0)
    with pytest.raises(ValueError, match=r"ground_altitude must be a finite altitude"):
        ja.simulate(POINT, Y0, t1=1.0, ground_altitude=jnp.nan)


def test_latitude_outside_pm_90_degrees_is_refused():
    """Latitude 91°, or 47 (degrees passed as radians), used to be accepted."""
    with pytest.raises(ValueError, match=r"latitude \(rad\) must be within ±π/2.*deg2rad\(47\)"):
        POINT.initial_state(altitude=1000.0, latitude=47.0, airspeed=60.0)
    with pytest.raises(ValueError, match=r"latitude \(rad\) must be within ±π/2.*91°"):
        POINT.initial_state(altitude=1000.0, latitude=jnp.deg2rad(91.0), airspeed=60.0)
    with pytest.raises(ValueError, match=r"WGS84: origin_latitude \(rad\) must be within"):
        ja.WGS84(origin_latitude=jnp.deg2rad(91.0))
    with pytest.raises(ValueError, match=r"FlatEarth: origin_longitude \(rad\) must be within"):
        ja.FlatEarth(origin_longitude=200.0)


# --------------------------------------------------------------------------------------
# The flight domain: leaving it ends the flight with a named termination


@pytest.fixture(scope="module")
def glide():
    """A dive from 100 m (it used to glide on to −625 m with success=True)."""
    y0 = POINT.initial_state(altitude=100.0, airspeed=60.0, inclination=-0.5)
    tr = ja.simulate(POINT, y0, t1=10.0, ts=jnp.linspace(0.0, 10.0, 11), throw=False)
    return y0, tr


@pytest.mark.slow
def test_ground_contact_ends_the_flight_with_its_own_code(glide):
    import diffrax

    y0, tr = glide
    assert int(tr.termination) == 1 and tr.termination_name == "ground_contact"
    assert not bool(tr.success) and tr.result == diffrax.RESULTS.event_occurred
    t_end = float(tr.t_end)
    assert 2.0 < t_end < 3.0
    ts = np.asarray(tr.ts)
    assert np.all(np.isfinite(ts[ts < t_end])) and np.all(np.isinf(ts[3:]))
    # The root finder's time is the contact: the same flight with the ground out of the
    # way (same compiled code) is at ground level then, to the 1 mm round-off margin.
    again = ja.simulate(
        POINT, y0, t1=t_end, ts=jnp.linspace(0.0, t_end, 11), throw=False, ground_altitude=-1e4
    )
    assert bool(again.success)
    np.testing.assert_allclose(float(again.altitude[-1]), 0.0, atol=2e-3)


def test_ground_contact_inside_shard_map(glide):
    """The event's root find traces inside ``jax.shard_map`` (one solver loop per device,
    as the throughput benchmarks fly; with Newton's method it failed equinox's
    closure-conversion check) and ends the flight at the same time as without it."""
    from jax.sharding import Mesh, PartitionSpec

    y0, tr = glide
    mesh = Mesh(np.array(jax.devices()[:1]), ("batch",))

    def fly(y):
        out = ja.simulate(POINT, y, t1=10.0, throw=False)
        return out.t_end, out.termination

    batched = jax.tree.map(lambda a: jnp.stack([a, a]), y0)
    spec = PartitionSpec("batch")
    t_end, code = jax.jit(
        jax.shard_map(jax.vmap(fly), mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)
    )(batched)
    assert list(np.asarray(code)) == [1, 1]  # ground_contact
    # Both locate the sign change of the same margin to 1.5e-8 s.
    np.testing.assert_allclose(np.asarray(t_end), float(tr.t_end), rtol=0, atol=1e-7)


def test_ground_contact_with_throw_names_cause_and_time(glide):
    y0, _ = glide
    with pytest.raises(RuntimeError, match=r"reached the ground .* at t = 2\.48\d* s.*throw=False"):
        ja.simulate(POINT, y0, t1=10.0, ts=jnp.linspace(0.0, 10.0, 11))


def test_ground_contact_is_a_named_failure_code_of_a_sweep(glide):
    """A sweep stores 101 (after diffrax's codes), named in its codes JSON; a failure."""
    import json

    from jaxaero._sweep import result_code, result_name
    from jaxaero._sweep._result_codes import codes_json

    _, tr = glide
    assert int(result_code(tr)) == 101 and result_name(101) == "ground_contact"
    codes = json.loads(codes_json())
    assert codes["101"] == "ground_contact" and codes["102"] == "left_atmosphere"
    assert codes["103"] == "singularity" and codes["0"] == "successful"
    assert int(result_code(tr.result)) == 11  # diffrax's own event_occurred, as before
    # A sweep's summary counts and names them as failures, never as successes.
    import xarray as xr

    ds = xr.Dataset(
        {
            "result": ("sample", np.array([0, 101, 102, 103], np.int32)),
            "x": ("sample", np.array([1.0, np.nan, np.nan, np.nan]), {"units": "m"}),
        },
        coords={"sample": np.arange(4)},
        attrs={"outcomes": '["x"]', "parameters": "[]"},
    )
    result = ja.SweepResult(ds)
    assert list(result.success) == [True, False, False, False]
    assert result.failures() == {"ground_contact": 1, "left_atmosphere": 1, "singularity": 1}
    assert "failed with ground_contact: 1" in result.summary()


@pytest.mark.slow
def test_batched_flights_are_flagged_per_element():
    """Under vmap with throw=False: a start underground or above the atmosphere is flagged
    at t0 (not refused: the values are traced), a flight leaving the atmosphere ends with
    its own code; a climb from exactly ground level does not trigger."""
    heights = jnp.array([0.0, -50.0, 90e3, 85.9e3])
    climbs = jnp.array([0.3, 0.3, 0.3, 1.5])

    def fly(h, gamma):
        y0 = POINT.initial_state(altitude=h, airspeed=300.0, inclination=gamma)
        return ja.simulate(POINT, y0, t1=1.0, throw=False)

    tr = jax.vmap(fly)(heights, climbs)
    names = ["none", "ground_contact", "left_atmosphere", "left_atmosphere"]
    assert list(tr.termination_name) == names
    assert list(np.asarray(tr.success)) == [True, False, False, False]
    assert np.isinf(np.asarray(tr.ts)[1:, 1]).all() and float(tr.t_end[1]) == 0.0
    assert 0.0 < float(tr.t_end[3]) < 1.0


# --------------------------------------------------------------------------------------
# Physical parameters reached past Aircraft(...)


@pytest.mark.runtime_errors
def test_non_physical_aircraft_through_tree_at_or_vmap_is_refused():
    """A negative mass set with eqx.tree_at used to fly until "increase max_steps"; under
    vmap with throw=False it flew (success False for that element only, no reason)."""
    negative = eqx.tree_at(lambda a: a.mass, AIRCRAFT, jnp.asarray(-1.0))
    with pytest.raises(ValueError, match=r"Aircraft: mass \(kg\) must be finite and positive"):
        ja.simulate(ja.PointMassQuaternion(negative), Y0, t1=1.0)
    # Traced (vmap, jit): eqx.error_if, which raises for the whole batch (documented).
    masses = jnp.array([500.0, -1.0])
    with pytest.raises(Exception, match=r"mass \(kg\) must be finite and positive"):
        jax.vmap(lambda m: eqx.tree_at(lambda a: a.mass, AIRCRAFT, m).check().mass)(masses)
    with pytest.raises(Exception, match=r"inertia \(kg m²\) must be finite, symmetric"):
        jax.jit(lambda i: eqx.tree_at(lambda a: a.inertia, AIRCRAFT, i).check().inertia)(
            -jnp.eye(3)
        )


def test_unclear_inertia_errors_are_one_line():
    """NaN inertia was reported as "must be symmetric"; shape (3,) was accepted, then an
    IndexError deep in the 6-DoF model."""
    with pytest.raises(ValueError, match=r"inertia \(kg m²\) holds NaN or inf"):
        ja.aircraft.Sphere(1.0, 1.0, 0.5, inertia=jnp.full((3, 3), jnp.nan))
    with pytest.raises(ValueError, match=r"shape \(3, 3\).*got shape \(3,\).*jnp\.diag"):
        ja.aircraft.Sphere(1.0, 1.0, 0.5, inertia=jnp.ones(3))


# --------------------------------------------------------------------------------------
# Wind and inputs


def test_integer_wind_function_and_stacked_batch():
    """A Function returning integers gave a float0 TypeError (now: converted to floats); a
    stacked batch without vmap gave a broadcast error (now: says to vmap over it)."""
    field = ja.wind.Function(lambda r, t, p: jnp.array([1, 0, 0]))
    assert jnp.issubdtype(field(jnp.zeros(3), 0.0).dtype, jnp.floating)
    jax.jacfwd(field)(jnp.zeros(3), 0.0)  # no float0
    batch = ja.wind.stack([ja.wind.Constant((1.0, 0.0, 0.0)), ja.wind.Constant((2.0, 0.0, 0.0))])
    with pytest.raises(ValueError, match=r"wind \(Constant\) cannot be evaluated.*jax\.vmap"):
        ja.simulate(POINT, Y0, t1=1.0, wind=batch)


def test_out_of_range_initial_angles_and_throttle_warn():
    """alpha = 3 (degrees meant?) and throttle = 5 were accepted silently; now they warn,
    and the throttle is saturated to [0, 1] as the inputs are in flight."""
    six = ja.SixDofSequential(ja.aircraft.f16())
    with pytest.warns(UserWarning, match=r"alpha = 3 rad \(171.9°\) is beyond ±90°.*deg2rad"):
        six.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=150.0, alpha=3.0)
    with pytest.warns(UserWarning, match=r"throttle = 5 is outside \[0, 1\]"):
        hot = six.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=150.0, throttle=5.0)
    full = six.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=150.0, throttle=1.0)
    np.testing.assert_allclose(hot.engine, full.engine)
    # The point-mass models saturate a throttle command as the 6-DoF models do.
    calm = ja.wind.Calm()
    d5, d1 = (
        POINT.vector_field(
            0.0, Y0, calm, ja.controls.ConstantInputs(ja.PointMassInputs(throttle=x))
        )
        for x in (5.0, 1.0)
    )
    np.testing.assert_allclose(d5.airspeed, d1.airspeed)


def test_schedule_with_nan_breakpoints_or_values_is_refused():
    """A NaN breakpoint passed the increasing-times check (every comparison with NaN is
    False) and a NaN value flew as NaN inputs: both are one line now."""
    inputs = ja.PointMassInputs(alpha=jnp.zeros(3), throttle=jnp.zeros(3))
    with pytest.raises(ValueError, match=r"Schedule: times must be finite breakpoints"):
        ja.controls.Schedule(jnp.array([0.0, jnp.nan, 2.0]), inputs)
    bad = ja.PointMassInputs(alpha=jnp.array([0.0, jnp.nan, 0.1]), throttle=0.5)
    with pytest.raises(ValueError, match=r"Schedule: the input values must be finite"):
        ja.controls.Schedule(jnp.array([0.0, 1.0, 2.0]), bad)
    ja.controls.Schedule(jnp.array([0.0, 1.0, 2.0]), inputs)  # finite: accepted
