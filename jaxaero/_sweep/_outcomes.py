"""Outcomes: the numbers a sweep keeps of each flight, built in (``OUTCOMES``) or given."""

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import jax.numpy as jnp
import numpy as np

from .._simulate import Trajectory

DEFAULT_OUTCOMES = ("final_position", "min_altitude", "max_load_factor")


def _final_position(tr: Trajectory):
    return tr.position_n[-1]


def _interp_time(tr: Trajectory, values, time):
    return jnp.interp(jnp.asarray(time, tr.ts.dtype), tr.ts, values)


def gate_miss(time: float, north: float, east: float, down: float) -> Callable:
    """An outcome: distance (m) at ``time`` (s) from the gate point ``(north, east, down)``.

    The position is interpolated linearly between the saved times ``ts``, so save
    densely enough around the gate.
    """
    point = np.asarray([north, east, down], dtype=float)

    def miss(tr: Trajectory):
        p = jnp.stack([_interp_time(tr, tr.position_n[:, i], time) for i in range(3)])
        return jnp.linalg.norm(p - jnp.asarray(point, p.dtype))

    return miss


OUTCOMES: dict[str, tuple[Callable[[Trajectory], Any], tuple[str, ...] | None]] = {
    "final_position": (_final_position, ("final_north", "final_east", "final_down")),
    "final_north": (lambda tr: tr.position_n[-1, 0], None),
    "final_east": (lambda tr: tr.position_n[-1, 1], None),
    "final_down": (lambda tr: tr.position_n[-1, 2], None),
    "final_altitude": (lambda tr: tr.altitude[-1], None),
    "final_airspeed": (lambda tr: tr.airspeed[-1], None),
    "min_altitude": (lambda tr: jnp.min(tr.altitude), None),
    "max_altitude": (lambda tr: jnp.max(tr.altitude), None),
    "min_airspeed": (lambda tr: jnp.min(tr.airspeed), None),
    "max_airspeed": (lambda tr: jnp.max(tr.airspeed), None),
    "max_load_factor": (lambda tr: jnp.max(tr.load_factor), None),
    "min_load_factor": (lambda tr: jnp.min(tr.load_factor), None),
    "max_alpha": (lambda tr: jnp.max(tr.alpha), None),
    "max_abs_beta": (lambda tr: jnp.max(jnp.abs(tr.beta)), None),
}
"""Built-in outcomes by name: ``name -> (function of a Trajectory, component names)``.

Extrema are taken over the saved times ``ts``, so their resolution is that of ``ts``."""


def resolve_outcomes(outcomes) -> tuple[tuple[str, Callable], ...]:
    """``sweep(outcomes=...)`` as ``((name, fn), ...)``; ``None`` means ``DEFAULT_OUTCOMES``.

    Vector-valued outcomes stay whole here; ``component_names`` names their components.
    """
    if outcomes is None:
        outcomes = DEFAULT_OUTCOMES
    if isinstance(outcomes, str):
        outcomes = [outcomes]
    pairs = outcomes.items() if isinstance(outcomes, Mapping) else [_pair(e) for e in outcomes]
    items: list[tuple[str, Callable]] = []
    for name, fn in pairs:
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(
                f"sweep(outcomes=...): outcome names must be identifiers (letters, digits, _); "
                f"got {name!r}."
            )
        if not callable(fn):
            raise ValueError(f"sweep(outcomes=...): outcome {name!r} must be callable(trajectory).")
        items.append((name, fn))
    if not items:
        raise ValueError("sweep(outcomes=...): give at least one outcome.")
    return tuple(items)


def _pair(entry) -> tuple[str, Callable]:
    """One entry of an outcome list: a built-in name or a ``(name, fn)`` pair."""
    if isinstance(entry, str):
        if entry not in OUTCOMES:
            raise ValueError(
                f"sweep(outcomes=...): unknown outcome {entry!r}; built-in outcomes are "
                f"{sorted(OUTCOMES)}, or pass a dict name -> function(trajectory)."
            )
        return entry, OUTCOMES[entry][0]
    if isinstance(entry, tuple) and len(entry) == 2 and callable(entry[1]):
        return entry
    raise ValueError(
        "sweep(outcomes=...): each entry must be a built-in outcome name or a "
        f"(name, function) pair; got {entry!r}."
    )


def component_names(
    outcomes: Sequence[tuple[str, Callable]], sizes: Sequence[int], parameters: Sequence[str]
) -> list[str]:
    """The name of each scalar an outcome flattens to; unique and no wind parameter's name.

    A built-in vector outcome uses its own names (``final_north``, …), any other one of
    ``size > 1`` becomes ``name_0``, ``name_1``, ….
    """
    names: list[str] = []
    for (name, _), size in zip(outcomes, sizes, strict=True):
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
