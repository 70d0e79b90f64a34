"""The controls interface: breakpoints reach the step-size controller; the SAS's formula.

``AbstractControls.breakpoints`` are passed by ``simulate`` to its default
``diffrax.PIDController`` as ``step_ts``. A flight with them is therefore compared with
the same flight under an explicit ``PIDController(step_ts=...)``: the two must be
bit-identical (same step sequence), and differ from the flight whose controls hide the
breakpoints behind a plain lambda (steps that straddle the kinks).
"""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja

AEROBATIC = ja.aircraft.aerobatic()
TOL = dict(rtol=1e-6, atol=1e-6)


def _solution(tr):
    return np.concatenate([np.ravel(x) for x in jax.tree.leaves(tr.state)])


def _assert_same_flight(a, b):
    assert int(a.stats["num_steps"]) == int(b.stats["num_steps"])
    np.testing.assert_array_equal(_solution(a), _solution(b))


def _assert_other_steps(a, b):
    """Different step sequences: other step counts (measured: Autopilot 61 vs 77 steps with
    12 vs 24 rejected; the kinked α 7 vs 8), so the solutions differ too."""
    assert int(a.stats["num_steps"]) != int(b.stats["num_steps"])
    assert not np.array_equal(_solution(a), _solution(b))


def test_breakpoints_of_the_built_in_controls():
    """Autopilot reports its guidance's breakpoints; Constant and plain callables none.

    The Half-Cuban Eight's times written out from its documented defaults (start 2 s,
    ramps 0.5 s, pull 8.4 s, roll 1.5 s with 0.1 s edges, pull-out 2.14 s).
    """
    expected = [0.0, 2.0, 2.5, 10.9, 11.4, 11.5, 12.9, 13.0, 13.5, 15.64, 16.14]
    guidance = ja.controls.half_cuban_eight()
    ap = ja.controls.Autopilot(guidance, ja.SixDofSequential(AEROBATIC))
    np.testing.assert_allclose(ap.breakpoints, expected, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(ap.breakpoints, guidance.times)
    assert isinstance(ap, ja.controls.AbstractControls)
    hidden = ja.controls.Autopilot(lambda t, y: guidance(t, y), ja.SixDofSequential(AEROBATIC))
    assert hidden.breakpoints is None
    assert ja.controls.ConstantInputs(ja.PointMassInputs(alpha=0.1)).breakpoints is None


@pytest.fixture(scope="module")
def cuban_entry():
    """SixDofSequential entering the Half-Cuban Eight: 0 … 3 s, across the 2 s and 2.5 s kinks."""
    model = ja.SixDofSequential(AEROBATIC)
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -1000.0), airspeed=90.0, alpha=0.04, throttle=1.0
    )
    guidance = ja.controls.half_cuban_eight()
    return model, y0, guidance, ja.controls.Autopilot(guidance, model)


@pytest.mark.slow
def test_autopilot_steps_end_on_the_guidance_breakpoints(cuban_entry):
    """The Autopilot's flight is the flight with ``step_ts = guidance times``, bit for bit.

    Before AbstractControls, the Autopilot (no ``times`` attribute) flew like the lambda.
    """
    model, y0, guidance, ap = cuban_entry
    kw = dict(t1=3.0, ts=jnp.linspace(0.0, 3.0, 7), **TOL)
    default = ja.simulate(model, y0, controls=ap, **kw)
    explicit = ja.simulate(
        model,
        y0,
        controls=ap,
        stepsize_controller=diffrax.PIDController(**TOL, step_ts=guidance.times),
        **kw,
    )
    hidden = ja.simulate(model, y0, controls=lambda t, y: ap(t, y), **kw)
    assert default.success and hidden.success
    _assert_same_flight(default, explicit)
    _assert_other_steps(default, hidden)


class _Kinked(ja.controls.AbstractControls):
    """α = 0.05 + 0.02 (t − t_k)⁺: continuous, its slope jumps at ``t_k``."""

    kink: jax.Array

    def __call__(self, t, state):
        alpha = 0.05 + 0.02 * jnp.maximum(t - self.kink, 0.0)
        return ja.PointMassInputs(alpha=alpha, throttle=0.8)

    @property
    def breakpoints(self):
        return jnp.reshape(self.kink, (1,))


@pytest.mark.slow
def test_custom_controls_breakpoints_are_honoured():
    model = ja.PointMassQuaternion(AEROBATIC)
    y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=80.0)
    controls = _Kinked(jnp.asarray(1.3))
    kw = dict(t1=3.0, **TOL)
    default = ja.simulate(model, y0, controls=controls, **kw)
    explicit = ja.simulate(
        model,
        y0,
        controls=controls,
        stepsize_controller=diffrax.PIDController(**TOL, step_ts=jnp.asarray([1.3])),
        **kw,
    )
    hidden = ja.simulate(model, y0, controls=lambda t, y: controls(t, y), **kw)
    _assert_same_flight(default, explicit)
    _assert_other_steps(default, hidden)


@pytest.mark.slow
def test_plain_lambda_is_still_accepted():
    """A lambda flies like the same constant inputs as ``Constant`` or as an inputs object.

    Same steps; the states agree to the last bits only (rtol 1e-13): the lambda's inputs
    are constants folded into the compiled program, the others' are its arguments.
    """
    model = ja.PointMassQuaternion(AEROBATIC)
    y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=80.0)
    u = ja.PointMassInputs(alpha=0.06, roll_rate=0.1, throttle=0.7)
    kw = dict(t1=2.0, ts=jnp.linspace(0.0, 2.0, 5), **TOL)
    by_lambda = ja.simulate(model, y0, controls=lambda t, y: u, **kw)
    assert by_lambda.success
    for other in (ja.controls.ConstantInputs(u), u):
        tr = ja.simulate(model, y0, controls=other, **kw)
        assert int(tr.stats["num_steps"]) == int(by_lambda.stats["num_steps"])
        np.testing.assert_allclose(_solution(by_lambda), _solution(tr), rtol=1e-13, atol=1e-12)


GAINS = (0.1, 0.3, 0.05, 0.2, 0.1)  # k_q, k_θ, k_p, k_φ, k_r


@pytest.mark.slow
@pytest.mark.parametrize("model_cls", [ja.SixDofSequential, ja.SixDofReference])
def test_stability_augmentation_formula(model_cls):
    """The SAS's inputs along a rolling, pitching flight equal its formula evaluated with
    the body Euler angles of ``Trajectory.euler`` and ``Trajectory.body_rates`` (1e-12)."""
    model = model_cls(AEROBATIC)
    y0 = model.initial_state(
        position_n=(0.0, 0.0, -1000.0), airspeed=80.0, alpha=0.05, throttle=0.7
    )
    schedule = ja.controls.Schedule(
        [0.0, 0.5, 1.0, 1.5, 2.0],
        ja.SixDofInputs(
            elevator=[-0.02, -0.06, -0.06, -0.02, -0.02],
            aileron=[0.0, -0.08, 0.0, 0.0, 0.0],
            rudder=0.01,
            throttle=0.7,
        ),
    )
    theta_ref = 0.05
    sas = ja.controls.StabilityAugmentation(schedule, theta_ref, GAINS)
    np.testing.assert_array_equal(sas.breakpoints, schedule.times)
    ts = jnp.linspace(0.0, 3.0, 7)
    tr = ja.simulate(model, y0, t1=3.0, ts=ts, controls=sas, **TOL)
    assert tr.success
    theta, phi = np.asarray(tr.euler[:, 1]), np.asarray(tr.euler[:, 2])
    assert np.ptp(phi) > 0.05 and np.ptp(theta) > 0.02  # the states do roll and pitch
    p, q, r = np.asarray(tr.body_rates).T
    k_q, k_theta, k_p, k_phi, k_r = GAINS
    open_loop = jax.vmap(schedule)(ts, tr.state)
    got = jax.vmap(sas)(ts, tr.state)
    np.testing.assert_allclose(
        got.elevator, open_loop.elevator + k_q * q + k_theta * (theta - theta_ref), atol=1e-12
    )
    np.testing.assert_allclose(got.aileron, open_loop.aileron + k_p * p + k_phi * phi, atol=1e-12)
    np.testing.assert_allclose(got.rudder, open_loop.rudder + k_r * r, atol=1e-12)
    np.testing.assert_array_equal(got.throttle, open_loop.throttle)


def test_stability_augmentation_checks_its_gains():
    schedule = ja.controls.ConstantInputs(ja.SixDofInputs(throttle=0.5))
    with pytest.raises(ValueError, match="five numbers"):
        ja.controls.StabilityAugmentation(schedule, 0.0, (0.1, 0.2))
    with pytest.raises(ValueError, match="callable"):
        ja.controls.StabilityAugmentation(None, 0.0, GAINS)
