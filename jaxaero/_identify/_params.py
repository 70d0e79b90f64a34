"""Which numbers ``identify`` may fit, and how they are substituted into a model.

A parameter is a **path** into the model pytree, written as ``jax.tree_util.keystr``
writes it without the leading dot: ``"aircraft.aero.Cm_q"``, ``"aircraft.mass"``,
``"aircraft.propulsion.max_thrust"``, or a whole array leaf, ``"aircraft.aero.Cm"``
(fitted element-wise), optionally with an index into an array leaf:
``"aircraft.aero.Cm[3]"``, ``"aircraft.aero.Cm[2:5]"``, ``"aircraft.inertia[0, 2]"``
(integers and slices). Or a **selector** in the ``equinox.tree_at`` style: a callable
taking the model and returning a leaf or a tuple of leaves,
``lambda m: (m.aircraft.aero.Cm_q, m.aircraft.aero.CL[0])`` (it may index array
leaves). Only floating-point leaves can be fitted.

Short names are a table name → path, for the aerodynamic coefficients of a ``LinearAero``
(``Cm_q`` → ``aircraft.aero.Cm_q``; for a ``TabulatedAero`` those of its ``linear`` part
that it uses, ``Cm_q`` → ``aircraft.aero.linear.Cm_q``), ``mass``, ``reference_area``,
``span``, ``chord`` (→ ``aircraft.<name>``) and ``Ixx``, ``Iyy``, ``Izz``, ``Ixz``
(→ ``aircraft.inertia[i, j]``); everything else works on paths.

Symmetric leaves (``aircraft.inertia``, which ``Aircraft`` requires symmetric): elements
(i, j) and (j, i) are one unknown, set together, so ``"aircraft.inertia[0, 2]"``,
``"aircraft.inertia[2, 0]"`` and ``"Ixz"`` name the same product of inertia and the whole
tensor has six unknowns.

Besides model parameters: the steady wind ``wind_north``, ``wind_east``, ``wind_down``
(m/s, with ``estimate_wind=True``) and the initial-state offsets ``initial_<signal>``
(with ``estimate_initial_state=True``). Every other number of the model is held fixed;
values are put in with ``equinox.tree_at``, so the fitted model is an ordinary model.
"""

import dataclasses
import difflib
import re
from collections.abc import Callable
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..aircraft import LinearAero, TabulatedAero

# LinearAero's coefficients (its fields but the stall model's).
LINEAR_AERO_NAMES = tuple(
    f.name
    for f in dataclasses.fields(LinearAero)
    if f.name not in ("alpha_stall", "stall_sharpness")
)
# TabulatedAero ignores these terms of its ``linear`` part (they are in its tables).
_TABULATED_IGNORED = ("CL0", "CL_alpha", "CD0", "CD_k", "Cm0", "Cm_alpha")
AIRCRAFT_NAMES = ("mass", "reference_area", "span", "chord")
INERTIA_NAMES = {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixz": (0, 2)}
# Leaves that are symmetric matrices by construction (``Aircraft`` checks the inertia).
SYMMETRIC = ("aircraft.inertia",)
WIND_NAMES = ("wind_north", "wind_east", "wind_down")
# Initial-state signals that may be offset (``initial_<name>``), with the scale (SI) used to
# normalise them for the solver.
INITIAL_STATE_SCALES = {
    "airspeed": 1.0,
    "alpha": 0.01,
    "beta": 0.01,
    "p": 0.01,
    "q": 0.01,
    "r": 0.01,
    "roll": 0.01,
    "pitch": 0.01,
    "yaw": 0.01,
}
_EXAMPLE = (
    "paths such as 'aircraft.aero.Cm_q', 'aircraft.aero.Cm[3]' or 'aircraft.inertia[0, 2]', "
    "short names such as 'Cm_q', 'mass', 'Ixz', or a selector "
    "lambda m: (m.aircraft.aero.Cm_q, m.aircraft.mass)"
)


class Entry(NamedTuple):
    """One item of ``params``, resolved to elements of one leaf.

    ``key``: how the results name it (the short name as given, or the path with its
    index); ``path``: the leaf's path; ``leaf``: its position in ``jax.tree.leaves(model)``;
    ``shape``: the leaf's shape; ``symmetric``: (i, j) and (j, i) are one unknown;
    ``elements``: the flat indices into the leaf of the entry's unknowns (i ≤ j for a
    symmetric leaf), in order; ``selection``: the shape of the selection (``()`` for one
    element) and ``take``: for each selected element (flattened), the position of its
    unknown in ``elements`` — the entry's values are ``unknowns[take].reshape(selection)``.
    """

    key: str
    path: str
    leaf: int
    shape: tuple
    symmetric: bool
    elements: tuple
    selection: tuple
    take: tuple

    def element_names(self) -> list[str]:
        """``path[i, j]`` of each unknown (the bare path for a scalar leaf)."""
        if self.shape == ():
            return [self.path]
        return [
            f"{self.path}[{', '.join(str(int(i)) for i in np.unravel_index(e, self.shape))}]"
            for e in self.elements
        ]

    def first_positions(self) -> list[int]:
        """For each unknown, its first position in the flattened selection."""
        take = list(self.take)
        return [take.index(k) for k in range(len(self.elements))]

    def arrange(self, unknowns):
        """The entry's values (a float, or an array of the selection's shape) from its
        unknowns."""
        values = np.asarray(unknowns, float)[np.asarray(self.take, int)]
        return float(values[0]) if self.selection == () else values.reshape(self.selection)


# --- the model's leaves --------------------------------------------------------------------


def _path_string(path) -> str:
    return jax.tree_util.keystr(path).removeprefix(".")


def _is_float(leaf) -> bool:
    if isinstance(leaf, bool | int):
        return False
    if isinstance(leaf, float):
        return True
    dtype = getattr(leaf, "dtype", None)
    return dtype is not None and jnp.issubdtype(dtype, jnp.floating)


def leaves_by_path(model) -> dict[str, tuple[int, object]]:
    """Every leaf of ``model`` by path: its position in ``jax.tree.leaves(model)`` and value."""
    flat = jax.tree_util.tree_flatten_with_path(model)[0]
    return {_path_string(path): (i, leaf) for i, (path, leaf) in enumerate(flat)}


def float_paths(model) -> list[str]:
    """The paths of the model's floating-point leaves (what can be fitted)."""
    return [p for p, (_, leaf) in leaves_by_path(model).items() if _is_float(leaf)]


def shorthand(model) -> dict[str, str]:
    """The short names allowed for ``model``, each with the path it stands for."""
    aero = model.aircraft.aero
    if isinstance(aero, LinearAero):
        table = {n: f"aircraft.aero.{n}" for n in LINEAR_AERO_NAMES}
    elif isinstance(aero, TabulatedAero):
        table = {
            n: f"aircraft.aero.linear.{n}" for n in LINEAR_AERO_NAMES if n not in _TABULATED_IGNORED
        }
    else:
        table = {}
    table.update({n: f"aircraft.{n}" for n in AIRCRAFT_NAMES})
    table.update({n: f"aircraft.inertia[{i}, {j}]" for n, (i, j) in INERTIA_NAMES.items()})
    leaves = leaves_by_path(model)
    return {n: p for n, p in table.items() if p.partition("[")[0] in leaves}


# --- resolving params -----------------------------------------------------------------------

_INDEX = re.compile(r"^(?P<path>.*?)\s*\[(?P<index>[^\[\]]*)\]$")


def _format_index(index) -> str:
    """``index`` (as given to ``__getitem__``) the way it would be written in brackets."""
    parts = index if isinstance(index, tuple) else (index,)

    def one(i):
        if isinstance(i, slice):
            text = ("" if i.start is None else str(i.start)) + ":"
            text += "" if i.stop is None else str(i.stop)
            return text + ("" if i.step is None else f":{i.step}")
        if i is Ellipsis:
            return "..."
        if isinstance(i, np.ndarray | list):
            return str(np.asarray(i).tolist())
        return str(i)

    return "[" + ", ".join(one(i) for i in parts) + "]"


def _parse_index(text: str, param: str):
    parts = []
    for item in text.split(","):
        item = item.strip()
        try:
            if ":" in item:
                bounds = [int(b) if b.strip() else None for b in item.split(":")]
                if len(bounds) > 3:
                    raise ValueError
                parts.append(slice(*bounds))
            else:
                parts.append(int(item))
        except ValueError:
            raise ValueError(
                f"identify: cannot read the index of parameter {param!r}; write integers and "
                "slices, e.g. 'aircraft.aero.Cm[3]', 'aircraft.aero.Cm[2:5]', "
                "'aircraft.inertia[0, 2]'."
            ) from None
    return tuple(parts)


def _entry(key: str, path: str, leaf: int, value, selected) -> Entry:
    """An entry from the flat indices ``selected`` (an int array of the selection's shape)."""
    shape = tuple(np.shape(value))
    symmetric = path in SYMMETRIC and len(shape) == 2 and shape[0] == shape[1]
    selected = np.asarray(selected, int)
    flat = selected.reshape(-1)
    if symmetric:
        rows, cols = np.unravel_index(flat, shape)
        flat = np.ravel_multi_index((np.minimum(rows, cols), np.maximum(rows, cols)), shape)
    elements, take = [], []
    for e in flat.tolist():
        if e not in elements:
            elements.append(e)
        elif not symmetric:
            raise ValueError(
                f"identify: params selects an element of {path} more than once ({key!r}); "
                "name each parameter once."
            )
        take.append(elements.index(e))
    if not elements:
        raise ValueError(f"identify: parameter {key!r} selects no element of {path}.")
    return Entry(key, path, leaf, shape, symmetric, tuple(elements), selected.shape, tuple(take))


def _leaf_entry(key: str, path: str, leaves, index=None) -> Entry:
    """The entry ``key`` for the leaf at ``path``, or the elements ``index`` of it."""
    i, value = leaves[path]
    if not _is_float(value):
        raise ValueError(
            f"identify: parameter {key!r} is a leaf of type {type(value).__name__} "
            f"({path}); only floating-point leaves can be fitted."
        )
    shape = np.shape(value)
    elements = np.arange(int(np.prod(shape)), dtype=int).reshape(shape)
    if index is not None:
        if shape == ():
            raise ValueError(
                f"identify: parameter {key!r} indexes {path}, which is a scalar; drop the index."
            )
        try:
            elements = elements[index]
        except IndexError as e:
            raise ValueError(
                f"identify: the index of parameter {key!r} does not fit {path} of shape "
                f"{shape}: {e}."
            ) from None
    return _entry(key, path, i, value, elements)


def _unknown(param: str, model, short, estimate_wind: bool) -> ValueError:
    candidates = list(short) + float_paths(model)
    close = difflib.get_close_matches(param, candidates, n=5, cutoff=0.6)
    base = param.partition("[")[0]
    close += [c for c in difflib.get_close_matches(base, candidates, n=3) if c not in close]
    hint = f" Nearest valid: {', '.join(close)}." if close else ""
    if param in WIND_NAMES and not estimate_wind:
        hint = " wind_north/east/down need estimate_wind=True."
    return ValueError(
        f"identify: unknown parameter {param!r}: no floating-point leaf of the model has that "
        f"path.{hint} Parameters are {_EXAMPLE}."
    )


def _from_string(param: str, model, leaves, short, estimate_wind: bool) -> Entry:
    text = param.strip().removeprefix(".")
    if text in short:  # a short name: keyed as given
        match = _INDEX.match(short[text])
        if match is None:
            return _leaf_entry(param, short[text], leaves)
        return _leaf_entry(param, match["path"], leaves, _parse_index(match["index"], param))
    if text in leaves:
        return _leaf_entry(text, text, leaves)
    match = _INDEX.match(text)
    if match is not None and match["path"].strip() in leaves:
        path, index = match["path"].strip(), _parse_index(match["index"], param)
        return _leaf_entry(path + _format_index(index), path, leaves, index)
    raise _unknown(param, model, short, estimate_wind)


class _Marker:
    """Stands in for a leaf while a selector runs: which leaf, and which of its elements."""

    def __init__(self, leaf: int, elements: np.ndarray, label: str):
        self.leaf, self.elements, self.label = leaf, elements, label

    def __getitem__(self, index):
        return _Marker(self.leaf, self.elements[index], self.label + _format_index(index))


def _from_selector(selector: Callable, model) -> list[Entry]:
    flat, treedef = jax.tree_util.tree_flatten_with_path(model)
    paths = [_path_string(p) for p, _ in flat]
    markers = [
        _Marker(i, np.arange(int(np.prod(np.shape(leaf))), dtype=int).reshape(np.shape(leaf)), p)
        for i, ((_, leaf), p) in enumerate(zip(flat, paths, strict=True))
    ]
    marked = jax.tree_util.tree_unflatten(treedef, markers)
    try:
        selected = selector(marked)
    except Exception as e:  # noqa: BLE001 (any error of the user's selector is reported)
        message = " ".join(str(e).split())
        raise ValueError(
            f"identify: the params selector raised {type(e).__name__}: {message}. A selector "
            "takes the model and returns a leaf or a tuple of leaves, e.g. "
            "lambda m: (m.aircraft.aero.Cm_q, m.aircraft.mass)."
        ) from e
    items = list(selected) if isinstance(selected, tuple | list) else [selected]
    entries = []
    for item in items:
        if not isinstance(item, _Marker):
            if item is None:
                what = "None (an unset field)"
            elif isinstance(item, bool | int | float | str):
                what = f"{item!r} (type {type(item).__name__})"
            else:
                what = f"a {type(item).__name__}"
            raise ValueError(
                f"identify: the params selector returns {what}, not a floating-point leaf of "
                "the model (static fields, integers, booleans and unset fields cannot be "
                "fitted); select array fields, e.g. lambda m: (m.aircraft.aero.Cm_q, "
                "m.aircraft.mass)."
            )
        path = paths[item.leaf]
        value = flat[item.leaf][1]
        if not _is_float(value):
            raise ValueError(
                f"identify: the params selector returns {path}, a leaf of type "
                f"{type(value).__name__}; only floating-point leaves can be fitted."
            )
        entries.append(_entry(item.label, path, item.leaf, value, item.elements))
    return entries


def resolve(model, params, *, estimate_wind: bool = False) -> tuple[list[Entry], list[str]]:
    """``params`` as model entries and the names of the other (wind) parameters.

    ``params``: a string, a selector, or a sequence of them (see the module docstring).
    A ``ValueError`` names what is wrong: an unknown path (with the nearest valid ones),
    a non-float leaf, a selector that fails or selects something else, repeats.
    """
    if isinstance(params, str) or callable(params):
        params = [params]
    params = list(params)
    leaves = leaves_by_path(model)
    short = shorthand(model)
    entries, extra = [], []
    for p in params:
        if callable(p):
            entries += _from_selector(p, model)
        elif isinstance(p, str):
            if p in WIND_NAMES and estimate_wind:
                if p in extra:
                    raise ValueError(f"identify: params repeat {p!r}; name each parameter once.")
                extra.append(p)
            else:
                entries.append(_from_string(p, model, leaves, short, estimate_wind))
        else:
            raise ValueError(
                f"identify: params must be strings or selectors ({_EXAMPLE}); got "
                f"{type(p).__name__} {p!r}."
            )
    seen: dict[tuple[int, int], str] = {}
    for entry in entries:
        for e, name in zip(entry.elements, entry.element_names(), strict=True):
            if (entry.leaf, e) in seen:
                raise ValueError(
                    f"identify: params repeat {name} (as {seen[entry.leaf, e]!r} and "
                    f"{entry.key!r}); name each parameter once."
                )
            seen[entry.leaf, e] = entry.key
    return entries, extra


# --- values, scales and substitution --------------------------------------------------------


def leaf_values(model, entry: Entry) -> np.ndarray:
    """The current values of an entry's unknowns (1-D, in ``entry.elements`` order)."""
    leaf = jax.tree.leaves(model)[entry.leaf]
    return np.asarray(leaf, float).reshape(-1)[np.asarray(entry.elements, int)]


def scale_of(model, entry: Entry) -> np.ndarray:
    """A typical magnitude of each of the entry's unknowns, for normalisation (1-D).

    Each element's start magnitude, floored at 1 % of the largest element of its leaf:
    a table entry or a product of inertia that starts at zero then moves in steps
    comparable to its neighbours'. Aerodynamic coefficients (leaves under
    ``aircraft.aero``, dimensionless) are floored at 1e-2 too: a change of 0.01 is what
    matters in a coefficient, whatever its start value (a zero derivative, a small
    ``CY_p``). A dimensional leaf that is zero throughout (say ``aircraft.cg``) has no
    magnitude of its own; it is in SI units, where 1 is a plausible step (as for the wind).
    """
    leaf = np.abs(np.asarray(jax.tree.leaves(model)[entry.leaf], float)).reshape(-1)
    peak = float(leaf.max()) if leaf.size else 0.0
    if entry.path.startswith("aircraft.aero."):
        floor = max(1e-2, 1e-2 * peak)
    else:
        floor = 1e-2 * peak if peak > 0 else 1.0
    return np.maximum(leaf[np.asarray(entry.elements, int)], floor)


def extra_scale(name: str) -> float:
    """The normalising scale of a wind or initial-state parameter (SI)."""
    if name.startswith("initial_"):
        return INITIAL_STATE_SCALES[name.removeprefix("initial_").split("_log")[0]]
    return 1.0  # wind, m/s


def plan(entries, offsets) -> tuple:
    """How θ is put into the model, per leaf: ``(leaf, positions, theta_index)`` tuples.

    ``offsets[k]``: where entry ``k``'s unknowns start in θ. Entries on the same leaf are
    merged, so the plan (static under ``jit``) depends only on which elements are fitted,
    not on how ``params`` named them. A symmetric leaf's unknown (i, j) is written to
    both (i, j) and (j, i).
    """
    by_leaf: dict[int, tuple[list, list]] = {}
    for entry, offset in zip(entries, offsets, strict=True):
        positions, index = by_leaf.setdefault(entry.leaf, ([], []))
        for k, e in enumerate(entry.elements):
            targets = [e]
            if entry.symmetric:
                i, j = np.unravel_index(e, entry.shape)
                mirror = int(np.ravel_multi_index((j, i), entry.shape))
                targets += [mirror] if mirror != e else []
            for t in targets:
                positions.append(int(t))
                index.append(offset + k)
    return tuple((leaf, tuple(p), tuple(i)) for leaf, (p, i) in sorted(by_leaf.items()))


def apply(model, plan_: tuple, theta):
    """``model`` with θ put in as ``plan_`` says (``eqx.tree_at``)."""
    if not plan_:
        return model
    leaves = jax.tree.leaves(model)
    new = []
    for leaf, positions, index in plan_:
        old = jnp.asarray(leaves[leaf])
        flat = old.astype(jnp.result_type(old, theta)).reshape(-1)
        flat = flat.at[np.asarray(positions)].set(theta[np.asarray(index)])
        new.append(flat.reshape(old.shape))
    ids = [leaf for leaf, _, _ in plan_]
    return eqx.tree_at(lambda m: [jax.tree.leaves(m)[i] for i in ids], model, new)


def substitute(model, entries, values):
    """``model`` with each entry's unknowns set to ``values[k]`` (1-D, ``elements`` order)."""
    sizes = [len(e.elements) for e in entries]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int).tolist()
    theta = jnp.concatenate([jnp.atleast_1d(jnp.asarray(v)) for v in values]) if values else None
    return apply(model, plan(entries, offsets), theta)
