"""What is refused or warned about, and how: one line naming the argument and the fix.

A reader can scan this file as the list; each check is cheap (no flight is compiled).
"""

import warnings

import jax.numpy as jnp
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
