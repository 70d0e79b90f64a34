"""Outcomes: the numbers a sweep keeps of each flight, built in (``OUTCOMES``) or given."""

from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import jax.numpy as jnp
import numpy as np

from .._simulate import Trajectory
from ..sampling import check_units
from ..sampling._units import UNKNOWN

DEFAULT_OUTCOMES = (
    "final_north",
    "final_east",
    "final_altitude",
    "min_altitude",
    "max_load_factor",
)
"""What a sweep keeps when ``outcomes`` is not given: where the flight ends (north, east,
altitude), how low it went and how hard it pulled."""


class Outcome(NamedTuple):
    """A built-in outcome: ``OUTCOMES[name]``.

    ``fn(trajectory)`` gives a scalar or a vector; ``components`` names a vector's
    components (each a built-in outcome of its own, with its own units), ``None`` for a
    scalar; ``units`` (CF, ``"m"``, ``"m s-1"``, ``"1"``) and ``long_name`` describe the
    value.
    """

    fn: Callable[[Trajectory], Any]
    components: tuple[str, ...] | None
    units: str
    long_name: str


class Resolved(NamedTuple):
    """One entry of ``sweep(outcomes=...)`` resolved: its name, function, units, long name."""

    name: str
    fn: Callable[[Trajectory], Any]
    units: str
    long_name: str


def _final_position(tr: Trajectory):
    return tr.position_n[-1]


def _interp_time(tr: Trajectory, values, time):
    return jnp.interp(jnp.asarray(time, tr.ts.dtype), tr.ts, values)


def gate_miss(time: float, north: float, east: float, down: float) -> Callable:
    """An outcome: distance (m) at ``time`` (s) from the gate point ``(north, east, down)``.

    The position is interpolated linearly between the saved times ``ts``, so save
    densely enough around the gate. The function carries ``units = "m"`` and a
    ``long_name``, which a sweep writes to its result file.
    """
    point = np.asarray([north, east, down], dtype=float)

    def miss(tr: Trajectory):
        p = jnp.stack([_interp_time(tr, tr.position_n[:, i], time) for i in range(3)])
        return jnp.linalg.norm(p - jnp.asarray(point, p.dtype))

    miss.units = "m"
    miss.long_name = (
        f"distance at {time:g} s from the gate (north {north:g} m, east {east:g} m, "
        f"down {down:g} m)"
    )
    return miss


OUTCOMES: dict[str, Outcome] = {
    "final_position": Outcome(
        _final_position,
        ("final_north", "final_east", "final_down"),
        "m",
        "final position (north, east, down)",
    ),
    "final_north": Outcome(lambda tr: tr.position_n[-1, 0], None, "m", "final north position"),
    "final_east": Outcome(lambda tr: tr.position_n[-1, 1], None, "m", "final east position"),
    "final_down": Outcome(
        lambda tr: tr.position_n[-1, 2], None, "m", "final down position (NED: minus altitude)"
    ),
    "final_altitude": Outcome(lambda tr: tr.altitude[-1], None, "m", "final altitude"),
    "final_airspeed": Outcome(lambda tr: tr.airspeed[-1], None, "m s-1", "final airspeed"),
    "min_altitude": Outcome(lambda tr: jnp.min(tr.altitude), None, "m", "minimum altitude"),
    "max_altitude": Outcome(lambda tr: jnp.max(tr.altitude), None, "m", "maximum altitude"),
    "min_airspeed": Outcome(lambda tr: jnp.min(tr.airspeed), None, "m s-1", "minimum airspeed"),
    "max_airspeed": Outcome(lambda tr: jnp.max(tr.airspeed), None, "m s-1", "maximum airspeed"),
    "max_load_factor": Outcome(
        lambda tr: jnp.max(tr.load_factor), None, "1", "maximum load factor"
    ),
    "min_load_factor": Outcome(
        lambda tr: jnp.min(tr.load_factor), None, "1", "minimum load factor"
    ),
    "max_alpha": Outcome(lambda tr: jnp.max(tr.alpha), None, "rad", "maximum angle of attack"),
    "max_abs_beta": Outcome(
        lambda tr: jnp.max(jnp.abs(tr.beta)), None, "rad", "maximum absolute sideslip"
    ),
}
"""Built-in outcomes by name (``Outcome``: function of a Trajectory, component names, units,
long name); ``OUTCOMES[name][0]`` is the function.

Extrema are taken over the saved times ``ts``, so their resolution is that of ``ts``.
``final_position`` is in NED (its third component is *down*); ``final_altitude`` is the
altitude."""


def resolve_outcomes(outcomes) -> tuple[Resolved, ...]:
    """``sweep(outcomes=...)`` as ``(Resolved(name, fn, units, long_name), ...)``.

    ``None`` means ``DEFAULT_OUTCOMES``. An entry is a built-in name, a pair
    ``(name, fn)``, or ``(name, fn, units)``/``(name, fn, units, long_name)``; a dict maps
    ``name`` to ``fn`` or to ``(fn, units[, long_name])``. Without them the units are
    ``fn.units`` (as ``gate_miss`` sets), else unknown (``""``), and the long name is
    ``fn.long_name``, else the name. Vector-valued outcomes stay whole here;
    ``component_names`` names their components.
    """
    if outcomes is None:
        outcomes = DEFAULT_OUTCOMES
    if isinstance(outcomes, str):
        outcomes = [outcomes]
    if isinstance(outcomes, Mapping):
        entries = [_from_dict(name, value) for name, value in outcomes.items()]
    else:
        entries = [_entry(e) for e in outcomes]
    items: list[Resolved] = []
    for name, fn, *info in entries:
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(
                f"sweep(outcomes=...): outcome names must be identifiers (letters, digits, _); "
                f"got {name!r}."
            )
        if not callable(fn):
            raise ValueError(f"sweep(outcomes=...): outcome {name!r} must be callable(trajectory).")
        units = info[0] if info else getattr(fn, "units", UNKNOWN)
        long_name = info[1] if len(info) > 1 else getattr(fn, "long_name", name)
        units = check_units(units, f"sweep(outcomes=...): outcome {name!r}")
        if not isinstance(long_name, str):
            raise ValueError(
                f"sweep(outcomes=...): the long name of outcome {name!r} must be a string; got "
                f"{type(long_name).__name__}."
            )
        items.append(Resolved(name, fn, units, long_name))
    if not items:
        raise ValueError("sweep(outcomes=...): give at least one outcome.")
    return tuple(items)


_SHAPES = (
    "a built-in outcome name, a (name, function) pair, or (name, function, units[, long_name])"
)


def _entry(entry) -> tuple:
    """One entry of an outcome list, as ``(name, fn[, units[, long_name]])``."""
    if isinstance(entry, str):
        if entry not in OUTCOMES:
            raise ValueError(
                f"sweep(outcomes=...): unknown outcome {entry!r}; built-in outcomes are "
                f"{sorted(OUTCOMES)}, or pass a dict name -> function(trajectory)."
            )
        builtin = OUTCOMES[entry]
        return entry, builtin.fn, builtin.units, builtin.long_name
    if isinstance(entry, tuple) and 2 <= len(entry) <= 4 and callable(entry[1]):
        return entry
    raise ValueError(f"sweep(outcomes=...): each entry must be {_SHAPES}; got {entry!r}.")


def _from_dict(name, value) -> tuple:
    """A dict entry ``name: fn`` or ``name: (fn, units[, long_name])``."""
    if callable(value):
        return name, value
    if isinstance(value, tuple) and 2 <= len(value) <= 3 and callable(value[0]):
        return name, *value
    raise ValueError(
        f"sweep(outcomes={{...}}): the value of {name!r} must be a function(trajectory) or "
        f"(function, units[, long_name]); got {value!r}."
    )


def component_names(
    outcomes: Sequence[Resolved], sizes: Sequence[int], parameters: Sequence[str]
) -> list[str]:
    """The name of each scalar an outcome flattens to; unique and no wind parameter's name.

    A built-in vector outcome uses its own names (``final_north``, …), any other one of
    ``size > 1`` becomes ``name_0``, ``name_1``, ….
    """
    names: list[str] = []
    for (name, *_), size in zip(outcomes, sizes, strict=True):
        builtin = OUTCOMES[name][1] if name in OUTCOMES else None
        if builtin is not None and len(builtin) == size:
            names.extend(builtin)
        elif size == 1:
            names.append(name)
        else:
            names.extend(f"{name}_{i}" for i in range(size))
    if len(set(names)) != len(names) or set(names) & set(parameters):
        raise ValueError(
            f"sweep: outcome names {names} repeat each other or a wind parameter name "
            f"({list(parameters)}); rename them."
        )
    return names


def component_info(outcomes: Sequence[Resolved], names: Sequence[str]) -> dict[str, dict]:
    """``{component name: {"units": ..., "long_name": ...}}`` for ``component_names``' names.

    Walks ``names`` as ``component_names`` made them: a built-in vector's components carry
    their own built-in units and long names, ``name_i`` those of ``name`` (", component i").
    """
    info: dict[str, dict] = {}
    position = 0
    for outcome in outcomes:
        builtin = OUTCOMES[outcome.name].components if outcome.name in OUTCOMES else None
        if builtin is not None and tuple(names[position : position + len(builtin)]) == builtin:
            for comp in builtin:
                info[comp] = {"units": OUTCOMES[comp].units, "long_name": OUTCOMES[comp].long_name}
            position += len(builtin)
        elif position < len(names) and names[position] == outcome.name:
            info[outcome.name] = {"units": outcome.units, "long_name": outcome.long_name}
            position += 1
        else:
            i = 0
            while position < len(names) and names[position] == f"{outcome.name}_{i}":
                info[names[position]] = {
                    "units": outcome.units,
                    "long_name": f"{outcome.long_name}, component {i}",
                }
                position += 1
                i += 1
    if position != len(names):
        raise ValueError(
            f"sweep: the outcome names {list(names)} do not follow from the outcomes "
            f"{[o.name for o in outcomes]}."
        )
    return info
