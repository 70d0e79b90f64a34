"""The flight model of a JSBSim aircraft: its aerodynamics, static FCS and mass balance on
jaxaero's sequential 6-DoF equations.

Per evaluation, as JSBSim orders it: the flight state gives JSBSim's air-data properties
(`state_properties`, in JSBSim's units), the pilot commands and the FCS components give
the ``fcs/`` properties, the aerodynamic functions give forces along their axes and
moments about the aerodynamic reference point, which are transferred to the c.g. as
``FGAerodynamics`` does; the equations of motion are those of
``jaxaero.SixDofSequential`` (DESIGN.md §5).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._frames import (
    dcm_b_abar,
    dcm_from_quat_normalized,
    euler_from_quat,
    matmul3_nt,
    matvec3,
    quat_mul,
    quat_y,
    quat_z,
    rmatvec3,
)
from ..aircraft import Aircraft
from ..atmosphere import G0, AbstractAtmosphere
from ..earth import AbstractEarth
from ..models import SixDofState
from ..models._base import (
    ATTITUDE_KEYWORDS,
    POSITION_VELOCITY_KEYWORDS,
    AbstractModel,
    InitialCondition,
    Outputs,
    check_airspeed,
    check_unit_quaternion,
    default_earth_atmosphere,
    model_outputs,
    translational,
)
from ..models._six_dof import sequential_derivative
from ..wind._kinematics import aerodynamic_rates
from ._aerodynamics import (
    G_FT,
    air_data_properties,
    build_aerodynamics,
    external_reads,
    mass_properties,
    metrics_properties,
)
from ._functions import Environment, check_graph
from ._initial import initial_keywords
from ._parse import Parsed, aircraft_file, parse

FT = 0.3048  # m
SLUG = 14.593902937206364  # kg (= lbf s²/ft)
LBF = 4.4482216152605  # N

#: Pilot commands (FGFCS's properties) and their defaults: the model's inputs.
PILOT_COMMANDS = {
    "fcs/aileron-cmd-norm": 0.0,
    "fcs/elevator-cmd-norm": 0.0,
    "fcs/rudder-cmd-norm": 0.0,
    "fcs/flap-cmd-norm": 0.0,
    "fcs/speedbrake-cmd-norm": 0.0,
    "fcs/spoiler-cmd-norm": 0.0,
    "fcs/pitch-trim-cmd-norm": 0.0,
    "fcs/roll-trim-cmd-norm": 0.0,
    "fcs/yaw-trim-cmd-norm": 0.0,
    "fcs/throttle-cmd-norm": 0.0,
    "fcs/mixture-cmd-norm": 1.0,
    "fcs/steer-cmd-norm": 0.0,
    "gear/gear-cmd-norm": 1.0,
}
#: FGFCS's surface positions: ``fcs/<s>-pos-rad`` and ``-deg`` are one value, ``mag-``
#: its magnitude (``FGFCS::SetDePos``); ``-norm`` is separate.
SURFACES = ("elevator", "left-aileron", "right-aileron", "rudder", "flap", "speedbrake", "spoiler")
#: Flight-state properties `state_properties` supplies (JSBSim's names and units).
STATE_PROPERTIES = (
    "aero/alpha-rad",
    "aero/beta-rad",
    "aero/alpha-deg",
    "aero/beta-deg",
    "aero/mag-beta-rad",
    "aero/qbar-psf",
    "aero/qbar-area",
    "aero/bi2vel",
    "aero/ci2vel",
    "aero/h_b-mac-ft",
    "aero/h_b-cg-ft",
    "velocities/vt-fps",
    "velocities/mach",
    "velocities/u-aero-fps",
    "velocities/v-aero-fps",
    "velocities/w-aero-fps",
    "velocities/p-aero-rad_sec",
    "velocities/q-aero-rad_sec",
    "velocities/r-aero-rad_sec",
    "velocities/p-rad_sec",
    "velocities/q-rad_sec",
    "velocities/r-rad_sec",
    "atmosphere/rho-slugs_ft3",
    "position/h-sl-ft",
    "position/h-agl-ft",
    "attitude/phi-rad",
    "attitude/theta-rad",
    "attitude/psi-rad",
    "attitude/roll-rad",
    "attitude/pitch-rad",
    "attitude/heading-true-rad",
)
#: Properties JSBSim has that this slice does not supply, and why (refused by name).
_NOT_SUPPLIED = {
    "aero/alphadot-rad_sec": "the rate of α (JSBSim: last frame's); load(..., alphadot='zero') "
    "drops the terms that use it",
    "aero/betadot-rad_sec": "the rate of β (JSBSim: last frame's); load(..., alphadot='zero') "
    "drops the terms that use it",
    "aero/cl-squared": "last frame's lift coefficient squared",
    "aero/stall-hyst-norm": "the stall hysteresis state",
}


class Alias(eqx.Module):
    """A property that is another's value times ``scale`` (or its magnitude)."""

    source: str = eqx.field(static=True)
    scale: float = eqx.field(static=True, default=1.0)
    magnitude: bool = eqx.field(static=True, default=False)

    def __call__(self, env):
        value = env.get(self.source)
        return jnp.abs(value) if self.magnitude else value * self.scale

    def reads(self):
        return iter(())


class JSBSimInputs(eqx.Module):
    """What a `JSBSimModel` applied: ``commands`` (every input property, defaults filled in)
    and ``fcs`` (the value of every property its FCS components define, e.g.
    ``fcs/elevator-pos-rad``), JSBSim's units. ``throttle``: ``fcs/throttle-cmd-norm``."""

    commands: dict
    fcs: dict

    @property
    def throttle(self):
        return self.commands.get("fcs/throttle-cmd-norm", jnp.zeros(()))


def _inputs_and_aliases(p: Parsed, definitions: dict, reads: dict):
    """The model's input properties (name -> default) and the surface-position aliases."""
    produced = set(definitions)
    inputs = {k: v for k, v in PILOT_COMMANDS.items() if k not in produced}
    declared = {**p.aero_declared, **p.declared}
    inputs.update({k: v for k, v in declared.items() if k not in produced})
    aliases = {}
    for s in SURFACES:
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
        norm = f"fcs/{s}-pos-norm"
        if norm in reads and norm not in produced:
            inputs[norm] = 0.0
    if "gear/gear-pos-norm" in reads and "gear/gear-pos-norm" not in produced:
        inputs["gear/gear-pos-norm"] = 1.0  # JSBSim's default: gear down
    return inputs, aliases


def _fcs_definitions(p: Parsed) -> dict:
    out: dict = dict(p.fcs_functions)
    for c in p.components:
        out[c.name] = c
        for o in c.outputs:
            if o != c.name:
                out[o] = Alias(c.name)
    return out


class JSBSimModel(AbstractModel):
    """A JSBSim aircraft flown on jaxaero's sequential 6-DoF equations (`load` builds it).

    **In flight only**: no ground reactions (contacts are not read), no propulsion
    (engines are refused, or ignored with ``load(..., without_propulsion=True)``). State:
    ``jaxaero.SixDofState``. Inputs: a dict keyed by JSBSim property names
    (``input_names``: the pilot commands ``fcs/elevator-cmd-norm``, ``fcs/aileron-cmd-norm``
    …, the file's declared ``<property value=...>``, and surface positions that no
    component of the file drives, such as ``fcs/elevator-pos-rad`` of a file without FCS);
    a missing one takes its default (0; ``fcs/mixture-cmd-norm``, ``gear/gear-cmd-norm``,
    ``gear/gear-pos-norm`` 1). Give them as ``controls=ConstantInputs({...})``, a
    ``Schedule(times, {...})`` or any ``(t, state) -> dict``. The aerodynamic functions see
    JSBSim's properties computed from the state and the wind (`state_properties`): rates
    relative to the air mass, ``position/h-sl-ft`` the geodetic height (JSBSim measures it
    along the radius: about 0.1 ft higher at mid latitudes), and ``position/h-agl-ft`` the
    same (the terrain at sea level, as ``simulate``'s default ``ground_altitude``). The FCS
    has no state: its static components are evaluated at each time from the inputs, where
    JSBSim uses the last frame's air data for the same (a difference of one time step).
    """

    aircraft: Aircraft
    earth: AbstractEarth
    atmosphere: AbstractAtmosphere
    input_defaults: tuple = eqx.field(static=True)
    reads: frozenset = eqx.field(static=True)  # every property the file reads from outside
    name: str = eqx.field(static=True)
    file: str = eqx.field(static=True)
    alphadot: str = eqx.field(static=True)
    norm_gain: float = 1.0
    max_sideslip: float = 1.3962634015954636  # 80°
    min_airspeed: float = 1.0
    initial_keywords: ClassVar[tuple[str, ...]] = POSITION_VELOCITY_KEYWORDS + tuple(
        k for k in ATTITUDE_KEYWORDS if k != "throttle"
    )
    starts_at_rest: ClassVar[bool] = False
    input_names = property(lambda self: tuple(k for k, _ in self.input_defaults))  # type: ignore

    # -- inputs -------------------------------------------------------------------------
    def default_inputs(self) -> dict:
        return {k: jnp.asarray(v) for k, v in self.input_defaults}

    def _commands(self, given) -> dict:
        if isinstance(given, JSBSimInputs):
            given = given.commands
        if not isinstance(given, dict):
            raise ValueError(
                "controls of a jaxaero.jsbsim model must return a dict of JSBSim properties, "
                f"e.g. {{'fcs/elevator-cmd-norm': -0.1}}; got {type(given).__name__}."
            )
        unknown = sorted(set(given) - set(self.input_names))
        if unknown:
            raise ValueError(
                f"{self.file!r}: {', '.join(map(repr, unknown))} not inputs of this aircraft; "
                f"its inputs are {', '.join(self.input_names)}."
            )
        out = self.default_inputs()
        out.update({k: jnp.asarray(v) for k, v in given.items()})
        return out

    # -- properties ---------------------------------------------------------------------
    def state_properties(self, alpha, beta, ctx, rates_a, omega_eb_b, dcm_o_b, q_o_b) -> dict:
        """JSBSim's flight-state properties (its names and units) at one evaluation."""
        m = self.aircraft.aero.metrics
        vt = ctx.airspeed / FT
        qbar = ctx.dynamic_pressure / (LBF / FT**2)
        h = ctx.altitude / FT
        rp = self.aircraft.aero.rp_body_ft
        yaw, pitch, roll = euler_from_quat(q_o_b)
        props = air_data_properties(
            alpha, beta, qbar, vt, ctx.mach,
            m["metrics/Sw-sqft"], m["metrics/bw-ft"], m["metrics/cbarw-ft"],
        )  # fmt: skip
        props.update({
            "aero/h_b-cg-ft": h / m["metrics/bw-ft"],
            "aero/h_b-mac-ft": (h - matvec3(dcm_o_b, rp)[2]) / m["metrics/bw-ft"],
            "velocities/p-aero-rad_sec": rates_a[0],
            "velocities/q-aero-rad_sec": rates_a[1],
            "velocities/r-aero-rad_sec": rates_a[2],
            "velocities/p-rad_sec": omega_eb_b[0],
            "velocities/q-rad_sec": omega_eb_b[1],
            "velocities/r-rad_sec": omega_eb_b[2],
            "atmosphere/rho-slugs_ft3": ctx.air.density / (SLUG / FT**3),
            "position/h-sl-ft": h,
            "position/h-agl-ft": h,
            "attitude/phi-rad": roll,
            "attitude/theta-rad": pitch,
            "attitude/psi-rad": yaw,
            "attitude/roll-rad": roll,
            "attitude/pitch-rad": pitch,
            "attitude/heading-true-rad": yaw,
        })  # fmt: skip
        if self.alphadot == "zero":
            props["aero/alphadot-rad_sec"] = jnp.zeros_like(alpha)
            props["aero/betadot-rad_sec"] = jnp.zeros_like(alpha)
        props.update(m)
        return props

    # -- dynamics -----------------------------------------------------------------------
    def _evaluate(self, t, state: SixDofState, wind, controls):
        commands = self._commands(controls(t, state))
        dcm_o_abar = dcm_from_quat_normalized(state.q_o_abar)
        dcm_b_a = dcm_b_abar(state.alpha, state.beta)
        dcm_b_o = matmul3_nt(dcm_b_a, dcm_o_abar)
        q_o_b = quat_mul(quat_mul(state.q_o_abar, quat_z(-state.beta)), quat_y(state.alpha))
        aero = self.aircraft.aero
        definitions = {**aero.functions, **aero.fcs}

        def force_fn(ctx):
            omega_eb_b = state.body_rates - matvec3(dcm_b_o, ctx.earth_rate_o)
            omega_ob_b = omega_eb_b - matvec3(dcm_b_o, ctx.transport_rate_o)
            rates_a = aerodynamic_rates(omega_eb_b, dcm_b_o, ctx.wind.rotation_o)
            props = self.state_properties(
                state.alpha, state.beta, ctx, rates_a, omega_eb_b, dcm_b_o.T, q_o_b
            )
            env = Environment({**props, **commands}, definitions)
            force_lbf, moment_lbfft = aero.evaluate(env)
            force_b = force_lbf * LBF
            moment_b = moment_lbfft * (LBF * FT)
            fcs = {k: env.get(k) for k in aero.fcs}
            aux = (force_b, moment_b, omega_ob_b, rates_a, JSBSimInputs(commands, fcs))
            return rmatvec3(dcm_b_a, force_b), aux

        tr = translational(
            self, t, state.position, state.airspeed, dcm_o_abar, force_fn, wind, rotation=True
        )
        return dcm_b_a, q_o_b, tr

    def vector_field(self, t, state: SixDofState, wind, controls) -> SixDofState:
        dcm_b_a, _, tr = self._evaluate(t, state, wind, controls)
        _, moment_b, omega_ob_b, _, _ = tr.aux
        return sequential_derivative(self, state, tr, dcm_b_a, moment_b, omega_ob_b, None)

    def outputs(self, t, state: SixDofState, wind, controls) -> Outputs:
        _, q_o_b, tr = self._evaluate(t, state, wind, controls)
        force_b, _, _, rates_a, applied = tr.aux
        return model_outputs(
            self,
            tr,
            state.position,
            state.airspeed,
            state.alpha,
            state.beta,
            euler_from_quat(state.q_o_abar),
            applied,
            force_b,
            load_factor=-force_b[2] / (self.aircraft.mass * G0),
            body_rates=state.body_rates,
            euler=euler_from_quat(q_o_b),
            aero_rates_b=rates_a,
            aero_in_range=jnp.ones((), bool),
        )

    def state_from(self, condition: InitialCondition) -> SixDofState:
        c = condition
        return SixDofState(c.position, c.airspeed, c.q_o_abar, c.alpha, c.beta, c.omega_ib_b)

    def check_state(self, state: SixDofState) -> SixDofState:
        q = check_unit_quaternion(state.q_o_abar, "q_o_abar")
        v = check_airspeed(state.airspeed, self.min_airspeed, type(self).__name__)
        b = eqx.error_if(
            state.beta,
            ~(jnp.abs(state.beta) < self.max_sideslip),
            "initial state: |beta| must be below max_sideslip (the model is singular at 90°).",
        )
        return eqx.tree_at(lambda s: (s.q_o_abar, s.airspeed, s.beta), state, (q, v, b))

    def event(self):
        def cond(t, y):
            return jnp.minimum(
                jnp.cos(y.beta) - np.cos(self.max_sideslip), y.airspeed - self.min_airspeed
            )

        return cond

    # -- trim ---------------------------------------------------------------------------
    def trim_unknowns(self) -> dict:
        """One input per axis that the file reads: the pilot command where the FCS reads
        it, else the surface position itself (a file without FCS)."""
        axes = (
            ("fcs/elevator-cmd-norm", "fcs/elevator-pos-rad"),
            ("fcs/aileron-cmd-norm", "fcs/right-aileron-pos-rad", "fcs/left-aileron-pos-rad"),
            ("fcs/rudder-cmd-norm", "fcs/rudder-pos-rad"),
        )
        out = {}
        for names in axes:
            used = [n for n in names if n in self.reads and n in self.input_names]
            if used:
                out[used[0]] = 0.0
        return out

    def trim_inputs(self, values) -> dict:
        return {n: values[n] for n in self.trim_unknowns()}

    def trim_residual(self, t, state, inputs, wind, turn_rate):
        d = self.vector_field(t, state, wind, lambda t, y: inputs)
        return jnp.concatenate([jnp.stack([d.airspeed, d.alpha, d.beta]), d.body_rates])

    # -- JSBSim initial conditions -------------------------------------------------------
    def initial_state_from_jsbsim(self, ic, *, wind=None) -> SixDofState:
        """The state at a JSBSim initial condition: a dict of ``ic/`` properties, or the
        path of a JSBSim initialisation file (``reset00.xml``; see `read_reset`).

        Position: ``ic/geod-alt-ft`` (geodetic height) or ``ic/h-sl-ft`` (taken as the
        geodetic height; JSBSim measures it along the radius, about 0.1 ft apart at mid
        latitudes), ``ic/lat-geod-deg|rad``, ``ic/long-gc-deg|rad``. Speed: ``ic/vt-fps``,
        ``ic/vt-kts``, ``ic/vc-kts`` (calibrated, subsonic), ``ic/mach`` (all relative to
        the air), or the body-axis ``ic/u-fps``, ``ic/v-fps``, ``ic/w-fps`` (kinematic).
        Attitude: ``ic/psi-true-deg|rad``, ``ic/theta-deg|rad``, ``ic/phi-deg|rad`` with
        ``ic/alpha-deg|rad``, ``ic/beta-deg|rad``; ``ic/gamma-deg|rad`` instead of theta
        when φ = β = 0 (then θ = α + γ). Rates: ``ic/p-rad_sec``, ``ic/q-rad_sec``,
        ``ic/r-rad_sec`` (body rates relative to the Earth, as JSBSim's). Any other
        property is refused by name.
        """
        return self.initial_state(**initial_keywords(self, ic), wind=wind)


def _refuse_engines(p: Parsed, without_propulsion: bool) -> None:
    if p.engines and not without_propulsion:
        e = p.engines[0]
        raise ValueError(
            f"{e.where}: the aircraft has {len(p.engines)} engine(s); jaxaero.jsbsim has no "
            "propulsion yet. load(..., without_propulsion=True) flies it without thrust."
        )


def load(
    name_or_path,
    *,
    root=None,
    earth=None,
    atmosphere=None,
    alphadot: str = "refuse",
    without_propulsion: bool = False,
) -> JSBSimModel:
    """A JSBSim aircraft as a jaxaero flight model (`JSBSimModel`), in flight only.

    **Arguments:**

    - ``name_or_path``: an aircraft name (``"c172x"``: ``<root>/aircraft/<name>/<name>.xml``)
      or the path of its XML file.
    - ``root``: JSBSim's root folder (with ``aircraft/`` and ``systems/``); default the
      installed ``jsbsim`` package's data folder.
    - ``earth``, ``atmosphere``: as for ``jaxaero.SixDofSequential`` (default
      ``FlatEarth()``, ``US76()``).
    - ``alphadot``: ``"refuse"`` (default): a file that reads ``aero/alphadot-rad_sec`` or
      ``aero/betadot-rad_sec`` is refused (this slice cannot supply them); ``"zero"``:
      they are 0, i.e. the terms that use them are dropped.
    - ``without_propulsion``: an aircraft with ``<engine>``s is refused unless this is
      true; then it flies with no thrust (its tanks still weigh their initial contents).

    Read: metrics, mass balance (empty weight, c.g., inertia with products, point masses,
    tanks at their contents), aerodynamics (every axis, the function operators of
    ``SUPPORTED_OPERATORS``) and the static FCS components of ``SUPPORTED_COMPONENTS``
    (systems named by ``file=`` are read from the aircraft's ``Systems`` folder or
    ``<root>/systems``). Ground reactions are not read: in flight only. Everything else is
    refused with a one-line ``ValueError`` naming the file, the element and its line.
    """
    if alphadot not in ("refuse", "zero"):
        raise ValueError(f"load: alphadot must be 'refuse' or 'zero'; got {alphadot!r}.")
    path = aircraft_file(name_or_path, root)
    p = parse(path, root)
    _refuse_engines(p, without_propulsion)
    weight, cg, inertia = mass_properties(p)
    aero = build_aerodynamics(p, cg)
    fcs = _fcs_definitions(p)
    definitions = {**aero.functions, **fcs}
    reads = external_reads(definitions)
    inputs, aliases = _inputs_and_aliases(p, definitions, reads)
    fcs.update(aliases)
    definitions.update(aliases)
    available = set(STATE_PROPERTIES) | set(inputs) | set(metrics_properties(p))
    if alphadot == "zero":
        available |= {"aero/alphadot-rad_sec", "aero/betadot-rad_sec"}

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

    check_graph(definitions, available, lambda d: d.reads(), unknown)
    earth, atmosphere = default_earth_atmosphere(earth, atmosphere)
    aero = dataclasses.replace(aero, fcs=fcs, neutral=tuple(sorted(inputs.items())))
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
    )
