"""The TOML layer (jaxaero._config): one validator, one registry of names, degrees only at the
edge; and a wind family with no sampling code of its own, swept through ``Sampled``."""

import math
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxaero as ja
import jaxaero.sampling as S
import jaxaero.wind as W
from jaxaero._config import _keys as K
from jaxaero._config import _registry as R
from jaxaero._config import _scenario

# --------------------------------------------------------------------------- the validator

# a table shaped like the fit command's, to show the schema serves it too
FIT = {
    "method": K.Key("str", "output_error", choices=("output_error", "equation_error")),
    "params": K.Key("list", items="str"),
    "estimate_initial_state": K.Key("bool", False),
    "max_steps": K.Key("int", 100, positive=True),
    "mass": K.Key("float", None, positive=True, help="kg"),
    "aircraft": K.Key("table", {}, schema={"name": K.Key("str", "aerobatic", choices=R.AIRCRAFT)}),
}


@pytest.mark.parametrize(
    "raw, message",
    [
        ({"params": ["Cm_q"], "estimate_initial_state": "false"},
         "fit.estimate_initial_state: must be true or false (a TOML boolean, without quotes); "
         "got the string 'false'"),
        ({"params": ["Cm_q"], "max_steps": 10.0}, "fit.max_steps: must be an integer"),
        ({"params": ["Cm_q"], "max_steps": True}, "fit.max_steps: must be an integer"),
        ({"params": ["Cm_q"], "mass": "870"}, "fit.mass: must be a number (kg); got the string"),
        ({"params": ["Cm_q"], "mass": -1}, "fit.mass: must be positive; got -1.0"),
        ({"params": ["Cm_q"], "mass": math.inf}, "fit.mass: must be finite"),
        ({"params": "Cm_q"}, "fit.params: must be a list"),
        ({"params": [1]}, "fit.params[0]: must be a string"),
        ({"params": ["Cm_q"], "aircraft": "f16"}, "fit.aircraft: must be a table"),
        ({"params": ["Cm_q"], "aircraft": {"name": "f61"}},
         "fit.aircraft.name: 'f61' is not allowed; allowed values: 'aerobatic', 'f16'; "
         "did you mean 'f16'?"),
        ({"params": ["Cm_q"], "methd": "x"},
         "fit.methd: unknown key; allowed: method, params, estimate_initial_state, max_steps, "
         "mass, aircraft; did you mean 'method'?"),
        ({}, "fit: missing key(s) params"),
        ({"params": ["Cm_q"], "method": "output-error"}, "did you mean 'output_error'?"),
    ],
)  # fmt: skip
def test_validator_names_the_key_the_type_and_the_fix(raw, message):
    with pytest.raises(ValueError) as info:
        K.check(raw, FIT, "fit")
    assert message in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_validator_fills_defaults_and_normalises_numbers():
    out = K.check({"params": ["Cm_q"], "mass": 870}, FIT, "fit")
    assert out == {"method": "output_error", "params": ["Cm_q"], "estimate_initial_state": False,
                   "max_steps": 100, "mass": 870.0, "aircraft": {"name": "aerobatic"}}  # fmt: skip
    assert type(out["mass"]) is float


def test_scenario_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[sweep]\nsave_paths = 'false'\n")
    with pytest.raises(ValueError) as info:
        _scenario.load(path)
    assert str(info.value) == (
        f"configuration: {path}: sweep.save_paths: must be true or false (a TOML boolean, "
        "without quotes); got the string 'false'"
    )


# --------------------------------------------------------------------------- one registry


def test_one_model_registry_resolves_every_old_name():
    # scenario.py accepted point_mass, point_mass_angles, six_dof, six_dof_reference; the fit
    # command six_dof_sequential, six_dof_reference: all resolve in the one registry
    old_scenario = ("point_mass", "point_mass_angles", "six_dof", "six_dof_reference")
    old_fit = ("six_dof_sequential", "six_dof_reference")
    classes = {n: R.MODELS.resolve(n, "model.type").make() for n in old_scenario + old_fit}
    assert classes["six_dof"] is classes["six_dof_sequential"] is ja.SixDofSequential
    assert classes["six_dof_reference"] is ja.SixDofReference
    assert classes["point_mass"] is ja.PointMassQuaternion
    assert classes["point_mass_angles"] is ja.PointMassAngles
    for name in old_scenario + old_fit:  # and the scenario's validator takes each
        assert _scenario._merge({"model": {"type": name}})["model"]["type"] == name
    assert R.MODELS.names("flies_surfaces") == ("six_dof_sequential", "six_dof_reference")
    assert set(R.OUTCOMES.names()) == set(ja.OUTCOMES)
    with pytest.raises(ValueError, match="did you mean 'six_dof_reference'"):
        R.MODELS.resolve("six_dof_refrence", "model")


# --------------------------------------------------------------------------- radians inside


def test_toml_degrees_give_the_python_radians_field():
    toml = "[wind.steady]\nspeed = 10.0\ndirection = {normal = {mean = 270.0, std = 9.0}}\n"
    from_toml = S.WindDistribution.from_config(tomllib.loads(toml)["wind"])
    python = S.WindDistribution(
        steady=S.SteadyWind(10.0, direction_rad=S.Normal(1.5 * math.pi, math.radians(9.0)))
    )
    assert from_toml.means() == pytest.approx(python.means(), rel=1e-15)
    assert from_toml.scales() == pytest.approx(python.scales(), rel=1e-15)
    p = python.sample_parameters(jax.random.key(3), 4)
    q = from_toml.sample_parameters(jax.random.key(3), 4)
    np.testing.assert_allclose(q["wind_direction"], p["wind_direction"], rtol=1e-15)
    point = jnp.array([1.0, 2.0, -300.0])
    mean = {k: jnp.asarray(v) for k, v in python.means().items()}
    np.testing.assert_allclose(from_toml.field(mean)(point, 0.0), [0.0, 10.0, 0.0], atol=1e-12)
    # sensitivity per radian: d v / d psi = V (sin psi, -cos psi, 0) = (-10, 0, 0) at 270 deg
    jac = jax.jacfwd(lambda m: python.field(m)(point, 0.0))(mean)["wind_direction"]
    np.testing.assert_allclose(jac, [-10.0, 0.0, 0.0], atol=1e-12)
    # and back to degrees in the TOML
    assert from_toml.to_config()["steady"]["direction"] == {"normal": {"mean": 270.0, "std": 9.0}}


# --------------------------------------------------------------------------- a new wind family


def _log_shear(speed, direction):
    """MIL-F-8785C logarithmic shear (no sampling twin): ``speed`` m/s at 6.096 m, from
    ``direction`` rad."""
    return W.LogShear(jnp.stack([-speed * jnp.cos(direction), -speed * jnp.sin(direction),
                                 0.0 * speed]))  # fmt: skip


def test_any_wind_field_is_swept_through_sampled():
    """A family with no sampling code: LogShear through ``Sampled`` and ``ja.sweep``."""
    wind = S.WindDistribution(
        log_shear=S.Sampled(_log_shear, speed=S.Uniform(2.0, 8.0), direction=S.Normal(0.0, 0.5))
    )
    model = ja.PointMassQuaternion(ja.aircraft.aerobatic())

    def y0(w):
        return model.initial_state(position_n=(0.0, 0.0, -300.0), airspeed=80.0, wind=w)

    r = ja.sweep(model, y0, wind, n=2, t1=1.0, key=5, chunk_size=2,
                 controls=ja.PointMassInputs(alpha=0.05, throttle=0.6),
                 outcomes=["final_position"], ts=jnp.linspace(0.0, 1.0, 3), save_paths=False,
                 sensitivities=True, progress=False)  # fmt: skip
    assert r.success.all()
    params = wind.sample_parameters(jax.random.PRNGKey(5), 2)
    for name in ("log_shear_speed", "log_shear_direction"):
        np.testing.assert_allclose(r.dataset[name].values, params[name], rtol=1e-15)
    # in 1 s a flyer drifts with the (uniform in time) wind: d east / d p = t d wind_east / d p
    # at its altitude (which changes by well under 1 m, ~1e-4 of the log profile)
    sens = r.dataset["sensitivity"].values  # sample, outcome, parameter
    east = r.outcomes.index("final_east")
    for i in range(2):
        p = {k: v[i] for k, v in params.items()}
        drift = jax.jacfwd(lambda p: wind.field(p)(jnp.array([40.0, 0.0, -300.0]), 0.0)[1])(p)
        expected = [drift[name] for name in wind.names]
        np.testing.assert_allclose(sens[i, east], expected, rtol=2e-2, atol=1e-3)
