"""Bad input to ``ja.trim`` (issue 17): no success for a trim that cannot be flown.

A trim that balances the equations with the throttle or a surface beyond its limits, or
with α outside the aerodynamic data or past the stall, is not a success, and its message
says which input or angle is out of which range and what to try; a flight-path angle
outside [−π/2, π/2] is refused before anything is traced. Each point-mass case shares one
compiled trim (same model structure and free unknowns); the 6-DoF case compiles once.
"""

import dataclasses
import re
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero.aircraft import AbstractAero, LinearAero

AEROBATIC = ja.aircraft.aerobatic()


@pytest.fixture(scope="module")
def point_mass():
    return ja.PointMassQuaternion(AEROBATIC)


@pytest.mark.parametrize(
    "keywords, name",
    [
        ({"inclination": 3.0}, "inclination"),
        ({"inclination": -2.0}, "inclination"),
        ({"inclination": float("nan")}, "inclination"),
        ({"flight_path_angle": 3.0}, "flight_path_angle"),
    ],
)
def test_inclination_beyond_half_pi_is_refused(point_mass, keywords, name):
    # Before: inclination=3.0 "trimmed" with success=True (a flight-path angle of 172°).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # flight_path_angle: the old name
        with pytest.raises(ValueError, match=rf"trim: {name} must be a flight-path angle in "
                           r"\[-pi/2, pi/2\] rad") as error:  # fmt: skip
            ja.trim(point_mass, airspeed=50.0, altitude=1000.0, throw=False, **keywords)
    assert "\n" not in str(error.value)


def test_inclination_beyond_half_pi_is_refused_for_a_six_dof_model():
    six = ja.SixDofSequential(AEROBATIC)  # refused before anything is traced or compiled
    with pytest.raises(ValueError, match=r"trim: inclination must be a flight-path angle"):
        ja.trim(six, airspeed=50.0, altitude=1000.0, inclination=3.0, throw=False)


def test_vertical_flight_path_is_allowed(point_mass):
    # ±π/2 is the edge of the allowed range, not beyond it: not refused as an inclination
    # (a vertical dive leaves the bank undetermined, which trim says in its own words).
    with pytest.raises(ValueError, match="bank is left undetermined"):
        ja.trim(point_mass, airspeed=50.0, altitude=1000.0, inclination=-np.pi / 2)


def test_point_mass_far_below_stall_names_alpha_and_the_stall_speed(point_mass):
    # At 10 m/s the point mass "trims" hanging on its propeller at α = 90° with 2.35 times
    # full throttle. Before: the message named the throttle only.
    r = ja.trim(point_mass, airspeed=10.0, altitude=1000.0, throw=False)
    assert not bool(r.success)
    assert "throttle 2.352 beyond [0, 1]" in r.message
    assert re.search(r"alpha 1\.569 rad \(90 deg\) is past the stall", r.message), r.message
    # C_L,max of the aerobatic aircraft (the stall blend) gives about 38 m/s at 1000 m.
    speed = float(re.search(r"stall speed here is about (\d+) m/s", r.message).group(1))
    assert 33 <= speed <= 42
    assert "try a higher airspeed" in r.message and "\n" not in r.message
    with pytest.raises(ValueError, match="past the stall"):
        ja.trim(point_mass, airspeed=10.0, altitude=1000.0)
    # A speed above the stall still trims (the same compiled program).
    ok = ja.trim(point_mass, airspeed=50.0, altitude=1000.0)
    assert bool(ok.success) and ok.message == ""


class NarrowData(AbstractAero):
    """The aerobatic aircraft's lift and drag, with data said to cover |α| ≤ 0.1 rad only."""

    linear: LinearAero

    def wind_axis_coefficients(self, alpha, beta, mach):
        return self.linear.wind_axis_coefficients(alpha, beta, mach)

    def in_range(self, air):
        return jnp.abs(air.alpha) <= 0.1


def test_point_mass_alpha_outside_the_data_is_no_success():
    # Before: a point mass ignored the aerodynamic model's in_range (only 6-DoF outputs
    # have aero_in_range), so α = 0.12 rad beyond data up to 0.1 rad was a success.
    aircraft = dataclasses.replace(AEROBATIC, aero=NarrowData(AEROBATIC.aero))
    r = ja.trim(ja.PointMassQuaternion(aircraft), airspeed=50.0, altitude=1000.0, throw=False)
    assert float(r.alpha) > 0.1
    assert not bool(r.success)
    assert "outside the aerodynamic data's range" in r.message, r.message


def test_six_dof_below_stall_gives_the_stall_speed():
    # Before: "The aircraft may be below its stall speed ..." without the number.
    six = ja.SixDofSequential(AEROBATIC)
    r = ja.trim(six, airspeed=10.0, altitude=1000.0, throw=False)
    assert not bool(r.success)
    assert re.search(r"below the aircraft's 1-g stall speed here \(about \d+ m/s\): try a "
                     r"higher airspeed", r.message), r.message  # fmt: skip


def test_trim_converges_without_x64():
    # Before: the default tol (1e-8) is below what float32 reaches (3e-8 here), so every
    # trim failed unless the caller had switched x64 on. The library never switches it.
    with jax.enable_x64(False):
        model = ja.PointMassQuaternion(ja.aircraft.aerobatic())
        r = ja.trim(model, airspeed=50.0, altitude=1000.0, throw=False)
        assert r.alpha.dtype == jnp.float32
    assert bool(r.success), r.message
    assert jax.config.jax_enable_x64  # the tests' setting is left as it was
