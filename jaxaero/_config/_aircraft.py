"""The ``[aircraft]`` TOML table -> a ``jaxaero.aircraft.Aircraft``.

An aircraft is given in one of three ways, every value checked by ``_keys``:

- a built-in one, ``name = "aerobatic"`` (or ``"f16"``), optionally with its mass,
  inertia, geometry, aerodynamic fields (``[aircraft.aero]``) or propulsion replaced;
- DAVE-ML files, ``[aircraft.daveml]`` (``aero``, ``inertia``, optional ``propulsion``;
  paths relative to the configuration file), read by ``jaxaero.aircraft.from_daveml``;
- a full description: ``mass``, ``reference_area``, ``span``, ``chord``, ``inertia`` and
  ``[aircraft.aero]`` (``LinearAero``'s coefficients), optionally ``[aircraft.propulsion]``.

SI units and radians, except ``deflection_limits_deg`` (degrees, as its name says).
``docs/fit_toml.md`` lists every key; ``tests/test_config.py`` checks that it does.
"""

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..aircraft import Aircraft, LinearAero, PropellerThrust, ScaledThrust, from_daveml
from ._keys import ConfigError, Key, check, each, join, prefixed, shown, value
from ._registry import AIRCRAFT

# --------------------------------------------------------------------------- the schemas


def _three(values, where):
    if len(values) != 3:
        raise ConfigError(f"{where}: must be a list of 3 numbers; got {shown(values)}")
    return tuple(values)


#: ``inertia = {Ixx = ..., ...}``: principal moments and products of inertia, kg m². The
#: products are the integrals (``Ixz = ∫ x z dm``, as Stevens & Lewis, JSBSim and DAVE-ML
#: give them); the tensor holds them negated.
INERTIA = {
    "Ixx": Key("float", positive=True, help="kg m²"),
    "Iyy": Key("float", positive=True, help="kg m²"),
    "Izz": Key("float", positive=True, help="kg m²"),
    "Ixy": Key("float", 0.0, help="kg m², ∫ x y dm"),
    "Ixz": Key("float", 0.0, help="kg m², ∫ x z dm"),
    "Iyz": Key("float", 0.0, help="kg m², ∫ y z dm"),
}

_INERTIA_FORMS = (
    "a 3x3 list [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]] (the tensor, kg m²) "
    "or a table {Ixx = ..., Iyy = ..., Izz = ..., Ixz = ...} (products as integrals)"
)


def _inertia(raw, where) -> np.ndarray:
    """The inertia tensor (kg m²) from either form; symmetric and positive definite."""
    if isinstance(raw, Mapping):
        i = check(raw, INERTIA, where)
        tensor = np.array(
            [
                [i["Ixx"], -i["Ixy"], -i["Ixz"]],
                [-i["Ixy"], i["Iyy"], -i["Iyz"]],
                [-i["Ixz"], -i["Iyz"], i["Izz"]],
            ]
        )
        tensor = tensor + 0.0  # a product of 0 gives 0, not -0
    elif (
        isinstance(raw, list)
        and len(raw) == 3
        and all(isinstance(row, list) and len(row) == 3 for row in raw)
    ):
        tensor = np.array(
            [[value(x, Key("float"), f"{where}[{r}][{c}]") for c, x in enumerate(row)]
             for r, row in enumerate(raw)]
        )  # fmt: skip
    else:
        raise ConfigError(f"{where}: must be {_INERTIA_FORMS}; got {shown(raw)}")
    if not np.array_equal(tensor, tensor.T):
        raise ConfigError(f"{where}: the 3x3 tensor must be symmetric; got {tensor.tolist()}")
    if np.any(np.linalg.eigvalsh(tensor) <= 0):
        raise ConfigError(
            f"{where}: must be positive definite (all principal moments > 0, products smaller "
            f"than the moments); got the tensor {tensor.tolist()}"
        )
    return tensor


#: ``[aircraft.propulsion]``: ``type`` -> (the class, the schema of its arguments).
PROPULSION = {
    "propeller": (
        PropellerThrust,
        {
            "max_power": Key("float", positive=True, help="W, shaft power"),
            "efficiency": Key("float", positive=True, help="propulsive efficiency, 0 to 1"),
            "static_thrust": Key("float", positive=True, help="N at full throttle, sea level"),
        },
    ),
    "scaled": (
        ScaledThrust,
        {"max_thrust": Key("float", positive=True, help="N at full throttle, sea level")},
    ),
}
PROPULSION_TYPE = Key("str", choices=tuple(PROPULSION), what="propulsion type")

#: ``[aircraft.daveml]``: the arguments of ``jaxaero.aircraft.from_daveml``.
DAVEML = {
    "aero": Key("str", help="the aerodynamic model's file"),
    "inertia": Key("str", help="the mass-properties model's file"),
    "propulsion": Key("str", None, help="the thrust model's file"),
    "inertia_inputs": Key(
        "table", {}, convert=each("float"), help="varID = value, the file's units"
    ),
    "mapping": Key("table", {}, convert=each("str"), help="varID = quantity"),
}


def _aero_help(name: str) -> str:
    if name.endswith(("_alpha", "_beta", "_de", "_da", "_dr")):
        return "1/rad"
    if name.endswith(("_p", "_q", "_r")):
        return "per non-dimensional rate, p b/2V, q c/2V, r b/2V"
    return {"alpha_stall": "rad", "stall_sharpness": "1/rad"}.get(name, "dimensionless")


#: ``[aircraft.aero]`` of a description: ``LinearAero``'s coefficients, its defaults.
LINEAR_AERO = {
    f.name: Key("float", f.default, help=_aero_help(f.name)) for f in dataclasses.fields(LinearAero)
}

#: Keys a description without ``name`` or ``[aircraft.daveml]`` must give.
DESCRIPTION = ("mass", "reference_area", "span", "chord", "inertia", "aero")

SCHEMA = {
    "name": Key("str", None, choices=AIRCRAFT, what="aircraft"),
    "daveml": Key("table", None, schema=DAVEML),
    "mass": Key("float", None, positive=True, help="kg"),
    "reference_area": Key("float", None, positive=True, help="m²"),
    "span": Key("float", None, positive=True, help="m"),
    "chord": Key("float", None, positive=True, help="m, the mean aerodynamic chord"),
    "inertia": Key("any", None, convert=_inertia),
    "cg": Key("list", None, items="float", convert=_three, help="m, body axes, x forward"),
    "deflection_limits_deg": Key(
        "list", None, items="float", positive=True, convert=_three, help="degrees"
    ),
    "aero": Key("table", None),  # checked against the aerodynamic model's fields
    "propulsion": Key("table", None),  # checked against its type's schema
}

# --------------------------------------------------------------------------- building


def _array_fields(module) -> dict[str, Key]:
    """One key per floating-point array field of ``module`` (a number for a scalar, a list
    for an array), and per unset optional one (``LinearAero.alpha_stall``)."""
    out = {}
    for f in dataclasses.fields(module):
        v = getattr(module, f.name)
        if f.metadata.get("static"):
            continue
        if v is None:
            out[f.name] = Key("float", None)
        elif isinstance(v, jax.Array) and jnp.issubdtype(v.dtype, jnp.floating):
            out[f.name] = Key("float", None) if v.ndim == 0 else Key("list", None)
    return out


def _numbers_array(raw, where) -> np.ndarray:
    """A (nested) list of finite numbers as an array, each element checked."""
    if isinstance(raw, list):
        rows = [_numbers_array(x, f"{where}[{i}]") for i, x in enumerate(raw)]
        if len({row.shape for row in rows}) > 1:
            raise ConfigError(f"{where}: nested lists must all have the same length")
        return np.array(rows)
    return np.asarray(value(raw, Key("float"), where))


def _replace_aero(aero, raw, where):
    """``aero`` with the fields given in ``raw`` (numbers, or lists for array fields)."""
    schema = _array_fields(aero)
    given = {k: v for k, v in check(raw, schema, where).items() if v is not None}
    values = {}
    for k, v in given.items():
        old = getattr(aero, k)
        shape = () if old is None else old.shape
        new = _numbers_array(v, join(where, k)) if schema[k].kind == "list" else v
        if np.shape(new) != shape:
            raise ConfigError(
                f"{join(where, k)}: must have the field's shape {shape} (a list for an array, "
                f"nested for more dimensions); got {shown(v)}"
            )
        values[k] = jnp.asarray(new)  # as the field's converter makes it
    if not values:
        return aero
    names = list(values)
    return eqx.tree_at(
        lambda a: [getattr(a, n) for n in names],
        aero,
        [values[n] for n in names],
        is_leaf=lambda x: x is None,
    )


def propulsion_from_config(raw, where: str = "aircraft.propulsion"):
    """A ``PropellerThrust`` or ``ScaledThrust`` from its table (``type`` and arguments)."""
    if not isinstance(raw, Mapping):
        return value(raw, Key("table"), where)  # raises the type error
    if "type" not in raw:
        raise ConfigError(f"{where}: missing key type (one of {', '.join(map(repr, PROPULSION))})")
    cls, schema = PROPULSION[value(raw["type"], PROPULSION_TYPE, join(where, "type"))]
    arguments = check(raw, {"type": PROPULSION_TYPE, **schema}, where)
    del arguments["type"]
    try:
        return cls(**arguments)
    except ValueError as e:
        raise prefixed(where, e) from None


def _from_daveml(table: dict, base_dir: Path, where: str) -> Aircraft:
    files = {}
    for key in ("aero", "inertia", "propulsion"):
        if table[key] is None:
            continue
        path = Path(table[key])
        path = path if path.is_absolute() else base_dir / path
        if not path.is_file():
            raise ConfigError(f"{join(where, key)}: no such file {str(path)!r}")
        if path.stat().st_size < 4096 and not path.read_bytes().strip():
            raise ConfigError(
                f"{join(where, key)}: {str(path)!r} is empty; it should be a DAVE-ML (.dml, "
                "XML) file"
            )
        files[key] = path
    try:
        return from_daveml(
            **files, mapping=table["mapping"], inertia_inputs=table["inertia_inputs"] or None
        )
    except (ValueError, OSError) as e:
        raise prefixed(where, e) from None


def check_aircraft(raw, where: str = "aircraft") -> dict:
    """The table checked against ``SCHEMA`` (types, spelling, the inertia): what can be
    checked before anything is built (``[aircraft.aero]`` and ``[aircraft.propulsion]``
    are checked by ``aircraft_from_config``)."""
    return check(raw, SCHEMA, where)


def aircraft_from_config(raw, where: str = "aircraft", base_dir=".") -> Aircraft:
    """The ``Aircraft`` of an ``[aircraft]`` table (module docstring; docs/fit_toml.md).

    **Arguments:**

    - ``raw``: the parsed table (a dict from ``tomllib``).
    - ``where``: its key path, for error messages.
    - ``base_dir``: the folder DAVE-ML paths are relative to (the configuration file's).

    **Returns:** the ``Aircraft``. Raises ``ConfigError`` (a ``ValueError``), one line
    naming the key, for a value of the wrong type, an unknown key, a missing one or a
    value the aircraft refuses.
    """
    t = check_aircraft(raw, where)
    if t["name"] is not None and t["daveml"] is not None:
        raise ConfigError(f"{where}: give name or a [{where}.daveml] table, not both")
    if t["name"] is not None:
        base = AIRCRAFT.resolve(t["name"], join(where, "name")).make()()
        aero = (
            base.aero if t["aero"] is None else _replace_aero(base.aero, t["aero"], f"{where}.aero")
        )
        propulsion = base.propulsion
    elif t["daveml"] is not None:
        if t["aero"] is not None:
            raise ConfigError(
                f"{where}.aero: the aerodynamics come from [{where}.daveml] aero; leave "
                f"[{where}.aero] out"
            )
        base = _from_daveml(t["daveml"], Path(base_dir), f"{where}.daveml")
        aero, propulsion = base.aero, base.propulsion
        if t["propulsion"] is not None and t["daveml"]["propulsion"] is not None:
            raise ConfigError(
                f"{where}.propulsion: the propulsion comes from [{where}.daveml] propulsion; "
                "give one of them"
            )
    else:
        missing = [k for k in DESCRIPTION if t[k] is None]
        if missing:
            raise ConfigError(
                f"{where}: give name = one of {', '.join(map(repr, AIRCRAFT.names()))}, a "
                f"[{where}.daveml] table, or a full description; missing {', '.join(missing)}"
            )
        coefficients = check(t["aero"], LINEAR_AERO, f"{where}.aero")
        aero = LinearAero(**{k: v for k, v in coefficients.items() if v is not None})
        base, propulsion = None, None
    if t["propulsion"] is not None:
        propulsion = propulsion_from_config(t["propulsion"], f"{where}.propulsion")
    fields = {k: t[k] for k in ("mass", "reference_area", "span", "chord", "inertia", "cg")}
    fields = {k: v for k, v in fields.items() if v is not None}
    if t["deflection_limits_deg"] is not None:
        fields["deflection_limits"] = tuple(math.radians(d) for d in t["deflection_limits_deg"])
    try:
        if base is None:
            return Aircraft(aero=aero, propulsion=propulsion, **fields)
        return dataclasses.replace(base, aero=aero, propulsion=propulsion, **fields)
    except ValueError as e:
        raise prefixed(where, e) from None
