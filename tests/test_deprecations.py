"""Renamed public names keep working for one release, warn, and give what the new name gives.

Frame suffixes (DESIGN.md §2): ``_n`` navigation frame, ``_o`` local NED, ``_b`` body. Each old
name must raise a ``DeprecationWarning`` that names its replacement, attributed to the caller's
line (so Python's default filter shows it in a user's script), and return the same value.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

AIRCRAFT = ja.aircraft.aerobatic()


def _warns(new_name):
    return pytest.warns(DeprecationWarning, match=new_name)


def test_initial_state_keywords():
    model = ja.PointMassQuaternion(AIRCRAFT)
    new = model.initial_state(position_n=(10.0, 20.0, -1000.0), velocity_o=(60.0, 5.0, -1.0))
    with _warns("position_n") as record:
        old = model.initial_state(position_ned=(10.0, 20.0, -1000.0), velocity_o=(60.0, 5.0, -1.0))
    assert record[0].filename == __file__  # attributed to this line, not to equinox or jaxaero
    with _warns("velocity_o"):
        old2 = model.initial_state(position_n=(10.0, 20.0, -1000.0), velocity_ned=(60.0, 5.0, -1.0))
    for a, b in ((new, old), (new, old2)):
        for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
            np.testing.assert_array_equal(x, y)
    with pytest.raises(ValueError, match="position_n or its old name position_ned"):
        with pytest.warns(DeprecationWarning):
            model.initial_state(position_n=(0, 0, -1e3), position_ned=(0, 0, -1e3), airspeed=50.0)
    with pytest.raises(TypeError, match="unexpected keyword 'positon_n'"):
        model.initial_state(positon_n=(0, 0, -1e3), airspeed=50.0)


def test_outputs_and_trajectory_fields():
    model = ja.PointMassQuaternion(AIRCRAFT)
    y0 = model.initial_state(altitude=1000.0, airspeed=60.0)
    wind = ja.wind.Constant(velocity_n=(3.0, -4.0, 0.0))
    trajectory = ja.simulate(model, y0, t1=1.0, ts=jnp.linspace(0.0, 1.0, 3), wind=wind)
    for old, new in (("position_ned", "position_n"), ("velocity_ned", "velocity_o"),
                     ("wind_ned", "wind_o")):  # fmt: skip
        with _warns(new) as record:
            value = getattr(trajectory, old)
        assert record[0].filename == __file__
        np.testing.assert_array_equal(value, getattr(trajectory.outputs, new))
    # The trajectory reads its outputs' fields directly; a wrong name is a clear error.
    np.testing.assert_array_equal(trajectory.altitude, trajectory.outputs.altitude)
    np.testing.assert_allclose(trajectory.wind_o[0], (3.0, -4.0, 0.0))
    with pytest.raises(AttributeError, match="no field 'altitud'"):
        _ = trajectory.altitud


def test_wind_and_earth_names():
    with _warns("velocity_n"):
        old = ja.wind.Constant(velocity_ned=(1.0, 2.0, 3.0))
    np.testing.assert_array_equal(old.velocity_n, (1.0, 2.0, 3.0))
    with _warns("velocity_n"):
        np.testing.assert_array_equal(old.velocity_ned, old.velocity_n)
    key = jax.random.key(0)
    new = ja.wind.FrozenTurbulence(key, 1.0, 300.0, advection_n=(5.0, 0.0, 0.0), num_modes=8)
    with _warns("advection_n"):
        turb = ja.wind.FrozenTurbulence(key, 1.0, 300.0, advection_ned=(5.0, 0.0, 0.0), num_modes=8)
    r = jnp.array([100.0, 50.0, -1000.0])
    np.testing.assert_array_equal(new(r, 2.0), turb(r, 2.0))
    earth = ja.WGS84(origin_latitude=0.8)
    with _warns("position_from_n"):
        old = earth.position_from_ned(r)
    np.testing.assert_array_equal(old, earth.position_from_n(r))


def test_controls_constant_and_trim_position():
    u = ja.PointMassInputs(alpha=0.05, throttle=0.5)
    with _warns("ConstantInputs"):
        cls = ja.controls.Constant
    assert cls is ja.controls.ConstantInputs
    assert cls(u)(0.0, None) is u
    model = ja.PointMassQuaternion(AIRCRAFT)
    new = ja.trim(model, airspeed=60.0, position_n=(0.0, 0.0, -1000.0))
    with _warns("position_n"):
        old = ja.trim(model, airspeed=60.0, position_ned=(0.0, 0.0, -1000.0))
    for x, y in zip(jax.tree.leaves(new.state), jax.tree.leaves(old.state), strict=True):
        np.testing.assert_array_equal(x, y)
