"""``load``: a JSBSim aircraft file to a `JSBSimModel` — parse, build the aerodynamics,
FCS, engines and external reactions, decide which properties are inputs, and check the
property graph (unknown properties, loops, the rest state) before anything is traced."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp

from ..aircraft import Aircraft
from ..models._base import default_earth_atmosphere
from ._aerodynamics import (
    G_FT,
    build_aerodynamics,
    external_reads,
    mass_properties,
    metrics_properties,
    structural_to_body,
)
from ._auxiliary import PILOT_PROPERTIES
from ._external import parse_external_reactions
from ._fcs import TRACKING_GAIN, DynamicComponent, stall_hysteresis
from ._functions import Function, Property, Value, check_graph, read_path
from ._model import (
    FT,
    PILOT_COMMANDS,
    RATE_PROPERTIES,
    SLUG,
    STATE_PROPERTIES,
    SURFACES,
    JSBSimModel,
)
from ._parse import Parsed, aircraft_file, parse
from ._piston import Piston, PistonValue
from ._propulsion import SpoolValue, Turbine, indexed, parse_engines
from ._turboprop import TurboProp

_RATE_WHY = (
    "the rate of {}, refused with load(..., alphadot='refuse'); alphadot='model' (the "
    "default) computes it from the equations of motion, alphadot='zero' drops the terms that "
    "use it"
)
#: Properties JSBSim has that this slice does not supply, and why (refused by name).
_NOT_SUPPLIED = {
    **{k: _RATE_WHY.format("α" if w == "alpha" else "β") for k, (w, _) in RATE_PROPERTIES.items()},
}


#: Weight-on-wheels properties (``FGLGear``): 0 in flight.
_WOW = re.compile(r"gear/unit(\[\d+\])?/WOW|gear/wow")


class Alias(eqx.Module):
    """A property that is another's value times ``scale`` (or its magnitude); ``where``:
    the element that defines it (for the graph's messages)."""

    source: str = eqx.field(static=True)
    scale: float = eqx.field(static=True, default=1.0)
    magnitude: bool = eqx.field(static=True, default=False)
    where: str = eqx.field(static=True, default="")

    def __call__(self, env):
        value = env.get(self.source)
        return jnp.abs(value) if self.magnitude else value * self.scale

    def reads(self):
        yield Property(self.source, 1.0, self.where or f"the alias of {self.source!r}")


def _inputs_and_aliases(p: Parsed, definitions: dict, reads: dict):
    """The model's input properties (name -> default) and the surface-position aliases."""
    produced = set(definitions)
    inputs = {k: v for k, v in PILOT_COMMANDS.items() if k not in produced}
    declared = {**p.aero_declared, **p.declared}
    inputs.update({k: v for k, v in declared.items() if k not in produced})
    aliases = {}
    for s in SURFACES:
        norm = f"fcs/{s}-pos-norm"  # FGFCS's own, 0 unless the FCS sets it
        if norm in reads and norm not in produced:
            inputs[norm] = 0.0
        rad, deg, mag = f"fcs/{s}-pos-rad", f"fcs/{s}-pos-deg", f"fcs/mag-{s}-pos-rad"
        if rad in produced:
            source = rad
        elif deg in produced:
            source = deg
            aliases[rad] = Alias(deg, math.pi / 180.0)
        elif rad in reads or deg in reads or mag in reads:
            source = rad
            inputs[rad] = 0.0
        else:
            continue
        if deg not in produced:
            aliases[deg] = Alias(rad, 180.0 / math.pi)
        if mag not in produced:
            aliases[mag] = Alias(rad, magnitude=True)
        del source
    if "gear/gear-pos-norm" in reads and "gear/gear-pos-norm" not in produced:
        inputs["gear/gear-pos-norm"] = 1.0  # JSBSim's default: gear down
    return inputs, aliases


class _Reads:
    """A pseudo-definition for `check_graph`: the reads of a component's rate."""

    def __init__(self, props: tuple):
        self.props = props

    def reads(self):
        return iter(self.props)


def _fcs_definitions(p: Parsed) -> dict:
    out: dict = dict(p.fcs_functions)
    for c in p.components:
        out[c.name] = c
        for o in c.outputs:
            if o != c.name:
                out[o] = Alias(c.name, where=c.where)
    return out


_STATEFUL = (DynamicComponent, Turbine, SpoolValue, Piston, PistonValue, TurboProp)


def _engine_inputs(engines, definitions: dict, reads: dict, inputs: dict, aliases: dict):
    """Each engine's throttle command as an input (engine 0's is a pilot command already)
    and its position ``fcs/throttle-pos-norm[i]`` equal to it unless the FCS sets it
    (``FGFCS::Run``); the same for the mixture, and for a propeller lever
    (``fcs/advance-cmd-norm[i]``, ``Piston.commands``), where something reads its position."""
    for e in engines:
        for what, default in (("throttle", 0.0), ("mixture", 1.0), *e.commands):
            cmd = indexed(f"fcs/{what}-cmd-norm", e.index)
            pos = indexed(f"fcs/{what}-pos-norm", e.index)
            if what != "throttle" and pos not in reads:
                continue
            if cmd not in definitions and cmd not in inputs:
                inputs[cmd] = default
            if pos not in definitions:
                aliases[pos] = Alias(cmd, where=e.where)


def load(
    name_or_path,
    *,
    root=None,
    earth=None,
    atmosphere=None,
    alphadot: str = "model",
    without_propulsion: bool = False,
    tracking_gain: float = TRACKING_GAIN,
    exclude_systems: tuple = (),
    torque_limit: str = "stop",
) -> JSBSimModel:
    """A JSBSim aircraft as a jaxaero flight model (`JSBSimModel`), in flight only.

    **Arguments:**

    - ``name_or_path``: an aircraft name (``"c172x"``: ``<root>/aircraft/<name>/<name>.xml``)
      or the path of its XML file.
    - ``root``: JSBSim's root folder (with ``aircraft/`` and ``systems/``); default the
      installed ``jsbsim`` package's data folder.
    - ``earth``, ``atmosphere``: as for ``jaxaero.SixDofSequential`` (default
      ``FlatEarth()``, ``US76()``).
    - ``alphadot``: ``"model"`` (default): ``aero/alphadot-rad_sec``,
      ``aero/betadot-rad_sec`` (and ``-deg_sec``) are α̇ and β̇ of the equations of motion,
      exact where no force axis reads them, else the fixed point of forces → equations of
      motion → α̇, β̇ (exact for forces affine in them; see `JSBSimModel`; JSBSim uses the
      last frame's); ``"zero"``: they are 0, i.e. the terms that
      use them are dropped; ``"refuse"``: a file that reads them is refused.
    - ``without_propulsion``: if true, the ``<engine>``s are not read and the aircraft
      flies with no thrust (its tanks still weigh their initial contents); default false:
      turbine engines with direct thrusters, and piston and turboprop engines with
      fixed-pitch, variable-pitch and constant-speed propellers are modelled (see
      `JSBSimModel`), any other engine or thruster is refused.
    - ``tracking_gain`` (1/s, default ``TRACKING_GAIN`` = 100): the gain ``k`` with which
      rate-limited actuators, kinematic transitions and hysteresis follow their target in
      continuous time (``x' = clip(k (v - x), -rate, rate)``; JSBSim limits per frame).
      Within ``rate/k`` of the target the motion is an exponential approach of time
      constant ``1/k`` instead of JSBSim's one-frame stop; a larger ``k`` is closer to
      JSBSim and bounds an explicit solver's step to about ``3/k``. The turbines' spools
      follow their targets with the same gain (JSBSim's ``Seek``), and so does the stall
      hysteresis. (Against JSBSim's own flights through stick inputs, the c172x's actuators,
      with hysteresis and rate limits, need ``k = 10⁴`` for the airspeed to stay within
      JSBSim's 120-vs-1 200 Hz difference: ``tests/test_jsbsim_flights.py``.)
    - ``exclude_systems``: a tuple of ``<system>``, ``<autopilot>`` or ``<flight_control>``
      sections left out, each named by its ``name=`` or, for ``<system file="X"/>``, its
      ``file=`` (an unknown name is refused with the list of the aircraft's sections).
      Nothing in them is read (a sensor there is not refused); every property they would
      define (a component's name and ``<output>``s, a ``<function>``, a ``<property>``) that
      the rest of the aircraft reads becomes an input of the model, default its
      ``<property value=...>`` or 0, settable through ``controls`` like the pilot commands:
      an autopilot left out is an autopilot that is off (its outputs 0). The f16 flies with
      ``exclude_systems=("pushback", "hook")`` (its ground pushback and arresting hook,
      whose systems read ground-reaction properties). E.g. the c172x
      flies with ``exclude_systems=("Navigation", "Fuel content in volume",
      "GNCUtilities", "Autopilot", "c172ap")``, its autopilot's ``ap/elevator_cmd``,
      ``ap/aileron_cmd`` and ``ap/roll-cmd-norm-output`` inputs at 0 (JSBSim's values with
      its autopilot off, its default).
    - ``torque_limit``: what happens where the propeller torque of a turboprop with an
      ``<ielumaxtorque>`` reaches it, where JSBSim's torque limiter (IELU) would take the
      throttle by a per-frame relay that jaxaero does not model
      (``jaxaero.jsbsim._turboprop``): ``"stop"`` (default): the flight ends there,
      ``Trajectory.termination_name == "model_limit"`` (``JSBSimModel.limits``; with
      ``simulate(throw=True)`` a one-line error naming the engine, its torque and
      limit); ``"ignore"``: it flies on with the throttle the FCS gives, which differs
      from JSBSim's flight above the limit. Anything else is refused.

    Read: metrics (with the ``EYEPOINT``), mass balance (empty weight, c.g., inertia with
    products, point masses, tanks at their contents), aerodynamics (every axis, the
    function operators of ``SUPPORTED_OPERATORS``; ``aero/cl-squared`` from the current
    lift, refused as an algebraic loop where the lift axes read it, see `JSBSimModel`;
    ``aero/stall-hyst-norm`` of ``<hysteresis_limits>``, a state, see `JSBSimModel`), the
    auxiliary properties
    ``velocities/vc-kts``, ``vg-fps``, ``u-fps``, ``v-fps`` and the pilot's
    ``accelerations/n-pilot-[xyz]-norm`` (this evaluation's; refused as an algebraic loop
    where the forces or moments read them with no FCS state between, see `JSBSimModel`)
    and the FCS components
    of ``SUPPORTED_COMPONENTS``: static ones, and in continuous time with their states in
    the model's state, ``lag_filter``, ``lead_lag_filter``, ``washout_filter``,
    ``second_order_filter``, ``integrator`` (with ``<trigger>``), ``pid`` (``kd`` on
    ``<pvdot>`` or on a filtered derivative of the input), ``actuator`` (lag, rate
    limits, deadband, hysteresis, bias, clip) and ``kinematic`` (see `JSBSimModel`).
    Systems named by ``file=`` are read from the aircraft's ``Systems`` folder or
    ``<root>/systems``, with the ``<property>``s of the aircraft file's element as
    overrides (``FGModel::Upload``); so are ``<metrics>``, ``<mass_balance>``,
    ``<propulsion>``, ``<aerodynamics>`` … named by ``file=``, from the aircraft's folder
    (``jaxaero.jsbsim._parse``). ``<external_reactions>``: ``<force>``s and
    ``<moment>``s in the ``BODY``, ``LOCAL`` and ``WIND`` frames whose magnitudes are the
    properties ``external_reactions/<name>/magnitude`` (lbf) and ``.../magnitude-lbsft``
    (lbf ft), inputs of the model at 0 (``jaxaero.jsbsim._external``; the f16's pushback
    and hook, 0 in flight). Propulsion: ``turbine_engine``s (``FGTurbine``'s running phase:
    spool dynamics, idle/military/augmented thrust from the engine file's ``IdleThrust``,
    ``MilThrust``, ``AugThrust`` functions, ``bleed``, ``augmented`` with ``augmethod``
    0, 1, 2, the ``N1SpoolUp`` … functions or JSBSim's default spool rates from
    ``bypassratio``) with ``direct`` thrusters (location, ``orient`` or ``pointing``, a
    reverser angle the FCS sets), engine and thruster files read from the aircraft's
    ``Engines`` folder or ``<root>/engine``; running from the start, no fuel burn
    (``tsfc``, ``atsfc`` are read and unused; tanks keep their contents), no water
    injection (refused); ``piston_engine``s (``FGPiston``'s running engine: manifold
    pressure with its lag, air and fuel flow, ``bsfc`` or JSBSim's default, the
    ``MIXTURE`` table, friction and pumping losses; no superchargers) with ``propeller``s
    (``C_THRUST``, ``C_POWER`` of the advance ratio, and of the blade angle for variable
    pitch, ``CT_MACH``, ``CP_MACH``, ``ct_factor``, ``cp_factor``, ``gearratio``, ``ixx``,
    ``sense``, ``p_factor``; ``minpitch``, ``maxpitch``, and for constant speed ``minrpm``,
    ``maxrpm``, ``constspeed``: the governor, its lever ``fcs/advance-cmd-norm[i]`` an
    input), the propeller RPM, manifold pressure and a governor's blade angle as states;
    ``turboprop_engine``s (``FGTurboProp``'s running engine: N1's lag, the power from
    ``EnginePowerRPM_N1`` and ``EnginePowerVC``, ``maxpower``, the fuel flow from ``psfc``
    and ``CombustionEfficiency_N1``; no torque limiter (``torque_limit`` above), reverse
    or start, ``jaxaero.jsbsim._turboprop``) with the same propellers, the propeller RPM,
    N1 and a governor's blade angle as states. Rocket and electric engines, feathering (an FCS that
    sets ``fcs/feather-pos-norm[i]``), a turboprop's reverser (an FCS that sets
    ``propulsion/engine[i]/reverser``), propellers on turbines, nozzles and rotors are refused
    (``load(..., without_propulsion=True)`` flies such an
    aircraft without thrust). Ground reactions are not read: in flight only (a gear's
    ``gear/unit[i]/WOW``, ``gear/wow`` are 0). Everything else (sensors outside the
    excluded systems, ``<delay>``, ``<buoyant_forces>``, an external force of
    ``frame="INERTIAL"`` or with a ``<function>`` magnitude, ...) is refused with a one-line
    ``ValueError`` naming the file, the element and its line.
    """
    if alphadot not in ("model", "zero", "refuse"):
        raise ValueError(f"load: alphadot must be 'model', 'zero' or 'refuse'; got {alphadot!r}.")
    if not (isinstance(torque_limit, str) and torque_limit in ("stop", "ignore")):
        raise ValueError(
            "load: torque_limit must be 'stop' (end a flight where a turboprop's torque "
            "limiter would act; the default) or 'ignore' (fly on without it, unlike JSBSim); "
            f"got {torque_limit!r}."
        )
    path = aircraft_file(name_or_path, root)
    p = parse(path, root, exclude_systems=exclude_systems)
    weight, cg, inertia = mass_properties(p)
    aero = build_aerodynamics(p, cg)
    _stall_hysteresis(p, aero)
    external = None if p.external is None else parse_external_reactions(p.external, cg)
    if not tracking_gain > 0:
        raise ValueError(f"load: tracking_gain must be positive (1/s); got {tracking_gain}.")
    gain = jnp.asarray(float(tracking_gain))
    p.components = [
        dataclasses.replace(c, tracking_gain=gain) if isinstance(c, DynamicComponent) else c
        for c in p.components
    ]
    fcs = _fcs_definitions(p)
    engines, engine_definitions = (), {}
    if p.engines and not without_propulsion:
        engines, engine_definitions = parse_engines(
            p.engines, Path(p.file).parent, p.root, cg, set(fcs), gain
        )
    fcs.update(engine_definitions)
    definitions = {**aero.functions, **fcs}
    reads = external_reads(definitions)
    # In flight only: no gear touches the ground (weight on wheels 0, as JSBSim's in flight).
    wow = {k: Function(k, Value(jnp.asarray(0.0)), f"{p.file!r} (in flight)") for k in reads
           if _WOW.fullmatch(k)}  # fmt: skip
    fcs.update(wow)
    definitions.update(wow)
    inputs, aliases = _inputs_and_aliases(p, definitions, reads)
    _engine_inputs(engines, definitions, reads, inputs, aliases)
    if external is not None:
        inputs.update(external.inputs())
    # What the excluded systems would define and the rest reads: inputs (an autopilot off).
    inputs.update({k: v for k, v in p.excluded.items() if k in reads and k not in inputs})
    fcs.update(aliases)
    definitions.update(aliases)
    available = set(STATE_PROPERTIES) | set(inputs) | set(metrics_properties(p))
    available.add("aero/cl-squared")
    available |= set(PILOT_PROPERTIES)
    if alphadot != "refuse":
        available |= set(RATE_PROPERTIES)

    def unknown(prop):
        why = _NOT_SUPPLIED.get(prop.name)
        if why:
            return ValueError(
                f"{prop.where}: reads {prop.name!r} ({why}), which jaxaero.jsbsim does not "
                "supply yet."
            )
        return ValueError(
            f"{prop.where}: reads the unknown property {prop.name!r}: not a flight-state "
            "property jaxaero.jsbsim supplies, not an input, and not defined by a function "
            "or component of the aircraft."
        )

    # Loops are checked on what each value reads given the FCS states (a component with a
    # state breaks a loop unless it feeds its input through); every rate's reads must be
    # known too. At rest (no states), a loop through filters has no one-pass evaluation.
    rates = {
        f"{c.name} (its rate)": _Reads(tuple(c.reads()))
        for c in fcs.values()
        if isinstance(c, DynamicComponent)
    }
    rates.update({f"{e.prefix} (its spool rates)": _Reads(tuple(e.rate_reads())) for e in engines})

    def given_state(d):
        return d.output_reads() if isinstance(d, _STATEFUL) else d.reads()

    def at_rest(d):
        return d.rest_reads() if isinstance(d, _STATEFUL) else d.reads()

    check_graph({**definitions, **rates}, available, given_state, unknown)
    rest_loop = ""
    try:
        check_graph(definitions, available, at_rest, unknown)
    except ValueError as e:
        rest_loop = str(e).split(": reading")[0]
    # aero/cl-squared is set from the lift before the other axes: the lift must not read it.
    lift = aero.lift_functions()
    if read_path(lift, definitions, given_state, {"aero/cl-squared"})[1]:
        raise _lift_loop(lift, definitions, given_state)
    if not rest_loop and read_path(lift, definitions, at_rest, {"aero/cl-squared"})[1]:
        rest_loop = str(_lift_loop(lift, definitions, at_rest)).split(": reads")[0]
    # The pilot's load factors come from this evaluation's forces and moments, which must
    # not read them (with the states given: an algebraic loop; at rest: no one-pass rest).
    rest_loop = _pilot_loads_loop(aero, engine_definitions, definitions, given_state, at_rest,
                                  rest_loop)  # fmt: skip
    # Which pass order α̇, β̇ take: exact in one pass where no force reads them.
    all_forces = [f for g in (*aero.forces, *aero.forces_at_cg) for f in g]
    forces = {str(i): f for i, f in enumerate(all_forces)}
    forces_read_rates = tuple(
        bool(read_path(forces, definitions, reads_of, set(RATE_PROPERTIES))[1])
        for reads_of in (given_state, at_rest)
    )
    earth, atmosphere = default_earth_atmosphere(earth, atmosphere)
    aero = dataclasses.replace(
        aero,
        fcs=fcs,
        neutral=tuple(sorted(inputs.items())),
        cl_squared="aero/cl-squared" in reads,
    )
    m = p.metrics
    aircraft = Aircraft(
        mass=weight / G_FT * SLUG,
        reference_area=m["Sw"] * FT**2,
        aero=aero,
        inertia=jnp.asarray(inertia) * (SLUG * FT**2),
        span=m["bw"] * FT,
        chord=m["cbarw"] * FT,
    )
    return JSBSimModel(
        aircraft=aircraft,
        earth=earth,
        atmosphere=atmosphere,
        input_defaults=tuple(sorted(inputs.items())),
        reads=frozenset(external_reads(definitions)),
        name=p.name,
        file=str(Path(p.file)),
        alphadot=alphadot,
        rest_loop=rest_loop,
        forces_read_rates=forces_read_rates,
        torque_limited=tuple(
            e.index
            for e in engines
            if torque_limit == "stop"
            and isinstance(e, TurboProp)
            and float(e.ielu_max_torque) > 0.0
        ),
        external=external,
        eyepoint_ft=(
            jnp.asarray(structural_to_body(p.metrics["EYEPOINT"], cg))
            if any(k in reads for k in PILOT_PROPERTIES)
            else None
        ),
    )


def _stall_hysteresis(p: Parsed, aero) -> None:
    """``aero/stall-hyst-norm`` where the file reads it: the latch of
    ``<hysteresis_limits>`` (a state, `stall_hysteresis`), or 0 where it has none or a
    limit is 0 (JSBSim then never sets it)."""
    name = "aero/stall-hyst-norm"
    reads = external_reads({**aero.functions, **_fcs_definitions(p)})
    if name not in reads:
        return
    if p.hysteresis is not None and p.hysteresis[0] != 0.0 and p.hysteresis[1] != 0.0:
        p.components.append(stall_hysteresis(*p.hysteresis))
    else:
        where = p.hysteresis[2] if p.hysteresis is not None else f"{p.file!r}, <aerodynamics>"
        p.fcs_functions[name] = Function(name, Value(jnp.asarray(0.0)), where)


def _pilot_loads_loop(aero, engines: dict, definitions: dict, given_state, at_rest, rest_loop):
    """Refuse forces or moments that read ``accelerations/n-pilot-*`` with the FCS states
    given (an algebraic loop); where they read them at rest only, the ``rest_loop``
    (no one-pass rest). Returns ``rest_loop``."""
    groups = (*aero.forces, *aero.forces_at_cg, *aero.moments)
    roots = {str(i): f for i, f in enumerate(f for g in groups for f in g)}
    roots.update(engines)
    if aero.rp_shift is not None:
        roots["rp_shift"] = aero.rp_shift
    targets = set(PILOT_PROPERTIES)
    _, path = read_path(roots, definitions, given_state, targets)
    if path:
        via = "".join(f" through {prop.name!r}" for prop in path[:-1])
        raise ValueError(
            f"{path[-1].where}: reads {path[-1].name!r}, which the aircraft's forces or "
            f"moments depend on{via} with no FCS state between: an algebraic loop (the load "
            "factor from the forces themselves; JSBSim uses last frame's accelerations), "
            "which jaxaero.jsbsim refuses."
        )
    _, path = read_path(roots, definitions, at_rest, targets)
    if path and not rest_loop:
        via = "".join(f" through {prop.name!r}" for prop in path[:-1])
        rest_loop = (
            f"{path[-1].where} (its {path[-1].name!r}, which the forces or moments read at "
            f"rest{via})"
        )
    return rest_loop


def _lift_loop(lift: dict, definitions: dict, reads) -> ValueError:
    """The error for a lift that reads ``aero/cl-squared`` (directly or through others)."""
    which, path = read_path(lift, definitions, reads, {"aero/cl-squared"})
    via = "".join(f" through {prop.name!r}" for prop in path[:-1])
    return ValueError(
        f"{path[-1].where}: reads 'aero/cl-squared', which {which} depends on{via}: an "
        "algebraic loop (the lift coefficient from the lift itself; JSBSim uses last "
        "frame's lift), which jaxaero.jsbsim refuses: the lift axes must not read "
        "aero/cl-squared."
    )
