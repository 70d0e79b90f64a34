"""JSBSim flight-control components without state (``FGSummer``, ``FGGain``, ``FGSwitch``,
``FGFCSFunction``, ``FGDeadBand``) as equinox modules.

Each component is a pure function of properties; its value defines the property of its
``name`` (``fcs/<name>``, lower case, blanks as ``-``, unless the name holds a ``/``) and of
each ``<output>``. Components with a state (filters, integrators, PID, actuators, rate
limits, kinematic transitions, sensors) are refused with the element and its line: their
continuous states are not in the model yet.
"""

from __future__ import annotations

import re

import equinox as eqx
import jax.numpy as jnp

from .._custom_types import Array
from ._functions import (
    AbstractExpr,
    Environment,
    Table,
    Value,
    normalise,
    parse_function,
    parse_parameter,
    parse_property,
    parse_table,
)
from ._xml import Node, fail, number

#: Component types evaluated (static: no state).
SUPPORTED_COMPONENTS = frozenset(
    {
        "summer",
        "pure_gain",
        "scheduled_gain",
        "aerosurface_scale",
        "switch",
        "fcs_function",
        "deadband",
    }
)
#: JSBSim's components with a state: refused for now.
UNSUPPORTED_COMPONENTS = frozenset(
    {
        "lag_filter",
        "lead_lag_filter",
        "washout_filter",
        "second_order_filter",
        "integrator",
        "pid",
        "actuator",
        "kinematic",
        "sensor",
        "accelerometer",
        "magnetometer",
        "gyro",
        "waypoint_heading",
        "waypoint_distance",
        "angle",
        "distributor",
    }
)

_COMPARISONS = {
    "==": jnp.equal,
    "eq": jnp.equal,
    "EQ": jnp.equal,
    "!=": jnp.not_equal,
    "ne": jnp.not_equal,
    "NE": jnp.not_equal,
    ">": jnp.greater,
    "gt": jnp.greater,
    "GT": jnp.greater,
    ">=": jnp.greater_equal,
    "ge": jnp.greater_equal,
    "GE": jnp.greater_equal,
    "<": jnp.less,
    "lt": jnp.less,
    "LT": jnp.less,
    "<=": jnp.less_equal,
    "le": jnp.less_equal,
    "LE": jnp.less_equal,
}


class Comparison(eqx.Module):
    """``left op right`` of a switch test."""

    left: AbstractExpr
    op: str = eqx.field(static=True)
    right: AbstractExpr

    def __call__(self, env):
        return _COMPARISONS[self.op](self.left(env), self.right(env))

    def reads(self):
        yield from self.left.reads()
        yield from self.right.reads()


class Condition(eqx.Module):
    """Comparisons and nested conditions joined by ``logic`` (AND, the default, or OR)."""

    logic: str = eqx.field(static=True)
    terms: tuple

    def __call__(self, env):
        values = [t(env) for t in self.terms]
        out = values[0]
        for v in values[1:]:
            out = jnp.logical_and(out, v) if self.logic == "AND" else jnp.logical_or(out, v)
        return out

    def reads(self):
        for t in self.terms:
            yield from t.reads()


def parse_condition(node: Node) -> Condition:
    logic = node.attrib.get("logic", "AND")
    if logic not in ("AND", "OR"):
        raise fail(node, f"logic={logic!r}: expected AND or OR.")
    terms = []
    for line in node.inner_text().splitlines():
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != 3 or tokens[1] not in _COMPARISONS:
            raise fail(node, f"test {line.strip()!r} is not 'property operator value'.")
        terms.append(
            Comparison(parse_property(node, tokens[0]), tokens[1], parse_parameter(node, tokens[2]))
        )
    for child in node.children:
        if child.tag != node.tag:
            raise fail(child, f"unexpected element inside <{node.tag}>.")
        terms.append(parse_condition(child))
    if not terms:
        raise fail(node, "is an empty condition.")
    return Condition(logic, tuple(terms))


class Component(eqx.Module):
    """One static FCS component: ``kind`` (the element name), its ``inputs``, parameters,
    optional table, switch tests, function and ``clip = (min, max)``."""

    kind: str = eqx.field(static=True)
    name: str = eqx.field(static=True)
    outputs: tuple = eqx.field(static=True)
    where: str = eqx.field(static=True)
    inputs: tuple
    gain: AbstractExpr | None = None
    bias: Array | None = None
    table: Table | None = None
    domain: tuple | None = None  # (min, max) of aerosurface_scale's input
    range: tuple | None = None  # (min, max) of its output
    zero_centered: bool = eqx.field(static=True, default=True)
    tests: tuple = ()  # ((Condition, value), ...); the default has Condition None
    function: AbstractExpr | None = None
    width: AbstractExpr | None = None
    clip: tuple | None = None
    cyclic: bool = eqx.field(static=True, default=False)

    def __call__(self, env: Environment) -> Array:
        x = self.inputs[0](env) if self.inputs else None
        kind = self.kind
        if kind == "summer":
            out = sum((i(env) for i in self.inputs), jnp.zeros(())) + self.bias
        elif kind == "pure_gain":
            out = self.gain(env) * x
        elif kind == "scheduled_gain":
            out = self.gain(env) * self.table(env) * x
        elif kind == "aerosurface_scale":
            (in_min, in_max), (out_min, out_max) = self.domain, self.range
            if self.zero_centered:
                out = jnp.where(
                    x == 0, 0.0, jnp.where(x > 0, x / in_max * out_max, x / in_min * out_min)
                )
            else:
                out = out_min + (x - in_min) / (in_max - in_min) * (out_max - out_min)
            out = out * self.gain(env)
        elif kind == "switch":
            out = jnp.zeros(())
            default = [v for c, v in self.tests if c is None]
            out = default[-1](env) if default else out
            for condition, value in reversed([t for t in self.tests if t[0] is not None]):
                out = jnp.where(condition(env), value(env), out)
        elif kind == "fcs_function":
            out = self.function(env)
            if x is not None:
                out = out * x
        else:  # deadband
            half = 0.5 * self.width(env)
            out = jnp.where(x < -half, x + half, jnp.where(x > half, x - half, 0.0)) * self.gain(
                env
            )
        if self.clip is not None:
            lo, hi = self.clip[0](env), self.clip[1](env)
            if self.cyclic:
                span = hi - lo
                wrapped = jnp.mod(out - lo, jnp.where(span != 0, span, 1.0)) + lo
                out = jnp.where((span > 0), wrapped, out)
            else:
                out = jnp.where(hi >= lo, jnp.clip(out, lo, hi), out)
        return out

    def reads(self):
        for i in self.inputs:
            yield from i.reads()
        for part in (self.gain, self.table, self.function, self.width):
            if part is not None:
                yield from part.reads()
        for condition, value in self.tests:
            if condition is not None:
                yield from condition.reads()
            yield from value.reads()
        if self.clip is not None:
            yield from self.clip[0].reads()
            yield from self.clip[1].reads()


def component_property(name: str) -> str:
    """The property a component's ``name`` defines (``FGFCSComponent::bind``)."""
    if "/" in name:
        return normalise(name)
    return "fcs/" + re.sub(r"\s", "-", name.strip().lower())


def _min_max(node: Node, tag: str, default=None):
    child = node.find(tag)
    if child is None:
        if default is None:
            raise fail(node, f"needs <{tag}> with <min> and <max>.")
        return default
    lo, hi = child.find("min"), child.find("max")
    if lo is None or hi is None:
        raise fail(child, "needs <min> and <max>.")
    return (jnp.asarray(number(lo)), jnp.asarray(number(hi)))


def parse_component(node: Node) -> Component:
    """One component of a ``<channel>``."""
    kind = node.tag
    if kind in UNSUPPORTED_COMPONENTS:
        raise fail(
            node,
            f"the flight-control component <{kind}> (name={node.attrib.get('name', '')!r}) "
            "has a state and is not supported yet by jaxaero.jsbsim.",
        )
    if kind not in SUPPORTED_COMPONENTS:
        raise fail(node, f"<{kind}> is not a JSBSim flight-control component jaxaero knows.")
    for tag in ("delay", "init"):
        if node.find(tag) is not None:
            raise fail(node.find(tag), f"<{tag}> in a component is not supported yet.")
    name = component_property(node.attrib.get("name", ""))
    outputs = tuple(normalise(o.inner_text()) for o in node.findall("output"))
    inputs = tuple(parse_property(i) for i in node.findall("input"))
    one = Value(jnp.asarray(1.0))
    fields: dict = {}
    if (
        kind in ("pure_gain", "scheduled_gain", "aerosurface_scale", "deadband")
        and len(inputs) != 1
    ):
        raise fail(node, f"<{kind}> takes exactly one <input>; it has {len(inputs)}.")
    if kind == "summer":
        bias = node.find("bias")
        fields["bias"] = jnp.asarray(0.0 if bias is None else number(bias))
    if kind in ("pure_gain", "scheduled_gain", "aerosurface_scale"):
        gain = node.find("gain")
        fields["gain"] = one if gain is None else parse_parameter(gain)
    if kind == "deadband":
        width = node.find("width")
        gain = node.find("gain")
        fields["width"] = Value(jnp.asarray(0.0)) if width is None else parse_parameter(width)
        fields["gain"] = one if gain is None else Value(jnp.asarray(number(gain)))
    if kind == "scheduled_gain":
        table = node.find("table")
        if table is None:
            raise fail(node, "a scheduled_gain needs a <table>.")
        fields["table"] = parse_table(table)
    if kind == "aerosurface_scale":
        fields["domain"] = _min_max(node, "domain", (jnp.asarray(-1.0), jnp.asarray(1.0)))
        fields["range"] = _min_max(node, "range")
        zc = node.find("zero_centered")
        fields["zero_centered"] = zc is None or zc.inner_text().strip() not in ("0", "false")
    if kind == "switch":
        tests = []
        default = node.find("default")
        if default is not None:
            tests.append((None, parse_parameter(default, default.attrib.get("value", ""))))
        for test in node.findall("test"):
            if "value" not in test.attrib:
                raise fail(test, "a switch <test> needs value=.")
            tests.append((parse_condition(test), parse_parameter(test, test.attrib["value"])))
        fields["tests"] = tuple(tests)
    if kind == "fcs_function":
        function = node.find("function")
        if function is None:
            raise fail(node, "an fcs_function needs a <function>.")
        fields["function"] = parse_function(function, name).expr
    clip = node.find("clipto")
    if clip is not None:
        lo, hi = clip.find("min"), clip.find("max")
        if lo is None or hi is None:
            raise fail(clip, "<clipto> needs <min> and <max>.")
        fields["clip"] = (parse_parameter(lo), parse_parameter(hi))
        fields["cyclic"] = clip.attrib.get("type") == "cyclic"
    return Component(kind, name, outputs, node.where, inputs, **fields)
