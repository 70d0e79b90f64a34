"""The ``[wind]`` TOML table <-> ``jaxaero.sampling.WindDistribution``.

Each built-in family (``steady``, ``shear``, ``gust``, ``downburst``,
``turbulence``) is a table of its constructor's arguments, checked by one
schema each (``_keys``); distributions are numbers (``Fixed``) or one-key
tables such as ``{normal = {mean = 0.0, std = 1.0}}``. Units are SI except the
steady wind's ``direction``, which the TOML gives in **degrees** (where the
wind comes from, clockwise from north) and the library holds in radians.
"""

import math
from collections.abc import Mapping

from .._config._keys import REQUIRED, ConfigError, Key, check, prefixed, shown, suggestion
from ._distributions import (
    DISTRIBUTIONS,
    AbstractDistribution,
    Fixed,
    is_number,
    plain,
    scaled,
)
from ._families import (
    FAMILIES,
    NAMED_DIRECTIONS,
    Downburst,
    Gust,
    Shear,
    SteadyWind,
    Turbulence,
)
from ._sampled import Sampled

_RAD_PER_DEG = math.pi / 180.0


def distribution_from_config(value, *, where: str) -> AbstractDistribution:
    """A scalar distribution from its config form (the inverse of ``to_config``).

    **Arguments:**

    - ``value``: a number (``Fixed``), a one-key dict such as
      ``{"normal": {"mean": 0.0, "std": 1.0}}``, ``{"uniform": {"low": 0.0,
      "high": 8.0}}``, ``{"truncated_normal": {"mean", "std", "low", "high"}}``,
      ``{"log_normal": {"median", "sigma"}}``, ``{"fixed": {"value": 1.0}}``,
      or an ``AbstractDistribution`` (returned as is).
    - ``where``: the key path of ``value`` for error messages, e.g.
      ``"wind.gust.amplitude"``.

    **Returns:** the ``AbstractDistribution``. Raises ``ValueError`` naming
    ``where``, the bad key and the allowed values.
    """
    if isinstance(value, AbstractDistribution):
        return value
    if is_number(value):
        try:
            return Fixed(float(value))
        except ValueError as e:
            raise prefixed(where, e) from e
    allowed = ", ".join(DISTRIBUTIONS)
    if not isinstance(value, Mapping) or len(value) != 1:
        raise ConfigError(
            f"{where}: expected a number or a table with exactly one distribution key "
            f"(one of {allowed}), e.g. {{normal = {{mean = 0.0, std = 1.0}}}}; got {shown(value)}"
        )
    ((kind, args),) = value.items()
    if kind not in DISTRIBUTIONS:
        raise ConfigError(
            f"{where}.{kind}: unknown distribution; allowed: {allowed}"
            + suggestion(kind, DISTRIBUTIONS)
        )
    cls, names = DISTRIBUTIONS[kind]
    # Infinite bounds are the distribution's to judge (a one-sided TruncatedNormal).
    numbers = check(args, {n: Key("float", finite=False) for n in names}, f"{where}.{kind}")
    try:
        return cls(*numbers.values())
    except ValueError as e:
        raise prefixed(where, e) from e


def _distribution(value, where):
    return distribution_from_config(value, where=where)


def _vector(value, where):
    if isinstance(value, str):
        return value  # a named direction: the constructor checks the name
    if not isinstance(value, list | tuple) or len(value) != 3 or not all(map(is_number, value)):
        raise ConfigError(
            f"{where}: must be a list of 3 numbers (north, east, down) or a name "
            f"({', '.join(NAMED_DIRECTIONS)}); got {shown(value)}"
        )
    return tuple(float(v) for v in value)


def _pair(value, where):
    if len(value) != 2 or not all(map(is_number, value)):
        raise ConfigError(
            f"{where}: must be a list of 2 numbers [kappa_min, kappa_max]; got {shown(value)}"
        )
    return tuple(float(k) for k in value)


def _d(default=REQUIRED, help=""):
    """A distribution key: a number or a one-key table."""
    return Key("any", default, convert=_distribution, help=help)


_DIRECTION = Key("any", convert=_vector)
SCHEMAS: dict[str, dict[str, Key]] = {
    "steady": {
        "speed": _d(help="m/s"),
        "direction": _d(help="degrees, where the wind comes from, clockwise from north"),
        "vertical": _d(0.0, help="m/s, NED down component"),
    },
    "shear": {
        "gradient_north": _d(0.0, help="1/s"),
        "gradient_east": _d(0.0, help="1/s"),
        "reference_altitude": Key("float", 1000.0, help="m"),
    },
    "gust": {
        "amplitude": _d(help="m/s"),
        "length": _d(help="m"),
        "start": _d(help="s, the encounter time"),
        "direction": Key("any", "north", convert=_vector),
        "component": Key("any", "up", convert=_vector),
        "speed": Key("float", 0.0, help="m/s"),
        "encounter_speed": Key("float", 90.0, help="m/s"),
    },
    "downburst": {
        "north": _d(help="m"),
        "east": _d(help="m"),
        "max_outflow": _d(help="m/s"),
        "radius": _d(1000.0, help="m"),
        "z_star": _d(200.0, help="m"),
        "epsilon": _d(30.0, help="m"),
    },
    "turbulence": {
        "sigma": _d(None, help="m/s"),
        "length_scale": _d(None, help="m"),
        "intensity": Key("str", None),
        "altitude": Key("float", None, help="m"),
        "form": Key("str", "von_karman"),
        "num_modes": Key("int", 32),
        "kappa_range": Key("list", (0.05, 20.0), convert=_pair),
    },
}
del _DIRECTION


def _construct(where: str, constructor, *args, **kwargs) -> Sampled:
    try:
        return constructor(*args, **kwargs)
    except ValueError as e:
        raise prefixed(where, e) from e


def _turbulence(v: dict, where: str) -> Sampled:
    options = {k: v[k] for k in ("form", "num_modes", "kappa_range")}
    preset = [k for k in ("intensity", "altitude") if v[k] is not None]
    explicit = [k for k in ("sigma", "length_scale") if v[k] is not None]
    if preset and explicit:
        raise ConfigError(
            f"{where}: give either intensity and altitude (the MIL-spec preset) or sigma and "
            f"length_scale, not both; got {', '.join(preset + explicit)}"
        )
    if preset:
        if len(preset) != 2:
            raise ConfigError(f"{where}: the MIL-spec preset needs both intensity and altitude")
        return _construct(where, Turbulence.mil_spec, v["intensity"], v["altitude"], **options)
    if len(explicit) != 2:
        missing = [k for k in ("sigma", "length_scale") if v[k] is None]
        raise ConfigError(
            f"{where}: missing key(s) {', '.join(missing)} (or give intensity and altitude for "
            "the MIL-spec preset)"
        )
    return _construct(where, Turbulence, v["sigma"], v["length_scale"], **options)


def family_from_config(name: str, cfg, where: str) -> Sampled:
    """The ``Sampled`` of the built-in family ``name`` from its table ``cfg``."""
    v = check(cfg, SCHEMAS[name], where)
    if name == "steady":
        direction = scaled(v.pop("direction"), _RAD_PER_DEG)
        return _construct(where, SteadyWind, v.pop("speed"), direction_rad=direction, **v)
    if name == "turbulence":
        return _turbulence(v, where)
    constructor = {"shear": Shear, "gust": Gust, "downburst": Downburst}[name]
    return _construct(where, constructor, **v)


def wind_from_config(cls, cfg, where: str = "wind"):
    """A ``cls`` (``WindDistribution``) from the ``[wind]`` table (see its ``from_config``)."""

    tables = check(cfg, {name: Key("table", None) for name in SCHEMAS}, where)
    given = {k: v for k, v in tables.items() if v is not None}
    return cls(**{k: family_from_config(k, v, f"{where}.{k}") for k, v in given.items()})


def _config(dist: AbstractDistribution):
    """Config form inside a family: a bare number for ``Fixed``."""
    return plain(dist.value) if isinstance(dist, Fixed) else dist.to_config()


def _direction_config(vector):
    for name, v in NAMED_DIRECTIONS.items():
        if v == vector:
            return name
    return list(vector)


def family_to_config(item: Sampled) -> dict:
    """The TOML table of one family; a family of your own build is described, not restorable."""
    d, build = item.distributions(), item.build
    family = FAMILIES.get(type(build))
    if family == "steady":
        direction = scaled(d["direction"], 1.0 / _RAD_PER_DEG)
        return {"speed": _config(d["speed"]), "direction": _config(direction),
                "vertical": _config(d["down"])}  # fmt: skip
    if family == "shear":
        return {"gradient_north": _config(d["north"]), "gradient_east": _config(d["east"]),
                "reference_altitude": plain(build.reference_altitude)}  # fmt: skip
    if family == "gust":
        return {
            **{k: _config(d[k]) for k in ("amplitude", "length", "start")},
            "direction": _direction_config(build.direction),
            "component": _direction_config(build.component),
            "speed": plain(build.speed),
            "encounter_speed": plain(build.encounter_speed),
        }
    if family == "turbulence":
        return {"sigma": _config(d["sigma"]), "length_scale": _config(d["length_scale"]),
                "form": build.form, "num_modes": build.num_modes,
                "kappa_range": list(build.kappa_range)}  # fmt: skip
    described = {k: _config(v) for k, v in d.items()}
    if family == "downburst":
        return described
    name = getattr(build, "__qualname__", type(build).__qualname__)
    return {"build": f"{getattr(build, '__module__', '?')}.{name}", **described}


def wind_to_config(dist) -> dict:
    """The ``[wind]`` table of a ``WindDistribution`` (see ``WindDistribution.to_config``)."""
    return {name: family_to_config(item) for name, item in dist.components().items()}
