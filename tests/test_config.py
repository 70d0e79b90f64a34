"""The TOML layer (jaxaero._config): one validator, one registry of names, degrees only at the
edge; and a wind family with no sampling code of its own, swept through ``Sampled``."""

import math
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path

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
from jaxaero.sampling._distributions import DISTRIBUTIONS
from jaxaero.sampling._toml import SCHEMAS as WIND_SCHEMAS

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


@pytest.mark.slow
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


# --------------------------------------------------------------------------- the docs

DOCS = Path(__file__).resolve().parent.parent / "docs"
KEY_HEADER = "| key | type | default | meaning |"


def _doc_tables(doc: str) -> dict[str, dict[str, list[str]]]:
    """``{header: {first cell's code: [the other cells]}}`` of the doc's tables."""
    tables, header = {}, None
    for line in (DOCS / doc).read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = None
        elif header is None:
            header = line.strip()
            tables.setdefault(header, {})
        elif m := re.match(r"\|\s*`([^`]+)`\s*\|(.*)\|\s*$", line):
            assert m.group(1) not in tables[header], f"{doc}: {m.group(1)} twice"
            tables[header][m.group(1)] = [c.strip() for c in m.group(2).split("|")]
    return tables


def _schema_keys(schema, prefix: str = "") -> dict:
    """``{dotted key path: Key}`` of a schema and its nested tables (``logs[].path``)."""
    out = {}
    for name, key in schema.items():
        path = K.join(prefix, name)
        out[path] = key
        if key.kind == "table" and key.schema is not None:
            out |= _schema_keys(key.schema, path)
        if key.kind == "list" and isinstance(key.items, Mapping):
            out |= _schema_keys(key.items, path + "[]")
    return out


def _plain(value):
    return [_plain(v) for v in value] if isinstance(value, list | tuple) else value


def _check_documented(doc: str, known: dict, required=()) -> None:
    """Every key the validator knows has a row (and no row names another key); "required"
    exactly for the required keys; a default written as TOML (`...`) is the schema's; each
    allowed name of a key with choices appears in its row."""
    rows = _doc_tables(doc)[KEY_HEADER]
    # a table (or list of tables) with a schema may go by its heading instead of a row
    sections = {p for p, k in known.items() if k.schema is not None or isinstance(k.items, Mapping)}
    missing = sorted(set(known) - sections - set(rows))
    extra = sorted(set(rows) - set(known))
    assert not missing and not extra, f"{doc}: undocumented {missing}; unknown {extra}"
    for path, key in known.items():
        if path not in rows:
            continue
        kind, default, meaning = rows[path]
        if key.default is K.REQUIRED or path in required:
            assert default == "required", (path, default)
        elif default.startswith("`") and default.endswith("`"):
            written = tomllib.loads(f"v = {default[1:-1]}")["v"]
            assert written == _plain(key.default), (path, written, key.default)
        else:  # words: an optional key without a value, or a table
            assert key.default is None or key.kind == "table", (path, default, key.default)
        choices = key.choices
        names = choices.names() if hasattr(choices, "names") else choices or ()
        for name in names:
            assert re.search(rf"[`\"]{re.escape(name)}[`\"]", kind + meaning), (path, name)


def test_sweep_doc_lists_every_scenario_key():
    known = _schema_keys(_scenario.SCHEMA)
    for family, schema in WIND_SCHEMAS.items():
        known |= _schema_keys(schema, f"wind.{family}")
    _check_documented("sweep_toml.md", known)
    distributions = _doc_tables("sweep_toml.md")["| distribution | its keys | example |"]
    assert set(distributions) == set(DISTRIBUTIONS)
    for name, (_, parameters) in DISTRIBUTIONS.items():
        assert re.findall(r"`(\w+)`", distributions[name][0]) == list(parameters), name


def test_fit_doc_lists_every_fit_key():
    from jaxaero._config import _aircraft as A
    from jaxaero._identify import _cli

    known = _schema_keys(_cli.SCHEMA) | _schema_keys(A.SCHEMA, "aircraft")
    known |= _schema_keys(A.INERTIA, "aircraft.inertia") | _schema_keys(
        A.LINEAR_AERO, "aircraft.aero"
    )
    known["aircraft.propulsion.type"] = A.PROPULSION_TYPE
    for _, schema in A.PROPULSION.values():
        known |= _schema_keys(schema, "aircraft.propulsion")
    _check_documented("fit_toml.md", known, required=tuple(_cli.NEEDED))


def _toml_blocks(doc: str) -> list[str]:
    return re.findall(r"```toml\n(.*?)```", (DOCS / doc).read_text(encoding="utf-8"), re.S)


def test_the_sweep_doc_example_loads(tmp_path):
    (example,) = _toml_blocks("sweep_toml.md")
    path = tmp_path / "scenario.toml"
    path.write_text(example)
    scenario = _scenario.load(path)
    raw = tomllib.loads(example)
    # what the file says is what the scenario holds (nothing dropped or defaulted over)
    for table in ("sweep", "aircraft", "model", "initial", "maneuver", "solver", "output"):
        for key, value in raw[table].items():
            assert scenario.settings[table][key] == _plain(value), (table, key)
    assert isinstance(scenario.model, ja.SixDofSequential) and scenario.t1 == 17.0
    assert set(scenario.settings["wind"]) == set(raw["wind"])


F16 = Path("nesc", "models", "F16_package", "F16_S119_source")


@pytest.mark.parametrize("index", range(3))
def test_the_fit_doc_examples_load(tmp_path, shared_dir, index):
    """Each example of docs/fit_toml.md is read and its model built by the real loader (the
    DAVE-ML one with NASA's F-16 files beside it; skipped without them)."""
    from jaxaero._identify import _cli

    blocks = _toml_blocks("fit_toml.md")
    assert len(blocks) == 3
    example = blocks[index]
    if "[aircraft.daveml]" in example:
        files = tomllib.loads(example)["aircraft"]["daveml"]
        source = None if shared_dir is None else shared_dir / F16
        if source is None or not all((source / files[k]).is_file() for k in ("aero", "inertia")):
            pytest.skip("NASA's DAVE-ML F-16 files (../shared/nesc) are not here")
        for k in ("aero", "propulsion", "inertia"):
            (tmp_path / files[k]).symlink_to(source / files[k])
    path = tmp_path / "fit.toml"
    path.write_text(example)
    config = _cli.read_config(path)
    model = _cli.build_model(config, path)
    raw = tomllib.loads(example)
    assert config["params"] == raw["params"] and len(config["logs"]) == len(raw["logs"])
    assert isinstance(
        model, ja.SixDofReference if "six_dof_reference" in example else ja.SixDofSequential
    )
    if "mass" in raw["aircraft"]:
        assert float(model.aircraft.mass) == raw["aircraft"]["mass"]
