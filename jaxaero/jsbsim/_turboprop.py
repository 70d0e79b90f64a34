"""JSBSim's turboprop engine (``FGTurboProp``) with its propeller (``FGPropeller``), running,
in continuous time.

State per engine ``i``: ``x = (RPM_p, N1)``, the propeller's RPM and the gas generator's
speed N1 (%), and with a constant-speed propeller ``x = (RPM_p, N1, β)``, β the governor's
blade angle (deg). The engine's RPM is ``N = RPM_p g`` (``g`` the propeller's gear ratio,
``FGPropeller::GetEngineRPM``).

**N1** (``FGTurboProp::Run``): JSBSim's per-frame ``ExpSeek`` of N1 toward its target,
``N1 ← target + (N1 - target) e^(-dt/τ)``, is exactly the ODE ::

    N1' = (N1_idle + T (N1_max - N1_idle) - N1) / τ,   τ = n1idle_max_delay (N1 below
                                                        its target), 2.4 n1idle_max_delay
                                                        (above)

with ``T`` the throttle ``fcs/throttle-pos-norm[i]`` (``idlen1``, ``maxn1``).

**Power and fuel flow** (``Run``), from the state: ::

    HP = min(EnginePowerRPM_N1(N, N1) · EnginePowerVC, maxpower)
    fuel flow (lbs/h) = psfc HP / CombustionEfficiency_N1(N1)

``EnginePowerRPM_N1``: the file's internal table, rows the engine RPM ``N``, columns N1;
``EnginePowerVC``: the file's ``<function name="EnginePowerVC">`` (or, deprecated, a bare
``<table name="EnginePowerVC">``), a property ``propulsion/engine[i]/EnginePowerVC`` any
function may read (the shipped files' read ``atmosphere/P-psf`` and ``velocities/ve-kts``);
``CombustionEfficiency_N1``: the file's table or JSBSim's default (60 … 110 % N1). The
power goes to the propeller as ``550 HP`` ft lbf/s (``max(…, 0)`` where ``N <= 0.1``,
``FGTurboProp::Calculate``), whose thrust, power, torque, RPM rate and governor are
``FGPropeller``'s (equations in ``jaxaero.jsbsim._piston``'s docstring).

JSBSim's frame steps N1 first and computes the power with the new N1 and the frame's
starting RPM; the governor steps β before the thrust; the RPM is stepped last: the state
``(RPM_p before the frame, N1 and β after it)`` gives JSBSim's thrust, power and torque of
that frame exactly.

**Not modelled**, as ``FGTurboProp`` runs them:

- the start, spin-up and off phases, cut-off and starvation (the engine runs from the
  start, as after ``propulsion/set-running``; JSBSim's first frame after ``run_ic`` puts
  N1 back to ``idlen1``, which a start copied from JSBSim after that frame includes);
- the temperatures (``ITT_N1``, ``itt_delay``: ``itt-c``, ``engtemp-c``, oil temperature and
  pressure): no power term reads them; a file that reads them is refused as reading an
  unknown property;
- the integrated electronic limiter (``ielumaxtorque``; ``Calculate``: while the last
  frame's propeller torque is above it and the lever is not below the limiter's throttle,
  that throttle falls by 0.1/s; once it intervened, it rises back by 0.05/s until the lever
  is below it, then the lever acts again: a per-frame relay with a memory, whose chatter
  at the limit has no continuous-time form that matches JSBSim's at 120 and 1 200 Hz):
  read, not applied; the throttle is the FCS's. Instead, by default
  (``load(..., torque_limit="stop")``), a flight ends where the limiter would first act:
  ``JSBSimModel.limits`` gives each such engine's margin ``(ielumaxtorque - |Q|) /
  ielumaxtorque`` from this module's propeller torque ``Q`` (``propeller-torque-ftlb``,
  at the state, where JSBSim compares the last frame's: a frame apart), and ``simulate``
  ends the flight where it falls through 0 (``Trajectory.termination_name ==
  "model_limit"``; a start beyond it is flagged at ``t0``); ``torque_limit="ignore"``
  flies on with the FCS's throttle, unlike JSBSim above the limit. JSBSim reports
  ``propulsion/engine[i]/ielu_intervent``. Its ``propulsion/set-running`` spins the engine
  up at full throttle (``GetSteadyState``), which often leaves the limiter intervening
  with a low throttle (the pc7: about 0.17 at the start, rising by 0.05/s): a lever pulled
  below it for one frame lets it go;
- reverse and beta range (``betarangeend``, ``reversemaxpower``, the propeller's
  ``reversepitch``: JSBSim's ``propulsion/engine[i]/reverser``, which no input sets here; an
  FCS that sets it is refused) and feathering (an FCS that sets
  ``fcs/feather-pos-norm[i]`` is refused);
- fuel burn (the fuel flow is published as ``fuel-flow-rate-pps``, JSBSim's value with fuel
  not frozen; the tanks keep their contents). JSBSim reads the numbers without their
  ``unit=`` (``FindElementValueAsNumber``): so does jaxaero.

**Accepted and ignored**, as ``FGTurboProp::Load`` ignores them: ``<milthrust>``, and
``<idlen2>``, ``<maxn2>`` (``FGTurbine``'s core speeds, which some turboprop files copy,
e.g. pogo-jsbsim's YT40-A-16); ``<idlefuelflow>`` is obsolete (JSBSim warns and uses
``CombustionEfficiency_N1``).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp

from ._functions import Function, Table, parse_function, parse_table
from ._piston import AIR_READS, HP_FTLBS, PistonValue, PropellerEngine, _indexed, _root
from ._propeller import Propeller, _internal_table, parse_propeller
from ._xml import Node, fail, number

#: ``FGTurboProp``'s numbers: element -> (field, default).
_NUMBERS = {
    "idlen1": ("idle_n1", 30.0),
    "maxn1": ("max_n1", 100.0),
    "maxpower": ("max_power_hp", 0.0),  # required: JSBSim leaves it unset
    "psfc": ("psfc", 0.0),  # JSBSim leaves it unset: no fuel flow here
    "n1idle_max_delay": ("n1_delay", 1.0),
    "ielumaxtorque": ("ielu_max_torque", -1.0),
}
#: Read by JSBSim, without effect on a running engine's power here (module docstring).
_IGNORED = frozenset(
    {
        "milthrust",  # not read by FGTurboProp
        "idlen2",  # FGTurbine's; not read by FGTurboProp
        "maxn2",  # FGTurbine's; not read by FGTurboProp
        "betarangeend",
        "reversemaxpower",
        "maxstartingtime",
        "startern1",
        "itt_delay",
        "idlefuelflow",  # obsolete (JSBSim: use CombustionEfficiency_N1)
        "documentation",
        "description",
    }
)
#: JSBSim's default ``CombustionEfficiency_N1`` (``9.333 - N1/12`` approximated).
_COMBUSTION_N1 = (60.0, 82.0, 96.0, 100.0, 104.0, 110.0)
_COMBUSTION = (12.0 / 52.0, 12.0 / 30.0, 12.0 / 16.0, 1.0, 1.5, 6.0)
#: ``N1`` approaches a lower target this many times slower (``ExpSeek``'s decel_tau).
_DOWN = 2.4
#: The properties a turboprop publishes (JSBSim's names under ``propulsion/engine[i]/``).
PUBLISHED = (
    "thrust-lbs",
    "n1",
    "engine-rpm",
    "propeller-rpm",
    "power-hp",
    "fuel-flow-rate-pps",
    "combustion_efficiency",
    "prop-induced-velocity_fps",
    "advance-ratio",
    "helical-tip-Mach",
    "thrust-coefficient",
    "propeller-power-ftlbps",
    "propeller-torque-ftlb",
    "blade-angle",
)
#: Of them, those that are the state itself.
FROM_STATE = ("n1", "engine-rpm", "propeller-rpm", "blade-angle")
#: The flight-state properties the propeller reads.
PROPELLER_READS = tuple(
    n
    for n in AIR_READS
    if n not in ("atmosphere/P-psf", "atmosphere/T-R", "propulsion/pt-lbs_sqft")
)


class TurboProp(PropellerEngine):
    """One ``turboprop_engine`` with its propeller, running (see the module docstring).

    State: ``(RPM_p, N1)`` (propeller RPM, N1 in %), with a constant-speed propeller
    ``(RPM_p, N1, β)`` (β the governor's blade angle, deg), in
    ``state.engine["engines"][prefix]``. Its values are JSBSim's properties ``<prefix>/``
    ``thrust-lbs``, ``n1``, ``power-hp``, ``propeller-rpm``, ``blade-angle`` …
    (`PUBLISHED`) and the file's ``<prefix>/EnginePowerVC``, which any function may read.
    ``pitch_set``: the FCS sets ``<prefix>/blade-angle`` (a manual variable-pitch
    propeller's angle; else it is ``minpitch``).
    """

    index: int = eqx.field(static=True)
    name: str = eqx.field(static=True)
    where: str = eqx.field(static=True)
    propeller: Propeller
    idle_n1: jnp.ndarray
    max_n1: jnp.ndarray
    max_power_hp: jnp.ndarray
    psfc: jnp.ndarray  # lbs/(hp h)
    n1_delay: jnp.ndarray  # s
    ielu_max_torque: jnp.ndarray  # ft lbf; not applied: a limit (module docstring)
    power_rpm_n1: Table  # hp, rows engine RPM, columns N1
    combustion: Table  # N1 -> combustion efficiency
    size: int = eqx.field(static=True, default=2)
    pitch_set: bool = eqx.field(static=True, default=False)
    PUBLISHED: ClassVar[tuple] = PUBLISHED

    # -- names --------------------------------------------------------------------------
    @property
    def commands(self) -> tuple:
        """As `Piston.commands`: a constant-speed propeller's lever, default 0."""
        return (("advance", 0.0),) if self.governed else ()

    @property
    def state_names(self) -> tuple:
        """JSBSim's properties (short names) of the state, in order."""
        return ("propeller-rpm", "n1", "blade-angle")[: self.size]

    def state_from_properties(self, given: dict):
        """The state from JSBSim's ``propeller-rpm``, ``n1`` (and a constant-speed
        propeller's ``blade-angle``) in ``given``."""
        return jnp.stack([given[self.function(n)] for n in self.state_names])

    # -- equations ----------------------------------------------------------------------
    def _input_names(self, rates: bool = True) -> tuple:
        names = (*PROPELLER_READS, self.function("EnginePowerVC"), self.throttle)
        if self.pitch_set:
            names += (self.function("blade-angle"),)
        if self.governed and rates:
            names += (self.advance,)
        return names

    def n1_target(self, inp):
        """``N1_idle + T (N1_max - N1_idle)`` (%)."""
        return self.idle_n1 + inp[self.throttle] * (self.max_n1 - self.idle_n1)

    def n1_rate(self, n1, inp):
        """``N1'`` (%/s): ``ExpSeek``'s lag as an ODE (module docstring)."""
        gap = self.n1_target(inp) - n1
        return gap / jnp.where(gap > 0, self.n1_delay, _DOWN * self.n1_delay)

    def power_hp(self, rpm_p, n1, inp):
        """``HP``: the engine's power (hp) at propeller RPM ``rpm_p`` and ``n1`` (%)."""
        rpm = rpm_p * self.propeller.gear_ratio
        hp = self.power_rpm_n1.lookup([rpm, n1]) * inp[self.function("EnginePowerVC")]
        return jnp.minimum(hp, self.max_power_hp)

    def quantities(self, x, inp) -> dict:
        """Every published value (`PUBLISHED`, short names), the body-axis force (lbf) and
        moment about the c.g. (lbf ft), and the state's rates, at state ``x``."""
        p = self.propeller
        rpm_p, n1 = x[0], x[1]
        hp = self.power_hp(rpm_p, n1, inp)
        power = HP_FTLBS * hp
        power = jnp.where(rpm_p * p.gear_ratio <= 0.1, jnp.maximum(power, 0.0), power)
        pitch = self.pitch(x, inp)
        out = p.calculate(rpm_p, power, inp, pitch)
        efficiency = self.combustion.lookup([n1])
        rates = [out.pop("rpm_rate"), self.n1_rate(n1, inp)]
        if self.governed:
            rates.append(p.pitch_rate(rpm_p, pitch, inp[self.advance]))
        out.update({
            "n1": n1,
            "engine-rpm": rpm_p * p.gear_ratio,
            "propeller-rpm": rpm_p,
            "power-hp": hp,
            "fuel-flow-rate-pps": self.psfc * hp / efficiency / 3600.0,
            "combustion_efficiency": efficiency,
            "rates": jnp.stack(rates),
        })  # fmt: skip
        return out

    def derivative(self, x, env):
        """``(RPM_p', N1')`` (RPM/s, %/s; and ``β'``, deg/s, with a governor) at state
        ``x``."""
        return self.quantities(x, self.inputs(env))["rates"]

    def _excess_power(self, rpm_p, n1, inp, pitch):
        """Engine minus propeller power (ft lbf/s) at propeller RPM ``rpm_p``, ``n1`` and
        blade angle ``pitch``: what `rest_state` zeroes."""
        power = HP_FTLBS * self.power_hp(rpm_p, n1, inp)
        return power - self.propeller.power_required(rpm_p, inp, pitch)

    def rest_state(self, env):
        """The running engine at rest for the present throttle (and propeller lever) and
        flight state: N1 at its target; with a governor the blade angle that balances
        engine and propeller power at the governed RPM (or the end of its range where none
        does), then the RPM where they balance (bisection over 1 … 3 ``maxrpm`` propeller
        RPM, the governor's, or 1 … 1e5 engine RPM without one), each root by
        ``_piston._root`` (its derivative by the implicit function theorem). Computed once
        per environment."""
        cached = env.values.get(self.key + " at rest")
        if cached is not None:
            return cached
        inp = self.inputs(env)
        p = self.propeller
        n1 = self.n1_target(inp)
        like = jnp.zeros_like(jax.lax.stop_gradient(n1))
        if not self.governed:
            pitch = self.pitch(None, inp)
            high = jax.lax.stop_gradient(1e5 / p.gear_ratio)
        else:
            target = p.min_rpm + (p.max_rpm - p.min_rpm) * inp[self.advance]

            def excess_at_target(beta):
                return self._excess_power(target, n1, inp, beta)

            root = _root(excess_at_target, like + p.min_pitch, like + p.max_pitch)
            low, high = excess_at_target(p.min_pitch), excess_at_target(p.max_pitch)
            end = jnp.where(high >= 0, p.max_pitch, p.min_pitch)
            pitch = jnp.where((low > 0) & (high < 0), root, end)
            high = jax.lax.stop_gradient(3.0 * p.max_rpm)
        rpm_p = _root(lambda rpm: self._excess_power(rpm, n1, inp, pitch), like + 1.0, like + high)
        out = jnp.stack([rpm_p, n1] + ([pitch] if self.governed else []))
        env.values[self.key + " at rest"] = out
        return out

    # -- the property graph: the engine is the definition of its thrust-lbs ------------
    def definitions(self, functions: dict) -> dict:
        out = {
            self.function(k): PistonValue(self.prefix, k, self.where, FROM_STATE) for k in PUBLISHED
        }
        out[self.function("thrust-lbs")] = self
        out.update(functions)
        return out


def parse_turboprop(node: Node, index: int, engine: Node, propeller: Propeller,
                    fcs: frozenset = frozenset()) -> tuple:  # fmt: skip
    """A ``<turboprop_engine>`` element -> (`TurboProp`, its functions by property: its
    ``EnginePowerVC``); ``fcs``: the properties the FCS defines."""
    values: dict = {}
    tables: dict = {}
    prefix = _indexed("propulsion/engine", index)
    vc_name = f"{prefix}/EnginePowerVC"
    functions: dict = {}
    for child in node.children:
        tag = child.tag
        if tag in _NUMBERS:
            values[_NUMBERS[tag][0]] = number(child)  # JSBSim ignores unit= here
        elif tag == "function":
            name = child.attrib.get("name", "")
            if name != "EnginePowerVC":
                raise fail(
                    child,
                    f"a turboprop's <function name={name!r}> is not supported yet (only "
                    "EnginePowerVC).",
                )
            functions[vc_name] = Function(vc_name, parse_function(child).expr, child.where)
        elif tag == "table":
            name = child.attrib.get("name", "")
            if name == "EnginePowerVC":  # deprecated: a table outside a <function>
                if vc_name not in functions:
                    functions[vc_name] = Function(vc_name, parse_table(child), child.where)
            elif name == "EnginePowerRPM_N1":
                tables[name] = _internal_table(child, columns=True)
            elif name == "CombustionEfficiency_N1":
                tables[name] = _internal_table(child)
            elif name == "ITT_N1":  # the temperature only; JSBSim needs it
                tables[name] = _internal_table(child, columns=True)
            else:
                raise fail(child, f"a turboprop table {name!r} is not one JSBSim knows.")
        elif tag not in _IGNORED:
            raise fail(child, f"<{tag}> in a <turboprop_engine> is not supported yet.")
    for name, what in (("EnginePowerRPM_N1", "table"), ("ITT_N1", "table")):
        if name not in tables:
            raise fail(node, f"a turboprop needs a <{what} name={name!r}> (JSBSim's too).")
    if vc_name not in functions:
        raise fail(node, "a turboprop needs a <function name='EnginePowerVC'> (JSBSim's too).")
    if tables["EnginePowerRPM_N1"].columns is None:
        raise fail(
            node,
            "the EnginePowerRPM_N1 table needs N1 columns (a first line of N1 breakpoints, "
            "rows of engine RPM).",
        )
    numbers_ = {f: jnp.asarray(float(values.get(f, d))) for f, d in _NUMBERS.values()}
    if not float(numbers_["n1_delay"]) > 0:
        raise fail(node.find("n1idle_max_delay"), "<n1idle_max_delay> must be positive (s).")
    if "max_power_hp" not in values:
        raise fail(node, "a turboprop needs <maxpower> (hp; JSBSim leaves it unset).")
    combustion = tables.get("CombustionEfficiency_N1")
    if combustion is None:
        combustion = Table((), jnp.asarray(_COMBUSTION_N1), None, jnp.asarray(_COMBUSTION))
    feather = _indexed("fcs/feather-pos-norm", index)
    pitch_set = f"{prefix}/blade-angle" in fcs
    if f"{prefix}/reverser" in fcs:
        raise fail(
            engine,
            f"the FCS sets '{prefix}/reverser': a turboprop's reverse and beta range are not "
            "supported yet by jaxaero.jsbsim.",
        )
    if propeller.mode != "fixed" and feather in fcs:
        raise fail(
            engine,
            f"the FCS sets {feather!r}: feathering is not supported yet by jaxaero.jsbsim "
            "(JSBSim's feathering step is per frame).",
        )
    if pitch_set and propeller.mode != "manual":
        raise fail(
            engine,
            f"the FCS sets '{prefix}/blade-angle' of a {propeller.mode}-pitch propeller: "
            "jaxaero.jsbsim supports it only on a manual variable-pitch one (constspeed 0).",
        )
    turboprop = TurboProp(
        index=index,
        name=node.attrib.get("name", ""),
        where=engine.where,
        propeller=propeller,
        power_rpm_n1=tables["EnginePowerRPM_N1"],
        combustion=combustion,
        size=3 if propeller.mode == "governed" else 2,
        pitch_set=pitch_set,
        **numbers_,
    )
    return turboprop, functions


def turboprop_engine(document: Node, i: int, engine: Node, thruster: Node, folder, root,
                     cg_in, find, fcs=frozenset()):  # fmt: skip
    """The engine ``i`` of ``<engine>`` with its propeller (``find``: `_document`; ``fcs``:
    the properties the FCS defines)."""
    prop = find(thruster, folder, root, "thruster", {"propeller", "direct", "nozzle", "rotor"})
    if prop.tag != "propeller":
        raise fail(prop, f"a turboprop with a <{prop.tag}> thruster is not supported yet.")
    propeller = parse_propeller(prop, thruster, cg_in)
    return parse_turboprop(document, i, engine, propeller, frozenset(fcs))
