"""``jaxaero fit`` configurations: any aircraft from TOML, every value checked, plain help.

The aircraft a TOML file describes is compared leaf by leaf with the one the Python
constructors build from the same numbers (written out here independently: the inertia
tensor by hand, the limits converted with NumPy); bad values are refused in one line
naming the file and the key. No fit runs here (``tests/test_identify.py`` runs one).
"""

import dataclasses
import textwrap
import tomllib

import jax
import numpy as np
import pytest

import jaxaero as ja
from jaxaero._identify import _cli
from jaxaero.cli import main

LOGS = '\n[[logs]]\npath = "flight.csv"\n'


def _write(tmp_path, body: str, name="fit.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


def _aircraft(path):
    return _cli.build_model(_cli.read_config(path), path).aircraft


def assert_same_tree(a, b):
    """Same structure, and every leaf equal in value, shape and dtype."""
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        x, y = np.asarray(x), np.asarray(y)
        assert x.dtype == y.dtype and x.shape == y.shape
        np.testing.assert_allclose(x, y, rtol=1e-15, atol=0.0)


DESCRIPTION = """
    params = ["Cm_alpha"]

    [aircraft]
    mass = 1040.0
    reference_area = 16.2
    span = 10.9
    chord = 1.49
    inertia = { Ixx = 1285.0, Iyy = 1825.0, Izz = 2667.0, Ixz = 95.0, Ixy = -3.0 }
    cg = [0.05, 0.0, 0.01]
    deflection_limits_deg = [25.0, 20.0, 16.0]

    [aircraft.aero]
    CL0 = 0.31
    CL_alpha = 4.41
    CD0 = 0.032
    CD_k = 0.054
    Cm0 = 0.04
    Cm_alpha = -0.61
    Cm_q = -12.4
    Cm_de = -1.12
    Cl_p = -0.48
    Cn_r = -0.094
    alpha_stall = 0.28

    [aircraft.propulsion]
    type = "propeller"
    max_power = 134000.0
    efficiency = 0.8
    static_thrust = 2600.0
"""


def _python_description(**changes):
    """The aircraft of ``DESCRIPTION`` from the Python constructors."""
    fields = dict(
        mass=1040.0,
        reference_area=16.2,
        span=10.9,
        chord=1.49,
        # Products of inertia are the integrals (Ixz = ∫xz dm): the tensor holds them negated.
        inertia=[[1285.0, 3.0, -95.0], [3.0, 1825.0, 0.0], [-95.0, 0.0, 2667.0]],
        cg=[0.05, 0.0, 0.01],
        deflection_limits=np.radians([25.0, 20.0, 16.0]),
        aero=ja.aircraft.LinearAero(
            CL0=0.31, CL_alpha=4.41, CD0=0.032, CD_k=0.054, Cm0=0.04, Cm_alpha=-0.61,
            Cm_q=-12.4, Cm_de=-1.12, Cl_p=-0.48, Cn_r=-0.094, alpha_stall=0.28,
        ),
        propulsion=ja.aircraft.PropellerThrust(
            max_power=134000.0, efficiency=0.8, static_thrust=2600.0
        ),
    )  # fmt: skip
    return ja.aircraft.Aircraft(**(fields | changes))


def test_a_description_builds_the_python_aircraft(tmp_path):
    """Mass, inertia (principal moments and products), geometry, c.g., limits, LinearAero
    and a propeller: the same pytree as the constructors give."""
    aircraft = _aircraft(_write(tmp_path, DESCRIPTION + LOGS))
    assert_same_tree(aircraft, _python_description())
    assert isinstance(aircraft.propulsion, ja.aircraft.PropellerThrust)


def test_the_tensor_form_and_scaled_thrust(tmp_path):
    """The inertia as the 3x3 tensor itself; ScaledThrust; no propulsion table: a glider."""
    body = DESCRIPTION.replace(
        "inertia = { Ixx = 1285.0, Iyy = 1825.0, Izz = 2667.0, Ixz = 95.0, Ixy = -3.0 }",
        "inertia = [[1285.0, 3.0, -95.0], [3.0, 1825.0, 0.0], [-95.0, 0.0, 2667.0]]",
    )
    propeller = body[body.index("    [aircraft.propulsion]") :]
    scaled = body.replace(propeller, '    [aircraft.propulsion]\n    type = "scaled"\n'
                          "    max_thrust = 3000.0\n")  # fmt: skip
    python = _python_description(propulsion=ja.aircraft.ScaledThrust(max_thrust=3000.0))
    assert_same_tree(_aircraft(_write(tmp_path, scaled + LOGS)), python)
    glider = _aircraft(_write(tmp_path, body.replace(propeller, "") + LOGS))
    assert_same_tree(glider, _python_description(propulsion=None))


def test_a_builtin_aircraft_with_its_numbers_replaced(tmp_path):
    path = _write(
        tmp_path,
        """
        params = ["Cm_q"]
        [aircraft]
        name = "aerobatic"
        mass = 870.0
        inertia = { Ixx = 560.0, Iyy = 1100.0, Izz = 1350.0, Ixz = 25.0 }
        [aircraft.aero]
        Cm_alpha = -0.4
        Cm_q = -10
        [aircraft.propulsion]
        type = "scaled"
        max_thrust = 3500.0
        """
        + LOGS,
    )
    base = ja.aircraft.aerobatic()
    expected = dataclasses.replace(
        base,
        mass=870.0,
        inertia=[[560.0, 0.0, -25.0], [0.0, 1100.0, 0.0], [-25.0, 0.0, 1350.0]],
        aero=dataclasses.replace(base.aero, Cm_alpha=-0.4, Cm_q=-10.0),
        propulsion=ja.aircraft.ScaledThrust(max_thrust=3500.0),
    )
    assert_same_tree(_aircraft(path), expected)
    # the F-16's aerodynamic model has other fields
    f16 = _write(tmp_path, 'params = ["mass"]\n[aircraft]\nname = "f16"\n[aircraft.aero]\n'
                 "xcg = 0.3\n" + LOGS, "f16.toml")  # fmt: skip
    assert_same_tree(_aircraft(f16), ja.aircraft.f16(xcg=0.3))


def test_daveml_files_build_what_from_daveml_builds(tmp_path, shared_dir):
    models = None if shared_dir is None else shared_dir / "nesc" / "models"
    if models is None or not (models / "brick_aero.dml").is_file():
        pytest.skip("NASA's DAVE-ML brick files (../shared/nesc/models) are not here")
    for name in ("brick_aero.dml", "brick_inertia.dml"):
        (tmp_path / name).symlink_to(models / name)
    path = _write(
        tmp_path,
        """
        params = ["mass"]
        [aircraft]
        span = 0.2
        [aircraft.daveml]
        aero = "brick_aero.dml"
        inertia = "brick_inertia.dml"
        """
        + LOGS,
    )
    python = ja.aircraft.from_daveml(  # the same paths: the file name is part of the model
        aero=tmp_path / "brick_aero.dml", inertia=tmp_path / "brick_inertia.dml"
    )
    assert_same_tree(_aircraft(path), dataclasses.replace(python, span=0.2))


DESCRIBED = "[aircraft]\nmass = 1.0\nreference_area = 1.0\nspan = 1.0\nchord = 1.0\n"


@pytest.mark.parametrize(
    "body, message",
    [
        ('[aircraft]\nname = "aerobatic"\ninertia = { Ixx = "560", Iyy = 1.0, Izz = 1.0 }\n',
         "aircraft.inertia.Ixx: must be a number (kg m²); got the string '560'"),
        ('[aircraft]\nname = "aerobatic"\n'
         "inertia = { Ixx = 1.0, Iyy = 1.0, Izz = 1.0, Ixz = 2.0 }\n",
         "aircraft.inertia: must be positive definite"),
        ('[aircraft]\nname = "aerobatic"\ninertia = [[1.0, 0.0], [0.0, 1.0]]\n',
         "aircraft.inertia: must be a 3x3 list"),
        ('[aircraft]\nname = "aerobatic"\ninertia = [[1, 0, 0], [0, 1, "0"], [0, 0, 1]]\n',
         "aircraft.inertia[1][2]: must be a number; got the string '0'"),
        ('[aircraft]\nname = "aerobatic"\ninertia = { Ixx = 1.0, Iyy = 1.0 }\n',
         "aircraft.inertia: missing key(s) Izz"),
        ('[aircraft]\nname = "aerobatic"\nmass = true\n',
         "aircraft.mass: must be a number (kg); got the boolean true"),
        ('[aircraft]\nname = "aerobatic"\nmass = -5.0\n', "aircraft.mass: must be positive"),
        ('[aircraft]\nname = "aerobatic"\ndeflection_limits_deg = [25.0, 20.0]\n',
         "aircraft.deflection_limits_deg: must be a list of 3 numbers"),
        ('[aircraft]\nname = "aerobatic"\ncg = [0.0, "0", 0.0]\n',
         "aircraft.cg[1]: must be a number"),
        ('[aircraft]\nname = "aerobatic"\nmas = 870.0\n',
         "aircraft.mas: unknown key; allowed: name, daveml, mass"),
        ('[aircraft]\nname = "cessna"\n', "aircraft.name: unknown aircraft 'cessna'"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.aero]\nCm_alfa = 1.0\n',
         "aircraft.aero.Cm_alfa: unknown key; allowed: CL0"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.aero]\nCm_q = "-12"\n',
         "aircraft.aero.Cm_q: must be a number; got the string '-12'"),
        ('[aircraft]\nname = "f16"\n[aircraft.aero]\nxcg = [0.3]\n',
         "aircraft.aero.xcg: must be a number; got the list [0.3]"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.propulsion]\ntype = "jet"\n',
         "aircraft.propulsion.type: unknown propulsion type 'jet'; allowed: 'propeller', 'scaled'"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.propulsion]\nmax_thrust = 1.0\n',
         "aircraft.propulsion: missing key type"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.propulsion]\ntype = "propeller"\n'
         "max_power = 1.0\n", "aircraft.propulsion: missing key(s) efficiency, static_thrust"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.propulsion]\ntype = "scaled"\n'
         'max_thrust = "3000"\n',
         "aircraft.propulsion.max_thrust: must be a number (N at full throttle, sea level)"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.propulsion]\ntype = "scaled"\n'
         "max_thrust = 1.0\nmax_power = 1.0\n",
         "aircraft.propulsion.max_power: unknown key; allowed: type, max_thrust"),
        (DESCRIBED, "aircraft: give name = one of 'aerobatic', 'f16', a [aircraft.daveml] table, "
                    "or a full description; missing inertia, aero"),
        (DESCRIBED + "inertia = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n[aircraft.aero]\nCL_alfa = 5\n",
         "aircraft.aero.CL_alfa: unknown key; allowed: CL0, CL_alpha"),
        ('[aircraft]\nname = "aerobatic"\n[aircraft.daveml]\naero = "a.dml"\ninertia = "i.dml"\n',
         "aircraft: give name or a [aircraft.daveml] table, not both"),
        ('[aircraft]\n[aircraft.daveml]\naero = "a.dml"\ninertia = "i.dml"\n',
         "aircraft.daveml.aero: no such file"),
        ('[aircraft]\n[aircraft.daveml]\naero = "a.dml"\n',
         "aircraft.daveml: missing key(s) inertia"),
        ('[aircraft]\n[aircraft.daveml]\naero = "a.dml"\ninertia = "i.dml"\n'
         "inertia_inputs = { CG = \"25\" }\n",
         "aircraft.daveml.inertia_inputs.CG: must be a number; got the string '25'"),
    ],
)  # fmt: skip
def test_bad_aircraft_values_are_refused_naming_the_file_and_key(tmp_path, capsys, body, message):
    path = _write(tmp_path, 'params = ["mass"]\n' + body + LOGS)
    args = type("Args", (), dict(config=str(path), out=None, overwrite=False))()
    assert _cli.fit_command(args) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"jaxaero fit: {path}: "), err
    assert message in err, err


@pytest.mark.parametrize(
    "body, message",
    [
        ('params = []\n[aircraft]\nname = "aerobatic"\n' + LOGS,
         "params: must be a non-empty list"),
        ('params = ["Cm_q", 3]\n[aircraft]\nname = "aerobatic"\n' + LOGS,
         "params[1]: must be a string"),
        ('[aircraft]\nname = "aerobatic"\n' + LOGS, "params: missing"),
        ('params = ["Cm_q"]\n' + LOGS, "aircraft: missing; the configuration needs an [aircraft]"),
        ('params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n', "logs: missing"),
        ('params = ["Cm_q"]\nmethod = "magic"\n', "method: unknown method 'magic'"),
        ('params = ["Cm_q"]\noptimizer = "bfgs"\n', "optimizer: unknown optimizer 'bfgs'"),
        ('params = ["Cm_q"]\njac = "central"\n', "jac: unknown jac 'central'"),
        ('params = ["Cm_q"]\nmodel = "point_mass"\n', "model: unknown model 'point_mass'"),
        ('params = ["Cm_q"]\nearth = "round"\n', "earth: unknown earth 'round'"),
        ('params = ["Cm_q"]\nsegment_duration = -2.0\n', "segment_duration: must be positive"),
        ('params = ["Cm_q"]\nsensor_errors = { alpha = "bias" }\n',
         "sensor_errors.alpha: must be a list"),
        ('params = ["Cm_q"]\nestimate_initial_state = "true"\n',
         "estimate_initial_state: must be true or false"),
        ('params = ["Cm_q"]\nmethd = "output_error"\n', "did you mean 'method'?"),
        ('params = ["Cm_q"]\n[wind]\nnorth = "2"\n', "wind.north: must be a number (m/s)"),
        ('params = ["Cm_q"]\n[[logs]]\npath = "f.csv"\nformat = "xls"\n',
         "logs[0].format: unknown log format 'xls'"),
        ('params = ["Cm_q"]\n[[logs]]\nformat = "csv"\n', "logs[0]: missing key(s) path"),
        ('params = ["Cm_q"]\n[[logs]]\npath = "f.csv"\ncolumns = { alpha = 3 }\n',
         "logs[0].columns.alpha: must be a string"),
        ('params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n[[logs]]\npath = "f.ulg"\n'
         'format = "ulog"\nunits = { alpha = "deg" }\n',
         "logs[0]: columns and units do not apply to ulog files"),
        ('params = ["Cm_q"]\n[aircraft]\nname = "aerobatic"\n' + LOGS,
         "logs[0].path: no such file"),
    ],
)  # fmt: skip
def test_bad_top_level_values_are_refused_naming_the_file_and_key(tmp_path, capsys, body, message):
    path = _write(tmp_path, body)
    args = type("Args", (), dict(config=str(path), out=None, overwrite=False))()
    assert _cli.fit_command(args) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith(f"jaxaero fit: {path}: "), err
    assert message in err, err


def test_earth_segments_and_sensor_errors_reach_identify(tmp_path, monkeypatch):
    """``earth``/``latitude`` build the model's Earth; ``segment_duration`` and
    ``sensor_errors`` are passed to ``identify`` as its keywords (captured here: no fit)."""
    (tmp_path / "flight.csv").write_text("time,elevator\n0,0\n1,0\n")
    path = _write(
        tmp_path,
        """
        params = ["Cm_q"]
        earth = "wgs84"
        latitude = 47.0
        segment_duration = 2.0
        sensor_errors = { alpha = ["bias", "scale"], p = ["delay"] }
        [aircraft]
        name = "aerobatic"
        [[logs]]
        path = "flight.csv"
        """,
    )
    seen = {}
    monkeypatch.setattr(_cli, "identify", lambda model, logs, params, **kw: seen.update(
        model=model, **kw))  # fmt: skip
    _cli.run_config(path)
    earth = seen["model"].earth
    assert isinstance(earth, ja.WGS84) and float(earth.origin_latitude) == np.radians(47.0)
    assert seen["segment_duration"] == 2.0
    assert seen["sensor_errors"] == {"alpha": ("bias", "scale"), "p": ("delay",)}
    flat = _cli.build_model(_cli.read_config(_write(tmp_path, DESCRIPTION + LOGS, "f.toml")), path)
    assert isinstance(flat.earth, ja.FlatEarth)
    with pytest.raises(ValueError, match="latitude: must be within ±90"):
        _cli.build_model(dict(_cli.read_config(path), latitude=147.0), path)


def test_fit_help_is_plain_text_with_a_valid_example(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fit", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for markup in ("``", "::", ":class:", ":func:", "**"):
        assert markup not in out, markup
    assert "docs/fit_toml.md" in out
    # the example in the help is a valid configuration (indented lines after "A minimal file")
    example = out.split("A minimal file:")[1].split("Every key")[0]
    lines = [line for line in example.splitlines() if line.startswith("    ") or not line.strip()]
    config = _cli.check_config(tomllib.loads(textwrap.dedent("\n".join(lines))))
    assert config["params"] == ["Cm_alpha", "Cm_q", "Cm_de"]
    assert config["logs"][0]["units"] == {"alpha": "deg", "q": "deg/s"}
