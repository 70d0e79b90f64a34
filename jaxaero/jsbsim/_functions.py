"""JSBSim ``<function>`` trees and ``<table>``s as equinox modules.

Every number of a file (``<value>``, table breakpoints and data) is a float leaf, so a
loaded aircraft can be vmapped over and differentiated with respect to any of them;
property names, operators and file positions are static. Evaluation is in JSBSim's own
units (the properties' units: ``aero/qbar-psf`` in lbf/ft², results in lbf and lbf·ft).

Semantics are JSBSim's (``FGFunction.cpp``, ``FGTable.cpp``):

- tables interpolate linearly and are **clamped** at their ends (no extrapolation); a 2-D
  table is bilinear in (row, column), a 3-D one interpolates linearly between the 2-D
  tables of its ``breakPoint``s; ``<independentVar lookup="row|column|table">``;
- ``quotient`` by zero gives ``+inf`` (JSBSim's ``HUGE_VAL``); comparisons give 1 or 0;
  ``ifthen``/``and``/``or``/``not`` take a value as true when ``|x| ≥ 1e-9`` (JSBSim
  refuses values other than 0 and 1 there; this evaluator does not check);
- a property read as ``-name`` is negated.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable, Iterator

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array
from ._xml import Node, fail, number, numbers

_IGNORED = ("description", "documentation")

_NARY = {
    "product": lambda a: _reduce(jnp.multiply, a),
    "sum": lambda a: _reduce(jnp.add, a),
    "avg": lambda a: _reduce(jnp.add, a) / len(a),
    "difference": lambda a: a[0] - _reduce(jnp.add, a[1:]) if len(a) > 1 else a[0],
    "min": lambda a: _reduce(jnp.minimum, a),
    "max": lambda a: _reduce(jnp.maximum, a),
    "and": lambda a: _reduce(jnp.logical_and, [_true(x) for x in a]).astype(a[0].dtype),
    "or": lambda a: _reduce(jnp.logical_or, [_true(x) for x in a]).astype(a[0].dtype),
}
_UNARY = {
    "abs": jnp.abs,
    "sin": jnp.sin,
    "cos": jnp.cos,
    "tan": jnp.tan,
    "asin": jnp.arcsin,
    "acos": jnp.arccos,
    "atan": jnp.arctan,
    "sqrt": jnp.sqrt,
    "exp": jnp.exp,
    "ln": jnp.log,
    "log10": jnp.log10,
    "log2": jnp.log2,
    "sign": lambda x: jnp.where(x < 0, -1.0, 1.0).astype(x.dtype),
    "toradians": lambda x: x * (math.pi / 180.0),
    "todegrees": lambda x: x * (180.0 / math.pi),
    "floor": jnp.floor,
    "ceil": jnp.ceil,
    "fraction": lambda x: x - jnp.trunc(x),
    "integer": jnp.trunc,
    "not": lambda x: jnp.where(_true(x), 0.0, 1.0).astype(x.dtype),
}
_BINARY = {
    "quotient": lambda x, y: jnp.where(y != 0, x / jnp.where(y != 0, y, 1.0), jnp.inf),
    "pow": jnp.power,
    "atan2": jnp.arctan2,
    "lt": lambda x, y: (x < y).astype(x.dtype),
    "le": lambda x, y: (x <= y).astype(x.dtype),
    "gt": lambda x, y: (x > y).astype(x.dtype),
    "ge": lambda x, y: (x >= y).astype(x.dtype),
    "eq": lambda x, y: (x == y).astype(x.dtype),
    "nq": lambda x, y: (x != y).astype(x.dtype),
}
_TERNARY = {"ifthen": lambda c, a, b: jnp.where(_true(c), a, b)}

#: Data elements of a function tree (besides the operators).
DATA = ("property", "p", "value", "v", "pi", "table", "t")
#: Every function operator this evaluator supports (JSBSim's names).
SUPPORTED_OPERATORS = frozenset(DATA) | frozenset(_NARY) | set(_UNARY) | set(_BINARY)
SUPPORTED_OPERATORS = SUPPORTED_OPERATORS | frozenset(_TERNARY)
#: JSBSim's other operators: refused with the element and its line.
UNSUPPORTED_OPERATORS = frozenset(
    {
        "random",
        "urandom",
        "switch",
        "interpolate1d",
        "fmod",
        "mod",
        "roundmultiple",
        "rotation_alpha_local",
        "rotation_beta_local",
        "rotation_gamma_local",
        "rotation_bf_to_wf",
        "rotation_wf_to_bf",
    }
)


def _reduce(f, args):
    out = args[0]
    for a in args[1:]:
        out = f(out, a)
    return out


def _true(x):
    return jnp.abs(x) >= 1e-9


def normalise(name: str) -> str:
    """A property path as JSBSim resolves it: no blanks, no leading ``/``, ``[0]`` dropped."""
    return name.strip().lstrip("/").replace("[0]", "")


class Environment:
    """Property values during one evaluation: given values, and definitions computed on
    demand (once each; ``definitions[name](env)``)."""

    def __init__(self, given: dict, definitions: dict):
        self.values = dict(given)
        self.definitions = definitions

    def get(self, name: str) -> Array:
        if name not in self.values:
            self.values[name] = jnp.asarray(self.definitions[name](self))
        return self.values[name]


class AbstractExpr(eqx.Module):
    """A node of a function tree: ``expr(env)`` evaluates it; ``reads()`` the properties."""

    @abc.abstractmethod
    def __call__(self, env: Environment) -> Array:
        """The node's value with the properties of ``env``."""

    def reads(self) -> Iterator[Property]:
        return iter(())


class Value(AbstractExpr):
    """A number of the file (a float leaf)."""

    value: Array

    def __call__(self, env):
        return self.value


class Property(AbstractExpr):
    """A property read, ``sign`` × its value; ``where``: its file and line."""

    name: str = eqx.field(static=True)
    sign: float = eqx.field(static=True)
    where: str = eqx.field(static=True)

    def __call__(self, env):
        value = env.get(self.name)
        return -value if self.sign < 0 else value

    def reads(self):
        yield self


class Op(AbstractExpr):
    """An operator (``product``, ``sum``, ``ifthen``, ...) applied to its arguments."""

    op: str = eqx.field(static=True)
    args: tuple
    integer_power: int | None = eqx.field(static=True, default=None)

    def __call__(self, env):
        if self.integer_power is not None:
            # pow(x, n) for a constant integer n: exact and differentiable at x <= 0.
            return self.args[0](env) ** self.integer_power
        args = [jnp.asarray(a(env)) for a in self.args]
        dtype = jnp.result_type(*args, float)
        args = [a.astype(dtype) for a in args]
        if self.op in _NARY:
            return _NARY[self.op](args)
        if self.op in _UNARY:
            return _UNARY[self.op](args[0])
        if self.op in _BINARY:
            return _BINARY[self.op](*args)
        return _TERNARY[self.op](*args)

    def reads(self):
        for a in self.args:
            yield from a.reads()


def _segment(grid: Array, key: Array):
    """The segment ``i`` of ``key`` in ``grid`` (``grid[i] … grid[i+1]``, ``key``'s shape)
    and the clamped fraction ``f`` along it; ``(None, 0)`` for a grid of one point.

    ``i`` is the number of interior breakpoints ``≤ key`` (as ``searchsorted(grid, key,
    side="right") - 1`` clipped to ``0 … n - 2``), found by comparing with all of them
    rather than by a binary search: a search is a loop per lookup, which in a flight's
    compiled program (dozens of lookups per evaluation, several evaluations per step, and
    their derivatives) costs more to compile than the few comparisons cost to run (the
    c172x's gradient of a 3-s flight w.r.t. its tables: 112 s to trace and compile
    against 136 s, 0.38 s to run against 0.48 s). The values at ``i`` and ``i + 1`` are
    then gathered (`_take`): picking them with a mask over the whole table instead made
    the c172x's vector field 15x slower (N = 1 000 flights in one ``vmap``: 32 µs per
    flight against 2.1 µs on a 2-core CPU), every lookup touching every value."""
    n = grid.shape[0]
    key = jnp.asarray(key)
    if n == 1:
        return None, jnp.zeros_like(key)
    i = jnp.sum(grid[1:-1] <= key[..., None], axis=-1)
    x0, x1 = grid[i], grid[i + 1]
    return i, jnp.clip((key - x0) / (x1 - x0), 0.0, 1.0)


def _take(values, i):
    """``values[i]`` along the first axis, elementwise in ``i``: ``values`` (n,) or
    (n, *i.shape) (a 3-D table's layer values at the keys)."""
    if values.ndim == 1:
        return values[i]
    return jnp.take_along_axis(values, jnp.expand_dims(i, 0), axis=0)[0]


def _lerp(values, i, f):
    if i is None:
        return values[0]
    v0, v1 = _take(values, i), _take(values, i + 1)
    return v0 + f * (v1 - v0)


class Table(AbstractExpr):
    """A JSBSim table: 1-D (``rows``, ``data`` (n,)), 2-D (``rows``, ``columns``, ``data``
    (n_rows, n_columns)) or 3-D (``layers``: breakpoints, ``data``: one 2-D ``Table`` per
    breakpoint); ``keys``: the row, column and table lookup properties."""

    keys: tuple
    rows: Array | None
    columns: Array | None
    data: object
    layers: Array | None = None

    def lookup(self, keys) -> Array:
        if self.layers is not None:
            k, f = _segment(self.layers, keys[2])
            shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in keys))
            values = jnp.stack([jnp.broadcast_to(t.lookup(keys), shape) for t in self.data])
            k = None if k is None else jnp.broadcast_to(k, shape)
            return _lerp(values, k, f)
        i, f = _segment(self.rows, keys[0])
        if self.columns is None:
            return _lerp(self.data, i, f)
        j, g = _segment(self.columns, keys[1])
        if j is None:  # one column
            return _lerp(self.data[:, 0], i, f)
        if i is None:  # one row
            return _lerp(self.data[0], j, g)
        # The four corners, gathered from the flattened values: along the rows at columns
        # j and j + 1, then along the columns (the arithmetic of a row-then-column lerp).
        flat, width = jnp.ravel(self.data), self.data.shape[1]
        at = lambda r, c: flat[r * width + c]
        c0 = at(i, j) + f * (at(i + 1, j) - at(i, j))
        c1 = at(i, j + 1) + f * (at(i + 1, j + 1) - at(i, j + 1))
        return c0 + g * (c1 - c0)

    def __call__(self, env):
        return self.lookup([k(env) for k in self.keys])

    def reads(self):
        for k in self.keys:
            yield from k.reads()


def parse_property(node: Node, text: str | None = None) -> Property:
    """A property reference (``name`` or ``-name``) written in ``node``."""
    raw = (node.inner_text() if text is None else text).strip()
    if "apply" in node.attrib:
        raise fail(node, "property templates (apply=...) are not supported yet.")
    if "#" in raw:
        raise fail(node, f"property {raw!r}: the '#' template character is not supported yet.")
    sign = 1.0
    if raw.startswith("-"):
        sign, raw = -1.0, raw[1:]
    if not raw:
        raise fail(node, "names no property.")
    return Property(normalise(raw), sign, node.where)


def parse_parameter(node: Node, text: str | None = None) -> AbstractExpr:
    """A number or a property (JSBSim's ``FGParameterValue``)."""
    raw = (node.inner_text() if text is None else text).strip()
    try:
        return Value(jnp.asarray(float(raw)))
    except ValueError:
        return parse_property(node, raw)


def _operands(node: Node) -> list[Node]:
    return [c for c in node.children if c.tag not in _IGNORED]


def _increasing(values: np.ndarray, node: Node, what: str) -> Array:
    if values.size > 1 and not np.all(np.diff(values) > 0):
        raise fail(
            node, f"the {what} breakpoints must be strictly increasing; got {values.tolist()}."
        )
    return jnp.asarray(values)


def _table_2d(data: Node, keys) -> Table:
    lines = [line for line in data.inner_text().splitlines() if line.strip()]
    if not lines:
        raise fail(data, "is empty.")
    columns = np.array([float(t) for t in lines[0].replace(",", " ").split()])
    try:
        body = np.array([float(t) for line in lines[1:] for t in line.replace(",", " ").split()])
    except ValueError:
        raise fail(data, "holds something that is not a number.") from None
    if columns.size == 0 or body.size % (columns.size + 1) or body.size == 0:
        raise fail(
            data,
            f"its rows do not match its {columns.size} column breakpoints (each row needs a "
            f"row breakpoint and {columns.size} values).",
        )
    body = body.reshape(-1, columns.size + 1)
    rows = _increasing(body[:, 0], data, "row")
    cols = _increasing(columns, data, "column")
    return Table(keys, rows, cols, jnp.asarray(body[:, 1:]))


def parse_table(node: Node) -> Table:
    """A ``<table>`` with its ``<independentVar>``s and ``<tableData>``."""
    if node.attrib.get("type") == "internal":
        raise fail(node, "internal tables are not supported.")
    order = {"row": 0, "column": 1, "table": 2}
    keys = [None, None, None]
    for var in node.findall("independentVar"):
        lookup = var.attrib.get("lookup", "row")
        if lookup.startswith("axis"):
            raise fail(
                var,
                f"lookup={lookup!r}: tables of more than three dimensions are not supported yet.",
            )
        if lookup not in order or keys[order[lookup]] is not None:
            raise fail(var, f"lookup={lookup!r}: expected one each of row, column, table.")
        keys[order[lookup]] = parse_property(var)
    n = sum(k is not None for k in keys)
    if n == 0 or any(k is None for k in keys[:n]):
        raise fail(
            node,
            "needs <independentVar> lookups row (1-D), row+column (2-D) or row+column+table (3-D).",
        )
    keys = tuple(keys[:n])
    data = node.findall("tableData")
    if not data:
        raise fail(node, "has no <tableData>.")
    if n == 1:
        values = np.array(numbers(data[0]))
        if values.size == 0 or values.size % 2:
            raise fail(data[0], "a 1-D table needs pairs of breakpoint and value.")
        values = values.reshape(-1, 2)
        return Table(
            keys, _increasing(values[:, 0], data[0], "row"), None, jnp.asarray(values[:, 1])
        )
    if n == 2:
        return _table_2d(data[0], keys)
    layers = []
    for d in data:
        if "breakPoint" not in d.attrib:
            raise fail(d, "a 3-D table needs breakPoint= on each <tableData>.")
        layers.append(float(d.attrib["breakPoint"]))
    tables = tuple(_table_2d(d, keys) for d in data)
    return Table(keys, None, None, tables, _increasing(np.array(layers), node, "table"))


_ARITY = {**{k: 1 for k in _UNARY}, **{k: 2 for k in _BINARY}, "ifthen": 3}


def parse_expr(node: Node) -> AbstractExpr:
    """One element of a function tree."""
    tag = node.tag
    if tag in ("property", "p"):
        return parse_property(node)
    if tag in ("value", "v"):
        return Value(jnp.asarray(number(node)))
    if tag == "pi":
        return Value(jnp.asarray(math.pi))
    if tag in ("table", "t"):
        return parse_table(node)
    if tag in UNSUPPORTED_OPERATORS:
        raise fail(node, f"the function operator <{tag}> is not supported yet by jaxaero.jsbsim.")
    if tag not in SUPPORTED_OPERATORS:
        raise fail(node, f"<{tag}> is not a JSBSim function operator that jaxaero knows.")
    args = tuple(parse_expr(c) for c in _operands(node))
    want = _ARITY.get(tag)
    if (want is not None and len(args) != want) or not args:
        raise fail(node, f"<{tag}> takes {want or 'at least one'} argument(s); got {len(args)}.")
    integer_power = None
    if tag == "pow" and isinstance(args[1], Value):
        exponent = float(args[1].value)
        if exponent.is_integer() and abs(exponent) <= 8:
            integer_power = int(exponent)
    return Op(tag, args, integer_power)


class Function(eqx.Module):
    """A named ``<function>``: its value defines the property ``name``."""

    name: str = eqx.field(static=True)
    expr: AbstractExpr
    where: str = eqx.field(static=True)

    def __call__(self, env: Environment) -> Array:
        return self.expr(env)

    def reads(self):
        return self.expr.reads()


def parse_function(node: Node, default_name: str = "") -> Function:
    """A ``<function name="...">`` element (exactly one operator inside)."""
    operands = _operands(node)
    if len(operands) != 1:
        raise fail(node, f"a <function> holds exactly one operator; it holds {len(operands)}.")
    name = normalise(node.attrib.get("name", default_name))
    return Function(name, parse_expr(operands[0]), node.where)


def check_graph(definitions: dict, available: set, reads: Callable, unknown: Callable) -> None:
    """Every property read is defined or available, and no definition depends on itself.

    ``reads(definition)`` yields its ``Property`` reads; ``unknown(prop)`` returns the
    error for a property nothing provides.
    """
    state: dict[str, int] = {}  # 1 visiting, 2 done

    def visit(name: str, via: Property | None) -> None:
        if name in available or state.get(name) == 2:
            return
        if name not in definitions:
            raise unknown(via)
        if state.get(name) == 1:
            raise ValueError(
                f"{via.where}: reading {name!r} here closes a loop of components or functions "
                "whose values read each other at once (an algebraic loop: a component with a "
                "state breaks one only if its value does not feed its input through); JSBSim "
                "would use last frame's value, which jaxaero does not model yet."
            )
        state[name] = 1
        for prop in reads(definitions[name]):
            visit(prop.name, prop)
        state[name] = 2

    for name in definitions:
        visit(name, None)


def read_path(roots: dict, definitions: dict, reads: Callable, targets) -> tuple:
    """``(root, reads)``: the first of ``roots`` (key -> definition) that depends on a
    property of ``targets`` (directly, or through the definitions it reads), and the chain
    of ``Property`` reads from the root's own read to the read of the target; ``("", [])``
    if none does. ``reads(definition)`` as for `check_graph`."""
    done: set[str] = set()

    def search(definition) -> list[Property]:
        for prop in reads(definition):
            if prop.name in targets:
                return [prop]
            if prop.name in definitions and prop.name not in done:
                done.add(prop.name)
                rest = search(definitions[prop.name])
                if rest:
                    return [prop, *rest]
        return []

    for key, definition in roots.items():
        path = search(definition)
        if path:
            return key, path
    return "", []
