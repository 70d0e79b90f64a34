"""Scenarios: an aircraft, a model, a maneuver, a wind distribution and outcomes, from TOML.

The command line (``jaxaero sweep``, ``jaxaero simulate``) reads a scenario from
a TOML file; every key has a default, so an empty file (or no file) is the
built-in scenario: the aerobatic aircraft flying a Half-Cuban Eight, point-mass
model, through sampled steady wind + shear + gust + turbulence, 1 000 samples.
``DEFAULT_TOML`` is that scenario written out in full; ``jaxaero sweep
--print-config`` prints it as a starting point for your own file. The tables
are checked by ``_keys`` against ``SCHEMA``; names resolve in ``_registry``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np

from .. import controls as controls_mod
from .._sweep import gate_miss
from .._trim import trim
from ..models import PointMassInputs
from ..sampling import WindDistribution
from ..sampling._toml import SCHEMAS as WIND_SCHEMAS
from ._keys import ConfigError, Key, check, read_toml
from ._registry import AIRCRAFT, EARTHS, MANEUVERS, MODELS, OUTCOMES

DEFAULT_TOML = """\
# jaxaero scenario (every key optional; these are the defaults)

[sweep]
n = 1000                 # number of sampled wind fields
seed = 0                 # 0 … 2**64 − 1
chunk_size = 250         # flights per chunk (memory is bounded by it)
outcomes = ["final_north", "final_east", "final_altitude", "min_altitude", "max_load_factor"]
save_paths = true        # keep each flight's path (for the 3-D bundle plot)
sensitivities = true     # d outcome / d wind parameter per sample (forward-mode AD, per radian
                         # for the wind direction)
# gates = [{time = 10.0, north = 700.0, east = 0.0, down = -1300.0}]

[aircraft]
name = "aerobatic"       # aerobatic | f16

[model]
type = "point_mass"      # point_mass | point_mass_angles | six_dof_sequential (or six_dof)
                         # | six_dof_reference
earth = "flat"           # flat | wgs84

[initial]
north = 0.0              # m
east = 0.0               # m
altitude = 1000.0        # m
airspeed = 90.0          # m/s
course = 0.0             # deg, aerodynamic course

[maneuver]
name = "half_cuban_eight"   # half_cuban_eight | loop | vertical_climb_with_roll | level
# duration = 20.0           # s (default: the maneuver's own length; 30 s for level)

[solver]
rtol = 1e-6
atol = 1e-6
max_steps = 16384
num_times = 201          # saved times over the flight (≥ 2: from its start to its end)

[output]
path = "sweep.nc"        # result file (NetCDF)
plots = "sweep_plots"    # folder for the PNG plots; "" for none

# [wind.*]: see default_toml(), which appends the default wind distribution
"""

_NUMBER = Key("float")
_POSITIVE_INT = Key("int", positive=True)
GATE = {k: _NUMBER for k in ("time", "north", "east", "down")}
SWEEP = {
    "n": Key("int", 1000, positive=True),
    "seed": Key("int", 0, help="0 … 2**64 − 1"),
    "chunk_size": Key("int", 250, positive=True),
    "outcomes": Key(
        "list",
        ["final_north", "final_east", "final_altitude", "min_altitude", "max_load_factor"],
        items="str",
        choices=OUTCOMES,
        what="outcome",
    ),
    "save_paths": Key("bool", True),
    "sensitivities": Key("bool", True),
    "gates": Key("list", [], items=GATE, help="a list of {time, north, east, down} tables"),
}
SCHEMA: dict[str, Key] = {
    "sweep": Key("table", {}, schema=SWEEP),
    "aircraft": Key("table", {}, schema={"name": Key("str", "aerobatic", choices=AIRCRAFT)}),
    "model": Key(
        "table",
        {},
        schema={
            "type": Key("str", "point_mass", choices=MODELS),
            "earth": Key("str", "flat", choices=EARTHS),
        },
    ),
    "initial": Key(
        "table",
        {},
        schema={
            "north": Key("float", 0.0, help="m"),
            "east": Key("float", 0.0, help="m"),
            "altitude": Key("float", 1000.0, help="m"),
            "airspeed": Key("float", 90.0, positive=True, help="m/s"),
            "course": Key("float", 0.0, help="degrees"),
        },
    ),
    "maneuver": Key(
        "table",
        {},
        schema={
            "name": Key("str", "half_cuban_eight", choices=MANEUVERS),
            "duration": Key("float", None, positive=True, help="s"),
        },
    ),
    "solver": Key(
        "table",
        {},
        schema={
            "rtol": Key("float", 1e-6, positive=True),
            "atol": Key("float", 1e-6, positive=True),
            "max_steps": Key("int", 16384, positive=True),
            "num_times": Key("int", 201, positive=True, help="≥ 2"),
        },
    ),
    "output": Key(
        "table", {}, schema={"path": Key("str", "sweep.nc"), "plots": Key("str", "sweep_plots")}
    ),
    "wind": Key("table", None),  # checked by _wind (WindDistribution.from_config)
}


@dataclass
class Scenario:
    """A scenario read from TOML: the plain settings plus the built objects."""

    settings: dict
    model: Any = field(repr=False)
    controls: Any = field(repr=False)
    wind: Any = field(repr=False)
    t1: float = 0.0
    initial_kwargs: dict = field(default_factory=dict, repr=False)

    def initial_state(self, wind_field=None):
        """The initial state in a given wind field (air-relative start)."""
        return self.model.initial_state(wind=wind_field, **self.initial_kwargs)

    def outcomes(self) -> list:
        out: list = list(self.settings["sweep"]["outcomes"])
        for i, g in enumerate(self.settings["sweep"]["gates"]):
            out.append((f"gate{i}_miss", gate_miss(g["time"], g["north"], g["east"], g["down"])))
        return out

    def sweep_kwargs(self) -> dict:
        s = self.settings
        return dict(
            n=s["sweep"]["n"],
            key=s["sweep"]["seed"],
            chunk_size=s["sweep"]["chunk_size"],
            t1=self.t1,
            controls=self.controls,
            outcomes=self.outcomes(),
            ts=np.linspace(0.0, self.t1, s["solver"]["num_times"]),
            save_paths=s["sweep"]["save_paths"],
            sensitivities=s["sweep"]["sensitivities"],
            rtol=s["solver"]["rtol"],
            atol=s["solver"]["atol"],
            max_steps=s["solver"]["max_steps"],
            config=s,
        )


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def default_toml() -> str:
    """The built-in scenario as a TOML file, wind distribution included (units as comments)."""
    lines = [DEFAULT_TOML.split("# [wind.*]")[0].rstrip(), ""]
    for family, values in _default_wind_config().items():
        lines.append(f"[wind.{family}]")
        for k, v in values.items():
            unit = WIND_SCHEMAS[family][k].help
            lines.append(f"{k} = {_toml_value(v)}" + (f"    # {unit}" if unit else ""))
        lines.append("")
    return "\n".join(lines)


def _err(where: str, message: str) -> ConfigError:
    return ConfigError(f"configuration: {where}: {message}")


def _merge(raw: dict) -> dict:
    """Defaults merged with ``raw``; unknown sections/keys and bad values raise."""
    try:
        settings = check(raw, SCHEMA)
    except ConfigError as e:
        raise ConfigError(f"configuration: {e}") from None
    seed = settings["sweep"]["seed"]
    if not 0 <= seed < 2**64:
        raise _err("sweep.seed", f"must be an integer in 0 … 2**64 − 1 (e.g. 0); got {seed}")
    num_times = settings["solver"]["num_times"]
    if num_times < 2:
        raise _err(
            "solver.num_times",
            "must be ≥ 2: the first and last saved times are the start and the end of the "
            f"flight (the final_* outcomes are read at the last); got {num_times}",
        )
    if settings["wind"] is None:
        settings["wind"] = _default_wind_config()
    return settings


def _default_wind_config() -> dict:
    return WindDistribution.default().to_config()


def load(path=None, *, overrides: dict | None = None) -> Scenario:
    """Read a scenario from a TOML file (``None``: the built-in default) and build it.

    ``overrides``: ``{"sweep": {"n": 10}, ...}`` applied on top of the file. Errors
    are one line, ``configuration: FILE: table.key: what is wrong and the fix``.
    """
    raw: dict = {}
    if path is not None:
        path = Path(path)
        try:
            raw = read_toml(path, empty_ok=True)  # an empty file: every default
        except ConfigError as e:
            raise ConfigError(f"configuration: {e}") from None
    for section, values in (overrides or {}).items():
        raw.setdefault(section, {})
        if isinstance(raw[section], dict):
            raw[section] = {**raw[section], **values}
    try:
        return build(raw)
    except ConfigError as e:
        if path is None:
            raise
        message = str(e).removeprefix("configuration: ")
        raise ConfigError(f"configuration: {path}: {message}") from None


def build(raw: dict) -> Scenario:
    """Build a scenario from a parsed TOML dict (see ``DEFAULT_TOML``)."""
    settings = _merge(raw)
    try:
        wind = WindDistribution.from_config(settings["wind"])
    except ValueError as e:
        raise ConfigError(f"configuration: {e}") from None
    settings["wind"] = wind.to_config()

    a, m, man, ini = (settings[k] for k in ("aircraft", "model", "maneuver", "initial"))
    aircraft = AIRCRAFT.resolve(a["name"], "aircraft.name").make()()
    earth = EARTHS.resolve(m["earth"], "model.earth").make()()
    model_entry = MODELS.resolve(m["type"], "model.type")
    six_dof = "six_dof" in model_entry.tags
    if "six_dof_only" in AIRCRAFT.resolve(a["name"], "aircraft.name").tags and not six_dof:
        names = " or ".join(MODELS.names("six_dof"))
        raise _err("model.type", f"the {a['name']} flies with a 6-DoF model: {names}")
    maneuver = MANEUVERS.resolve(man["name"], "maneuver.name")
    if a["name"] == "f16" and "trim" not in maneuver.tags:
        raise _err(
            "maneuver.name",
            "the built-in maneuvers are tuned for the aerobatic aircraft; the f16 allows 'level'",
        )
    model = model_entry.make()(aircraft, earth=earth)

    course = np.radians(ini["course"])  # degrees at the edge, radians inside
    initial = dict(
        position_n=(ini["north"], ini["east"], -ini["altitude"]),
        airspeed=ini["airspeed"],
        course=course,
    )
    if "trim" in maneuver.tags:
        trimmed = trim(
            model, airspeed=ini["airspeed"], altitude=ini["altitude"], course=course, throw=False
        )
        if not bool(trimmed.success):
            raise _err("initial", trimmed.message.removeprefix("trim: "))
        controls = trimmed.inputs
        for key in ("alpha", "throttle"):
            if key in model.initial_keywords:
                initial[key] = float(trimmed.values[key])
        t1 = man["duration"] or 30.0
    else:
        guidance = maneuver.make()()
        # Guidance gives point-mass inputs; a model flown by its surfaces needs the autopilot.
        flies_guidance = isinstance(model.default_inputs(), PointMassInputs)
        controls = guidance if flies_guidance else controls_mod.Autopilot(guidance, model)
        entry = dict(alpha=0.04, throttle=1.0)
        initial.update({k: v for k, v in entry.items() if k in model.initial_keywords})
        t1 = man["duration"] or float(guidance.times[-1])
    return Scenario(settings, model, controls, wind, float(t1), initial)


def mean_parameters(wind) -> dict:
    """The distribution means as one sample's parameter dict (for ``jaxaero simulate``)."""
    return {k: jnp.asarray(v) for k, v in wind.means().items()}
