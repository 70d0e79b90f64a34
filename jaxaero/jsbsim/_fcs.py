"""JSBSim flight-control components as equinox modules: static ones (``FGSummer``,
``FGGain``, ``FGSwitch``, ``FGFCSFunction``, ``FGDeadBand``) and, in continuous time, those
with a state (``FGFilter``, ``FGPID`` and ``<integrator>``, ``FGActuator``, ``FGKinemat``).

Each component's value defines the property of its ``name`` (``fcs/<name>``, lower case,
blanks as ``-``, unless the name holds a ``/``) and of each ``<output>``. A static one is a
pure function of properties. One with a state (`DynamicComponent`) is a function of its
state ``x`` (and, where its transfer function has a direct feed-through, of its input);
``derivative`` gives ``dx/dt`` and ``rest_state`` the state at rest for the present input.
The continuous equations are those JSBSim discretises (``FGFilter`` by Tustin at the
channel's rate, ``FGPID`` by trapezoid or Adams-Bashforth, ``FGActuator``/``FGKinemat`` per
frame), ``u`` the input, ``y`` the output before ``<clipto>``:

- ``lag_filter`` ``C1/(s + C1)``: ``x' = C1 (u - x)``, ``y = x``;
- ``washout_filter`` ``s/(s + C1)``: ``x' = C1 (u - x)``, ``y = u - x``;
- ``lead_lag_filter`` ``(C1 s + C2)/(C3 s + C4)``: ``x' = u - a x``, ``y = b x + d u`` with
  ``a = C4/C3``, ``d = C1/C3``, ``b = C2/C3 - d a`` (``C3 = 0`` is refused: improper);
- ``second_order_filter`` ``(C1 s² + C2 s + C3)/(C4 s² + C5 s + C6)``: controllable
  canonical form ``x1' = x2``, ``x2' = u - a0 x1 - a1 x2``, ``y = (b0 - b2 a0) x1 +
  (b1 - b2 a1) x2 + b2 u`` (coefficients divided by ``C4``; ``C4 = 0`` with ``C1 = 0`` is
  the lead-lag of ``C2 … C6``, with ``C1 ≠ 0`` refused);
- ``integrator`` ``C1/s`` and ``pid`` (``kp``, ``ki``, ``kd`` with ``<pvdot>``, ``type=
  "standard"``): ``I' = ki u``, ``y = kp u + I + kd pvdot`` (standard: ``kp (u + I + kd
  pvdot)``); ``<trigger>``: ``|trigger| ≥ 1e-6`` holds ``I``, ``trigger < 0`` resets it (here:
  ``I' = -k I``, a decay at the tracking gain ``k``). Without ``<pvdot>``, JSBSim
  differences its input over one frame, ``(u_n - u_{n-1})/dt``; here the rate is the
  filtered derivative ``D = k (u - z)``, ``z' = k (u - z)`` (a second state, ``z = u`` at
  rest, so ``D = 0`` there): ``u'`` seen through a lag of ``1/k``, which converges to
  JSBSim's difference as ``k`` grows (after a change of slope ``Δ`` the two differ by
  ``kd Δ e^{-k t}``). The integral is exact here; JSBSim's trapezoid (``ki type="trap"``, the
  integrator) agrees to O(dt²), its default Adams-Bashforth sum is the integral plus
  ``dt ki u`` (a frame ahead);
- ``actuator``: ``<lag>`` (``x' = lag (u - x)``), then ``<rate_limit>`` (both senses or
  ``sense="incr|decr"``), ``<deadband_width>``, ``<hysteresis_width>``, ``<bias>``,
  ``<clipto>``, in JSBSim's order; it starts at its input (JSBSim's first frame). A
  ``<lag>`` of 0 holds it there, as JSBSim's Tustin lag with C = 0 does (the f22's
  aileron, rudder, elevator and TVC actuators never move);
- ``kinematic``: the ``<traverse>`` settings (positions not decreasing, the time to
  move from the previous one); the input times the last position (unless ``<noscale/>``)
  and limited to the positions is the target, which the output approaches at the rate of
  the segment it is in (a time of 0: at once). A position equal to the one before it is
  dropped with its time: ``FGKinemat::Run`` picks the segment by strict comparisons
  (moving up, the first position above the output ends it; moving down, the last below it
  starts it), so within the positions it never moves on a segment of length 0. Refused:
  decreasing positions (JSBSim limits the input to the first and last, and its segment
  search assumes them ascending), fewer than two distinct ones, and a repeated first
  position above 0 (JSBSim's output starts at 0, below it, on that segment of length 0,
  where it stops, or with a time of 0 jumps to the input).

- ``stall_hysteresis`` (not an FCS element: ``<hysteresis_limits>`` of the aerodynamics,
  `stall_hysteresis`): ``aero/stall-hyst-norm``, JSBSim's latch on α followed at the
  tracking gain, ``x' = k (target - x)``.

**Rate limits in continuous time.** A rate limit (actuator, kinematic) and a hysteresis are
discontinuous per frame in JSBSim; here the state follows its target ``v`` as
``x' = clip(k (v - x), -rate_down, rate_up)`` with the finite *tracking gain* ``k``
(``tracking_gain``, 1/s; default `TRACKING_GAIN`, ``load(..., tracking_gain=...)``), so
that an explicit adaptive solver integrates it. Away from the target the motion is exactly
at the limited rate, as JSBSim's; within ``rate/k`` of it the approach is exponential with
time constant ``1/k`` instead of ending in one frame, and a target moving at ``v'`` below
the limit is followed ``v'/k`` behind (at ``k = 100``: 10 ms, about JSBSim's own frame at
120 Hz). The mode ``-k`` bounds an explicit solver's step to about ``3/k`` while the
actuator is not saturated. A hysteresis follows ``clip(x, v - w/2, v + w/2)`` at gain ``k``.

Not modelled (refused with the element and its line): ``<delay>``, ``<init>``, sensors,
waypoints, angles, distributors; the actuator's failure properties
(``fcs/<name>/malfunction/...``) and ``saturated`` are not defined.
"""

from __future__ import annotations

import re

import equinox as eqx
import jax.numpy as jnp

from .._custom_types import Array
from ._functions import (
    AbstractExpr,
    Environment,
    Property,
    Table,
    Value,
    normalise,
    parse_function,
    parse_parameter,
    parse_property,
    parse_table,
)
from ._xml import Node, fail, number

#: Component types evaluated: static ones, then those with a state (continuous time).
STATIC_COMPONENTS = frozenset(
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
DYNAMIC_COMPONENTS = frozenset(
    {
        "lag_filter",
        "lead_lag_filter",
        "washout_filter",
        "second_order_filter",
        "integrator",
        "pid",
        "actuator",
        "kinematic",
    }
)
SUPPORTED_COMPONENTS = STATIC_COMPONENTS | DYNAMIC_COMPONENTS
#: JSBSim's other components: refused with the element and its line.
UNSUPPORTED_COMPONENTS = frozenset(
    {
        "sensor",
        "accelerometer",
        "magnetometer",
        "gyro",
        "waypoint_heading",
        "waypoint_distance",
        "angle",
        "distributor",
        "linear_actuator",
    }
)
#: Default tracking gain ``k`` (1/s) of rate limits, kinematic transitions, hysteresis and
#: integrator resets (see the module docstring).
TRACKING_GAIN = 100.0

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


def _clip(out, clip, cyclic: bool, env):
    """``FGFCSComponent::Clip``: ``<clipto>`` (ignored where max < min), cyclic or not."""
    if clip is None:
        return out
    lo, hi = clip[0](env), clip[1](env)
    if cyclic:
        span = hi - lo
        wrapped = jnp.mod(out - lo, jnp.where(span != 0, span, 1.0)) + lo
        return jnp.where((span > 0), wrapped, out)
    return jnp.where(hi >= lo, jnp.clip(out, lo, hi), out)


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
                # JSBSim's x == 0 case (output 0) is the limit of both sides: no branch of
                # its own, whose zero slope would make a trim about 0 undetermined.
                out = jnp.where(x >= 0, x / in_max * out_max, x / in_min * out_min)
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
        return _clip(out, self.clip, self.cyclic, env)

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


def _clipto(node: Node) -> dict:
    """A component's ``<clipto>`` as its ``clip`` (min, max) and ``cyclic`` fields, or none."""
    clip = node.find("clipto")
    if clip is None:
        return {}
    lo, hi = clip.find("min"), clip.find("max")
    if lo is None or hi is None:
        raise fail(clip, "<clipto> needs <min> and <max>.")
    return {"clip": (parse_parameter(lo), parse_parameter(hi)),
            "cyclic": clip.attrib.get("type") == "cyclic"}  # fmt: skip


def parse_component(node: Node) -> Component | DynamicComponent:
    """One component of a ``<channel>``."""
    kind = node.tag
    if kind in UNSUPPORTED_COMPONENTS:
        raise fail(
            node,
            f"the flight-control component <{kind}> (name={node.attrib.get('name', '')!r}) "
            "is not supported yet by jaxaero.jsbsim.",
        )
    if kind not in SUPPORTED_COMPONENTS:
        raise fail(node, f"<{kind}> is not a JSBSim flight-control component jaxaero knows.")
    for tag in ("delay", "init"):
        if node.find(tag) is not None:
            raise fail(node.find(tag), f"<{tag}> in a component is not supported yet.")
    if kind in DYNAMIC_COMPONENTS:
        return parse_dynamic(node)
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
    fields.update(_clipto(node))
    return Component(kind, name, outputs, node.where, inputs, **fields)


# -- components with a state ------------------------------------------------------------------

#: Prefix of the environment key that holds a component's state during one evaluation.
STATE_KEY = "#state "
#: Components whose state has no rest value (integrals): ``rest_state`` keeps it.
_INTEGRATING = ("pid",)
_FILTER_COEFFICIENTS = {
    "lag_filter": 1,
    "washout_filter": 1,
    "lead_lag_filter": 4,
    "second_order_filter": 6,
}
_ALLOWED = {
    "lag_filter": {"c1"},
    "washout_filter": {"c1"},
    "lead_lag_filter": {"c1", "c2", "c3", "c4"},
    "second_order_filter": {"c1", "c2", "c3", "c4", "c5", "c6"},
    "integrator": {"c1", "trigger"},
    "pid": {"kp", "ki", "kd", "pvdot", "trigger"},
    "actuator": {"lag", "rate_limit", "bias", "deadband_width", "hysteresis_width"},
    "kinematic": {"traverse", "noscale"},
}
_COMMON = {"input", "output", "clipto", "description", "documentation"}


def _is_zero(expr) -> bool:
    return isinstance(expr, Value) and float(expr.value) == 0.0


def _divide(a, b, otherwise):
    """``a / b`` where ``b ≠ 0``, else ``otherwise`` (safe for gradients)."""
    nonzero = b != 0
    return jnp.where(nonzero, a / jnp.where(nonzero, b, 1.0), otherwise)


class DynamicComponent(eqx.Module):
    """One FCS component with a state, in continuous time (see the module docstring).

    ``kind``: ``lag_filter``, ``washout_filter``, ``lead_lag_filter``,
    ``second_order_filter`` (``coefficients`` C1 …), ``pid`` (``coefficients`` kp, ki, kd;
    an ``<integrator>`` is a pid with kp = kd = 0, as in JSBSim), ``actuator``,
    ``kinematic``, ``stall_hysteresis`` (``coefficients``: the α limits, rad). ``size``:
    the length of its state vector (0: an actuator with no lag,
    rate limit or hysteresis, a static function). Its value in an `Environment` is
    ``output(x, env)`` with ``x`` the environment's ``STATE_KEY + name``; where the
    environment holds no state for it, the component is at rest for its present input
    (``rest_state``; a pid's integral then 0).
    """

    kind: str = eqx.field(static=True)
    name: str = eqx.field(static=True)
    outputs: tuple = eqx.field(static=True)
    where: str = eqx.field(static=True)
    size: int = eqx.field(static=True)
    input: AbstractExpr
    coefficients: tuple = ()
    trigger: AbstractExpr | None = None
    pvdot: AbstractExpr | None = None
    standard: bool = eqx.field(static=True, default=False)
    feedthrough: bool = eqx.field(static=True, default=False)  # its value reads its input
    lag: AbstractExpr | None = None
    rate_up: AbstractExpr | None = None
    rate_down: AbstractExpr | None = None
    bias: Array | None = None
    deadband: Array | None = None
    hysteresis: Array | None = None
    detents: Array | None = None
    times: Array | None = None
    scale: bool = eqx.field(static=True, default=True)
    clip: tuple | None = None
    cyclic: bool = eqx.field(static=True, default=False)
    differenced: bool = eqx.field(static=True, default=False)  # a pid's kd without pvdot
    tracking_gain: Array = eqx.field(default_factory=lambda: jnp.asarray(TRACKING_GAIN))

    # -- pieces -------------------------------------------------------------------------
    @property
    def key(self) -> str:
        return STATE_KEY + self.name

    @property
    def integrating(self) -> bool:
        """Its state is an integral (pid, integrator): no rest value, kept by `rest_state`."""
        return self.kind in _INTEGRATING

    def kept_at_rest(self, x):
        """What of the state ``x`` stands while the FCS is put at rest (None: nothing):
        an integral; a pid's filtered derivative (``differenced``) goes to rest."""
        if not self.integrating:
            return None
        return x[:1] if self.differenced else x

    def _c(self, env):
        return [c(env) for c in self.coefficients]

    def _actuator_slots(self):
        """Indices of the lag, rate-limit and hysteresis states in ``x`` (or None)."""
        slots, i = [], 0
        rate = self.rate_up is not None or self.rate_down is not None
        for present in (self.lag is not None, rate, self.hysteresis is not None):
            slots.append(i if present else None)
            i += present
        return slots

    def _deadband(self, v):
        if self.deadband is None:
            return v
        half = 0.5 * self.deadband
        return jnp.where(v < -half, v + half, jnp.where(v > half, v - half, 0.0))

    def _limits(self, env):
        inf = jnp.asarray(jnp.inf)
        up = inf if self.rate_up is None else self.rate_up(env)
        down = inf if self.rate_down is None else self.rate_down(env)
        return down, up

    def _target(self, env):
        """A kinematic's target: the input (times the last position) within the positions."""
        u = self.input(env)
        if self.scale:
            u = u * self.detents[-1]
        return jnp.clip(u, self.detents[0], self.detents[-1])

    def _segment_rates(self, x):
        """The kinematic's rates (up, down) at ``x``: of the segment above ``x`` when moving
        up, below it when moving down (``FGKinemat::Run``); a time of 0 is an infinite rate."""
        d, t = self.detents, self.times[1:]
        positive = t > 0
        rates = jnp.where(positive, jnp.diff(d) / jnp.where(positive, t, 1.0), jnp.inf)
        n = d.shape[0]
        up = jnp.clip(jnp.searchsorted(d, x, side="right"), 1, n - 1) - 1
        down = jnp.clip(jnp.searchsorted(d, x, side="left"), 1, n - 1) - 1
        return rates[up], rates[down]

    def _latch(self, x, env):
        """The stall hysteresis's target: 1 above the upper α limit, 0 below the lower
        one, ``x`` between (``FGAerodynamics::Run``)."""
        alpha = self.input(env)
        lo, hi = self._c(env)
        return jnp.where(alpha > hi, 1.0, jnp.where(alpha < lo, 0.0, x))

    def _track(self, target, x, down, up):
        return jnp.clip(self.tracking_gain * (target - x), -down, up)

    # -- the interface ------------------------------------------------------------------
    def output(self, x, env) -> Array:
        """The component's value with state ``x`` (after ``<clipto>``)."""
        kind = self.kind
        if kind == "lag_filter":
            y = x[0]
        elif kind == "washout_filter":
            y = self.input(env) - x[0]
        elif kind == "lead_lag_filter":
            c1, c2, c3, c4 = self._c(env)
            d = c1 / c3
            y = (c2 / c3 - d * c4 / c3) * x[0]
            if self.feedthrough:
                y = y + d * self.input(env)
        elif kind == "second_order_filter":
            c1, c2, c3, c4, c5, c6 = self._c(env)
            b2, b1, b0, a1, a0 = c1 / c4, c2 / c4, c3 / c4, c5 / c4, c6 / c4
            y = (b0 - b2 * a0) * x[0] + (b1 - b2 * a1) * x[1]
            if self.feedthrough:
                y = y + b2 * self.input(env)
        elif kind == "pid":
            kp, _, kd = self._c(env)
            u = self.input(env) if self.feedthrough else 0.0
            derivative = 0.0 if self.pvdot is None else kd * self.pvdot(env)
            if self.differenced and x.shape[0] == 2:  # (x[:1] alone: at rest, D = 0)
                derivative = kd * self.tracking_gain * (self.input(env) - x[1])
            if self.standard:
                y = kp * (u + x[0] + derivative)
            else:
                y = kp * u + x[0] + derivative
        elif kind == "stall_hysteresis":
            y = x[0]
        elif kind == "actuator":
            lag, rate, hyst = self._actuator_slots()
            v = x[rate] if rate is not None else (x[lag] if lag is not None else self.input(env))
            v = x[hyst] if hyst is not None else self._deadband(v)
            y = v if self.bias is None else v + self.bias
        else:  # kinematic
            y = x[0]
        return _clip(jnp.asarray(y), self.clip, self.cyclic, env)

    def derivative(self, x, env) -> Array:
        """``dx/dt`` with state ``x`` and the present input."""
        kind = self.kind
        if kind in ("lag_filter", "washout_filter"):
            (c1,) = self._c(env)
            return jnp.stack([c1 * (self.input(env) - x[0])])
        if kind == "lead_lag_filter":
            _, _, c3, c4 = self._c(env)
            return jnp.stack([self.input(env) - c4 / c3 * x[0]])
        if kind == "second_order_filter":
            _, _, _, c4, c5, c6 = self._c(env)
            return jnp.stack([x[1], self.input(env) - c6 / c4 * x[0] - c5 / c4 * x[1]])
        if kind == "pid":
            ki = self.coefficients[1](env)
            rate = ki * self.input(env)
            if self.trigger is not None:
                test = self.trigger(env)
                reset = -self.tracking_gain * x[0]
                rate = jnp.where(jnp.abs(test) < 1e-6, rate, jnp.where(test < 0, reset, 0.0))
            if self.differenced:
                return jnp.stack([rate, self.tracking_gain * (self.input(env) - x[1])])
            return jnp.stack([rate])
        if kind == "stall_hysteresis":
            return jnp.stack([self.tracking_gain * (self._latch(x[0], env) - x[0])])
        if kind == "actuator":
            lag, rate, hyst = self._actuator_slots()
            out = []
            v = self.input(env)
            if lag is not None:
                out.append(self.lag(env) * (v - x[lag]))
                v = x[lag]
            if rate is not None:
                down, up = self._limits(env)
                out.append(self._track(v, x[rate], down, up))
                v = x[rate]
            if hyst is not None:
                v = self._deadband(v)
                half = 0.5 * self.hysteresis
                held = jnp.clip(x[hyst], v - half, v + half)
                out.append(self.tracking_gain * (held - x[hyst]))
            return jnp.stack(out) if out else jnp.zeros((0,))
        up, down = self._segment_rates(x[0])
        return jnp.stack([self._track(self._target(env), x[0], down, up)])

    def rest_state(self, env, x=None) -> Array:
        """The state at rest for the present input (``dx/dt = 0``); a pid's integral is
        kept (``x``, or 0), and so is a filter state without rest (a zero pole)."""
        kind = self.kind
        keep = jnp.zeros((self.size,)) if x is None else x
        if kind in ("lag_filter", "washout_filter"):
            return jnp.stack([self.input(env)])
        if kind == "lead_lag_filter":
            _, _, c3, c4 = self._c(env)
            return jnp.stack([_divide(self.input(env), c4 / c3, keep[0])])
        if kind == "second_order_filter":
            _, _, _, c4, _, c6 = self._c(env)
            return jnp.stack([_divide(self.input(env), c6 / c4, keep[0]), jnp.zeros(())])
        if kind == "pid":
            if self.differenced:
                integral = jnp.zeros(()) if x is None else x[0]
                return jnp.stack([integral, self.input(env)])
            return keep
        if kind == "stall_hysteresis":  # from 0, JSBSim's start: 1 only above the upper limit
            return jnp.stack([self._latch(jnp.zeros(()), env)])
        if kind == "actuator":
            lag, rate, hyst = self._actuator_slots()
            v = self.input(env)
            out = [v] * ((lag is not None) + (rate is not None))
            if hyst is not None:
                out.append(self._deadband(v))
            return jnp.stack(out) if out else jnp.zeros((0,))
        return jnp.stack([self._target(env)])

    def state_from_value(self, y, env) -> Array:
        """The state whose value is ``y`` (e.g. JSBSim's value of the component) with the
        present input of ``env``, each part in steady motion: a filter's, kinematic's,
        actuator's stages at ``y`` (less a bias), a pid's integral ``y − kp u`` (standard
        form ``y/kp − u``) with its filtered derivative at the input, i.e. the derivative
        term 0, a lead-lag's ``x = (y − d u)/b`` (at rest where ``b = 0``: a pure gain);
        an unclipped ``y``. Refused for second-order filters (their state is two values)."""
        kind = self.kind
        y = jnp.asarray(y)
        if kind in ("lag_filter", "kinematic", "stall_hysteresis"):
            return jnp.stack([y])
        if kind == "washout_filter":
            return jnp.stack([self.input(env) - y])
        if kind == "pid":
            kp = self.coefficients[0](env)
            u = self.input(env) if self.feedthrough else jnp.zeros(())
            integral = y / kp - u if self.standard else y - kp * u
            return jnp.stack([integral, self.input(env)] if self.differenced else [integral])
        if kind == "actuator":
            v = y if self.bias is None else y - self.bias
            return jnp.stack([v] * self.size) if self.size else jnp.zeros((0,))
        if kind == "lead_lag_filter":  # y = b x + d u; b = 0 (a pure gain): x at rest
            c1, c2, c3, c4 = self._c(env)
            u, d = self.input(env), c1 / c3
            rest = _divide(u, c4 / c3, jnp.zeros(()))
            return jnp.stack([_divide(y - d * u, c2 / c3 - d * c4 / c3, rest)])
        raise ValueError(
            f"{self.where}: the state of a {kind} is not given by its value alone; give "
            "the FCS states in state.engine['fcs'] instead."
        )

    def __call__(self, env: Environment) -> Array:
        x = env.values.get(self.key)
        if x is None:
            x = self.rest_state(env)
        return self.output(x, env)

    def output_reads(self, rest: bool = False):
        """The properties the value reads given the state (its direct feed-through);
        ``rest``: given only what `kept_at_rest` keeps."""
        kind = self.kind
        if self.feedthrough or (self.differenced and not rest):
            yield from self.input.reads()
        if kind in ("lead_lag_filter", "second_order_filter"):
            for c in self.coefficients:
                yield from c.reads()
        if kind == "pid":
            kp, _, kd = self.coefficients
            yield from kp.reads()
            if self.pvdot is not None:
                yield from kd.reads()
                yield from self.pvdot.reads()
            elif self.differenced and not rest:
                yield from kd.reads()
        if self.clip is not None:
            yield from self.clip[0].reads()
            yield from self.clip[1].reads()

    def rest_reads(self):
        """The properties the value reads at rest (no state given)."""
        yield from self.output_reads(rest=True)
        if self.kind != "pid":
            yield from self.input.reads()
            for c in self.coefficients:
                yield from c.reads()

    def reads(self):
        """Every property it reads: for its value, its rate and its rest state."""
        yield from self.rest_reads()
        yield from self.input.reads()
        for part in (*self.coefficients, self.trigger, self.pvdot, self.lag, self.rate_up,
                     self.rate_down):  # fmt: skip
            if part is not None:
                yield from part.reads()


def stall_hysteresis(lower: float, upper: float, where: str) -> DynamicComponent:
    """``aero/stall-hyst-norm`` of ``<hysteresis_limits>`` (α limits in rad): JSBSim's latch
    (``FGAerodynamics::Run``: 1 once α exceeds ``upper``, 0 once it drops below ``lower``,
    unchanged between; 0 at the start) as a state ``x`` following its target at the
    tracking gain ``k``, ``x' = k (target - x)``, as an actuator's hysteresis does (see the
    module docstring). At rest it is the latch's value from 0: 1 above ``upper``, else 0."""
    limits = (Value(jnp.asarray(float(lower))), Value(jnp.asarray(float(upper))))
    alpha = Property("aero/alpha-rad", 1.0, where)
    return DynamicComponent(
        "stall_hysteresis", "aero/stall-hyst-norm", (), where, 1, alpha, coefficients=limits
    )


def _number_of(node: Node, tag: str):
    child = node.find(tag)
    return None if child is None else jnp.asarray(number(child))


def _unexpected_children(node: Node) -> None:
    allowed = _ALLOWED[node.tag] | _COMMON
    for child in node.children:
        if child.tag not in allowed:
            raise fail(
                child,
                f"<{child.tag}> in a <{node.tag}> is not supported by jaxaero.jsbsim (it reads "
                f"{', '.join(sorted(_ALLOWED[node.tag]))}).",
            )


def parse_dynamic(node: Node) -> DynamicComponent:
    """A component with a state (see the module docstring for the equations)."""
    kind = node.tag
    _unexpected_children(node)
    name = component_property(node.attrib.get("name", ""))
    outputs = tuple(normalise(o.inner_text()) for o in node.findall("output"))
    inputs = node.findall("input")
    if len(inputs) != 1:
        raise fail(node, f"<{kind}> takes exactly one <input>; it has {len(inputs)}.")
    fields: dict = {"input": parse_property(inputs[0])}
    fields.update(_clipto(node))

    def coefficient(tag, required=True, default=0.0):
        child = node.find(tag)
        if child is None:
            if required:
                raise fail(node, f"<{kind}> (name={node.attrib.get('name', '')!r}) needs <{tag}>.")
            return Value(jnp.asarray(default))
        return parse_parameter(child)

    size = 1
    if kind in _FILTER_COEFFICIENTS:
        cs = tuple(coefficient(f"c{i}") for i in range(1, _FILTER_COEFFICIENTS[kind] + 1))
        if kind == "second_order_filter" and _is_zero(cs[3]):
            if not _is_zero(cs[0]):
                raise fail(node, "c4 = 0 with c1 ≠ 0 is an improper filter (a differentiator).")
            kind, cs = "lead_lag_filter", cs[1:3] + cs[4:6]
        if kind == "lead_lag_filter" and _is_zero(cs[2]):
            raise fail(node, "c3 = 0 is an improper lead-lag filter (a differentiator).")
        size = 2 if kind == "second_order_filter" else 1
        fields["coefficients"] = cs
    elif kind == "integrator":
        kind = "pid"
        zero = Value(jnp.asarray(0.0))
        fields["coefficients"] = (zero, coefficient("c1"), zero)
    elif kind == "pid":
        kp, ki, kd = (coefficient(t, required=False) for t in ("kp", "ki", "kd"))
        pvdot = node.find("pvdot")
        if pvdot is not None:
            fields["pvdot"] = parse_property(pvdot)
        elif not _is_zero(kd):
            fields["differenced"] = True  # the filtered derivative: a second state
            size = 2
        fields["coefficients"] = (kp, ki, kd)
        fields["standard"] = node.attrib.get("type") == "standard"
    if kind == "pid":
        trigger = node.find("trigger")
        if trigger is not None:
            fields["trigger"] = parse_property(trigger)
    elif kind == "actuator":
        lag = node.find("lag")
        if lag is not None:
            fields["lag"] = parse_parameter(lag)
        for limit in node.findall("rate_limit"):
            sense = limit.attrib.get("sense", "")
            value = parse_parameter(limit)
            if sense[:4] not in ("", "incr", "decr"):
                raise fail(limit, f"sense={sense!r}: expected incr or decr (or none: both).")
            if sense[:4] in ("", "incr"):
                fields["rate_up"] = value
            if sense[:4] in ("", "decr"):
                fields["rate_down"] = value
        for tag, field in (("bias", "bias"), ("deadband_width", "deadband"),
                           ("hysteresis_width", "hysteresis")):  # fmt: skip
            value = _number_of(node, tag)
            if value is not None and float(value) != 0.0:
                fields[field] = value
        size = sum(
            (
                "lag" in fields,
                "rate_up" in fields or "rate_down" in fields,
                "hysteresis" in fields,
            )
        )
    elif kind == "kinematic":
        traverse = node.find("traverse")
        settings = [] if traverse is None else traverse.findall("setting")
        if len(settings) < 2:
            raise fail(node, "a <kinematic> needs a <traverse> with two <setting>s or more.")
        positions, times = [], []
        for setting in settings:
            pos, time = setting.find("position"), setting.find("time")
            if pos is None or time is None:
                raise fail(setting, "a <setting> needs <position> and <time>.")
            positions.append(number(pos))
            times.append(number(time))
        if any(b < a for a, b in zip(positions, positions[1:], strict=False)):
            raise fail(
                traverse,
                "the positions must not decrease (JSBSim's kinematic assumes them ascending); "
                f"got {positions}.",
            )
        # A repeated position ends a segment of length 0, which FGKinemat::Run never
        # moves on within the positions (module docstring): dropped with its time.
        kept = [0] + [i for i in range(1, len(positions)) if positions[i] > positions[i - 1]]
        if len(kept) < 2:
            raise fail(traverse, f"a <kinematic> needs two distinct positions; got {positions}.")
        if positions[1] == positions[0] > 0:
            raise fail(
                traverse,
                f"the first position {positions[0]:g} is repeated and above 0: JSBSim's "
                "kinematic starts at 0, on that segment of length 0, and stays there (or "
                f"jumps to its input); got {positions}.",
            )
        fields["detents"] = jnp.asarray([positions[i] for i in kept])
        fields["times"] = jnp.asarray([times[i] for i in kept])
        fields["scale"] = node.find("noscale") is None
    cs = fields.get("coefficients", ())
    fields["feedthrough"] = (
        kind == "washout_filter"
        or (kind in ("lead_lag_filter", "second_order_filter", "pid") and not _is_zero(cs[0]))
        or (kind == "actuator" and size == 0)
    )
    return DynamicComponent(kind, name, outputs, node.where, size, **fields)
