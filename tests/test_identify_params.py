"""``identify`` fits any parameter of a model: paths, indices, selectors, short names.

One short flight (4 s at 10 Hz, noise-free) of a glider-sized aircraft with
``TabulatedAero`` aerodynamics (C_L, C_D, C_m tabulated at 7 angles of attack) and a
``ScaledThrust`` engine, through an elevator doublet, aileron and rudder doublets and a
throttle step. Table entries, the thrust scale, the inertia tensor and a rate derivative
start 20 % off (the product of inertia at zero) and are fitted jointly; every check is
against the values the log was flown with. Each variant of ``params`` below maps onto the
same elements, so they share one compiled fit. The bad-input checks need no simulation.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
from jaxaero import identify
from jaxaero._identify._params import resolve
from jaxaero.aircraft import Aircraft, LinearAero, ScaledThrust, TabulatedAero
from jaxaero.controls import Schedule
from jaxaero.io import FlightLog

ALPHA = np.linspace(-0.1, 0.2, 7)  # breakpoints, rad (0.05 apart)
CL = 0.1 + 4.8 * ALPHA - 3.0 * ALPHA**2
CD = 0.03 + 0.06 * CL**2
CM = 0.02 - 0.6 * ALPHA - 1.5 * ALPHA**2
INERTIA = np.array([[560.0, 0.0, -40.0], [0.0, 1050.0, 0.0], [-40.0, 0.0, 1300.0]])
MAX_THRUST = 3000.0  # N
CM_Q = -12.0
LINEAR = LinearAero(
    CL_q=4.0, CL_de=0.4, CY_beta=-0.35, CY_dr=0.18, Cl_beta=-0.06, Cl_p=-0.45, Cl_r=0.1,
    Cl_da=-0.25, Cm_q=CM_Q, Cm_de=-1.2, Cn_beta=0.07, Cn_r=-0.11, Cn_dr=-0.07,
)  # fmt: skip
SIGNALS = ("airspeed", "alpha", "beta", "p", "q", "r", "roll", "pitch", "yaw", "ax", "ay", "az")
# The flight spans α ≈ 0.03 … 0.11 rad: the table entries at 0.05, 0.1 and 0.15 rad
# (indices 3, 4, 5) shape it most.
PARAMS = [
    "aircraft.aero.Cm[3]",
    "aircraft.aero.Cm[4]",
    "aircraft.aero.Cm[5]",
    "aircraft.propulsion.max_thrust",
    "Cm_q",
    "aircraft.inertia",
    "aircraft.aero.linear.Cm_alpha",  # a term TabulatedAero ignores (its table has it)
]
# Noise-free: what is left of the misfit is the integration error of identify's own
# simulation (rtol = atol = 1e-7 against the log's 1e-10), measured to move the
# estimates by < 1e-6 relative; 1e-4 is far inside what a wrong mapping would give
# (the start is 20 % off).
RTOL = 1e-4


def _pulse(t, t0, t1, ramp=0.1):
    return np.clip((t - t0) / ramp + 0.5, 0, 1) * np.clip((t1 - t) / ramp + 0.5, 0, 1)


@pytest.fixture(scope="module")
def flight():
    """The true model and its noise-free log (untrimmed: the start transient excites too)."""
    aircraft = Aircraft(
        mass=850.0,
        reference_area=10.7,
        span=8.0,
        chord=1.34,
        inertia=INERTIA,
        aero=TabulatedAero(alpha=ALPHA, CL=CL, CD=CD, Cm=CM, linear=LINEAR),
        propulsion=ScaledThrust(max_thrust=MAX_THRUST),
    )
    model = ja.SixDofSequential(aircraft)
    ts = np.arange(0.0, 4.0 + 1e-9, 0.1)
    de = -0.02 + 0.03 * (_pulse(ts, 0.5, 1.5) - _pulse(ts, 1.5, 2.5))
    da = 0.03 * (_pulse(ts, 1.0, 1.5) - _pulse(ts, 1.5, 2.0))
    dr = 0.03 * (_pulse(ts, 2.5, 3.0) - _pulse(ts, 3.0, 3.5))
    throttle = 0.3 + 0.4 * _pulse(ts, 2.0, 3.5)
    schedule = Schedule(ts, ja.SixDofInputs(de, da, dr, throttle))
    y0 = model.initial_state(position_n=(0.0, 0.0, -1000.0), airspeed=50.0, alpha=0.1)
    traj = ja.simulate(model, y0, t1=ts[-1], ts=ts, controls=schedule, rtol=1e-10, atol=1e-10)
    return model, FlightLog.from_trajectory(traj, name="tabulated")


def start_model(model):
    """The truth with Cm[3:6], the thrust and the inertia's diagonal 20 % off, Cm_q 20 %
    low and the product of inertia I_xz at zero."""
    cm = CM * np.array([1.0, 1.0, 1.0, 1.2, 0.8, 1.2, 1.0])
    inertia = np.diag(np.diag(INERTIA) * [1.2, 0.8, 1.2])
    return eqx.tree_at(
        lambda m: (
            m.aircraft.aero.Cm,
            m.aircraft.propulsion.max_thrust,
            m.aircraft.aero.linear.Cm_q,
            m.aircraft.inertia,
        ),
        model,
        (
            jnp.asarray(cm),
            jnp.asarray(1.2 * MAX_THRUST),
            jnp.asarray(0.8 * CM_Q),
            jnp.asarray(inertia),
        ),
    )


def fit(flight, params):
    model, log = flight
    return identify(start_model(model), log, params, signals=SIGNALS)


@pytest.fixture(scope="module")
def by_path(flight):
    return fit(flight, PARAMS)


@pytest.mark.slow
def test_table_entries_and_thrust_recovered(by_path):
    """Three entries of a TabulatedAero table and the thrust scale of a ScaledThrust, from
    20 % off: the flown values to 1e-4, with standard errors of the entries' shape."""
    res = by_path
    assert res.success
    for k in (3, 4, 5):
        key = f"aircraft.aero.Cm[{k}]"
        assert res.values[key] == pytest.approx(CM[k], rel=RTOL), key
        assert res.start[key] == pytest.approx(CM[k] * (1.2, 0.8, 1.2)[k - 3], rel=1e-12)
        assert isinstance(res.stderr[key], float) and 0 < res.stderr[key] < np.inf
    thrust = res.values["aircraft.propulsion.max_thrust"]
    assert thrust == pytest.approx(MAX_THRUST, rel=RTOL)
    assert res.values["Cm_q"] == pytest.approx(CM_Q, rel=RTOL)
    # The fitted model is an ordinary model holding the estimates; the rest is untouched.
    np.testing.assert_allclose(
        np.asarray(res.model.aircraft.aero.Cm)[3:6],
        [res.values[f"aircraft.aero.Cm[{k}]"] for k in (3, 4, 5)],
        rtol=1e-14,
    )
    np.testing.assert_array_equal(
        np.asarray(res.model.aircraft.aero.Cm)[[0, 1, 2, 6]], CM[[0, 1, 2, 6]]
    )
    assert float(res.aircraft.propulsion.max_thrust) == thrust
    assert "aircraft.aero.Cm[4]" in res.report()


def test_selector_gives_the_same_fit(flight, by_path):
    """A selector (with a slice into the table) names the same elements as the paths: the
    same fit to rounding, keyed by the leaves' paths, the table entries as one (3,) array."""
    res = fit(
        flight,
        lambda m: (
            m.aircraft.aero.Cm[3:6],
            m.aircraft.propulsion.max_thrust,
            m.aircraft.aero.linear.Cm_q,
            m.aircraft.inertia,
            m.aircraft.aero.linear.Cm_alpha,
        ),
    )
    assert list(res.values) == [
        "aircraft.aero.Cm[3:6]",
        "aircraft.propulsion.max_thrust",
        "aircraft.aero.linear.Cm_q",
        "aircraft.inertia",
        "aircraft.aero.linear.Cm_alpha",
    ]
    entries = res.values["aircraft.aero.Cm[3:6]"]
    assert entries.shape == (3,) and res.stderr["aircraft.aero.Cm[3:6]"].shape == (3,)
    assert res.stderr_corrected["aircraft.aero.Cm[3:6]"].shape == (3,)
    np.testing.assert_allclose(entries, CM[3:6], rtol=RTOL)
    expected = [by_path.values[f"aircraft.aero.Cm[{k}]"] for k in (3, 4, 5)]
    np.testing.assert_allclose(entries, expected, rtol=1e-10)
    assert res.param_names == by_path.param_names
    np.testing.assert_allclose(res.covariance, by_path.covariance, rtol=1e-8)


def test_short_name_is_its_path(flight, by_path):
    """``"Cm_q"`` is shorthand for the path it stands for (for a TabulatedAero, its linear
    part's): the same results. For a LinearAero it is ``aircraft.aero.Cm_q``, checked with
    the equation-error method (no simulation) on a log of the tabulated flight."""
    res = fit(flight, [p if p != "Cm_q" else "aircraft.aero.linear.Cm_q" for p in PARAMS])
    assert res.values["aircraft.aero.linear.Cm_q"] == by_path.values["Cm_q"]
    assert res.stderr["aircraft.aero.linear.Cm_q"] == by_path.stderr["Cm_q"]
    model, log = flight
    linear = ja.SixDofSequential(
        Aircraft(
            mass=850.0, reference_area=10.7, span=8.0, chord=1.34, inertia=INERTIA, aero=LINEAR
        )
    )
    short = identify(linear, log, ["Cm_q", "Cm_de"], method="equation_error")
    long = identify(
        linear, log, ["aircraft.aero.Cm_q", "aircraft.aero.Cm_de"], method="equation_error"
    )
    assert list(short.values.values()) == list(long.values.values())
    assert list(short.stderr.values()) == list(long.stderr.values())
    assert resolve(linear, ["Cm_q"])[0][0].path == "aircraft.aero.Cm_q"
    assert resolve(model, ["Cm_q"])[0][0].path == "aircraft.aero.linear.Cm_q"


def test_whole_leaf_fitted_elementwise(by_path):
    """``"aircraft.inertia"`` fits the tensor element-wise, kept symmetric: six unknowns,
    values and standard errors of the leaf's shape (3, 3), I_xz found from zero. A leaf the
    model never reads (TabulatedAero's ignored ``linear.Cm_alpha``) has no information:
    infinite standard error, start value kept."""
    res = by_path
    inertia, stderr = res.values["aircraft.inertia"], res.stderr["aircraft.inertia"]
    assert inertia.shape == (3, 3) and stderr.shape == (3, 3)
    np.testing.assert_array_equal(inertia, inertia.T)
    np.testing.assert_array_equal(stderr, stderr.T)
    # Diagonal and I_xz to 1e-4 of themselves; the zero products to 1e-4 of the diagonal.
    np.testing.assert_allclose(inertia, INERTIA, rtol=RTOL, atol=RTOL * 560.0)
    assert np.all((stderr > 0) & np.isfinite(stderr))
    names = [n for n in res.param_names if n.startswith("aircraft.inertia")]
    assert names == [f"aircraft.inertia[{i}, {j}]" for i in range(3) for j in range(i, 3)]
    np.testing.assert_array_equal(np.asarray(res.model.aircraft.inertia), inertia)
    p = len(res.param_names)
    assert p == 3 + 1 + 1 + 6 + 1 and res.covariance.shape == (p, p) and res.theta.shape == (p,)
    i = res.param_names.index("aircraft.inertia[0, 2]")
    assert res.theta[i] == inertia[0, 2] == inertia[2, 0]
    blind = "aircraft.aero.linear.Cm_alpha"
    assert res.stderr[blind] == np.inf and res.values[blind] == res.start[blind] == 0.0
    assert "not identifiable from these logs (no sensitivity): " + blind in res.report()


def test_deprecated_keywords_give_the_same_fit(flight, by_path):
    """The keywords of the previous release still work, each with a DeprecationWarning
    that names its replacement: ``optimizer=`` and ``tol=`` make the default solver
    (``solver=optx.LevenbergMarquardt(rtol=1e-4, atol=1e-4)``), ``jac="fwd"`` the default
    adjoint (``adjoint=diffrax.ForwardMode()``): the same fit (and compiled program)."""
    model, log = flight
    with pytest.warns(DeprecationWarning) as record:
        res = identify(
            start_model(model),
            log,
            PARAMS,
            signals=SIGNALS,
            optimizer="levenberg_marquardt",
            tol=1e-4,
            jac="fwd",
        )
    messages = [str(w.message) for w in record if w.category is DeprecationWarning]
    for old, new in (("optimizer", "solver"), ("tol", "solver"), ("jac", "adjoint")):
        assert any(f"identify({old}=...) is deprecated; pass {new}=" in m for m in messages), old
    assert all(w.filename == __file__ for w in record)  # attributed to the caller
    assert res.param_names == by_path.param_names
    np.testing.assert_allclose(res.theta, by_path.theta, rtol=1e-12)
    np.testing.assert_allclose(res.covariance, by_path.covariance, rtol=1e-10)


# --- bad input (no simulation) ------------------------------------------------------------


def test_bad_params_messages(flight):
    model, log = flight
    cases = [
        # A path that does not exist: the nearest valid paths are named.
        ("aircraft.aero.Cmm", r"unknown parameter 'aircraft.aero.Cmm'.*Nearest valid: aircraft"),
        ("aircraft.propulsion.max_thrus", r"Nearest valid: aircraft.propulsion.max_thrust"),
        ("aircraft.aero.Cm[9]", r"does not fit aircraft.aero.Cm of shape \(7,\)"),
        ("aircraft.aero.Cm[a]", r"cannot read the index of parameter 'aircraft.aero.Cm\[a\]'"),
        ("aircraft.mass[0]", r"indexes aircraft.mass, which is a scalar"),
        # A selector that picks a non-float leaf: unset (None), a constant, a sub-model.
        (lambda m: m.aircraft.aero.linear.alpha_stall, r"returns None \(an unset field\)"),
        (lambda m: m.aircraft.propulsion.angular_momentum, r"returns 0.0 \(type float\)"),
        (lambda m: m.aircraft.aero.linear, r"returns a LinearAero, not a floating-point leaf"),
        # A selector that raises: the error names params.
        (lambda m: m.aircraft.aero.Cmm, r"params selector raised AttributeError: .*Cmm"),
        # Repeated params, however named.
        (["Cm_q", "aircraft.aero.linear.Cm_q"], r"params repeat aircraft.aero.linear.Cm_q"),
        (["Ixz", "aircraft.inertia[2, 0]"], r"params repeat aircraft.inertia\[0, 2\]"),
        (["aircraft.aero.Cm", "aircraft.aero.Cm[3]"], r"params repeat aircraft.aero.Cm\[3\]"),
        (lambda m: (m.aircraft.mass, m.aircraft.mass), r"params repeat aircraft.mass"),
    ]
    for params, message in cases:
        with pytest.raises(ValueError, match=message) as info:
            identify(model, log, params)
        assert "\n" not in str(info.value), str(info.value)
    integer = eqx.tree_at(lambda m: m.norm_gain, model, 1)  # an int leaf
    for params in ("norm_gain", lambda m: m.norm_gain):
        with pytest.raises(ValueError, match=r"of type int.*only floating-point leaves"):
            identify(integer, log, params)
