"""JSBSim's propulsion (``FGPropulsion``): turbine engines (``FGTurbine``) with their
``direct`` thrusters (``FGThruster``), in continuous time; piston engines with their
propellers are in ``jaxaero.jsbsim._piston``.

Per engine ``i`` (``FGTurbine::Run``, the running phase), with ``T`` its throttle
``fcs/throttle-pos-norm[i]`` (above 1: ``T = 1`` and the excess ``A = T - 1`` is the
augmentation command), JSBSim's ``Seek`` of the spools becomes a rate-limited tracking
of their targets, as the FCS rate limits (``jaxaero.jsbsim._fcs``, tracking gain ``k``)::

    N2' = clip(k (N2_idle + T (N2_max - N2_idle) - N2), -N2SpoolDown, N2SpoolUp)
    N1' = clip(k (N1_idle + T (N1_max - N1_idle) - N1), -N1SpoolDown, N1SpoolUp)

(%/s) with the file's ``N1SpoolUp`` … functions, or JSBSim's default
``FGSpoolUp``: ``f 90/(BPR + 3) / (1 + 3 (1 - n)³ + 1 - σ)``, ``n = min(1, N2norm + 0.1)``,
``σ`` the density ratio ``atmosphere/sigma``, ``f`` 1 (up) and 2.4 (N1 down), 3 (N2
down). JSBSim steps ``N ± dt·rate`` per frame and stops at the target; here the motion
away from the target is at the same rate, within ``rate/k`` of it an exponential approach
of time constant ``1/k``. The thrust (lbf) is::

    N2norm = (N2 - N2_idle)/(N2_max - N2_idle)
    F_idle = F_mil IdleThrust,  F = (F_idle + (F_mil - F_idle) MilThrust N2norm²) (1 - bleed)

and with ``<augmented>1``: ``<augmethod>1`` ``F = F_max AugThrust`` while ``T > 0.99`` and
``N2 > 97``; ``<augmethod>2`` ``F = F + (F_max AugThrust - F) min(A, 1)`` while ``A > 0``
(in both, no bleed while augmenting, JSBSim's flag of the present frame instead of the
last one's); ``<augmethod>0`` never augments (JSBSim has no command for it). The
``direct`` thruster gives ``thrust-lbs = cos(reverser) F`` (the reverser angle
``propulsion/engine[i]/reverser-angle-rad`` where the FCS defines it, else 0) along its
``<orient>`` (roll, pitch, yaw: ``FGForce``'s first column, ``(cθ cψ, cθ sψ, -sθ)``) or
``<pointing>``, at its ``<location>``: the moment about the c.g. is ``r × F``. The
engine's own ``<location>``/``<orient>`` are ignored, as JSBSim ignores them.

Engines are running from the start (JSBSim's ``propulsion/set-running = -1``): no
start, spin-up, cut-off, stall or seizure phase, no starvation. Fuel burn is not modelled
(``tsfc``, ``atsfc`` are read, the tanks weigh their initial contents throughout); water
injection (``<injected>1``) is refused. Turboprop engines with their propellers are in
``jaxaero.jsbsim._turboprop``. Other engines (``rocket_engine``, ``electric_engine``,
``brushless_dc_motor``), thrusters (``nozzle``, ``rotor``; a ``propeller`` on a turbine)
are refused with the file, the element and its line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._frames import cross3
from ..atmosphere._atmosphere import _H_BASE, _LAPSE, _P_BASE, _T_BASE, G0, R0_GEOPOTENTIAL, R_AIR
from ._aerodynamics import structural_to_body
from ._fcs import STATE_KEY
from ._functions import Function, Property, parse_function
from ._piston import piston_engine
from ._turboprop import turboprop_engine
from ._xml import Node, convert, fail, number, read_xml, triplet

SUPPORTED_ENGINES = frozenset({"turbine_engine", "piston_engine", "turboprop_engine"})
UNSUPPORTED_ENGINES = frozenset({"rocket_engine", "electric_engine", "brushless_dc_motor"})
SUPPORTED_THRUSTERS = frozenset({"direct", "propeller"})  # a propeller on a piston or turboprop
UNSUPPORTED_THRUSTERS = frozenset({"nozzle", "rotor"})
#: ``FGTurbine``'s numbers: element -> (field, default).
_TURBINE_NUMBERS = {
    "milthrust": ("milthrust", 10000.0),
    "maxthrust": ("maxthrust", 10000.0),
    "bypassratio": ("bypassratio", 0.0),
    "bleed": ("bleed", 0.0),
    "idlen1": ("idle_n1", 30.0),
    "idlen2": ("idle_n2", 60.0),
    "maxn1": ("max_n1", 100.0),
    "maxn2": ("max_n2", 100.0),
}
#: Elements of a turbine that only matter outside the running phase, or for fuel burn:
#: read by JSBSim, without effect here (engines run from the start; no fuel burn).
_TURBINE_IGNORED = frozenset(
    {
        "tsfc",
        "atsfc",
        "ignitionn1",
        "ignitionn2",
        "n1spinup",
        "n2spinup",
        "n1startrate",
        "n2startrate",
        "n1spindown",
        "n2spindown",
        "disable-windmill",
        "documentation",
        "description",
    }
)
_SPOOLS = ("N1SpoolUp", "N1SpoolDown", "N2SpoolUp", "N2SpoolDown")
_SPOOL_FACTORS = (1.0, 2.4, 1.0, 3.0)  # FGTurbine::Load's FGSpoolUp defaults
_FUNCTIONS = ("IdleThrust", "MilThrust", "AugThrust", *_SPOOLS)


def indexed(base: str, i: int) -> str:
    """JSBSim's indexed property name: ``base`` for 0 (``[0]`` is dropped), else
    ``base[i]``."""
    return base if i == 0 else f"{base}[{i}]"


def _file(node: Node, folder: Path, root: Path | None, what: str) -> Path:
    """The engine or thruster file of ``node``'s ``file=`` (``FGPropulsion::
    FindFullPathName``: the aircraft's ``Engines`` folder, then ``<root>/engine``)."""
    name = node.attrib["file"]
    name = name if name.endswith(".xml") else f"{name}.xml"
    candidates = [folder / d / name for d in ("Engines", "engines", "Engine", "engine")]
    if root is not None:
        candidates.append(root / "engine" / name)
    for c in candidates:
        if c.is_file():
            return c
    raise fail(
        node,
        f"the {what} file {name!r} is missing (looked for "
        f"{', '.join(repr(str(c)) for c in candidates)}); or load(..., "
        "without_propulsion=True) flies the aircraft without thrust.",
    )


def _document(node: Node, folder: Path, root: Path | None, what: str, kinds) -> Node:
    """The engine or thruster definition of ``node``: its file's root, or inline."""
    if "file" in node.attrib:
        top = read_xml(_file(node, folder, root, what), f"JSBSim {what} file")
        if top.tag in kinds:
            return top
        node = top
    for child in node.children:
        if child.tag in kinds:
            return child
    raise fail(node, f"holds no {what} definition JSBSim knows (one of {sorted(kinds)}).")


class Thruster(eqx.Module):
    """A ``direct`` thruster: where it acts and which way (body axes, from the c.g.)."""

    location_b_ft: jnp.ndarray  # from the c.g., body axes, ft
    direction_b: jnp.ndarray  # unit thrust direction, body axes
    where: str = eqx.field(static=True)


def _angles(node: Node) -> tuple:
    """``<orient>``'s roll, pitch, yaw (or x, y, z) in rad (``FindElementTripletConvertTo``)."""
    out = []
    for names in (("x", "roll"), ("y", "pitch"), ("z", "yaw")):
        child = next((c for c in (node.find(n) for n in names) if c is not None), None)
        out.append(0.0 if child is None else convert(number(child), node, "RAD"))
    return tuple(out)


def parse_thruster(node: Node, folder: Path, root: Path | None, cg_in) -> Thruster:
    """The ``<thruster>`` of an ``<engine>`` (``FGThruster``'s constructor)."""
    kind = _document(node, folder, root, "thruster", SUPPORTED_THRUSTERS | UNSUPPORTED_THRUSTERS)
    if kind.tag != "direct":
        raise fail(
            kind,
            f"the <{kind.tag}> thruster is not supported yet by jaxaero.jsbsim on a turbine "
            "engine (only direct; propellers on piston engines).",
        )
    for child in kind.children:
        if child.tag not in ("documentation", "description"):
            raise fail(child, f"<{child.tag}> in a <direct> thruster is not supported yet.")
    location = node.find("location")
    if location is None:
        raise fail(node, "a <thruster> needs a <location>.")
    for child in node.children:
        if child.tag not in ("location", "orient", "pointing", "documentation", "description"):
            raise fail(child, f"<{child.tag}> in a <thruster> is not supported yet.")
    pointing = node.find("pointing")
    if pointing is not None:
        direction = np.array(triplet(pointing, "RAD"))
    else:
        orient = node.find("orient")
        _, pitch, yaw = (0.0, 0.0, 0.0) if orient is None else _angles(orient)
        direction = np.array(
            [np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), -np.sin(pitch)]
        )
    return Thruster(
        location_b_ft=jnp.asarray(structural_to_body(triplet(location, "IN"), cg_in)),
        direction_b=jnp.asarray(direction),
        where=node.where,
    )


class Turbine(eqx.Module):
    """One ``turbine_engine`` with its thruster, running (see the module docstring).

    State: ``(N1, N2)`` (%), in ``state.engine["engines"][prefix]``, ``prefix`` =
    ``propulsion/engine[i]`` (``propulsion/engine`` for engine 0). Its values are JSBSim's
    properties ``<prefix>/n1``, ``<prefix>/n2``, ``<prefix>/thrust-lbs`` and the file's
    functions ``<prefix>/IdleThrust`` …, which any function or component may read.
    """

    index: int = eqx.field(static=True)
    name: str = eqx.field(static=True)
    where: str = eqx.field(static=True)
    milthrust: jnp.ndarray
    maxthrust: jnp.ndarray
    bypassratio: jnp.ndarray
    bleed: jnp.ndarray
    idle_n1: jnp.ndarray
    idle_n2: jnp.ndarray
    max_n1: jnp.ndarray
    max_n2: jnp.ndarray
    thruster: Thruster
    augmented: bool = eqx.field(static=True, default=False)
    augmethod: int = eqx.field(static=True, default=0)
    spools: tuple = eqx.field(static=True, default=(False,) * 4)  # file functions present
    reverser: bool = eqx.field(static=True, default=False)  # the FCS defines the angle
    tsfc: object = None  # read, unused (no fuel burn): a number or a Function
    atsfc: object = None
    tracking_gain: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(100.0))
    size: int = eqx.field(static=True, default=2)

    # -- names --------------------------------------------------------------------------
    @property
    def prefix(self) -> str:
        return indexed("propulsion/engine", self.index)

    @property
    def key(self) -> str:
        return STATE_KEY + self.prefix

    @property
    def throttle(self) -> str:
        return indexed("fcs/throttle-pos-norm", self.index)

    def function(self, name: str) -> str:
        return f"{self.prefix}/{name}"

    published = ("n1", "n2", "thrust-lbs")  # what JSBSimInputs.propulsion reports
    commands = ()  # no commands besides the throttle (see Piston.commands)

    def state_from_properties(self, given: dict):
        """The state from JSBSim's ``n1`` and ``n2`` in ``given``."""
        return jnp.stack([given[self.function("n1")], given[self.function("n2")]])

    def _read(self, name: str) -> Property:
        return Property(name, 1.0, self.where)

    # -- equations ----------------------------------------------------------------------
    def _throttle(self, env):
        """``(T, A)``: the throttle (at most 1) and the augmentation command."""
        t = env.get(self.throttle)
        excess = jnp.where(t > 1.0, t - 1.0, 0.0)
        return t - excess, excess

    def targets(self, env):
        """The spools' targets ``(N1, N2)`` for the present throttle (%)."""
        t, _ = self._throttle(env)
        return jnp.stack(
            [
                self.idle_n1 + t * (self.max_n1 - self.idle_n1),
                self.idle_n2 + t * (self.max_n2 - self.idle_n2),
            ]
        )

    def _n2norm(self, x):
        return (x[1] - self.idle_n2) / (self.max_n2 - self.idle_n2)

    def _spool(self, k: int, x, env):
        if self.spools[k]:
            return env.get(self.function(_SPOOLS[k]))
        delay = _SPOOL_FACTORS[k] * 90.0 / (self.bypassratio + 3.0)
        n = jnp.minimum(1.0, self._n2norm(x) + 0.1)
        return delay / (1.0 + 3.0 * (1.0 - n) ** 3 + (1.0 - env.get("atmosphere/sigma")))

    def derivative(self, x, env):
        """``(N1', N2')`` (%/s) at state ``x``."""
        target = self.targets(env)
        k = self.tracking_gain
        return jnp.stack(
            [
                jnp.clip(
                    k * (target[i] - x[i]),
                    -self._spool(2 * i + 1, x, env),
                    self._spool(2 * i, x, env),
                )  # fmt: skip
                for i in range(2)
            ]
        )

    def rest_state(self, env):
        """The spools at rest for the present throttle: at their targets."""
        return self.targets(env)

    def state(self, env):
        x = env.values.get(self.key)
        return self.rest_state(env) if x is None else x

    def engine_thrust(self, x, env):
        """The engine's thrust (lbf) at state ``x``, before the thruster."""
        idle = self.milthrust * env.get(self.function("IdleThrust"))
        mil = (self.milthrust - idle) * env.get(self.function("MilThrust"))
        n2norm = self._n2norm(x)
        dry = idle + mil * n2norm * n2norm
        if not self.augmented or self.augmethod == 0:
            return dry * (1.0 - self.bleed)
        full = self.maxthrust * env.get(self.function("AugThrust"))
        t, excess = self._throttle(env)
        if self.augmethod == 1:
            on = (t > 0.99) & (x[1] > 97.0)
            return jnp.where(on, full, dry * (1.0 - self.bleed))
        on = excess > 0.0
        return jnp.where(on, dry + (full - dry) * jnp.minimum(excess, 1.0), dry * (1 - self.bleed))

    def thrust(self, env):
        """``thrust-lbs``: the thruster's thrust (lbf)."""
        f = self.engine_thrust(self.state(env), env)
        if self.reverser:
            f = f * jnp.cos(env.get(self.function("reverser-angle-rad")))
        return f

    def force_moment(self, env):
        """Body-axis force (lbf) and moment about the c.g. (lbf ft) of the thruster."""
        force = env.get(self.function("thrust-lbs")) * self.thruster.direction_b
        return force, cross3(self.thruster.location_b_ft, force)

    # -- the property graph: the engine is the definition of its thrust-lbs ------------
    def __call__(self, env):
        return self.thrust(env)

    def definitions(self, functions: dict) -> dict:
        """The properties this engine defines: name -> definition (itself for
        ``thrust-lbs``)."""
        out = {
            self.function("n1"): SpoolValue(self.prefix, 0, self.throttle, self.where),
            self.function("n2"): SpoolValue(self.prefix, 1, self.throttle, self.where),
            self.function("thrust-lbs"): self,
        }
        out.update(functions)
        return out

    def output_reads(self, state_given: bool = True):
        """What ``thrust-lbs`` reads with the state given (or at rest)."""
        yield self._read(self.function("IdleThrust"))
        yield self._read(self.function("MilThrust"))
        if self.augmented and self.augmethod:
            yield self._read(self.function("AugThrust"))
        if not state_given or (self.augmented and self.augmethod):
            yield self._read(self.throttle)
        if self.reverser:
            yield self._read(self.function("reverser-angle-rad"))

    def rest_reads(self):
        return self.output_reads(False)

    def reads(self):
        yield from self.output_reads(False)
        yield from self.output_reads(True)

    def rate_reads(self):
        yield self._read(self.throttle)
        yield self._read("atmosphere/sigma")
        for k, name in enumerate(_SPOOLS):
            if self.spools[k]:
                yield self._read(self.function(name))


class SpoolValue(eqx.Module):
    """``n1`` (``which`` 0) or ``n2`` (1) of the engine ``prefix``: from its state in the
    environment, or at rest (the engine, the definition of ``<prefix>/thrust-lbs``, gives
    its targets) where the environment holds none."""

    prefix: str = eqx.field(static=True)
    which: int = eqx.field(static=True)
    throttle: str = eqx.field(static=True)
    where: str = eqx.field(static=True)

    def __call__(self, env):
        x = env.values.get(STATE_KEY + self.prefix)
        if x is None:
            x = env.definitions[f"{self.prefix}/thrust-lbs"].rest_state(env)
        return x[self.which]

    def output_reads(self):
        return iter(())

    def rest_reads(self):
        yield Property(self.throttle, 1.0, self.where)  # the targets

    def reads(self):
        return self.rest_reads()


def _turbine(node: Node, index: int, engine: Node, thruster: Thruster, fcs: set) -> tuple:
    """A ``<turbine_engine>`` element -> (`Turbine`, its functions by property)."""
    values: dict = {}
    flags = {"augmented": 0, "augmethod": 0, "injected": 0}
    functions: dict = {}
    prefix = indexed("propulsion/engine", index)
    fuel: dict = {}
    for child in node.children:
        tag = child.tag
        if tag in _TURBINE_NUMBERS:
            values[_TURBINE_NUMBERS[tag][0]] = convert(number(child), child, "LBS")
        elif tag in flags:
            flags[tag] = int(number(child))
        elif tag == "function":
            name = child.attrib.get("name", "")
            if name not in _FUNCTIONS:
                raise fail(
                    child,
                    f"a turbine's <function name={name!r}> is not supported yet (only "
                    f"{', '.join(_FUNCTIONS)}).",
                )
            full = f"{prefix}/{name}"
            functions[full] = Function(full, parse_function(child).expr, child.where)
        elif tag in ("tsfc", "atsfc"):
            try:  # a number or a function (FGTurbine::Load); unused: no fuel burn
                fuel[tag] = jnp.asarray(float(child.inner_text().strip()))
            except ValueError:
                fuel[tag] = None
        elif tag.startswith("injection"):
            raise fail(child, "water injection is not supported yet by jaxaero.jsbsim.")
        elif tag not in _TURBINE_IGNORED:
            raise fail(child, f"<{tag}> in a <turbine_engine> is not supported yet.")
    if flags["injected"]:
        raise fail(
            node.find("injected"),
            "water injection (<injected>1) is not supported yet by jaxaero.jsbsim.",
        )
    if flags["augmethod"] not in (0, 1, 2):
        raise fail(node.find("augmethod"), "<augmethod> must be 0, 1 or 2.")
    needed = ["IdleThrust", "MilThrust"] + (["AugThrust"] if flags["augmented"] else [])
    for name in needed:
        if f"{prefix}/{name}" not in functions:
            raise fail(node, f"a turbine needs a <function name={name!r}> (JSBSim's too).")
    numbers = {f: jnp.asarray(values.get(f, d)) for f, d in _TURBINE_NUMBERS.values()}
    if not float(numbers["max_n2"]) > float(numbers["idle_n2"]):
        raise fail(node, "<maxn2> must be above <idlen2>.")
    turbine = Turbine(
        index=index,
        name=node.attrib.get("name", ""),
        where=engine.where,
        thruster=thruster,
        augmented=bool(flags["augmented"]),
        augmethod=flags["augmethod"],
        spools=tuple(f"{prefix}/{s}" in functions for s in _SPOOLS),
        reverser=f"{prefix}/reverser-angle-rad" in fcs,
        tsfc=fuel.get("tsfc"),
        atsfc=fuel.get("atsfc"),
        **numbers,
    )
    return turbine, functions


def parse_engines(engines: list, folder: Path, root: Path | None, cg_in, fcs: set, gain):
    """The ``<engine>`` elements of ``<propulsion>`` -> (engines, their definitions by
    property). ``fcs``: the properties the FCS defines (a reverser angle, a throttle);
    ``gain``: the tracking gain of the spools (1/s)."""
    out, definitions = [], {}
    kinds = SUPPORTED_ENGINES | UNSUPPORTED_ENGINES
    for i, engine in enumerate(engines):
        document = _document(engine, folder, root, "engine", kinds)
        if document.tag in UNSUPPORTED_ENGINES:
            raise fail(
                document,
                f"the <{document.tag}> engine is not supported yet by jaxaero.jsbsim (only "
                "turbine_engine, piston_engine, turboprop_engine); load(..., "
                "without_propulsion=True) flies the aircraft without thrust.",
            )
        thruster_node = engine.find("thruster")
        if thruster_node is None:
            raise fail(engine, "an <engine> needs a <thruster> (JSBSim's too).")
        if document.tag in ("piston_engine", "turboprop_engine"):
            build = piston_engine if document.tag == "piston_engine" else turboprop_engine
            unit, functions = build(
                document, i, engine, thruster_node, folder, root, cg_in, _document, fcs
            )
        else:
            thruster = parse_thruster(thruster_node, folder, root, cg_in)
            unit, functions = _turbine(document, i, engine, thruster, fcs)
            unit = dataclasses.replace(unit, tracking_gain=gain)
        out.append(unit)
        definitions.update(unit.definitions(functions))
    return tuple(out), definitions


_RHO_BASE = _P_BASE / (R_AIR * _T_BASE)  # US76 density at the layer bases, kg/m³
_FT = 0.3048


def density_altitude_ft(density):
    """``atmosphere/density-altitude`` (ft): the geometric altitude of the U.S. Standard
    Atmosphere 1976 where the density is ``density`` (kg/m³), as
    ``FGStandardAtmosphere::CalculateDensityAltitude`` (the barometric formula solved for
    the geopotential altitude, layer by layer, then made geometric)."""
    rho = jnp.asarray(density)
    out = jnp.zeros_like(rho)
    top = len(_H_BASE) - 1
    for i in reversed(range(len(_H_BASE))):  # layer i: from its base density down to the next
        hb, tb, lapse, rb = _H_BASE[i], _T_BASE[i], _LAPSE[i], _RHO_BASE[i]
        if lapse != 0.0:
            h = hb + tb / lapse * ((rho / rb) ** (-1.0 / (1.0 + G0 / (R_AIR * lapse))) - 1.0)
        else:
            h = hb - R_AIR * tb / G0 * jnp.log(rho / rb)
        out = h if i == top else jnp.where(rho >= _RHO_BASE[i + 1], h, out)
    geometric = R0_GEOPOTENTIAL * out / (R0_GEOPOTENTIAL - out)
    return geometric / _FT
